"""The walker census: (evolved on) x (strategy), each cell seeded runs whose champions are
walked on every engine and classified by the walker rule (current version).

A cell's grammar (one engine or several, randomisation, settings, curricula, '~ENGINES'
selection) is harness.studies.cells's.
For each cell: the fraction of runs whose champion walks on its own engine(s), on each of
the four, and on all four, with Wilson intervals. Reil and Husbands (the paper's
reference [9]) report ~10 % of runs giving stable walkers. Stored as kind "walkers".
"""

from __future__ import annotations

import dataclasses
import os
from collections import Counter
from pathlib import Path

import numpy as np

import backends

from ..core import genome as genome_mod
from ..core.config import ConfigError, EvalConfig
from ..core.evaluate import Evaluator
from ..core.settings import differences, to_dict
from ..core.stats import wilson_interval
from ..core.walker import WALKER_RULE_VERSION, terms
from ..run import cost
from ..run.campaign import seeded_runs
from ..run.evolve import RunSummary, reselect
from ..run.store import Store
from .cells import Stage as Stage
from .cells import cell_name as cell_name
from .cells import cell_name_of, parse_stages, stages_name
from .cells import parse_cell as parse_cell

DEFAULT_CELLS = ("mujoco", "ode", "mujoco,ode", "ode,bullet", "mujoco,ode@friction=0.6:1.2,mass=0.9:1.1")


class Judges:
    """Walks champions on any engine under a curriculum's last stage's settings (a stage that
    changes the controller changes the dynamics, so the experiment's settings would judge a
    different gait): one Evaluator per (engine, settings), opened on first use."""

    def __init__(self, ev: EvalConfig):
        self.ev, self._open = ev, {}

    def walk(self, stage: Stage, engine: str, genomes: list) -> list[dict]:
        """The score rows of ``genomes`` on ``engine`` (nominal conditions, one batch) under the
        settings of ``stage``, the last of the genomes' curriculum."""
        if (engine, stage.settings) not in self._open:
            self._open[engine, stage.settings] = Evaluator(engine, stage.eval_config(self.ev))
        scores = self._open[engine, stage.settings].evaluate_genomes(genomes).scores
        return [scores.row(b) for b in range(len(genomes))]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for e in self._open.values():
            e.close()


def later_generations(cells, generations: int, stage_generations: int | None) -> int | None:
    """A curriculum's later stages' generations when they differ from ``generations`` (then
    part of an experiment's stored configuration), else None."""
    curriculum = any(">" in c for c in cells)
    return stage_generations if curriculum and stage_generations not in (None, generations) else None


def curriculum_runs(
    stages,
    strategy,
    n_runs: int,
    generations: int,
    stage_generations: int,
    population: int,
    ev: EvalConfig,
    store: Store,
    out_dir,
    combine: str,
    progress: bool,
    symmetry: str,
    where: dict | None,
    conditions: int = 1,
    select_by: str = "fitness",
    optimizer: str = "ga",
) -> tuple[list, list]:
    """Seeds 1..n_runs through every stage, each stage's run of seed S starting from the
    previous stage's run of seed S; (the last stage's RunSummaries, every stage's run ids).
    ``select_by`` ranks a '~ENGINES' stage's selection (evolve --select-by)."""
    sources, ids = None, []
    for k, stage in enumerate(stages):
        runs = seeded_runs(
            stage.engines,
            strategy,
            n_runs,
            generations if k == 0 else stage_generations,
            population,
            stage.eval_config(ev),
            store,
            out_dir,
            progress,
            symmetry=symmetry,
            combine=combine,
            randomize=stage.randomize,
            conditions=conditions if stage.randomize else 1,
            sources=sources,
            optimizer=optimizer,
            **(where or {}),
        )
        sources = {s.seed: f"{Path(store.path).resolve()}:{s.run_id}" for s in runs}
        ids.append([s.run_id for s in runs])
    if stages[-1].select:
        runs = [selected(store, s, stages[-1].select.split(","), select_by, out_dir) for s in runs]
    return runs, ids


