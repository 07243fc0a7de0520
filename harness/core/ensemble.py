"""Genes scored on several engines and conditions at once: evolution across engines and
domain randomisation (Jakobi's noise envelope; dynamics randomisation in RL).

Each generation is scored on every engine of the list under the generation's conditions:
``conditions`` draws of the randomised quantities, the same for the whole population
(common random numbers). The draws come from the run's seed and the generation number
alone (SeedSequence(seed, spawn_key=(1, generation))), so a resumed run draws exactly what
the uninterrupted one did. The fitness combines the (engine, condition) scores: ``min``
(a gait must work everywhere), ``mean``, ``blend`` (the mean of the two), or
``min-of-means`` (each engine's mean over the conditions, then the least over the engines:
a gait must work on every engine, and the conditions are a noise envelope whose expected
fitness counts; with one condition it is ``min``, with one engine ``mean``).
A single engine without randomisation is the Evaluator's own scores, unchanged.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from robots.variants import with_masses

from .config import ConfigError, EvalConfig
from .evaluate import Evaluator, engine_key
from .fitness import Scores, concat_scores

COMBINES = ("min", "mean", "blend", "min-of-means")
# name -> (allowed range, unit): friction is the Coulomb coefficient itself, mass a factor
# drawn for each link independently, slope degrees uphill along +x, soft_start the seconds over
# which the commands rise from standing (ControllerConfig.soft_start: the start itself randomised).
RANDOMIZABLE = {
    "friction": ((0.05, 5.0), ""),
    "mass": ((0.1, 10.0), "x per link"),
    "slope": ((-20.0, 20.0), "deg"),
    "soft_start": ((0.0, 60.0), "s"),
}


def parse_randomize(text: str) -> tuple:
    """'friction=0.6:1.2,mass=0.9:1.1' -> (('friction', 0.6, 1.2), ('mass', 0.9, 1.1)), sorted by name."""
    if not text:
        return ()
    out = {}
    for item in text.split(","):
        name, _, span = item.strip().partition("=")
        lo, _, hi = span.partition(":")
        if name not in RANDOMIZABLE:
            raise ConfigError(f"--randomize: unknown quantity {name!r}; known: {', '.join(RANDOMIZABLE)}")
        try:
            lo, hi = float(lo), float(hi)
        except ValueError:
            raise ConfigError(f"--randomize: {item.strip()!r}: expected {name}=LOW:HIGH") from None
        (a, b), _ = RANDOMIZABLE[name]
        if not (a <= lo <= hi <= b):
            raise ConfigError(f"--randomize: {name} range {lo}:{hi} must satisfy {a} <= LOW <= HIGH <= {b}")
        if name in out:
            raise ConfigError(f"--randomize: {name} given twice")
        out[name] = (name, lo, hi)
    return tuple(out[k] for k in sorted(out))


def randomize_text(ranges: tuple) -> str:
    return ",".join(f"{n}={lo:g}:{hi:g}" for n, lo, hi in ranges)


def draw_conditions(ranges: tuple, count: int, seed: int, generation: int, links: tuple) -> list[dict]:
    """``count`` conditions of one generation: {quantity: value} ('mass': {link: factor})."""
    if not ranges:
        return [{}]
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, generation)))
    out = []
    for _ in range(count):
        c = {}
        for name, lo, hi in ranges:
            c[name] = (
                {link: float(rng.uniform(lo, hi)) for link in links} if name == "mass" else float(rng.uniform(lo, hi))
            )
        out.append(c)
    return out


def combine(values: np.ndarray, how: str, engines=None) -> np.ndarray:
    """(P, B) fitness of P (engine, condition) pairs -> (B,); ``engines`` names each pair's
    engine (``min-of-means`` needs it: the mean over each engine's pairs, then the least)."""
    if how == "min-of-means":
        names = list(engines) if engines is not None else [None] * len(values)
        if len(names) != len(values):
            raise ValueError(f"min-of-means: {len(values)} rows of scores, {len(names)} engine names")
        return np.min(
            [values[[i for i, n in enumerate(names) if n == e]].mean(axis=0) for e in dict.fromkeys(names)], axis=0
        )
    if how == "min":
        return values.min(axis=0)
    if how == "mean":
        return values.mean(axis=0)
    return 0.5 * (values.min(axis=0) + values.mean(axis=0))


@dataclass
class EnsembleScores:
    """Scores of a batch on several (engine, condition) pairs; the attributes the GA and the
    store read (fitness, distance, fell, diverged, walker, reasons) are combined: distance
    the least, fell/diverged any, walker all."""

    parts: list  # [(engine, condition index, Scores)]
    how: str
    conditions: list

    def __post_init__(self):
        s = [p[2] for p in self.parts]
        self.fitness = combine(np.stack([x.fitness for x in s]), self.how, [p[0] for p in self.parts])
        self.distance = np.min([x.distance for x in s], axis=0)
        self.fell = np.any([x.fell for x in s], axis=0)
        self.diverged = np.any([x.diverged for x in s], axis=0)
        self.walker = np.all([x.walker for x in s], axis=0)
        self.reasons = [next((x.reasons[i] for x in s if x.reasons[i]), "") for i in range(len(self.fitness))]

    @classmethod
    def concat(cls, parts: list) -> EnsembleScores:
        """Ensemble scores of consecutive chunks of one batch, as one."""
        return cls(
            [(e, k, concat_scores([p.parts[j][2] for p in parts])) for j, (e, k, _) in enumerate(parts[0].parts)],
            parts[0].how,
            parts[0].conditions,
        )

    def row(self, i: int) -> dict:
        return {
            "fitness": float(self.fitness[i]),
            "combine": self.how,
            "walker": bool(self.walker[i]),
            "distance": float(self.distance[i]),
            "fell": bool(self.fell[i]),
            "diverged": bool(self.diverged[i]),
            "status": self.reasons[i] or "ok",
            "engines": [{"backend": e, "condition": k, **s.row(i)} for e, k, s in self.parts],
        }


class Ensemble:
    """Evaluators for each engine and each condition of the current generation; the engines
    run at once in threads (each engine's batch is native code or worker processes). Every
    evaluator gets all the cores: the OS shares them while several run, and the slowest
    engine has them all once the others are done (MuJoCo + ODE on 2 cores: 1.6x faster
    than one core each)."""

    def __init__(
        self,
        engines,
        cfg: EvalConfig,
        *,
        how: str = "min",
        randomize: tuple = (),
        conditions: int = 1,
        seed: int = 0,
        threads: int | None = None,
    ):
        if how not in COMBINES:
            raise ConfigError(f"--combine must be one of {', '.join(COMBINES)}, got {how!r}")
        if not (isinstance(conditions, int) and 1 <= conditions <= 100):
            raise ConfigError(f"--conditions must be an integer in [1, 100], got {conditions!r}")
        self.engines, self.cfg, self.how, self.randomize = list(engines), cfg, how, tuple(randomize)
        self.n_conditions, self.seed = (conditions if randomize else 1), seed
        self.threads = threads or os.cpu_count() or 1
        self._nominal = {e: Evaluator(e, cfg, threads=self.threads) for e in self.engines}
        first = self._nominal[self.engines[0]]
        self.robot, self.n_joints, self.sensor_names = first.robot, first.n_joints, first.sensor_names
        self._tmp = tempfile.mkdtemp(prefix="gaitbench-variants-") if randomize else None
        self._current, self._key = {}, None

    @property
    def single(self) -> bool:
        return len(self.engines) == 1 and not self.randomize

    def version(self) -> str:
        return ", ".join(
            f"{e} {ev.version()}" if len(self.engines) > 1 else ev.version() for e, ev in self._nominal.items()
        )

    def conditions(self, generation: int) -> list[dict]:
        return draw_conditions(self.randomize, self.n_conditions, self.seed, generation, self.robot.subtree)

    def condition_config(self, condition: dict) -> EvalConfig:
        cfg = self.cfg
        world = dataclasses.replace(
            cfg.world,
            friction=condition.get("friction", cfg.world.friction),
            slope_deg=condition.get("slope", cfg.world.slope_deg),
        )
        controller = dataclasses.replace(
            cfg.controller, soft_start=condition.get("soft_start", cfg.controller.soft_start)
        )
        robot = cfg.robot
        if "mass" in condition:
            robot = str(with_masses(cfg.robot_path(), condition["mass"], self._tmp))
        return dataclasses.replace(cfg, world=world, robot=robot, controller=controller)

    def _evaluators(self, generation: int | None):
        """[(engine, condition index, Evaluator)] for a generation (None: nominal conditions)."""
        if generation is None or not self.randomize:
            return [(e, 0, ev) for e, ev in self._nominal.items()], [{}]
        conds = self.conditions(generation)
        if self._key != generation:
            previous, self._current = self._current, {}
            for k, c in enumerate(conds):
                cfg = self.condition_config(c)
                for e in self.engines:
                    old = previous.pop((e, k), None)
                    if old is not None and old.engine_key == engine_key(e, cfg):
                        # the same engine model (a launch or a controller drawn anew): its simulation
                        # carries over, its worker processes with it
                        self._current[e, k] = Evaluator(e, cfg, threads=self.threads, sim=old.sim)
                    else:
                        if old is not None:
                            old.close()
                        self._current[e, k] = Evaluator(e, cfg, threads=self.threads)
            for ev in previous.values():
                ev.close()
            self._key = generation
        return [(e, k, ev) for (e, k), ev in self._current.items()], conds

    def evaluate_genes(
        self, genes: np.ndarray, strategy: str, coef: float, generation: int | None = None
    ) -> Scores | EnsembleScores:
        """Scores under ``generation``'s conditions (None: the nominal ones): a single engine
        without randomisation gives its Evaluator's own Scores, anything else EnsembleScores."""
        scores = self.evaluate_parts(genes, strategy, coef, generation)
        return scores.parts[0][2] if self.single else scores

    def evaluate_parts(
        self, genes: np.ndarray, strategy: str, coef: float, generation: int | None = None
    ) -> EnsembleScores:
        """EnsembleScores under ``generation``'s conditions, one part per (engine, condition),
        whatever their number."""
        pairs, conds = self._evaluators(generation)
        for _, _, ev in pairs:
            ev.rearm()
        # Every engine in a thread, one alone too: the main thread then waits where a signal can
        # interrupt it (a native batch in the main thread would hold Ctrl-C until it returns).
        pool = ThreadPoolExecutor(len(pairs))
        try:
            done = list(pool.map(lambda p: p[2].score_genes(genes, strategy, coef), pairs))
        except BaseException:  # an interrupt: the engines' threads must not finish their batches first,
            for _, _, ev in pairs:  # and the command must not wait for them (a worker killed while it
                ev.abort()  # sent its result can leave an engine thread waiting for good)
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        return EnsembleScores([(e, k, s) for (e, k, _), s in zip(pairs, done)], self.how, conds)

    def close(self) -> None:
        for ev in list(self._nominal.values()) + list(self._current.values()):
            ev.close()
        self._nominal, self._current = {}, {}
        if self._tmp:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
