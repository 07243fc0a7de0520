"""Which individual of a finished run is its champion.

- By default: the run's highest stored fitness (earliest on ties).
- Under randomisation each generation was scored under its own draw, so the best stored
  fitness is the luckiest draw's (the winner's curse of a noisy fitness): each generation's
  best is walked again under the nominal conditions, in one batch, and the champion is the
  best of those (earliest generation on ties).
- Selected on other engines (``RunConfig.select_on``): the candidates, every individual of
  the last generation and each generation's best, are walked on those engines under the
  nominal conditions (one batch per engine) and the champion is the best by the run's
  combine rule over them (earliest on ties). By default the fitness alone chooses; with
  ``RunConfig.select_by = 'walkers'`` the walker rule ranks first (the candidate that is a
  walker on the most of those engines, then the best fitness among them): a combined fitness
  (a mean over engines) can rank a four-engine walker below a fitter non-walker (docs:
  findings, walkers: *Walkers first*), and the census counts walkers. Ranked walkers first
  with ``min`` or ``min-of-means`` (the least over the engines at the nominal condition), the
  walk is of contenders only: every candidate on the first engine, then on each later engine
  only those that can still win (``_contender``; the same champion as the full walk).
  A population evolved on one engine holds gaits that walk on all four which its own fitness
  ranks low (docs: findings, walkers:
  *Selection on the four engines*); this picks among what evolution found, so the
  engines it selects on no longer test transfer: the census names such a cell 'mujoco~all'.
"""

from __future__ import annotations

import contextlib

import numpy as np

from ..core.config import SELECT_BY, SELECT_RULES, RunConfig
from ..core.ensemble import Ensemble, EnsembleScores
from .store import Store, StoreError


def _bests(store: Store, run_id: int) -> list[dict]:
    bests = store.generation_bests(run_id)
    if not bests:
        raise StoreError(
            f"{store.path}: run {run_id} has no stored generation (it was stopped before its first "
            f"ended): nothing to select from; 'gaitbench resume {run_id}' goes on with it"
        )
    return bests


def candidates(store: Store, run_id: int) -> list[dict]:
    """The last stored generation's individuals and each generation's best, each once, by
    (generation, index): dicts of generation, idx, genes."""
    bests = _bests(store, run_id)
    last = bests[-1]["generation"]
    found = {(b["generation"], b["idx"]): b["genes"] for b in bests}
    found.update({(last, i): g for i, g in enumerate(store.genes(run_id, last))})
    return [{"generation": g, "idx": i, "genes": found[g, i]} for g, i in sorted(found)]


def walk_on(engines, cfg: RunConfig, genes: np.ndarray, threads: int | None = None) -> EnsembleScores:
    """EnsembleScores of ``genes`` on ``engines`` under the nominal conditions, combined by the
    run's rule (one engine too: its row then lists that engine, as several would)."""
    with Ensemble(engines, cfg.eval, how=cfg.combine, threads=threads) as judge:
        return judge.evaluate_parts(genes, cfg.ga.strategy, cfg.ga.coef)


def first(fitness: np.ndarray, walkers: np.ndarray, by: str = "fitness") -> int:
    """Index of the candidate ranked first: by ``fitness`` (n,) alone, or by ``walkers``: the
    count of rows of ``walkers`` (walks, n) it is a walker in, then fitness. Earliest on ties;
    a non-finite fitness ranks last."""
    if by not in SELECT_BY:
        raise ValueError(f"select by {by!r}: one of {', '.join(SELECT_BY)}")
    fit = np.where(np.isfinite(fitness), fitness, -np.inf)
    count = np.asarray(walkers, bool).sum(axis=0) if by == "walkers" else np.zeros(len(fit))
    return int(np.lexsort((np.arange(len(fit)), -fit, -count))[0])


def select_on(cfg: RunConfig, store: Store, run_id: int, engines, threads: int | None = None) -> tuple[dict, dict]:
    """The candidate of run ``run_id`` that ``engines`` rank first (``cfg.select_by``), and its scores there."""
    pool = candidates(store, run_id)
    genes = np.stack([c["genes"] for c in pool])
    if cfg.select_by == "walkers" and cfg.combine in BOUNDED and len(engines) > 1:
        k = _contender(cfg, store, run_id, engines, pool, genes, threads)
        row = walk_on(engines, cfg, genes[k : k + 1], threads).row(0)  # batch-independent: the same scores
    else:
        scores = walk_on(engines, cfg, genes, threads)
        store.save_selection(run_id, ",".join(engines), pool, scores.parts)  # every candidate's walk, to read later
        k = first(scores.fitness, np.stack([p[2].walker for p in scores.parts]), cfg.select_by)
        row = scores.row(k)
    chosen = pool[k]
    stored = store.individual(run_id, chosen["generation"], chosen["idx"])
    return {**stored, "candidates": len(pool)}, row


