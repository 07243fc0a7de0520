"""Robustness: one genome swept through perturbations on each engine.

For each engine and perturbation, a sweep of levels; at each level K seeded trials, each a
full episode scored by the fitness and the walker rule (current version). A perturbation
whose level leaves nothing to chance (friction, slope, torque cap, physics step) gives
every trial the same episode: it runs once and reports trials = 1. Level "none" (every
perturbation at its nominal value) is exactly ``gaitbench eval``.

Tolerance, per side of the nominal value: the level at which the walking fraction falls
below 50 %, interpolated linearly between the last level at or above it and the first
below; the range's end when it never falls below ("censored"); the nominal value when the
genome does not walk there. Intervals: a bootstrap over each level's trials.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import tempfile
from dataclasses import dataclass

import numpy as np

from robots.model import read
from robots.variants import with_masses

from ..core.config import ConfigError, EvalConfig
from ..core.evaluate import Evaluator
from ..core.settings import to_dict
from ..core.stats import wilson_interval
from ..run import tasks


@dataclass(frozen=True)
class Perturbation:
    name: str
    unit: str
    levels: tuple
    nominal: float
    stochastic: bool
    doc: str


PERTURBATIONS = {
    p.name: p
    for p in (
        Perturbation(
            "friction",
            "Coulomb coefficient",
            (0.2, 0.3, 0.4, 0.6, 0.8, 1.0, 1.2, 1.5),
            1.0,
            False,
            "robot-floor friction coefficient",
        ),
        Perturbation(
            "mass",
            "x nominal",
            (0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3),
            1.0,
            True,
            "every link's mass and inertia times level x U(0.95, 1.05), drawn for each link",
        ),
        Perturbation(
            "slope",
            "degrees",
            (-8.0, -6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0),
            0.0,
            False,
            "ground slope, uphill along +x (as --terrain slope:DEG)",
        ),
        Perturbation(
            "motor_noise",
            "fraction of the joint's command range",
            (0.0, 0.02, 0.05, 0.1, 0.2, 0.3),
            0.0,
            True,
            "Gaussian noise added to every command at every control step",
        ),
        Perturbation(
            "torque",
            "x URDF effort",
            (0.5, 0.6, 0.7, 0.85, 1.0, 1.2),
            1.0,
            False,
            "every joint's torque cap times level",
        ),
        Perturbation(
            "physics_step",
            "ms",
            (0.5, 1.0, 2.0, 2.5, 5.0),
            1.0,
            False,
            "the engine's physics step (the control step stays 10 ms)",
        ),
        Perturbation(
            "pose",
            "rad (standard deviation)",
            (0.0, 0.02, 0.05, 0.1, 0.2, 0.3),
            0.0,
            True,
            "every actuated joint starts at a Gaussian angle of this standard deviation, kept inside its "
            "limits (at rest, lifted to stand 1 mm above the floor)",
        ),
        Perturbation(
            "soft_start",
            "s",
            (0.0, 0.05, 0.1, 0.2, 0.3, 0.5),
            0.0,
            False,
            "the commands rise from the standing command over this many seconds (controller.soft_start): "
            "whether the gait needs the network's first command as a step to get going",
        ),
        Perturbation(
            "push",
            "N s (+: forward)",
            (-30.0, -20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0, 30.0),
            0.0,
            True,
            "a horizontal impulse on the pelvis: level / 0.1 s along x for 0.1 s, starting at a time "
            "drawn uniformly in [1, 7] s (a random phase of the gait)",
        ),
    )
}
PUSH_SECONDS = 0.1  # the push's duration: 10 control steps


def check_names(names) -> list:
    bad = [n for n in names if n not in PERTURBATIONS]
    if bad:
        raise ConfigError(f"--perturb: unknown {', '.join(bad)}; known: {', '.join(PERTURBATIONS)}")
    return list(names) or list(PERTURBATIONS)


def _trial_rng(seed: int, name: str, level_index: int) -> np.random.Generator:
    key = int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "little")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, key, level_index)))


def _level_config(p: Perturbation, level: float, cfg: EvalConfig, tmp: str, masses=None) -> EvalConfig:
    w = cfg.world
    if p.name == "friction":
        return dataclasses.replace(cfg, world=dataclasses.replace(w, friction=level))
    if p.name == "slope":
        return dataclasses.replace(cfg, world=dataclasses.replace(w, slope_deg=level))
    if p.name == "physics_step":
        substeps = w.dt / (level * 1e-3)
        if abs(substeps - round(substeps)) > 1e-9:
            raise ConfigError(f"physics_step {level} ms does not divide the {w.dt * 1e3:g} ms control step")
        return dataclasses.replace(cfg, world=dataclasses.replace(w, substeps=int(round(substeps))))
    if p.name == "torque":
        return dataclasses.replace(cfg, robot=str(with_masses(cfg.robot_path(), {}, tmp, effort_scale=level)))
    if p.name == "mass":
        return dataclasses.replace(cfg, robot=str(with_masses(cfg.robot_path(), masses, tmp)))
    if p.name == "soft_start":
        return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, soft_start=level))
    return cfg


def level_trials(
    genome, engine: str, p: Perturbation, index: int, cfg: EvalConfig, trials: int, seed: int, tmp: str
) -> list[dict]:
    """The trials of one level on one engine: a list of Scores rows."""
    level = p.levels[index]
    rng = _trial_rng(seed, p.name, index)
    if p.name == "mass":  # a robot per trial: the trials spread over the cores, one engine load each
        links = read(cfg.robot_path()).subtree
        configs = [
            _level_config(p, level, cfg, tmp, {link: level * float(rng.uniform(0.95, 1.05)) for link in links})
            for _ in range(trials)
        ]
        return tasks.ordered(_one_trial, [(engine, c, genome) for c in configs])
    with Evaluator(engine, _level_config(p, level, cfg, tmp)) as ev:
        if p.name not in ("motor_noise", "push", "pose"):
            return [ev.evaluate_genome(genome).scores.row(0)]
        if p.name == "pose":  # the trials as one batch, either loop
            disturbance = {"initial": initial_poses(level, trials, ev.robot, rng)}
        elif p.name == "push":
            disturbance = {"forces": push_forces(level, trials, cfg, rng)}
        else:
            shape = (trials, cfg.physics_steps, ev.n_joints)
            disturbance = {"noise": rng.normal(0.0, 1.0, shape) * level * np.abs(ev.motor.scale)}
        scores = ev.evaluate_genomes([genome] * trials, **disturbance).scores
        return [scores.row(i) for i in range(trials)]


def initial_poses(std: float, trials: int, robot, rng: np.random.Generator) -> np.ndarray:
    """(trials, J): Gaussian joint angles of standard deviation ``std`` rad, clipped to each
    joint's limits (continuous joints are not clipped)."""
    lo = np.array([-np.inf if n in robot.continuous else l for n, (l, _, _, _) in zip(robot.actuated, robot.limits)])
    hi = np.array([np.inf if n in robot.continuous else h for n, (_, h, _, _) in zip(robot.actuated, robot.limits)])
    return np.clip(rng.normal(0.0, std, (trials, len(robot.actuated))), lo, hi)


