"""Fitness terms, the fall rule and the walker classifier on constructed trajectories.

These are kinematic test vectors (no physics is claimed): each describes a motion
whose verdict follows from the rule's definition.
"""
import numpy as np
import pytest

from backends.base import Trajectory
from harness.core.config import FitnessConfig
from harness.core.fitness import WORST_FITNESS, score, sign_changes, tilt

T, DT = 800, 0.01
BONUS = FitnessConfig().alive_bonus  # added for the fraction of the episode spent up
t = np.arange(T + 1) * DT


def traj(x, z=None, com_z=None, hips=None, pitch=None):
    z = np.full(T + 1, 0.9) if z is None else z
    com_z = np.full(T + 1, 0.6) if com_z is None else com_z
    pitch = np.zeros(T + 1) if pitch is None else pitch
    pos = np.stack([x, np.zeros_like(x), z], axis=1)[None]
    com = np.stack([x, np.zeros_like(x), com_z], axis=1)[None]
    quat = np.stack([np.cos(pitch / 2), 0 * pitch, np.sin(pitch / 2), 0 * pitch], axis=1)[None]
    joints = np.zeros((1, T + 1, 6))
    if hips is not None:
        joints[0, :, 0], joints[0, :, 3] = hips, -hips
    return Trajectory(DT, pos, quat, com, joints, np.array([False]), [""])


ALTERNATE = 0.3 * np.sin(2 * np.pi * 1.0 * t)  # 1 Hz: zero crossings at 0.5, 1.0, ..., 7.5 s


def test_steady_walk_is_a_walker():
    s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert s.walker[0] and not s.fell[0]
    assert s.distance[0] == pytest.approx(1.6)
    assert s.fitness[0] == pytest.approx(1.6 + BONUS)  # 2 * min(half) = 1.6, every factor 1
    assert s.hip_sign_changes[0] == 15


def test_late_lunge_is_not():
    x = np.where(t < 6.5, 0.0, (t - 6.5) * 1.0)
    s = score(traj(x, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert not s.walker[0]
    assert s.fitness[0] == pytest.approx(BONUS)  # halves progress: nothing in the first half


def test_scoot_without_alternation_is_not_and_scores_a_fifth():
    s = score(traj(0.2 * t, hips=np.zeros(T + 1)), FitnessConfig(), (0, 3))
    assert not s.walker[0] and s.hip_sign_changes[0] == 0
    assert s.fitness[0] == pytest.approx(1.6 / 5 + BONUS)


def test_fall_by_tilt_ends_the_episode():
    pitch = np.where(t < 4.0, 0.0, 1.2)
    s = score(traj(0.2 * t, hips=ALTERNATE, pitch=pitch), FitnessConfig(), (0, 3))
    assert s.fell[0] and s.fall_time[0] == pytest.approx(4.0)
    assert s.distance[0] == pytest.approx(0.8)
    assert s.fitness[0] == pytest.approx(0.8 * 0.5 * 0.5 + 0.5 * BONUS)  # fall_factor * alive fraction
    assert not s.walker[0]


def test_crouch_at_the_end_is_not_a_walker():
    z = np.where(t < 7.0, 0.9, 0.75)
    s = score(traj(0.2 * t, z=z, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert not s.walker[0] and s.height_error[0] == pytest.approx(0.15)
    assert s.fitness[0] == pytest.approx(1.6 * 0.5 + BONUS)  # posture factor 2 - 0.15 / 0.1


def test_backward_walking_gets_nothing():
    s = score(traj(-0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert s.fitness[0] == pytest.approx(BONUS) and not s.walker[0]


def test_blow_up_is_diverged_with_worst_fitness():
    x = 0.2 * t
    x[500] = 1e6
    s = score(traj(x, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert s.diverged[0] and s.fitness[0] == WORST_FITNESS and s.reasons[0] == "absurd state"
    x[500] = np.nan
    s = score(traj(x, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert s.diverged[0] and s.reasons[0] == "non-finite state"


def test_sign_changes_deadband():
    sig = np.array([0.0, 0.1, 0.02, -0.03, 0.04, -0.1, -0.2, 0.2])
    assert sign_changes(sig, 0.05) == 2
    assert sign_changes(sig, 0.0) == 4


def test_tilt_of_a_pitch_rotation():
    a = np.array([0.0, 0.5, 1.0, np.pi])
    q = np.stack([np.cos(a / 2), 0 * a, np.sin(a / 2), 0 * a], axis=1)
    np.testing.assert_allclose(tilt(q), a, atol=1e-7)
