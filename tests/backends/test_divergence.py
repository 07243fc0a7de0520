"""A blow-up is an outcome on every engine: status 'diverged', the worst fitness, never a
crash or a silent NaN; and MuJoCo's threaded rollout does not depend on the thread count or
on an episode's position in the batch."""

import dataclasses
import re

import numpy as np

import backends
from backends.base import ActuatorSpec, WorldSpec
from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator
from harness.core.fitness import WORST_FITNESS
from robots.biped import urdf_path

from conftest import require


def _strong_robot(tmp_path):
    """The biped with a torque cap of 1e9 N m: a spring of kp 1e9 is then free to blow up."""
    path = tmp_path / "strong.urdf"
    path.write_text(re.sub(r'effort="(80\.0|40\.0)"', 'effort="1e9"', urdf_path("planar").read_text()))
    return path


def _trigger(engine, tmp_path) -> EvalConfig:
    if engine == "dart":
        # DART solves its servo motors inside the LCP and stayed finite with every gain and mass tried;
        # a gravity of 1e12 m/s^2 on a robot 50 m up blows it up.
        return EvalConfig(world=WorldSpec(world="3d", drop=50.0, gravity=1e12), robot=str(urdf_path("3d")))
    return EvalConfig(robot=str(_strong_robot(tmp_path)), actuator=ActuatorSpec(model="spring", kp=1e9, kd=1e-3))


def test_a_blow_up_is_recorded_as_diverged(engine, tmp_path):
    cfg = dataclasses.replace(_trigger(engine, tmp_path), duration=1.0)
    with Evaluator(engine, cfg, threads=1) as ev:
        genes = np.random.default_rng(0).uniform(-1, 1, (3, 42))
        sc = ev.evaluate_genes(genes, "adaptive", 0.005).scores
    assert sc.diverged.all(), sc.reasons
    assert np.all(sc.fitness == WORST_FITNESS) and all(r for r in sc.reasons)
    assert all(sc.row(i)["diverged"] and sc.row(i)["status"] == sc.reasons[i] for i in range(3))


def test_mujoco_rollout_is_independent_of_threads_and_batch_order():
    require("mujoco")
    cmd = np.random.default_rng(5).uniform(-0.5, 0.5, (6, 200, 6))
    out = []
    for threads, order in ((1, slice(None)), (2, slice(None)), (2, slice(None, None, -1))):
        sim = backends.get("mujoco").load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=threads)
        try:
            tr = sim.rollout(cmd[order])
        finally:
            sim.close()
        out.append({k: getattr(tr, k)[order] for k in ("base_pos", "base_quat", "com", "joint_pos")})
    for other in out[1:]:
        for k, v in out[0].items():
            np.testing.assert_array_equal(v, other[k], err_msg=k)
