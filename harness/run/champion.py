"""A run's champion: selected (harness.run.select), checked against the store by a re-walk,
written as a genome file under OUT/run-N/, and never over another store's file."""

from __future__ import annotations

import json
from pathlib import Path

from ..core.config import RunConfig
from ..core.ensemble import Ensemble
from ..core.genome import GenomeError, genome_from_genes, load
from ..core.settings import to_dict
from .provenance import code_digest, git_commit
from .select import select_champion
from .store import Store, StoreError


def write_champion(
    cfg: RunConfig,
    store: Store,
    run_id: int,
    evaluator: Ensemble,
    version: str,
    out_dir: Path,
    name: str = "champion.json",
    finish: bool = True,
):
    """Select the run's champion (harness.run.select), check it against the store, write it to
    OUT/run-N/``name`` and (``finish``) record it as the run's: (path, its recorded scores)."""
    best, chosen, selected_by = select_champion(cfg, store, run_id, evaluator, evaluator.threads)
    # Re-walk the champion under its generation's conditions: it must score exactly what the
    # store holds (determinism check). Its recorded scores are those it was selected by, if any.
    genes = best["genes"][None]
    again = evaluator.evaluate_genes(genes, cfg.ga.strategy, cfg.ga.coef, best["generation"]).row(0)
    if again["fitness"] != best["fitness"]:
        raise RuntimeError(
            f"run {run_id}: champion re-evaluated to {again['fitness']!r}, stored "
            f"{best['fitness']!r}: the engine is not deterministic here"
        )
    scores = again if chosen is None else chosen
    genome = genome_from_genes(
        best["genes"],
        evaluator.n_joints,
        cfg.ga.strategy,
        cfg.ga.coef,
        cfg.eval.controller.network_dt,
        sensors=evaluator.sensor_names,
        robot=str(cfg.eval.robot),
        world=cfg.eval.world.world,
        evaluation=to_dict(cfg.eval),
        provenance={
            "run_id": run_id,
            "engine": cfg.backend,
            "engine_version": version,
            "seed": cfg.seed,
            "generation": best["generation"],
            "idx": best["idx"],
            "fitness": best["fitness"],
            "scores": scores,
            "combine": cfg.combine,
            "randomize": cfg.randomize,
            "conditions": cfg.conditions,
            "evolved_scores": again,
            "git_commit": git_commit(),
            "code_sha256": code_digest(),
            **({"selected_by": selected_by} if selected_by else {}),
            **({"selected_on": cfg.select_on} if cfg.select_on else {}),
        },
    )
    path = Path(out_dir) / f"run-{run_id}" / name
    check_ours(path, store)
    genome.provenance["store"] = str(store.path.resolve())
    path = genome.save(path)
    if finish:
        store.finish_run(run_id, str(path))
    return path, scores


def check_ours(path: Path, store: Store) -> None:
    """Refuse to replace a champion file that another store wrote (two stores given one --out
    would otherwise share OUT/run-N/): a file whose provenance names another store, or none (a
    file this check cannot place), is left alone."""
    path = Path(path)
    if not path.exists():
        return
    try:
        owner = json.loads(path.read_text()).get("provenance", {}).get("store")
    except (OSError, ValueError, AttributeError):
        owner = None
    if owner != str(store.path.resolve()):
        raise StoreError(
            f"--out: {path} holds a champion of {'another store, ' + owner if owner else 'another store'}; "
            f"give this store ({store.path}) another --out"
        )


def kept_selection(store: Store, run_id: int, cfg: RunConfig, path: Path):
    """(path, recorded scores) of a selection already written to ``path`` by this code (its
    code_digest) from this store's run ``run_id`` under ``cfg`` (its seed, evaluation and engines),
    so that a re-run census or ``select`` reads it rather than walking every candidate again; else
    None (and it is walked)."""
    if not path.is_file():
        return None
    try:
        genome = load(path)
        p = genome.provenance
        stored = store.individual(run_id, p["generation"], p["idx"])
    except (GenomeError, StoreError, KeyError, TypeError):
        return None
    same = (
        p.get("run_id") == run_id
        and p.get("seed") == cfg.seed
        and p.get("code_sha256") == code_digest()
        and p.get("selected_on") == cfg.select_on
        and p.get("fitness") == stored["fitness"]
        and genome.evaluation == json.loads(json.dumps(to_dict(cfg.eval)))
        and isinstance(p.get("scores"), dict)
    )
    return (path, p["scores"]) if same else None
