"""Experiments made of many runs. Each run is stored like any other."""
from __future__ import annotations

import math

import numpy as np

from .config import EvalConfig, GAConfig, RunConfig, to_dict
from .evolve import evolve
from .store import Store


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def walker_census(backend: str, strategies, n_runs: int, generations: int, population: int, ev: EvalConfig,
                  store: Store, out_dir, progress: bool = True) -> list[dict]:
    """For each strategy, seeds 1..n_runs: is the champion a walker (WalkerRule)? Also counts
    the runs in which any individual of any generation was one."""
    table = []
    for strategy in strategies:
        bests, walkers, any_walker, run_ids = [], 0, 0, []
        for seed in range(1, n_runs + 1):
            cfg = RunConfig(backend=backend, seed=seed, eval=ev,
                            ga=GAConfig(strategy=strategy, generations=generations, population=population))
            previous = store.find_run(to_dict(cfg))  # re-running the command continues where it stopped
            s = evolve(cfg, store, out_dir, progress=progress, run_id=previous and previous["id"])
            bests.append(s.best_fitness)
            walkers += int(s.champion_scores["walker"])
            any_walker += int(any(h["walkers"] > 0 for h in store.history(s.run_id)))
            run_ids.append(s.run_id)
        table.append({"strategy": strategy, "runs": n_runs, "walkers": walkers, "fraction": walkers / n_runs,
                      "ci": wilson_interval(walkers, n_runs), "runs_with_any_walker": any_walker,
                      "median_best": float(np.median(bests)),
                      "run_ids": run_ids})
    return table