def push_forces(impulse: float, trials: int, cfg: EvalConfig, rng: np.random.Generator) -> np.ndarray:
    """(trials, T, 3): ``impulse`` N s along +x over PUSH_SECONDS, each trial from its own start."""
    T, dt = cfg.physics_steps, cfg.world.dt
    n = int(round(PUSH_SECONDS / dt))
    starts = np.round(rng.uniform(1.0, 7.0, trials) / dt).astype(int)
    forces = np.zeros((trials, T, 3))
    for i, s in enumerate(np.minimum(starts, T - n)):
        forces[i, s : s + n, 0] = impulse / (n * dt)
    return forces


def _one_trial(engine: str, cfg: EvalConfig, genome) -> dict:
    with Evaluator(engine, cfg, threads=1) as ev:
        return ev.evaluate_genome(genome).scores.row(0)


def crossing(levels, walking, nominal: float, side: str):
    """The level where the walking fraction falls below 0.5 going from nominal toward ``side``
    ('low' or 'high'): (value, censored)."""
    lv, wk = np.asarray(levels, float), np.asarray(walking, float)
    order = np.argsort(lv)
    lv, wk = lv[order], wk[order]
    at = int(np.argmin(np.abs(lv - nominal)))
    if wk[at] < 0.5:
        return float(lv[at]), False
    path = range(at - 1, -1, -1) if side == "low" else range(at + 1, len(lv))
    prev = at
    for k in path:
        if wk[k] < 0.5:
            f = (wk[prev] - 0.5) / (wk[prev] - wk[k])
            return float(lv[prev] + f * (lv[k] - lv[prev])), False
        prev = k
    return float(lv[prev]), True


