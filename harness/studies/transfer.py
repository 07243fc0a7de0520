"""Transfer: evolve on each source (an engine, or several with one combined fitness, with
optional randomisation, or a curriculum of such stages: the walker census's cells), walk
every champion on every engine."""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..core import genome as genome_mod
from ..core.config import EvalConfig
from ..core.settings import to_dict
from ..run.store import Store
from .walkers import Judges, curriculum_runs, later_generations, parse_stages, stages_name


def matrix(
    engines,
    n_runs: int,
    generations: int,
    population: int,
    strategy: str,
    ev: EvalConfig,
    store: Store,
    out_dir,
    progress: bool = True,
    sources=None,
    combine: str = "min",
    where: dict | None = None,
    stage_generations: int | None = None,
    optimizer: str = "ga",
) -> dict:
    """Evolve on each source (seeds 1..n_runs; default: each engine alone), walk every
    champion on every engine.

    fitness[s][t]: mean fitness on engine t of the champions evolved on s; kept[s][t]: the
    mean over champions of fitness on t / their mean fitness on the engines of s (nominal
    conditions); walkers[s][t]: how many walk on t (walker rule, current version). A
    curriculum's later stages run ``stage_generations`` (default ``generations``).
    """
    sources = [stages_name(c) for c in (sources or engines)]
    stages = {src: parse_stages(src) for src in sources}
    own_engines = {src: stages[src][-1].engines.split(",") for src in sources}  # its last stage's
    champions = {}
    for src in sources:
        runs, _ = curriculum_runs(
            stages[src],
            strategy,
            n_runs,
            generations,
            stage_generations or generations,
            population,
            ev,
            store,
            out_dir,
            combine,
            progress,
            "none",
            where,
            optimizer=optimizer,
        )
        champions[src] = [genome_mod.load(r.champion) for r in runs]
    judges = list(dict.fromkeys(list(engines) + [n for s in sources for n in own_engines[s]]))
    with Judges(ev) as judge:
        scores = {(src, tgt): judge.walk(stages[src][-1], tgt, champions[src]) for tgt in judges for src in sources}

    def own(src, k):
        return float(np.mean([scores[src, e][k]["fitness"] for e in own_engines[src]]))

    fit = {s: {t: float(np.mean([r["fitness"] for r in scores[s, t]])) for t in engines} for s in sources}
    kept = {
        s: {
            t: float(np.mean([b["fitness"] / own(s, k) if own(s, k) > 0 else 0.0 for k, b in enumerate(scores[s, t])]))
            for t in engines
        }
        for s in sources
    }
    walk = {s: {t: int(sum(r["walker"] for r in scores[s, t])) for t in engines} for s in sources}
    # Each champion's gait by name on each engine ("walks on MuJoCo, skips on ODE"): class -> count.
    classes = {
        s: {t: dict(Counter(r.get("gait_class", "?") for r in scores[s, t]).most_common()) for t in engines}
        for s in sources
    }
    return {
        "engines": list(engines),
        "sources": sources,
        "runs": n_runs,
        "generations": generations,
        "population": population,
        "strategy": strategy,
        "combine": combine,
        "fitness": fit,
        "kept": kept,
        "walkers": walk,
        "classes": classes,
        "champions": {s: [str(g.provenance.get("run_id")) for g in champions[s]] for s in sources},
        "cells": {f"{s}->{t}": scores[s, t] for s in sources for t in engines},
    }


def run(
    engines,
    n_runs: int,
    generations: int,
    population: int,
    strategy: str,
    ev: EvalConfig,
    store: Store,
    out_dir,
    progress: bool = True,
    sources=None,
    combine: str = "min",
    where: dict | None = None,
    stage_generations: int | None = None,
    optimizer: str = "ga",
) -> dict:
    """The transfer matrix, stored with its configuration. ``where``: seeded_runs' executor and
    address (the runs on a Ray cluster)."""
    later = later_generations(sources or engines, generations, stage_generations)
    r = matrix(
        engines,
        n_runs,
        generations,
        population,
        strategy,
        ev,
        store,
        out_dir,
        progress,
        sources,
        combine,
        where,
        later,
        optimizer,
    )
    store.save_experiment(
        "transfer",
        {
            "engines": list(engines),
            "sources": r["sources"],
            "runs": n_runs,
            "generations": generations,
            "population": population,
            "strategy": strategy,
            "combine": combine,
            "eval": to_dict(ev),
            **({"stage_generations": later} if later else {}),
            **({"optimizer": optimizer} if optimizer != "ga" else {}),
        },
        r,
    )
    return r
