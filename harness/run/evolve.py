"""One evolutionary run: GA x evaluator x store, resumable, with a progress bar.

Randomness: one root SeedSequence per run (the run's seed); the GA's generator is
its first child. Nothing uses numpy's global generator.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.config import SELECT_RULES, ConfigError, RunConfig
from ..core.ensemble import Ensemble, parse_randomize
from ..core.ga import GA
from ..core.genome import gene_index, mirror_of
from ..core.settings import from_dict, to_dict
from . import cost
from .champion import kept_selection, write_champion
from .executor import LocalExecutor, RayExecutor
from .provenance import code_digest, git_commit, robot_digest
from .store import Store, StoreError


def genotype(cfg: RunConfig, n: int, evaluator, extra: int):
    """The GA's genotype map (None: the network's genes themselves; ga.symmetry)."""
    if cfg.ga.symmetry == "none":
        return None
    if n != evaluator.n_joints:
        raise ConfigError(
            "ga.symmetry needs one neuron per actuated joint (ga.neurons 0): mirrors are found by joint name"
        )
    try:
        mirror = mirror_of(evaluator.robot.actuated)
    except ValueError as exc:
        raise ConfigError(f"{cfg.eval.robot_path()}: {exc}") from None
    return gene_index(cfg.ga.symmetry, n, cfg.ga.strategy, mirror, extra)


def _check_unchanged(store: Store, run_id: int, rec: dict, cfg: RunConfig, allow_code_change: bool) -> None:
    if rec["status"] == "finished":
        return  # nothing left to compute: reusing a finished run's stored results mixes nothing
    stored = store.run_meta(run_id).get("robot_sha256")
    if stored is not None and stored != robot_digest(cfg):
        raise StoreError(
            f"{store.path}: run {run_id}: the robot file {cfg.eval.robot_path()} changed since the run "
            "started (its sha256 differs): the run is not resumed"
        )
    if allow_code_change:
        return
    code = store.run_meta(run_id).get("code_sha256")
    if code is not None:  # the code's own digest: a commit of documentation alone changes nothing
        if code != code_digest():
            raise StoreError(
                f"{store.path}: run {run_id}: the harness's code changed since the run started (the "
                "sha256 of its source files differs): resume with --allow-code-change to continue it "
                "anyway"
            )
        return
    now = git_commit()  # a run stored before the digest was recorded: its commit
    if "unknown" not in (now, rec["git_commit"]) and now != rec["git_commit"]:
        raise StoreError(
            f"{store.path}: run {run_id} was started at commit {rec['git_commit'][:10]}, the harness is "
            f"at {now[:10]}: resume with --allow-code-change to continue it anyway"
        )


def ga_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


@dataclass
class RunSummary:
    run_id: int
    db: str
    backend: str
    engine_version: str
    strategy: str
    world: str
    seed: int
    best_fitness: float
    champion: str
    champion_scores: dict
    history: list = field(default_factory=list)
    seconds: float = 0.0
    evaluations_per_second: float = 0.0
    report: str = ""
    cost: dict | None = None  # harness.run.cost.of_run: wall, CPU and core-seconds, per phase

    def to_json(self) -> dict:
        return dict(self.__dict__)


class _Progress:
    """tqdm bar on stderr: generation, best and mean fitness, evaluations per second."""

    def __init__(self, total: int, initial: int, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="gen", file=sys.stderr, dynamic_ncols=True)

    def update(self, best: float, mean: float, eps: float, walkers: int):
        if self.bar is not None:
            self.bar.set_postfix(best=f"{best:.3f}", mean=f"{mean:.3f}", walkers=walkers, evals_s=f"{eps:.0f}")
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def ensemble_args(cfg: RunConfig) -> dict:
    """Ensemble's keyword arguments for a run (its engines, settings and conditions)."""
    return {
        "engines": cfg.engines,
        "cfg": cfg.eval,
        "how": cfg.combine,
        "randomize": parse_randomize(cfg.randomize),
        "conditions": cfg.conditions,
        "seed": cfg.seed,
    }


def build_ga(cfg: RunConfig, evaluator: Ensemble):
    """The run's GA (seeded from cfg.seed, not yet restored; its generation 0 from
    cfg.init_from when set) and its genotype map."""
    n = cfg.ga.neurons or evaluator.n_joints
    extra = len(evaluator.sensor_names) * n
    index = genotype(cfg, n, evaluator, extra)
    if cfg.ga.optimizer == "ga":
        ga = GA(cfg.ga, n, ga_rng(cfg.seed), extra_genes=extra, index=index)
    else:
        from ..core.cmaes import CMA

        if cfg.init_from:
            raise ConfigError(
                f"--init-from {cfg.init_from}: a run starts from another's population with the GA only "
                f"(--optimizer {cfg.ga.optimizer} has none to start from)"
            )
        ga = CMA(cfg.ga, n, ga_rng(cfg.seed), extra_genes=extra, index=index)
    if cfg.init_from:
        ga.seed(inherited_population(cfg.init_from, cfg.ga.strategy, cfg.ga.population, ga.n_genes))
    return ga, index


