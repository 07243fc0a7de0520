"""Every engine behind the same protocol, and the conformance checks as tests.

Findings (an engine outside a tolerance chosen from physics) are strict xfails: the
test documents the finding and fails loudly if the engine starts to conform.
"""

import itertools
import math

import numpy as np
import pytest

import backends
from backends.base import ActuatorSpec, Simulation, WorldSpec
from harness.core.config import EvalConfig
from harness.studies import conformance as C
from robots.biped import urdf_path

from conftest import ENGINES, kill_when_busy, require


def _load(engine, world="planar", **kw):
    return backends.get(engine).load(
        urdf_path("planar" if world == "planar" else "3d"), WorldSpec(world=world), ActuatorSpec(**kw)
    )


def test_protocol_shapes(engine):
    sim = _load(engine)
    try:
        assert isinstance(sim, Simulation)
        assert sim.joint_names == ("left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")
        tr = sim.rollout(np.zeros((2, 30, 6)))
        assert tr.base_pos.shape == (2, 31, 3) and tr.base_quat.shape == (2, 31, 4)
        assert tr.com.shape == (2, 31, 3) and tr.joint_pos.shape == (2, 31, 6)
        np.testing.assert_allclose(np.linalg.norm(tr.base_quat, axis=-1), 1.0, atol=1e-6)
        assert tr.base_pos[0, 0, 2] == pytest.approx(0.901, abs=1e-6)  # 1 mm above the floor
        with pytest.raises(ValueError, match="trailing dimension of commands must be 6, got 5"):
            sim.rollout(np.zeros((1, 10, 5)))
    finally:
        sim.close()


def test_import_parity(engine):
    for world in ("3d", "planar"):
        (row,) = C.import_parity([engine], urdf_path(world), world)
        assert row["passed"], row


def test_free_fall(engine):
    (row,) = C.free_fall([engine], urdf_path("3d"))
    assert row["passed"], row


def test_standing(engine):
    (row,) = C.standing([engine], urdf_path("planar"))
    assert row["passed"], row


def test_limits(engine):
    (row,) = C.limits([engine], urdf_path("3d"))
    assert row["passed"], row


def test_a_joint_stop_is_inelastic(engine):
    """A free pendulum swung into its stop arrives at the rate energy conservation gives and
    stays there (restitution 0): rebound within 5 % of that rate."""
    rows = C.stop_impact([engine])
    assert len(rows) == 2 and all(r["passed"] for r in rows), rows


@pytest.fixture(scope="module", params=["velocity", "spring"])
def hanging_rows(request):
    for e in ENGINES:
        require(e)
    rows, _ = C.hanging(list(ENGINES), urdf_path("3d"), request.param)
    return {row["backends"]: row for row in rows}


@pytest.mark.parametrize("pair", [f"{a}-{b}" for i, a in enumerate(ENGINES) for b in ENGINES[i + 1 :]])
def test_hanging_open_loop(pair, hanging_rows):
    """One torque law on every engine: the same commands give the same joint trajectories
    (the spring law, without contacts: within 2e-5 rad RMS, measured)."""
    assert hanging_rows[pair]["passed"], hanging_rows[pair]


def test_determinism(engine):
    (row,) = C.determinism([engine])
    assert row["passed"], row


def test_world_mismatch_names_the_file(engine):
    with pytest.raises(backends.BackendError, match="biped_3d.urdf: world 'planar' needs a URDF rooted"):
        backends.get(engine).load(urdf_path("3d"), WorldSpec(world="planar"), ActuatorSpec())


