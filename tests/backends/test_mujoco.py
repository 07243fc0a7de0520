"""MuJoCo adapter against the URDF and against itself (real engine, nothing mocked)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import backends
from backends.base import ActuatorSpec, BackendError, WorldSpec
from robots.biped import urdf_path


@pytest.fixture(scope="module", params=["planar", "3d"])
def sim(request):
    s = backends.get("mujoco").load(urdf_path(request.param), WorldSpec(world=request.param), ActuatorSpec())
    yield s
    s.close()


def _urdf_masses(world):
    root = ET.parse(urdf_path(world)).getroot()
    return {
        l.get("name"): float(l.find("inertial/mass").get("value"))
        for l in root.findall("link")
        if l.find("inertial") is not None
    }


def test_model_parity_with_urdf(sim):
    world = sim.world.world
    info = sim.model_info()
    urdf = _urdf_masses(world)
    assert set(info.link_masses) == set(urdf)
    for name, m in urdf.items():
        assert info.link_masses[name] == pytest.approx(m, rel=1e-12), name
    assert info.total_mass == pytest.approx(sum(urdf.values()), rel=1e-12)
    root = ET.parse(urdf_path(world)).getroot()
    for j in info.joints:
        el = root.find(f"joint[@name='{j.name}']")
        lim = el.find("limit")
        assert j.lower == pytest.approx(float(lim.get("lower")), rel=1e-12)
        assert j.upper == pytest.approx(float(lim.get("upper")), rel=1e-12)
        assert j.effort == pytest.approx(float(lim.get("effort")), rel=1e-12)
        np.testing.assert_allclose(j.axis, [float(v) for v in el.find("axis").get("xyz").split()])
    # Box inertias: principal moments of the file's diagonal tensor.
    thigh = root.find("link[@name='left_thigh']/inertial/inertia")
    moments = sorted(float(thigh.get(k)) for k in ("ixx", "iyy", "izz"))
    np.testing.assert_allclose(info.principal_inertias["left_thigh"], moments, rtol=1e-10)


def test_stands_still_on_zero_spring_targets(sim):
    traj = sim.rollout(np.zeros((1, 200, 6)))
    z0 = traj.base_pos[0, 0, 2]
    assert not traj.diverged[0]
    assert abs(traj.base_pos[0, -1, 2] - z0) < 0.01  # settles by under 1 cm in 2 s
    assert abs(traj.base_pos[0, -1, 0]) < 0.01
    assert np.abs(traj.joint_pos[0, -1]).max() < 0.05


def test_free_fall_matches_analytic():
    """Lifted 2 m with the legs rigid (zero velocity targets): com z = z0 - g t^2 / 2 before impact."""
    s = backends.get("mujoco").load(urdf_path("3d"), WorldSpec(world="3d"), ActuatorSpec(model="velocity"))
    try:
        s._initial_state[1 + 2] += 2.0  # qpos[2] of the free joint (state = time, qpos, ...)
        traj = s.rollout(np.zeros((1, 30, 6)))
        t = np.arange(31) * 0.01
        expected = traj.com[0, 0, 2] - 0.5 * 9.81 * t**2
        # Semi-implicit Euler: z_k = z0 - g dt^2 k (k + 1) / 2, i.e. g t dt / 2 below the parabola.
        np.testing.assert_allclose(traj.com[0, :, 2], expected - 0.5 * 9.81 * t * 0.01, atol=1e-9)
    finally:
        s.close()


def test_rollout_is_reproducible(sim):
    rng = np.random.default_rng(0)
    t = np.arange(150) * 0.01
    cmd = 0.3 * np.sin(2 * math.pi * 1.3 * t)[None, :, None] * rng.uniform(0.5, 1, (3, 1, 6))
    a = sim.rollout(cmd)
    b = sim.rollout(cmd)
    np.testing.assert_array_equal(a.joint_pos, b.joint_pos)
    np.testing.assert_array_equal(a.com, b.com)


def test_divergence_is_reported_not_scored(tmp_path):
    """A velocity servo far too stiff for its 40 ms physics step, on joints allowed 1e9 N m,
    blows up: MuJoCo resets the data, the adapter flags it and the read-outs are NaN from
    there on; the score counts it only when it came before the fall (fitness version 2)."""
    import re

    strong = tmp_path / "strong.urdf"
    strong.write_text(re.sub(r'effort="(80\.0|40\.0)"', 'effort="1e9"', urdf_path("planar").read_text()))
    s = backends.get("mujoco").load(
        strong,
        WorldSpec(world="planar", dt=0.04, substeps=1),
        ActuatorSpec(model="velocity", velocity_time_constant=1e-4),
    )
    try:
        t = np.arange(100) * 0.04
        cmd = 50 * np.sign(np.sin(2 * math.pi * 3 * t))[None, :, None] * np.ones((1, 1, 6))
        traj = s.rollout(cmd)
        from harness.core.config import FitnessConfig
        from harness.core.fitness import WORST_FITNESS, score

        assert traj.diverged[0] and traj.reasons[0] == "engine reset (unstable)"
        nan = np.isnan(traj.base_pos[0, :, 0])
        first = int(np.argmax(nan))
        assert nan[first:].all() and not nan[:first].any()
        sc = score(traj, FitnessConfig(), (0, 3), np.zeros(traj.base_pos.shape[:2] + (2, 3)))
        fall = round(sc.fall_time[0] / 0.04) if sc.fell[0] else traj.steps + 1
        assert bool(sc.diverged[0]) is (first <= fall)
        assert bool(sc.fitness[0] == WORST_FITNESS) is bool(sc.diverged[0])
    finally:
        s.close()


def test_bad_commands():
    s = backends.get("mujoco").load(urdf_path("planar"), WorldSpec(), ActuatorSpec())
    try:
        with pytest.raises(ValueError, match="trailing dimension of commands must be 6, got 5"):
            s.rollout(np.zeros((1, 10, 5)))
        with pytest.raises(ValueError, match="non-finite"):
            s.rollout(np.full((1, 10, 6), np.nan))
    finally:
        s.close()


def test_world_mismatch_is_a_clear_error():
    with pytest.raises(BackendError, match="planar.*world"):
        backends.get("mujoco").load(urdf_path("3d"), WorldSpec(world="planar"), ActuatorSpec())


def test_unknown_backend():
    with pytest.raises(BackendError, match="unknown backend .havok.; known: mujoco, bullet, dart, ode"):
        backends.get("havok")
