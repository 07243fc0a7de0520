"""The closed loop: sensors read the same on every engine; zero sensor weights are the open loop."""

import dataclasses
import json

import numpy as np
import pytest

from harness.core.config import EvalConfig, GAConfig, RunConfig
from harness.core.evaluate import Evaluator
from harness.core.genome import load
from harness.run.evolve import evolve
from harness.run.store import Store

from conftest import interrupted_and_resumed, require


def _closed(sensors="proprio+contact"):
    cfg = EvalConfig()
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, sensors=sensors))


GENES = np.random.default_rng(5).uniform(-1, 1, (4, 42))


@pytest.mark.parametrize("name", ["mujoco", "bullet", "dart", "ode"])
def test_zero_sensor_weights_give_the_open_loop_scores(name):
    require(name)
    with Evaluator(name, EvalConfig()) as open_loop, Evaluator(name, _closed()) as closed:
        a = open_loop.evaluate_genes(GENES, "adaptive", 0.005)
        n_sensor_genes = closed.sensor_map.count * 6
        b = closed.evaluate_genes(np.concatenate([GENES, np.zeros((4, n_sensor_genes))], axis=1), "adaptive", 0.005)
    np.testing.assert_array_equal(a.scores.fitness, b.scores.fitness)
    np.testing.assert_array_equal(a.trajectory.joint_pos, b.trajectory.joint_pos)


@pytest.mark.parametrize("name", ["mujoco", "bullet", "dart", "ode"])
def test_zero_sensor_weights_are_the_open_loop_under_pushes_poses_and_motor_noise(name):
    """The robustness study's disturbances act on the closed loop as on the open loop."""
    require(name)
    rng = np.random.default_rng(8)
    with Evaluator(name, EvalConfig()) as open_loop, Evaluator(name, _closed()) as closed:
        T, J = open_loop.cfg.physics_steps, open_loop.n_joints
        forces = np.zeros((4, T, 3))
        forces[:2, 50:60, 0] = 200.0
        disturbances = {
            "forces": forces,
            "initial": rng.normal(0.0, 0.05, (4, J)),
            "noise": rng.normal(0.0, 0.05, (4, T, J)),
        }
        a = open_loop.evaluate_genes(GENES, "adaptive", 0.005, **disturbances)
        plain = open_loop.evaluate_genes(GENES, "adaptive", 0.005)
        zeros = np.zeros((4, closed.sensor_map.count * 6))
        b = closed.evaluate_genes(np.concatenate([GENES, zeros], axis=1), "adaptive", 0.005, **disturbances)
    np.testing.assert_array_equal(a.scores.fitness, b.scores.fitness)
    np.testing.assert_array_equal(a.trajectory.joint_pos, b.trajectory.joint_pos)
    assert not np.array_equal(a.trajectory.joint_pos[:, :3], plain.trajectory.joint_pos[:, :3])  # they acted


def test_standing_sensors_read_as_documented():
    with Evaluator("mujoco", _closed("proprio+contact+com")) as ev:
        names, leg, feet = ev.sensor_names, ev.leg_length, [ev.robot.subtree.index(f) for f in ev.feet]
        tr = ev.sim.rollout(np.zeros((1, 1, 6)), record_links=True)
        from backends.base import Sample

        sample = Sample(
            tr.base_pos[:, 0],
            tr.base_quat[:, 0],
            tr.com[:, 0],
            tr.joint_pos[:, 0],
            tr.link_pos[:, 0],
            tr.link_quat[:, 0],
        )
        s, previous = ev.sensor_map.read(sample, None, 0.01)
        moved = dataclasses.replace(sample, com=sample.com + np.array([0.002, 0.0, 0.0]))
        s2, previous2 = ev.sensor_map.read(moved, previous, 0.01)
    values, later = dict(zip(names, s[0])), dict(zip(names, s2[0]))
    lo, hi = -0.523598775598, 2.356194490192  # the hip's URDF range: q = 0 reads 2 (0 - mid) / range
    assert values["q:left_hip"] == pytest.approx(-(lo + hi) / (hi - lo), abs=1e-6)
    assert values["pitch"] == pytest.approx(0, abs=1e-6) and values["pitch_rate"] == 0.0
    assert values["contact:left_foot"] == values["contact:right_foot"] == 1.0  # standing on both feet
    assert len(names) == 6 + 2 + 2 + 3
    # the centre of mass: no speed at the first read; 2 mm in 10 ms is 0.2 m/s, over sqrt(g L)
    assert values["com_speed"] == 0.0
    assert later["com_speed"] == pytest.approx(0.2 / np.sqrt(9.81 * leg), rel=1e-9)
    for k, foot in zip(feet, ev.feet):
        ahead = (sample.com[0, 0] - sample.link_pos[0, k, 0]) / leg
        assert values[f"com_ahead:{foot}"] == pytest.approx(ahead, abs=1e-12)
        assert later[f"com_ahead:{foot}"] == pytest.approx(ahead + 0.002 / leg, abs=1e-12)
    np.testing.assert_array_equal(previous2[:, 1], moved.com[:, 0])