def tolerance(p: Perturbation, rows: list, rng: np.random.Generator, n_boot: int = 1000) -> dict:
    """Both sides' tolerance with bootstrap intervals from one engine's rows of ``p``."""
    levels = [r["level"] for r in rows]
    outcomes = [np.array(r["walkers"], float) for r in rows]
    out = {}
    for side in ("low", "high"):
        value, censored = crossing(levels, [o.mean() for o in outcomes], p.nominal, side)
        boot = [
            crossing(levels, [rng.choice(o, len(o)).mean() for o in outcomes], p.nominal, side)[0]
            for _ in range(n_boot)
        ]
        out[side] = value
        out[f"{side}_ci"] = [float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))]
        out[f"{side}_censored"] = censored
    return out


def sweep(genome, genome_key: str, engines, names, cfg: EvalConfig, trials: int, seed: int, store) -> dict:
    """Every engine x perturbation; each (engine, perturbation) stored on its own and reused."""
    if not 1 <= trials <= 10000:
        raise ConfigError(f"--trials must be in [1, 10000], got {trials}")
    names = check_names(names)
    rows, tol = [], []
    tmp = tempfile.mkdtemp(prefix="gaitbench-robustness-")
    try:
        for engine in engines:
            with Evaluator(engine, cfg) as ev:
                none = ev.evaluate_genome(genome).scores.row(0)
            rows.append(_row(engine, "none", None, [none]))
            for name in names:
                p = PERTURBATIONS[name]
                key = part_key(genome_key, engine, name, cfg, trials, seed)
                part = store.experiment("robustness-part", key)
                if part is None:
                    part = compute_part(genome, engine, name, cfg, trials, seed, tmp)
                    store.save_experiment("robustness-part", key, part)
                rows += part["rows"]
                t = tolerance(p, part["rows"], _trial_rng(seed, "bootstrap:" + name, 0))
                tol.append({"backend": engine, "perturbation": name, "unit": p.unit, "nominal": p.nominal, **t})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"rows": rows, "tolerance": tol}


def part_key(genome_key: str, engine: str, name: str, cfg: EvalConfig, trials: int, seed: int) -> dict:
    """What one (engine, perturbation) sweep of a genome is stored under (kind 'robustness-part')."""
    return {
        "genome": genome_key,
        "backend": engine,
        "perturbation": name,
        "levels": list(PERTURBATIONS[name].levels),
        "trials": trials,
        "seed": seed,
        "eval": to_dict(cfg),
    }


def compute_part(genome, engine: str, name: str, cfg: EvalConfig, trials: int, seed: int, tmp: str | None = None):
    """One (engine, perturbation) sweep: {"rows": one row per level}."""
    own = tmp is None
    tmp = tmp or tempfile.mkdtemp(prefix="gaitbench-robustness-")
    try:
        p = PERTURBATIONS[name]
        return {
            "rows": [
                _row(engine, name, level, level_trials(genome, engine, p, k, cfg, trials, seed, tmp))
                for k, level in enumerate(p.levels)
            ]
        }
    finally:
        if own:
            shutil.rmtree(tmp, ignore_errors=True)


def _row(engine, name, level, trial_rows) -> dict:
    n = len(trial_rows)
    walking = sum(int(r["walker"]) for r in trial_rows)
    return {
        "backend": engine,
        "perturbation": name,
        "level": level,
        "trials": n,
        "walking": walking / n,
        "walking_ci": wilson_interval(walking, n),
        "standing": sum(int(not r["fell"] and not r["diverged"]) for r in trial_rows) / n,
        "fitness": [r["fitness"] for r in trial_rows],
        "walkers": [bool(r["walker"]) for r in trial_rows],
        "failures": sorted({t for r in trial_rows for t in r["walker_failures"]}),
        "classes": [r.get("gait_class") for r in trial_rows],  # each trial's gait by name (harness.core.gaits)
        "walks_v3": sum(int(r.get("walker_v3", False)) for r in trial_rows) / n,
    }


def run(genome, genome_file: str, engines, names, cfg: EvalConfig, trials: int, seed: int, store) -> dict:
    """The sweep of ``genome`` (keyed by the file's content), stored as kind 'robustness'."""
    key = hashlib.sha256(json.dumps(genome.to_json()["network"], sort_keys=True).encode()).hexdigest()[:16]
    result = {"genome": genome_file, **sweep(genome, key, engines, names, cfg, trials, seed, store)}
    store.save_experiment(
        "robustness",
        {
            "genome": key,
            "backends": list(engines),
            "perturb": check_names(names),
            "trials": trials,
            "seed": seed,
            "eval": to_dict(cfg),
        },
        result,
    )
    return result
