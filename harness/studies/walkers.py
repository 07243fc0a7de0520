"""The walker census: the fraction of seeded runs whose champion is a walker, per strategy.

Reil and Husbands (the paper's reference [9]) report ~10 % of runs giving stable walkers.
The table is stored (kind "walkers") so that the report can show it.
"""
from __future__ import annotations

import numpy as np

from ..core.config import EvalConfig, to_dict
from ..run.evolve import seeded_runs
from ..run.store import Store
from .stats import wilson_interval


def census(backend: str, strategies, n_runs: int, generations: int, population: int, ev: EvalConfig,
                  store: Store, out_dir, progress: bool = True) -> list[dict]:
    """For each strategy, seeds 1..n_runs: is the champion a walker (WalkerRule)? Also counts
    the runs in which any individual of any generation was one."""
    table = []
    for strategy in strategies:
        runs = seeded_runs(backend, strategy, n_runs, generations, population, ev, store, out_dir, progress)
        walkers = sum(int(s.champion_scores["walker"]) for s in runs)
        any_walker = sum(int(any(h["walkers"] > 0 for h in store.history(s.run_id))) for s in runs)
        table.append({"strategy": strategy, "runs": n_runs, "walkers": walkers, "fraction": walkers / n_runs,
                      "ci": wilson_interval(walkers, n_runs), "runs_with_any_walker": any_walker,
                      "median_best": float(np.median([s.best_fitness for s in runs])),
                      "run_ids": [s.run_id for s in runs],
                      "walker_seeds": [s.seed for s in runs if s.champion_scores["walker"]]})
    return table


def run(backend: str, strategies, n_runs: int, generations: int, population: int, ev: EvalConfig, store: Store,
        out_dir, progress: bool = True) -> list[dict]:
    """The census, stored with its configuration."""
    table = census(backend, strategies, n_runs, generations, population, ev, store, out_dir, progress)
    store.save_experiment("walkers", {"backend": backend, "strategies": list(strategies), "runs": n_runs,
                                      "generations": generations, "population": population, "eval": to_dict(ev)},
                          {"backend": backend, "rows": table})
    return table


