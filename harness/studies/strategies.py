"""The paper's Fig. 2: seeded runs per strategy, best and mean fitness per generation
over runs with 95 % Student-t bands, a summary table and Mann-Whitney U tests between
strategies. Each run is stored like any other; rerunning continues where it stopped.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..core.config import EvalConfig, GAConfig
from ..core.settings import to_dict
from ..core.stats import mann_whitney, mean_band
from ..run.campaign import seeded_runs
from ..run.store import Store
from .oscillation import oscillating_fraction


def compare(
    backend: str,
    names,
    n_runs: int,
    generations: int,
    population: int,
    ev: EvalConfig,
    store: Store,
    out_dir,
    threshold: float = 1.0,
    progress: bool = True,
    where: dict | None = None,
) -> dict:
    """``where``: seeded_runs' executor and address (the runs on a Ray cluster)."""
    per = {}
    every = seeded_runs(
        backend, list(names), n_runs, generations, population, ev, store, out_dir, progress, **(where or {})
    )  # one batch: on a cluster every strategy's runs at once
    for k, name in enumerate(names):
        runs = every[k * n_runs : (k + 1) * n_runs]
        best = np.array([[h["best"] for h in store.history(s.run_id)] for s in runs])
        mean = np.array([[h["mean"] for h in store.history(s.run_id)] for s in runs])
        reach = [int(np.argmax(b >= threshold)) if (b >= threshold).any() else None for b in best]
        checkpoints = sorted({0, 10, 25, 50, generations - 1} & set(range(generations)))
        b_mean, b_lo, b_hi = mean_band(best)
        m_mean, m_lo, m_hi = mean_band(mean)
        per[name] = {
            "runs": [s.run_id for s in runs],
            "final_best": best[:, -1].tolist(),
            "curves": {
                "best": b_mean.tolist(),
                "best_lo": b_lo.tolist(),
                "best_hi": b_hi.tolist(),
                "mean": m_mean.tolist(),
                "mean_lo": m_lo.tolist(),
                "mean_hi": m_hi.tolist(),
            },
            "best_at": {str(g): float(b_mean[g]) for g in checkpoints},
            "generations_to_threshold": reach,
            "median_generations_to_threshold": (
                float(np.median([r for r in reach if r is not None])) if any(r is not None for r in reach) else None
            ),
            "walker_runs": sum(int(s.champion_scores["walker"]) for s in runs),
            "generation0_oscillating": {
                k: float(
                    np.mean(
                        [oscillating_fraction(store.genes(s.run_id, 0), name, GAConfig().coef, ev)[k] for s in runs]
                    )
                )
                for k in ("active", "periodic")
            },
        }
    tests = []
    for a, b in itertools.combinations(names, 2):
        u, p = mann_whitney(per[a]["final_best"], per[b]["final_best"])
        tests.append({"a": a, "b": b, "U": float(u), "p": float(p)})
    return {
        "backend": backend,
        "runs": n_runs,
        "generations": generations,
        "population": population,
        "threshold": threshold,
        "strategies": per,
        "mann_whitney": tests,
    }


def run(
    backend: str,
    names,
    n_runs: int,
    generations: int,
    population: int,
    ev: EvalConfig,
    store: Store,
    out_dir,
    threshold: float = 1.0,
    progress: bool = True,
    where: dict | None = None,
) -> dict:
    """The comparison, stored with its configuration."""
    r = compare(backend, names, n_runs, generations, population, ev, store, out_dir, threshold, progress, where)
    store.save_experiment(
        "strategies",
        {
            "backend": backend,
            "strategies": list(names),
            "runs": n_runs,
            "generations": generations,
            "population": population,
            "threshold": threshold,
            "eval": to_dict(ev),
        },
        r,
    )
    return r