BOUNDED = ("min", "min-of-means")  # at the nominal condition the least over the engines: walked ones bound it


def _contender(cfg, store, run_id, engines, pool, genes, threads, first_full: int = 8) -> int:
    """Walkers first, walking only the candidates that can still win: every candidate on the
    first engine; the ``first_full`` with the best bounds on every engine (the incumbent); then
    engine by engine, only those whose bound (walker on the engines walked, and on every engine
    left; the least fitness so far) could still beat the incumbent. The champion is the full
    walk's (a candidate's bound is never below its final rank, so the first ranked is never
    dropped; ties go to the earlier candidate as there). Each walk is stored."""
    with contextlib.ExitStack() as stack:
        judges = {}

        def judge(e: str) -> Ensemble:  # each engine loaded once, on its first walk
            if e not in judges:
                judges[e] = stack.enter_context(Ensemble([e], cfg.eval, how=cfg.combine, threads=threads))
            return judges[e]

        return _contend(cfg, store, run_id, list(engines), pool, genes, judge, first_full)


def _contend(cfg, store, run_id, names, pool, genes, judge, first_full) -> int:
    n = len(pool)
    walked = np.zeros((n, len(names)), bool)
    walker = np.zeros((n, len(names)), bool)
    least = np.full(n, np.inf)
    label = ",".join(names)

    def walk(rows, e):
        part = judge(names[e]).evaluate_parts(genes[rows], cfg.ga.strategy, cfg.ga.coef).parts[0][2]
        store.save_selection(run_id, label, [pool[i] for i in rows], [(names[e], 0, part)])
        fit = np.where(np.isfinite(part.fitness), part.fitness, -np.inf)
        walked[rows, e], walker[rows, e] = True, part.walker
        least[rows] = np.minimum(least[rows], fit)

    def keys(bound: bool):  # (walker count, least fitness) per candidate; the bound counts the engines left
        return walker.sum(axis=1) + (~walked).sum(axis=1) * bound, least

    def order(count, fit):
        return np.lexsort((np.arange(n), -fit, -count))

    walk(np.arange(n), 0)
    top = order(*keys(True))[: min(first_full, n)]
    for e in range(1, len(names)):
        walk(top, e)

    def incumbent():  # the first ranked of the candidates walked on every engine
        done = walked.all(axis=1)
        count, fit = keys(False)
        return int(order(np.where(done, count, -1), np.where(done, fit, -np.inf))[0]), count, fit

    for e in range(1, len(names)):
        best, count, fit = incumbent()
        ub_count, ub_fit = keys(True)
        beats = (ub_count > count[best]) | (
            (ub_count == count[best]) & ((ub_fit > fit[best]) | ((ub_fit == fit[best]) & (np.arange(n) < best)))
        )
        rows = np.flatnonzero(beats & ~walked[:, e])
        if len(rows):
            walk(rows, e)
    return incumbent()[0]


def select_champion(
    cfg: RunConfig, store: Store, run_id: int, evaluator: Ensemble, threads: int | None = None
) -> tuple[dict, dict | None, str | None]:
    """(the run's champion as stored, its recorded scores or None for its stored ones, how it
    was selected or None for the default)."""
    if cfg.select_on:
        best, scores = select_on(cfg, store, run_id, cfg.select_on.split(","), threads)
        rule = SELECT_RULES[cfg.select_by].words.format(combine=cfg.combine)
        return (
            best,
            scores,
            (
                f"walk on {cfg.select_on} ({rule}) of the last generation and each "
                f"generation's best ({best['candidates']} candidates)"
            ),
        )
    bests = _bests(store, run_id)
    if not cfg.randomize:  # the best stored fitness (earliest on ties)
        return bests[int(np.argmax([b["fitness"] for b in bests]))], None, None
    nominal = evaluator.evaluate_genes(np.stack([b["genes"] for b in bests]), cfg.ga.strategy, cfg.ga.coef)
    k = int(np.argmax(nominal.fitness))  # the first maximum: the earliest generation
    return bests[k], nominal.row(k), "nominal re-walk of each generation's best"


def walker_counts(store: Store, run_id: int, engines: str) -> dict:
    """Of a stored selection's candidates: how many, how many were walked and walk on each
    engine, and on all (a walkers-first selection walks on its later engines only the
    candidates that can still win: its counts are of those walked)."""
    walks = store.selection_walks(run_id, engines)
    names = engines.split(",")
    by = {}
    for w in walks:
        by.setdefault((w["generation"], w["idx"]), {})[w["backend"]] = bool(w["walker"])
    return {
        "candidates": len(by),
        "walked": {e: sum(e in v for v in by.values()) for e in names},
        "walkers": {e: sum(v.get(e, False) for v in by.values()) for e in names},
        "walkers_on_all": sum(all(v.get(e, False) for e in names) for v in by.values()),
    }
