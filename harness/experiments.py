"""Experiments made of many runs (each stored like any other run; rerunning continues).

- ``seeded_runs``: R seeded runs per strategy, reusing finished or interrupted runs of
  the same configuration found in the store.
- ``walker_census``: the fraction of runs whose champion is a walker.
- ``strategies``: the paper's Fig. 2: best and mean fitness per generation over runs
  with 95 % bands, a summary table and Mann-Whitney U tests between strategies.
"""
from __future__ import annotations

import itertools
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


def seeded_runs(backend: str, strategy: str, n_runs: int, generations: int, population: int, ev: EvalConfig,
                store: Store, out_dir, progress: bool = True) -> list:
    """Seeds 1..n_runs of one strategy; RunSummary per run."""
    summaries = []
    for seed in range(1, n_runs + 1):
        cfg = RunConfig(backend=backend, seed=seed, eval=ev,
                        ga=GAConfig(strategy=strategy, generations=generations, population=population))
        previous = store.find_run(to_dict(cfg))  # re-running the command continues where it stopped
        summaries.append(evolve(cfg, store, out_dir, progress=progress, run_id=previous and previous["id"]))
    return summaries


def walker_census(backend: str, strategies, n_runs: int, generations: int, population: int, ev: EvalConfig,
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


def _band(values: np.ndarray) -> tuple:
    """Mean and a 95 % normal-approximation band over runs (axis 0)."""
    mean = values.mean(axis=0)
    half = 1.96 * values.std(axis=0, ddof=1) / np.sqrt(len(values)) if len(values) > 1 else np.zeros_like(mean)
    return mean, mean - half, mean + half


def oscillating_fraction(genes: np.ndarray, strategy: str, coef: float, ev: EvalConfig) -> dict:
    """Fractions of a population whose network outputs move (Beer's activity criterion) and
    are periodic (a measured return) during the controller's window: warm-up, then the episode."""
    from .genome import bias_mode_of, decode, neurons_for
    from .oscillation import CensusConfig, run_circuits

    w, b, tau = decode(genes, neurons_for(genes.shape[1], strategy), strategy)
    mode = "adaptive" if bias_mode_of(strategy) == "adaptive" else "random"
    cfg = CensusConfig(mode=mode, coef=coef, dt=ev.controller.network_dt)
    steps = ev.physics_steps // ev.controller.physics_per_network_step
    act, per = run_circuits(w, b, tau, np.zeros(b.shape), ev.controller.warmup, steps, cfg, steps)
    return {"active": float((act > cfg.threshold).any(axis=-1).mean()), "periodic": float(np.isfinite(per).mean())}


def strategies(backend: str, names, n_runs: int, generations: int, population: int, ev: EvalConfig,
               store: Store, out_dir, threshold: float = 1.0, progress: bool = True) -> dict:
    from scipy.stats import mannwhitneyu

    per = {}
    for name in names:
        runs = seeded_runs(backend, name, n_runs, generations, population, ev, store, out_dir, progress)
        best = np.array([[h["best"] for h in store.history(s.run_id)] for s in runs])
        mean = np.array([[h["mean"] for h in store.history(s.run_id)] for s in runs])
        reach = [int(np.argmax(b >= threshold)) if (b >= threshold).any() else None for b in best]
        checkpoints = sorted({0, 10, 25, 50, generations - 1} & set(range(generations)))
        b_mean, b_lo, b_hi = _band(best)
        m_mean, m_lo, m_hi = _band(mean)
        per[name] = {
            "runs": [s.run_id for s in runs],
            "final_best": best[:, -1].tolist(),
            "curves": {"best": b_mean.tolist(), "best_lo": b_lo.tolist(), "best_hi": b_hi.tolist(),
                       "mean": m_mean.tolist(), "mean_lo": m_lo.tolist(), "mean_hi": m_hi.tolist()},
            "best_at": {str(g): float(b_mean[g]) for g in checkpoints},
            "generations_to_threshold": reach,
            "median_generations_to_threshold": (float(np.median([r for r in reach if r is not None]))
                                                if any(r is not None for r in reach) else None),
            "walker_runs": sum(int(s.champion_scores["walker"]) for s in runs),
            "generation0_oscillating": {k: float(np.mean([oscillating_fraction(store.genes(s.run_id, 0), name,
                                                                               GAConfig().coef, ev)[k]
                                                          for s in runs])) for k in ("active", "periodic")},
        }
    tests = []
    for a, b in itertools.combinations(names, 2):
        u, p = mannwhitneyu(per[a]["final_best"], per[b]["final_best"], alternative="two-sided")
        tests.append({"a": a, "b": b, "U": float(u), "p": float(p)})
    return {"backend": backend, "runs": n_runs, "generations": generations, "population": population,
            "threshold": threshold, "strategies": per, "mann_whitney": tests}


def transfer(engines, n_runs: int, generations: int, population: int, strategy: str, ev: EvalConfig, store: Store,
             out_dir, progress: bool = True) -> dict:
    """Evolve on each engine (seeds 1..n_runs), walk every champion on every engine.

    fitness[s][t]: mean fitness on engine t of the champions evolved on s; kept[s][t]:
    the mean over champions of fitness on t / fitness on s; walkers[s][t]: how many walk on t.
    """
    from . import genome as genome_mod
    from .evaluate import Evaluator

    champions = {src: [genome_mod.load(r.champion) for r in
                       seeded_runs(src, strategy, n_runs, generations, population, ev, store, out_dir, progress)]
                 for src in engines}
    scores = {}
    for tgt in engines:
        with Evaluator(tgt, ev) as evaluator:
            for src in engines:
                scores[src, tgt] = [evaluator.evaluate_genome(g).scores.row(0) for g in champions[src]]
    fit = {s: {t: float(np.mean([r["fitness"] for r in scores[s, t]])) for t in engines} for s in engines}
    kept = {s: {t: float(np.mean([b["fitness"] / a["fitness"] if a["fitness"] > 0 else 0.0
                                  for a, b in zip(scores[s, s], scores[s, t])])) for t in engines} for s in engines}
    walk = {s: {t: int(sum(r["walker"] for r in scores[s, t])) for t in engines} for s in engines}
    return {"engines": list(engines), "runs": n_runs, "generations": generations, "population": population,
            "strategy": strategy, "fitness": fit, "kept": kept, "walkers": walk,
            "champions": {s: [str(g.provenance.get("run_id")) for g in champions[s]] for s in engines},
            "cells": {f"{s}->{t}": scores[s, t] for s in engines for t in engines}}
