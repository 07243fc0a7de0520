"""Transfer: evolve on each engine, walk every champion on every engine."""
from __future__ import annotations

import numpy as np

from ..core import genome as genome_mod
from ..core.config import EvalConfig, to_dict
from ..core.evaluate import Evaluator
from ..run.evolve import seeded_runs
from ..run.store import Store


def matrix(engines, n_runs: int, generations: int, population: int, strategy: str, ev: EvalConfig, store: Store,
             out_dir, progress: bool = True) -> dict:
    """Evolve on each engine (seeds 1..n_runs), walk every champion on every engine.

    fitness[s][t]: mean fitness on engine t of the champions evolved on s; kept[s][t]:
    the mean over champions of fitness on t / fitness on s; walkers[s][t]: how many walk on t.
    """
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


def run(engines, n_runs: int, generations: int, population: int, strategy: str, ev: EvalConfig, store: Store,
        out_dir, progress: bool = True) -> dict:
    """The transfer matrix, stored with its configuration."""
    r = matrix(engines, n_runs, generations, population, strategy, ev, store, out_dir, progress)
    store.save_experiment("transfer", {"engines": list(engines), "runs": n_runs, "generations": generations,
                                       "population": population, "strategy": strategy, "eval": to_dict(ev)}, r)
    return r