def inherited_state(init_from: str, strategy: str | None = None) -> dict:
    """'STORE:RUN' -> that run's GA state, checked: the store and run exist, it has a finished
    generation and (given ``strategy``) was evolved with the same strategy (the genes would
    mean something else). One clear error naming the option otherwise."""
    path, run = init_from.rsplit(":", 1)
    if not Path(path).is_file():
        raise ConfigError(f"--init-from {init_from}: no store at {path}")
    try:
        with Store(path, create=False) as src:
            rec = src.run(int(run))
    except StoreError as exc:
        raise ConfigError(f"--init-from {init_from}: {exc}") from None
    if rec["ga_state"] is None:
        raise ConfigError(f"--init-from {init_from}: run {run} has no finished generation")
    if "population" not in rec["ga_state"]:
        raise ConfigError(f"--init-from {init_from}: run {run} was evolved by CMA-ES: it stores no population")
    if strategy is not None and rec["strategy"] != strategy:
        raise ConfigError(
            f"--init-from {init_from}: run {run} was evolved with --strategy {rec['strategy']}, this "
            f"run uses {strategy} (its genes would mean something else)"
        )
    return rec["ga_state"]


def inherited_population(init_from: str, strategy: str, population: int, n_genes: int) -> np.ndarray:
    """The run's next population (its GA state's, in rank order: elites first), cut or
    repeated to ``population`` rows."""
    pop = np.asarray(inherited_state(init_from, strategy)["population"], dtype=np.float64)
    if pop.ndim != 2 or pop.shape[1] != n_genes:
        raise ConfigError(
            f"--init-from {init_from}: that run's genomes have {pop.shape[-1]} genes, this run's "
            f"{n_genes} (the same robot, sensors and symmetry are needed)"
        )
    return pop[np.arange(population) % len(pop)]


def open_run(
    cfg: RunConfig, store: Store, version: str, run_id: int | None = None, allow_code_change: bool = False
) -> tuple[int, dict | None]:
    """A new run in the store, or the stored run ``run_id`` checked for resuming; (run id,
    its GA state or None)."""
    if run_id is None:
        return store.create_run(
            backend=cfg.backend,
            engine_version=version,
            seed=cfg.seed,
            strategy=cfg.ga.strategy,
            world=cfg.eval.world.world,
            git_commit=git_commit(),
            config=to_dict(cfg),
            meta={"robot_sha256": robot_digest(cfg), "code_sha256": code_digest()},
        ), None
    rec = store.run(run_id)
    if rec["engine_version"] != version:  # a resumed run must not mix two engines' physics
        raise StoreError(
            f"{store.path}: run {run_id} was made with {rec['engine_version']}; this machine "
            f"has {version}: its results would not be comparable, so it is not resumed"
        )
    _check_unchanged(store, run_id, rec, cfg, allow_code_change)
    return run_id, rec["ga_state"]


def steps(cfg: RunConfig, ga: GA, index, pool):
    """The GA's remaining generations, one at a time: (generation, the network's genes, scores,
    the GA's state after it, seconds). The caller stores them (evolve here, or the driver of a
    Ray task: harness.run.campaign)."""
    while not ga.stop():
        t0 = time.perf_counter()
        genes = ga.ask()
        full = genes if index is None else genes[:, index]  # the network's genes (stored)
        generation = ga.generation
        scores = pool.evaluate(full, cfg.ga.strategy, cfg.ga.coef, generation)
        ga.tell(genes, scores.fitness)
        yield generation, full, scores, ga.state(), time.perf_counter() - t0