def selected(store: Store, run: RunSummary, engines: list, by: str, out_dir) -> RunSummary:
    """``run`` with its champion chosen again by a walk on ``engines`` ranked ``by`` (reselect),
    the walk's cost added to the run's selection (a kept selection is not walked again)."""
    with cost.Meter() as m:
        path, scores = reselect(store, run.run_id, engines, Path(out_dir), by=by)
    cost.record(store, run.run_id, "selection", m, os.cpu_count() or 1)
    return dataclasses.replace(
        run,
        champion=str(path),
        champion_scores=scores,
        best_fitness=float(scores["fitness"]),
        cost=cost.of_run(store, run.run_id),
    )


def _run_settings(
    ev: EvalConfig,
    symmetry: str,
    combine: str,
    conditions: int,
    stages: list,
    select_by: str = "fitness",
    optimizer: str = "ga",
) -> list[str]:
    """What this row's runs changed from the defaults, besides the cell and sensors (in the report)."""
    several = any(len(st.engines.split(",")) > 1 for st in stages)
    randomised = any(st.randomize for st in stages)
    return (
        [d for d in differences(ev, EvalConfig()) if not d.startswith("controller.sensors=")]
        + ([f"ga.symmetry={symmetry}"] if symmetry != "none" else [])
        + ([f"combine={combine}"] if combine != "min" and (several or (randomised and conditions > 1)) else [])
        + ([f"conditions={conditions}"] if randomised and conditions > 1 else [])
        + ([f"select_by={select_by}"] if select_by != "fitness" and stages[-1].select else [])
        + ([f"ga.optimizer={optimizer}"] if optimizer != "ga" else [])
    )


def _row(cell: str, own: list, strategy: str, runs, walked: list, judges: list) -> dict:
    n = len(runs)
    on = {j: sum(int(w[j]["walker"]) for w in walked) for j in judges}
    own_n = sum(int(all(w[j]["walker"] for j in own)) for w in walked)
    all_n = sum(int(all(w[j]["walker"] for j in judges)) for w in walked)
    rule = walked[0][judges[0]]["walker_rule"] if walked else WALKER_RULE_VERSION
    failures = {j: {t: sum(int(t in w[j]["walker_failures"]) for w in walked) for t in terms(rule)} for j in judges}
    # The gaits by name on each engine (harness.core.gaits), and walker rule 3's verdict beside the rule applied.
    classes = {j: dict(Counter(w[j].get("gait_class", "?") for w in walked).most_common()) for j in judges}
    v3_on = {j: sum(int(w[j].get("walker_v3", False)) for w in walked) for j in judges}
    v3_all = sum(int(all(w[j].get("walker_v3", False) for j in judges)) for w in walked)
    return {
        **_per_core_hour(runs, {"all": all_n, "v3_all": v3_all}),
        "cell": cell,
        "strategy": strategy,
        "runs": n,
        "own": own_n,
        "own_ci": wilson_interval(own_n, n),
        "all": all_n,
        "all_ci": wilson_interval(all_n, n),
        "on": on,
        "on_ci": {j: wilson_interval(on[j], n) for j in judges},
        "failures": failures,
        "classes": classes,
        "v3_on": v3_on,
        "v3_all": v3_all,
        "v3_all_ci": wilson_interval(v3_all, n),
        "median_best": float(np.median([s.best_fitness for s in runs])),
        "run_ids": [s.run_id for s in runs],
        "champions": [
            {
                "seed": s.seed,
                "run_id": s.run_id,
                "champion": s.champion,
                "scores": {
                    j: {
                        k: w[j].get(k)
                        for k in (
                            "fitness",
                            "distance",
                            "walker",
                            "walker_failures",
                            "stance_slip",
                            "steps",
                            "hip_sign_changes",
                            "max_tilt",
                            "duty_factor",
                            "duty_balance",
                            "crossing",
                            "flight",
                            "gait_class",
                            "walker_v3",
                            "walker_v3_failures",
                            "walk_factor",
                            "gait",
                        )
                    }
                    for j in judges
                },
            }
            for s, w in zip(runs, walked)
        ],
    }


