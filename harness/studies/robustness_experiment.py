"""The robustness experiment: the walker census's champions swept on every engine, and
rank tests of its three questions (strategies, engines of origin, engines as judges).

Each champion (every run of every stored walker census, once) is swept through the chosen
perturbations on each engine (``robustness.sweep``, stored per engine and perturbation, so a
repeated or interrupted experiment reuses what is done). Per champion, engine and
perturbation: the *standing area* (the mean over the levels of the fraction of trials that
stay up), the *walking area* (the same for the walker rule) and *fitness kept* (the mean
over the levels of the mean fitness over the nominal fitness). Comparisons, each per
perturbation on the standing area averaged over the engines:
- strategies (same cell): Kruskal-Wallis over the strategies, and Mann-Whitney U of each
  pair (does run-time bias adaptation give more robust gaits?);
- engines of origin (same strategy and settings): Kruskal-Wallis over the cells, when there
  are several;
- engines as judges: Friedman over the four engines, each champion its own block (which
  engine is most and least forgiving of the same gaits).
Stored as kind "robustness-experiment".
"""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path

import numpy as np

from ..core import genome as genome_mod
from ..core.config import ConfigError, EvalConfig
from ..core.settings import from_dict
from ..core.stats import friedman, kruskal, mann_whitney
from ..run import tasks
from . import coef_control as coef_control_mod
from . import robustness

DEFAULT_PERTURBATIONS = ("slope", "push")


def champions(store, cells=(), strategies=(), runs_per_group: int | None = None, groups=()) -> list[dict]:
    """Every open-loop champion of the stored walker censuses, once (by run id), with its
    group: {group, cell, strategy, settings, seed, run_id, path}; filtered by cell and
    strategy, and by group label (``groups``: as printed, e.g. 'mujoco / adaptive').
    Closed-loop champions are left out: pushes, motor noise and posed starts
    replay open-loop commands."""
    seen, out = set(), []
    for _, result in store.experiments("walkers"):
        for row in result.get("rows", []):
            if (cells and row["cell"] not in cells) or (strategies and row["strategy"] not in strategies):
                continue
            if row.get("sensors", "none") != "none":
                continue
            settings = [s for s in row.get("settings", []) if not s.startswith("ga.symmetry=none")]
            group = f"{row['cell']} / {row['strategy']}" + (f" [{', '.join(settings)}]" if settings else "")
            if groups and group not in groups:
                continue
            for c in row["champions"]:
                if c["run_id"] in seen:
                    continue
                seen.add(c["run_id"])
                out.append(
                    {
                        "group": group,
                        "cell": row["cell"],
                        "strategy": row["strategy"],
                        "settings": settings,
                        "seed": c["seed"],
                        "run_id": c["run_id"],
                        "path": c["champion"],
                    }
                )
    if runs_per_group is not None:
        kept = []
        for g in dict.fromkeys(c["group"] for c in out):
            kept += sorted((c for c in out if c["group"] == g), key=lambda c: c["seed"])[:runs_per_group]
        out = kept
    return out


def summarise(rows: list[dict], engine: str, name: str) -> dict:
    """One champion's areas on one engine for one perturbation (its sweep's rows)."""
    levels = [r for r in rows if r["backend"] == engine and r["perturbation"] == name]
    nominal = next(r for r in rows if r["backend"] == engine and r["perturbation"] == "none")["fitness"][0]
    kept = [np.mean(r["fitness"]) / nominal if nominal > 0 else np.nan for r in levels]
    return {
        "standing": float(np.mean([r["standing"] for r in levels])),
        "walking": float(np.mean([r["walking"] for r in levels])),
        "kept": float(np.nanmean(kept)) if np.any(np.isfinite(kept)) else None,
        "nominal_walker": bool(
            next(r for r in rows if r["backend"] == engine and r["perturbation"] == "none")["walking"]
        ),
    }


def compare(per: list[dict], engines, names) -> list[dict]:
    """The three comparisons on the standing area (mean over engines for the first two)."""
    out = []
    for name in names:
        mean = {c["run_id"]: float(np.mean([c["areas"][e][name]["standing"] for e in engines])) for c in per}
        by_cell = {}
        for c in per:
            by_cell.setdefault((c["cell"], tuple(c["settings"])), []).append(c)
        for (cell, settings), members in by_cell.items():  # strategies within a cell and settings
            groups = {}
            for c in members:
                groups.setdefault(c["strategy"], []).append(mean[c["run_id"]])
            if len(groups) >= 2:
                h, p = kruskal(list(groups.values()))
                out.append(
                    {
                        "question": "strategies",
                        "perturbation": name,
                        "within": f"{cell} {list(settings)}",
                        "test": "Kruskal-Wallis",
                        "statistic": h,
                        "p": p,
                        "medians": {k: float(np.median(v)) for k, v in groups.items()},
                        "n": {k: len(v) for k, v in groups.items()},
                    }
                )
                for a, b in itertools.combinations(sorted(groups), 2):
                    u, pu = mann_whitney(groups[a], groups[b])
                    out.append(
                        {
                            "question": "strategies",
                            "perturbation": name,
                            "within": f"{cell} {list(settings)}",
                            "test": f"Mann-Whitney {a} vs {b}",
                            "statistic": u,
                            "p": pu,
                            "medians": {a: float(np.median(groups[a])), b: float(np.median(groups[b]))},
                            "n": {a: len(groups[a]), b: len(groups[b])},
                        }
                    )
        by_strategy = {}
        for c in per:
            by_strategy.setdefault((c["strategy"], tuple(c["settings"])), {}).setdefault(c["cell"], []).append(
                mean[c["run_id"]]
            )
        for (strategy, settings), cells in by_strategy.items():
            if len(cells) >= 2:
                h, p = kruskal(list(cells.values()))
                out.append(
                    {
                        "question": "engines of origin",
                        "perturbation": name,
                        "within": f"{strategy} {list(settings)}",
                        "test": "Kruskal-Wallis",
                        "statistic": h,
                        "p": p,
                        "medians": {k: float(np.median(v)) for k, v in cells.items()},
                        "n": {k: len(v) for k, v in cells.items()},
                    }
                )
        if len(engines) >= 3 and len(per) >= 2:
            columns = [[c["areas"][e][name]["standing"] for c in per] for e in engines]
            chi2, p = friedman(columns)
            out.append(
                {
                    "question": "engines as judges",
                    "perturbation": name,
                    "within": "all champions",
                    "test": "Friedman",
                    "statistic": chi2,
                    "p": p,
                    "medians": {e: float(np.median(col)) for e, col in zip(engines, columns)},
                    "means": {e: float(np.mean(col)) for e, col in zip(engines, columns)},
                    "n": {e: len(per) for e in engines},
                }
            )
    return out