def evolve(
    cfg: RunConfig,
    store: Store,
    out_dir: Path,
    *,
    run_id: int | None = None,
    progress: bool = True,
    threads: int | None = None,
    on_generation=None,
    allow_code_change: bool = False,
    executor: str = "local",
    address: str = "auto",
) -> RunSummary:
    """Run (or resume, when ``run_id`` is given) an evolution to cfg.ga.generations.

    A resume is refused when the engine's version, the robot file's content or (unless
    ``allow_code_change``) the harness's code (code_digest) differ from the run's: its generations
    would not be one computation. ``on_generation(generation, scores)`` is called after each
    stored generation. ``executor``: where populations are evaluated (harness.run.executor:
    'local', or 'ray' on the cluster at ``address``); the results are the same.
    """
    started = time.perf_counter()
    args = ensemble_args(cfg)
    evaluator = Ensemble(**args, threads=threads)
    cores = os.cpu_count() or 1  # the run holds the machine's cores (its engines use them all)
    pool = None
    try:
        pool = LocalExecutor(evaluator) if executor == "local" else RayExecutor(args, address)
        ga, index = build_ga(cfg, evaluator)
        version = evaluator.version()
        run_id, state = open_run(cfg, store, version, run_id, allow_code_change)
        if state is not None:
            ga.restore(state)
        bar = _Progress(cfg.ga.generations, ga.generation, progress)
        evals, eval_secs = 0, 0.0
        try:
            for generation, full, scores, state, secs in _metered(steps(cfg, ga, index, pool), store, run_id, cores):
                store.commit_generation(run_id, generation, full, scores, state, secs)
                evals += len(full)
                eval_secs += secs
                bar.update(
                    float(scores.fitness.max()),
                    float(scores.fitness.mean()),
                    evals / eval_secs,
                    int(scores.walker.sum()),
                )
                if on_generation is not None:
                    on_generation(generation, scores)
        finally:
            bar.close()
        if progress and cfg.select_on:  # one native batch per engine: no bar, but say what the wait is
            print(
                f"selecting the champion: walking the candidates on {cfg.select_on} "
                f"({SELECT_RULES[cfg.select_by].words.format(combine=cfg.combine)})",
                file=sys.stderr,
                flush=True,
            )
        with cost.Meter() as m:
            champion_path, champion_scores = write_champion(cfg, store, run_id, evaluator, version, out_dir)
        cost.record(store, run_id, "selection", m, cores)
    finally:
        if pool is not None:
            pool.close()
        evaluator.close()
    return summary(
        cfg,
        store,
        run_id,
        version,
        champion_path,
        champion_scores,
        time.perf_counter() - started,
        (evals / eval_secs) if eval_secs else 0.0,
    )


def _metered(generations, store: Store, run_id: int, cores: int):
    """The generations, each one's cost (the store's write excluded) added to the run's
    evaluation cost as it is stored."""
    for step, m in cost.metered(generations):
        cost.record(store, run_id, "evaluation", m, cores)
        yield step


def summary(
    cfg: RunConfig,
    store: Store,
    run_id: int,
    version: str,
    champion_path,
    champion_scores: dict,
    seconds: float,
    evals_per_second: float,
) -> RunSummary:
    history = [{"generation": h["generation"], "best": h["best"], "mean": h["mean"]} for h in store.history(run_id)]
    return RunSummary(
        run_id,
        str(store.path),
        cfg.backend,
        version,
        cfg.ga.strategy,
        cfg.eval.world.world,
        cfg.seed,
        float(champion_scores["fitness"]),
        str(champion_path),
        champion_scores,
        history,
        seconds,
        evals_per_second,
        cost=cost.of_run(store, run_id),
    )


def reselect(store: Store, run_id: int, engines: list, out_dir: Path, threads: int | None = None, by: str = "fitness"):
    """A stored run's champion chosen again by a walk on ``engines`` (harness.run.select), ranked
    ``by`` fitness or walkers first, written beside its own as OUT/run-N/champion-on-ENGINES.json
    (ENGINES-walkers.json for walkers first); the run is not changed."""
    cfg = dataclasses.replace(
        from_dict(RunConfig, store.run(run_id)["config"]), select_on=",".join(engines), select_by=by
    )
    name = f"champion-on-{'+'.join(engines)}{SELECT_RULES[by].suffix}.json"
    kept = kept_selection(store, run_id, cfg, Path(out_dir) / f"run-{run_id}" / name)
    if kept is not None:
        return kept
    with Ensemble(**ensemble_args(cfg), threads=threads) as evaluator:
        return write_champion(cfg, store, run_id, evaluator, evaluator.version(), out_dir, name, finish=False)


def resume(
    store: Store,
    run_id: int,
    out_dir: Path,
    *,
    progress: bool = True,
    threads=None,
    allow_code_change: bool = False,
    executor: str = "local",
    address: str = "auto",
) -> RunSummary:
    rec = store.run(run_id)
    cfg = from_dict(RunConfig, rec["config"])
    return evolve(
        cfg,
        store,
        out_dir,
        run_id=run_id,
        progress=progress,
        threads=threads,
        allow_code_change=allow_code_change,
        executor=executor,
        address=address,
    )