def _per_core_hour(runs, counts: dict) -> dict:
    """The runs' core-hours (harness.run.cost: wall x cores, evaluation and selection) and, per
    count of gaits, gaits per core-hour with the Wilson interval of the count's proportion
    scaled alike; nothing when a run has no recorded cost (stored before costs were)."""
    if not runs or any(getattr(s, "cost", None) is None for s in runs):
        return {}
    hours = sum(s.cost["core_s"] for s in runs) / 3600.0
    out = {"core_hours": hours}
    for name, k in counts.items():
        lo, hi = wilson_interval(k, len(runs))
        out[f"{name}_per_core_hour"] = k / hours
        out[f"{name}_per_core_hour_ci"] = (lo * len(runs) / hours, hi * len(runs) / hours)
    return out


def check_selection(cells, select_by: str) -> None:
    """A ranking other than fitness needs a cell that selects ('~ENGINES')."""
    if select_by != "fitness" and not any(parse_stages(c)[-1].select for c in cells):
        raise ConfigError(f"--select-by {select_by} ranks a selection: no --cell ends in '~ENGINES'")


def run(
    cells,
    strategies,
    n_runs: int,
    generations: int,
    population: int,
    ev: EvalConfig,
    store: Store,
    out_dir,
    combine: str = "min",
    progress: bool = True,
    symmetry: str = "none",
    where: dict | None = None,
    stage_generations: int | None = None,
    conditions: int = 1,
    select_by: str = "fitness",
    optimizer: str = "ga",
) -> list[dict]:
    """Walker census: one row per (cell, strategy): runs, walkers on their own engines, per
    engine, on all. ``where``: seeded_runs' executor and address (the runs on a Ray cluster);
    ``stage_generations``: a curriculum's later stages' generations (default ``generations``);
    ``conditions``: randomised draws per generation in a randomised stage; ``select_by``: how a
    '~ENGINES' cell's champion is ranked there (fitness, or walkers first); ``optimizer``: the GA
    or CMA-ES (GAConfig.optimizer). Stored with its
    configuration (``conditions`` there only when above 1, ``select_by`` only when not fitness,
    ``optimizer`` only when not the GA,
    so a census stored before the option existed is found again)."""
    cells = [stages_name(c) for c in cells]
    check_selection(cells, select_by)
    later = later_generations(cells, generations, stage_generations)
    judges = list(backends.known())
    table = []
    with Judges(ev) as judge:
        for text in cells:
            stages = parse_stages(text)
            own = stages[-1].engines.split(",")
            for strategy in strategies:
                runs, stage_ids = curriculum_runs(
                    stages,
                    strategy,
                    n_runs,
                    generations,
                    later or generations,
                    population,
                    ev,
                    store,
                    out_dir,
                    combine,
                    progress,
                    symmetry,
                    where,
                    conditions,
                    select_by,
                    optimizer,
                )
                champions = [genome_mod.load(s.champion) for s in runs]
                rows = {j: judge.walk(stages[-1], j, champions) for j in judges}
                walked = [{j: rows[j][k] for j in judges} for k in range(len(runs))]
                table.append(
                    {
                        **_row(cell_name_of(stages), own, strategy, runs, walked, judges),
                        **({"stage_run_ids": stage_ids} if len(stages) > 1 else {}),
                        "sensors": ev.controller.sensors,
                        "settings": _run_settings(ev, symmetry, combine, conditions, stages, select_by, optimizer),
                    }
                )
    store.save_experiment(
        "walkers",
        {
            "cells": cells,
            "strategies": list(strategies),
            "runs": n_runs,
            "generations": generations,
            "population": population,
            "combine": combine,
            "eval": to_dict(ev),
            **({"symmetry": symmetry} if symmetry != "none" else {}),
            **({"stage_generations": later} if later else {}),
            **({"conditions": conditions} if conditions > 1 else {}),
            **({"select_by": select_by} if select_by != "fitness" else {}),
            **({"optimizer": optimizer} if optimizer != "ga" else {}),
        },
        {"cells": cells, "judges": list(backends.known()), "rows": table},
    )
    return table