@pytest.mark.parametrize("engine_name", ["bullet", "dart", "ode"])
def test_worker_processes_change_nothing(engine_name):
    """A batch split over two worker processes gives the single-process result bit for bit."""
    require(engine_name)
    cmd = np.random.default_rng(1).uniform(-0.5, 0.5, (4, 120, 6))
    one = backends.get(engine_name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=1)
    two = backends.get(engine_name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=2)
    try:
        a, b = one.rollout(cmd), two.rollout(cmd, record_links=True)
        for name in ("base_pos", "base_quat", "com", "joint_pos"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert b.link_pos.shape == (4, 121, 7, 3)
    finally:
        one.close()
        two.close()


OTHER_ROBOT = """<robot name="two_legged_box">
  <link name="body"><inertial><mass value="4"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
    <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <link name="leg_b"><inertial><origin xyz="0 0 -0.15"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <link name="leg_a"><inertial><origin xyz="0 0 -0.15"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <joint name="swing_b" type="revolute"><parent link="body"/><child link="leg_b"/><origin xyz="0 0.1 -0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
  <joint name="swing_a" type="revolute"><parent link="body"/><child link="leg_a"/><origin xyz="0 -0.1 -0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
</robot>
"""


def test_any_urdf_gets_one_neuron_per_revolute_joint(tmp_path, engine):
    """A robot that is not ours: motor order is the file's joint order; every engine loads it."""
    import dataclasses

    from harness.core.config import EvalConfig
    from harness.core.evaluate import Evaluator
    from robots.model import check

    urdf = tmp_path / "other.urdf"
    urdf.write_text(OTHER_ROBOT)
    assert check(urdf) == []
    cfg = dataclasses.replace(EvalConfig(robot=str(urdf), world=WorldSpec(world="3d")), duration=1.0)
    with Evaluator(engine, cfg, threads=1) as ev:
        assert ev.robot.actuated == ("swing_b", "swing_a") and ev.n_joints == 2
        assert ev.hip_index == (0, 1)  # no '*hip*' joints: the first two
        result = ev.evaluate_genes(np.random.default_rng(0).uniform(-1, 1, (2, 6)), "adaptive", 0.005)
        info = ev.sim.model_info()
    assert result.trajectory.joint_pos.shape == (2, 101, 2)
    assert info.total_mass == pytest.approx(6.0, rel=1e-9)


def test_actuator_parameters_are_checked():
    with pytest.raises(backends.BackendError, match="actuator.velocity_time_constant must be > 0 s"):
        ActuatorSpec(model="velocity", velocity_time_constant=0.0)
    with pytest.raises(backends.BackendError, match="actuator.kp must be >= 0"):
        ActuatorSpec(kp=-1.0)
    with pytest.raises(backends.BackendError, match="world.substeps must be an integer in"):
        WorldSpec(substeps=0)


def test_the_torque_law_is_the_documented_one():
    from backends.common import joint_torque

    eff, kv = np.array([80.0, 40.0]), np.array([3.0, 5.0])
    spring, velocity = ActuatorSpec(), ActuatorSpec(model="velocity")
    np.testing.assert_array_equal(
        joint_torque(spring, np.array([0.1, -2.0]), np.zeros(2), np.array([1.0, 0.0]), eff, kv),
        [200 * 0.1 - 10 * 1.0, -40.0],
    )
    np.testing.assert_array_equal(
        joint_torque(velocity, np.array([2.0, 100.0]), np.zeros(2), np.array([1.0, 0.0]), eff, kv), [3.0, 40.0]
    )


@pytest.mark.parametrize("check", ["rest", "sliding", "static-friction", "landing"])
def test_contacts_hold(engine, check):
    from harness.studies import contacts

    rows = contacts.checks([engine], (check,))
    assert rows and all(r["passed"] for r in rows), rows


def test_ode_shim_checks_its_model():
    """Indices out of range or a gap in the motor numbering are refused, not stepped."""
    import ctypes

    from backends.ode import CHECKS, OdeSimulation

    sim = OdeSimulation(EvalConfig().robot_path(), WorldSpec(), ActuatorSpec())
    m = sim._model
    assert sim._lib.gb_check(ctypes.byref(m)) == 0
    motors = np.ctypeslib.as_array(m.joint_motor, shape=(m.njoint,))
    saved = motors.copy()
    try:
        motors[motors == 1] = 64
        assert CHECKS[sim._lib.gb_check(ctypes.byref(m))] == "a joint's motor index out of range"
        motors[:] = saved
        motors[motors == 1] = 0
        assert CHECKS[sim._lib.gb_check(ctypes.byref(m))] == "motors not numbered 0..n-1 once each"
    finally:
        motors[:] = saved
    assert sim._lib.gb_check(ctypes.byref(m)) == 0
    sim.close()


def test_odes_model_info_is_read_back_from_the_world_the_shim_built():
    """Import parity compares what each engine built: ODE's masses, inertias, axes and stops come
    from its bodies and joints (gb_info), so a model the shim is handed after loading (a pelvis
    of 7 kg, a left hip without stops) is what model_info reports, not the harness's own model."""
    require("ode")
    from backends.ode import OdeSimulation

    sim = OdeSimulation(EvalConfig().robot_path(), WorldSpec(), ActuatorSpec())
    r, m = sim.rigid, sim._model
    before = sim.model_info()
    assert before.link_masses == {n: float(v) for n, v in zip(r.body_names, r.body_mass)}
    masses = np.ctypeslib.as_array(m.body_mass, shape=(m.nbody,))
    limited = np.ctypeslib.as_array(m.joint_limited, shape=(m.njoint,))
    pelvis, hip = r.body_names.index("pelvis"), r.joint_names.index("left_hip")
    saved = masses[pelvis], limited[hip]
    try:
        masses[pelvis], limited[hip] = 7.0, 0
        after = sim.model_info()
    finally:
        masses[pelvis], limited[hip] = saved
    assert after.link_masses["pelvis"] == 7.0 and r.body_mass[pelvis] == 6.0
    left_hip = next(j for j in after.joints if j.name == "left_hip")
    assert (left_hip.lower, left_hip.upper) == (-math.inf, math.inf)
    assert next(j for j in before.joints if j.name == "left_hip").lower == pytest.approx(-math.pi / 6)
    sim.close()


def test_an_ode_error_ends_the_episode_not_the_process():
    """ODE ends the process after an error or a failed check (exit, abort); the shim's handler
    turns one into a diverged episode with ODE's message, and the next batch is unaffected.
    (A zero physics step is refused by WorldSpec; set here behind its back to make ODE fail.)"""
    require("ode")
    from backends.ode import OdeSimulation

    sim = OdeSimulation(EvalConfig().robot_path(), WorldSpec(), ActuatorSpec())
    cmd = np.zeros((2, 20, 6))
    good = sim.rollout(cmd)
    sim._model.dt = 0.0
    bad = sim.rollout(cmd)
    assert bad.diverged.all() and all("stepsize must be > 0" in r for r in bad.reasons), bad.reasons
    assert np.isnan(bad.base_pos[:, 1:]).all()
    sim._model.dt = WorldSpec().physics_dt
    again = sim.rollout(cmd)
    assert not again.diverged.any()
    np.testing.assert_array_equal(again.base_pos, good.base_pos)
    sim.close()


@pytest.mark.parametrize("name", ["bullet", "ode"])
def test_a_killed_worker_is_an_error_not_a_hang(name):
    """A worker killed mid-batch made the parent wait forever."""
    require(name)
    from backends.base import BackendError

    sim = backends.get(name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=2)
    try:
        cmd = np.zeros((4, 2000, 6))  # each worker's chunk takes ~1 s here
        sim.rollout(cmd[:2, :5])  # the pool is up
        killer = kill_when_busy(next(iter(sim._pool._processes)))
        with pytest.raises(BackendError, match="worker process died"):
            sim.rollout(cmd)
        killer.join()
        a = sim.rollout(cmd[:2, :50])  # a fresh pool serves the next batch
        one = backends.get(name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=1)
        np.testing.assert_array_equal(a.base_pos, one.rollout(cmd[:2, :50]).base_pos)
        one.close()
    finally:
        sim.close()


def test_a_push_moves_the_centre_of_mass_as_momentum_says(engine):
    """A horizontal force F on the pelvis of the robot in free fall (no contact) for t seconds
    moves the centre of mass by F t^2 / 2M and leaves it at F t / M, on every engine (within
    one physics step of the integrator's order: a t dt and a dt); a zero force is no force."""
    from robots.model import read

    urdf = urdf_path("3d")
    M = sum(link.mass for link in read(urdf).links.values())
    sim = backends.get(engine).load(urdf, WorldSpec(world="3d", drop=5.0), ActuatorSpec(), threads=2)
    try:
        T, F, dt = 50, 100.0, WorldSpec().physics_dt
        cmd = np.zeros((2, T, 6))
        forces = np.zeros((2, T, 3))
        forces[1, 10:30, 0] = F
        none, pushed = sim.rollout(cmd), sim.rollout(cmd, forces=forces)
        np.testing.assert_array_equal(sim.rollout(cmd, forces=np.zeros((2, T, 3))).com, none.com)
        np.testing.assert_array_equal(pushed.com[0], none.com[0])  # the unpushed episode of the batch
        a, t = F / M, 0.2
        x = pushed.com[1, 30, 0] - pushed.com[1, 10, 0]
        v = (pushed.com[1, 50, 0] - pushed.com[1, 30, 0]) / 0.2  # coasting after the push
        assert abs(x - a * t * t / 2) <= a * t * dt, (x, a * t * t / 2)
        assert abs(v - a * t) <= 2 * a * dt, (v, a * t)
        assert abs(none.com[0, 50, 0] - none.com[0, 0, 0]) < 1e-9
    finally:
        sim.close()


@pytest.mark.parametrize("world", ["3d", "planar"])
def test_a_posed_start_reads_its_angles_and_stands_where_the_kinematics_say(world):
    """rollout(initial=...): sample 0 reads the given joint angles, the base starts at the
    height robots.rigid.pose_lift gives (the same on every engine), all-zero angles are
    exactly the zero pose, and the engines' trajectories from the pose agree."""
    from robots.model import read
    from robots.rigid import pose_lift, rigid_model

    urdf = urdf_path(world)
    robot = read(urdf)
    angles = np.array([[0.3, -0.6, -0.2, -0.2, -0.3, -0.1], [0.0, -0.2, 0.0, 0.1, 0.0, -0.3]])
    cmd = np.repeat(angles[:, None, :], 100, axis=1)
    rise = [pose_lift(robot, dict(zip(robot.actuated, a))) - rigid_model(robot).lift for a in angles]
    q = {}
    for name in ENGINES:
        require(name)
        sim = backends.get(name).load(urdf, WorldSpec(world=world), ActuatorSpec(model="spring"))
        try:
            posed = sim.rollout(cmd, initial=angles)
            plain = sim.rollout(cmd[:, :20])
            zeros = sim.rollout(cmd[:, :20], initial=np.zeros_like(angles))
        finally:
            sim.close()
        np.testing.assert_allclose(posed.joint_pos[:, 0], angles, atol=1e-12)
        np.testing.assert_allclose(
            posed.base_pos[:, 0, 2] - plain.base_pos[:, 0, 2],
            rise,
            atol=1e-9 if name != "bullet" else 1e-7,
            err_msg=name,
        )  # Bullet: its planar carriage reads back to 5e-8 m
        assert np.array_equal(zeros.joint_pos, plain.joint_pos) and np.array_equal(zeros.com, plain.com)
        assert not posed.diverged.any()
        q[name] = posed.joint_pos
    for a, b in itertools.combinations(q, 2):  # the same spring law from the same pose: a few mrad apart
        assert np.sqrt(np.mean((q[a] - q[b]) ** 2)) < 0.02, (a, b)


ROTATED_INERTIA = """<robot name="rotated_inertia">
  <link name="body"><inertial><mass value="4"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
    <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <link name="leg"><inertial><origin xyz="0.02 0.01 -0.15" rpy="0.3 0 0.2"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.004"/></inertial>
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <joint name="swing" type="revolute"><parent link="body"/><child link="leg"/><origin xyz="0 0 -0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="5"/></joint>
</robot>
"""


def test_link_frames_are_the_urdf_frames_on_every_engine(tmp_path):
    """A link whose centre of mass is offset and whose inertia axes are rotated from its frame,
    started with its joint at 0.5 rad: before any step, every engine reports the URDF link
    frames (origin and orientation), not the bodies' centre-of-mass frames, and all four agree
    to 1e-6 (Bullet's frames are 1.5e-8 m from the others' here; a composition in the wrong
    order is off by the inertial rotation, 0.3 rad: centimetres at the leg's 0.15 m)."""
    path = tmp_path / "rotated.urdf"
    path.write_text(ROTATED_INERTIA)
    frames = {}
    for e in ENGINES:
        require(e)
        sim = backends.get(e).load(path, WorldSpec(world="3d"), ActuatorSpec(model="velocity"))
        try:
            tr = sim.rollout(np.zeros((1, 1, 1)), record_links=True, initial=np.array([[0.5]]))
        finally:
            sim.close()
        names = list(tr.link_names)
        pos, quat = tr.link_pos[0, 0], tr.link_quat[0, 0]
        quat = quat * np.sign(quat[:, :1])  # q and -q are one rotation
        frames[e] = (pos[[names.index("body"), names.index("leg")]], quat[[names.index("body"), names.index("leg")]])
    pos, quat = frames[ENGINES[0]]
    half = 0.25  # the leg's frame is the body's turned 0.5 rad about y
    np.testing.assert_allclose(quat[1], [math.cos(half), 0, math.sin(half), 0], atol=1e-9)
    np.testing.assert_allclose(pos[1] - pos[0], [0, 0, -0.05], atol=1e-9)
    for e, (p, q) in frames.items():
        np.testing.assert_allclose(p, pos, atol=1e-6, err_msg=e)
        np.testing.assert_allclose(q, quat, atol=1e-6, err_msg=e)
