"""The time step at which the engines agree: a speed-accuracy curve (after Erez, Tassa and
Todorov 2015).

For each engine and physics step h (the control step stays 10 ms: h = 10 ms / substeps),
a fixed set of episodes is rolled out: hanging open loop (the spring law, 4 s), standing
(zero targets, 2 s) and, when given, a genome's command sequence in its own world. The
error is the RMS joint-angle difference (rad) against the same engine at a much smaller
step (REFERENCE_DT: self-consistency), worst over the episodes; the cross-engine error is
the mean over the other engines of the same difference at the same h. A diverged episode
has an infinite error. Steps per second are physics steps over wall time.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

import backends
from backends.base import ActuatorSpec, WorldSpec
from robots.biped import urdf_path
from robots.model import read

from ..core.config import EvalConfig
from ..core.controller import MotorMap, Networks, command_sequences
from .conformance import hanging_commands

PHYSICS_DTS = (0.01, 0.005, 0.002, 0.001, 0.0005)  # s
REFERENCE_DT = 0.0001  # s: 100 physics steps per control step
CONTROL_DT = WorldSpec().dt


def _episodes(genome=None, genome_cfg: EvalConfig | None = None) -> dict:
    """name -> (urdf, WorldSpec without substeps, ActuatorSpec, commands (1, T, J))."""
    J = 6
    eps = {
        "hanging": (urdf_path("3d"), WorldSpec(world="fixed", drop=1.0), ActuatorSpec(), hanging_commands(J, "spring")),
        "standing": (urdf_path("planar"), WorldSpec(world="planar"), ActuatorSpec(), np.zeros((1, 200, J))),
    }
    if genome is not None:  # its commands: the network does not depend on the engine
        cfg = genome_cfg or EvalConfig()
        robot = read(cfg.robot_path())
        motor = MotorMap.build(cfg.actuator.model, robot.limits, cfg.controller, robot.actuated, dt=cfg.world.dt)
        eps["genome"] = (
            cfg.robot_path(),
            cfg.world,
            cfg.actuator,
            command_sequences(Networks.of_genome(genome), cfg.controller, motor, cfg.physics_steps)[0],
        )
    return eps


def _roll(engine, urdf, world: WorldSpec, actuator, commands, h: float):
    substeps = int(round(CONTROL_DT / h))
    sim = backends.get(engine).load(urdf, dataclasses.replace(world, substeps=substeps), actuator, threads=1)
    try:
        t0 = time.perf_counter()
        q = sim.rollout(commands).joint_pos[0]
        secs = time.perf_counter() - t0
    finally:
        sim.close()
    return q, commands.shape[1] * substeps / secs


def _rms(a, b) -> float:
    d = np.sqrt(np.mean((a - b) ** 2))
    return float(d) if np.isfinite(d) else float("inf")


def run_curve(engines, genome=None, genome_cfg=None, dts=PHYSICS_DTS) -> dict:
    eps = _episodes(genome, genome_cfg)
    traj, rate, ref = {}, {}, {}
    for e in engines:
        for name, (urdf, world, act, cmd) in eps.items():
            ref[e, name] = _roll(e, urdf, world, act, cmd, REFERENCE_DT)[0]
            for h in dts:
                traj[e, name, h], r = _roll(e, urdf, world, act, cmd, h)
                rate.setdefault((e, h), []).append(r)
    rows = []
    for e in engines:
        for h in dts:
            per = {n: _rms(traj[e, n, h], ref[e, n]) for n in eps}
            cross = {
                n: float(np.mean([_rms(traj[e, n, h], traj[o, n, h]) for o in engines if o != e]))
                if len(engines) > 1
                else None
                for n in eps
            }
            rows.append(
                {
                    "backend": e,
                    "physics_dt": h,
                    "error": max(per.values()),
                    "cross_engine_error": None if len(engines) < 2 else max(cross.values()),
                    "steps_per_s": float(np.median(rate[e, h])),
                    "episodes": per,
                }
            )
    return {"reference_dt": REFERENCE_DT, "control_dt": CONTROL_DT, "episodes": list(eps), "rows": rows}


def run(engines, store, genome=None, genome_cfg=None, genome_file: str = "") -> dict:
    """The curve on ``engines``, stored (kind "accuracy")."""
    r = run_curve(engines, genome, genome_cfg)
    store.save_experiment("accuracy", {"backends": list(engines), "genome": genome_file}, r)
    return r