def _load(store, c: dict):
    """A census champion's path, genome, evaluation settings and genome key."""
    path = Path(c["path"]) if Path(c["path"]).is_absolute() else store.champion_path(c["path"])
    g = genome_mod.load(path)
    cfg = from_dict(EvalConfig, g.evaluation, "evaluation") if g.evaluation else EvalConfig()
    return path, g, cfg, hashlib.sha256(json.dumps(g.to_json()["network"], sort_keys=True).encode()).hexdigest()[:16]


def prefetch_on_ray(store, chosen, engines, names, trials: int, seed: int, address: str, progress=None) -> int:
    """Every (champion, engine, perturbation) sweep not yet stored, computed as one Ray task
    each on the cluster at ``address`` and stored here as it arrives (so the pass that follows
    only reads the store); a task whose worker dies is retried once by Ray (a sweep is a pure
    function of its inputs). Returns how many were computed."""
    calls, keys = [], []
    for c in chosen:
        _, g, cfg, key = _load(store, c)
        for e in engines:
            for name in names:
                k = robustness.part_key(key, e, name, cfg, trials, seed)
                if store.experiment("robustness-part", k) is None:
                    calls.append((g, e, name, cfg, trials, seed))
                    keys.append(k)
    total = len(calls)
    for done, (i, part) in enumerate(
        tasks.map_tasks(robustness.compute_part, calls, executor="ray", address=address, retries=1), 1
    ):
        store.save_experiment("robustness-part", keys[i], part)
        if progress:
            progress(done, total, None)
    return total


def run(
    store,
    engines,
    names=DEFAULT_PERTURBATIONS,
    trials: int = 20,
    seed: int = 1,
    cells=(),
    strategies=(),
    runs_per_group: int | None = None,
    progress=None,
    groups=(),
    coef_control: bool = False,
    address: str | None = None,
) -> dict:
    """The sweeps of every selected champion and the comparisons, stored. ``coef_control``:
    also each adaptive champion's slopes at raised coef (harness.studies.coef_control).
    ``address``: the sweeps computed first as Ray tasks on that cluster (same results)."""
    names = robustness.check_names(names)
    chosen = champions(store, cells, strategies, runs_per_group, groups)
    if not chosen:
        raise ConfigError(
            f"{store.path}: no walker census champions to sweep (run gaitbench experiment walkers "
            f"into this store first)" + (" matching --cell/--strategy" if cells or strategies else "")
        )
    if address is not None:
        prefetch_on_ray(store, chosen, engines, names, trials, seed, address)
    per, adaptive = [], []
    for k, c in enumerate(chosen):
        path, g, cfg, key = _load(store, c)
        sweep = robustness.sweep(g, key, engines, names, cfg, trials, seed, store)
        per.append(
            {
                **c,
                "path": str(path),
                "areas": {e: {n: summarise(sweep["rows"], e, n) for n in names} for e in engines},
                "tolerance": sweep["tolerance"],
            }
        )
        if coef_control and g.bias_mode == "adaptive":
            adaptive.append(
                {
                    "run_id": c["run_id"],
                    "group": c["group"],
                    "coef": g.coef,
                    "fractions": {
                        e: coef_control_mod.fractions(coef_control_mod.walk(g, key, e, cfg, store)) for e in engines
                    },
                }
            )
        if progress:
            progress(k + 1, len(chosen), c)
    result = {
        "engines": list(engines),
        "perturbations": names,
        "trials": trials,
        "seed": seed,
        "champions": per,
        "comparisons": compare(per, engines, names),
    }
    if coef_control:
        result["coef_control"] = {
            "slopes": list(coef_control_mod.SLOPES),
            "multipliers": list(coef_control_mod.MULTIPLIERS),
            "champions": adaptive,
            "comparisons": coef_control_mod.compare(adaptive, engines) if adaptive else [],
        }
    store.save_experiment(
        "robustness-experiment",
        {
            "engines": list(engines),
            "perturbations": names,
            "trials": trials,
            "seed": seed,
            "cells": list(cells),
            "strategies": list(strategies),
            "runs_per_group": runs_per_group,
            "groups": list(groups),
            **({"coef_control": True} if coef_control else {}),
        },
        result,
    )
    return result