def test_sensing_changes_the_gait_and_a_genome_keeps_its_sensors(tmp_path):
    with Store(tmp_path / "db.sqlite") as store:
        cfg = RunConfig(seed=3, eval=_closed("proprio"), ga=GAConfig(population=10, generations=3))
        full = evolve(cfg, store, tmp_path / "full", progress=False)
    resumed = interrupted_and_resumed(cfg, tmp_path / "cut.sqlite", tmp_path / "cut")
    assert resumed.history == full.history
    g = load(full.champion)
    assert g.sensors[-2:] == ("pitch", "pitch_rate") and g.sensor_weights.shape == (8, 6)
    doc = json.loads((tmp_path / "full" / "run-1" / "champion.json").read_text())
    assert doc["evaluation"]["controller"]["sensors"] == "proprio"
    with Evaluator("ode", _closed("proprio")) as ev:  # another engine walks it through its own closed loop
        assert np.isfinite(ev.evaluate_genome(g).scores.fitness[0])
    with Evaluator("mujoco", EvalConfig()) as ev, pytest.raises(Exception, match="senses"):
        ev.evaluate_genome(g)


@pytest.mark.parametrize("name", ["mujoco", "ode"])
def test_genomes_walked_as_one_batch_score_as_each_alone(name):
    """Evaluator.evaluate_genomes (the census's and transfer's judges): row b is genome b's walk."""
    require(name)
    from harness.core.genome import genome_from_genes

    with Evaluator(name, _closed(), threads=2) as ev:
        genes = np.concatenate([GENES[:3], np.random.default_rng(6).uniform(-1, 1, (3, ev.sensor_map.count * 6))], 1)
        genomes = [
            genome_from_genes(g, 6, "adaptive", 0.005, ev.cfg.controller.network_dt, sensors=ev.sensor_names)
            for g in genes
        ]
        batch = ev.evaluate_genomes(genomes).scores.fitness
        alone = [ev.evaluate_genome(g).scores.fitness[0] for g in genomes]
    np.testing.assert_array_equal(batch, alone)
    assert len(set(alone)) == 3  # three different walks, not one repeated


@pytest.mark.parametrize("name", ["mujoco", "bullet"])  # the lockstep path and the stepping loop
def test_a_soft_start_is_the_same_in_the_open_and_the_closed_loop(name):
    require(name)
    soft = dataclasses.replace(EvalConfig().controller, soft_start=1.0)
    cfg = dataclasses.replace(EvalConfig(), controller=soft)
    closed = dataclasses.replace(cfg, controller=dataclasses.replace(soft, sensors="proprio+contact"))
    with (
        Evaluator(name, cfg) as open_loop,
        Evaluator(name, closed) as closed_loop,
        Evaluator(name, EvalConfig()) as hard,
    ):
        a = open_loop.evaluate_genes(GENES, "adaptive", 0.005)
        zeros = np.zeros((4, closed_loop.sensor_map.count * 6))
        b = closed_loop.evaluate_genes(np.concatenate([GENES, zeros], axis=1), "adaptive", 0.005)
        c = hard.evaluate_genes(GENES, "adaptive", 0.005)
    np.testing.assert_array_equal(a.trajectory.joint_pos, b.trajectory.joint_pos)
    # The first control step holds the standing posture (the robot stands still under it); without
    # the soft start the network's first command has moved the joints by then.
    assert np.abs(a.trajectory.joint_pos[:, 1]).max() < 1e-6 < 1e-2 < np.abs(c.trajectory.joint_pos[:, 1]).max()


def test_the_contact_sensors_foot_heights_are_the_ground_points_heights():
    """The closed loop's fast path (a rotation's third row) against the general one, on the
    biped's box feet in random poses (non-unit quaternions too), and a round foot's path."""
    from harness.core.walker import FootGeometry, foot_geometry, ground_heights, ground_points
    from robots.biped import urdf_path
    from robots.model import Shape, read

    robot = read(urdf_path("planar"))
    feet = foot_geometry(robot, ["left_foot", "right_foot"])
    rng = np.random.default_rng(3)
    pos = rng.normal(0.0, 0.5, (200, 2, 3))
    quat = rng.normal(0.0, 1.0, (200, 2, 4)) * rng.uniform(0.5, 2.0, (200, 2, 1))
    expected = ground_points(pos, quat, feet)[..., 2]
    np.testing.assert_allclose(ground_heights(pos, quat, feet), expected, rtol=0, atol=1e-12)
    assert np.ptp(expected) > 1.0  # the poses differ: the test is not of one pose
    ball = FootGeometry(np.zeros((0, 3)), ((Shape("sphere", np.array([0.05]), np.eye(4)), np.eye(4)),))
    np.testing.assert_array_equal(
        ground_heights(pos, quat, [ball, ball]), ground_points(pos, quat, [ball, ball])[..., 2]
    )
