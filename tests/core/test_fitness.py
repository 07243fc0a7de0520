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


def _realistic_fall(t_fall: float, speed: float = 0.5, by: str = "height"):
    """Walks at ``speed``, then from ``t_fall`` pitches forward onto the floor over 0.4 s:
    pelvis and centre of mass end on the floor (by height), or the pelvis tips past 1 rad
    while the centre of mass is still above the fall height (by tilt)."""
    x = speed * np.minimum(t, t_fall)
    s = np.clip((t - t_fall) / 0.4, 0.0, 1.0)  # 0 -> 1 during the fall
    pitch = s * (np.pi / 2 if by == "height" else 1.3)
    z = 0.9 - s * (0.8 if by == "height" else 0.1)
    com_z = 0.6 - s * (0.55 if by == "height" else 0.05)
    return traj(x, z=z, com_z=com_z, hips=ALTERNATE, pitch=pitch)


@pytest.mark.parametrize("by", ["height", "tilt"])
def test_walking_before_a_realistic_fall_earns_credit(by):
    """Issue 9: 3 m at 0.5 m/s, then a fall at 6.2 s used to score the alive bonus alone
    (0.156), less than standing still for 8 s (0.2). Every term is now read up to the fall."""
    cfg = FitnessConfig()
    s = score(_realistic_fall(6.2, by=by), cfg, (0, 3))
    assert s.fell[0] and not s.walker[0]
    # The first sample that is down: centre of mass below 0.7 x 0.6 m, or tilt above 1 rad.
    k = np.arange(T + 1)
    frac = np.clip((t - 6.2) / 0.4, 0, 1)
    down = (0.6 - frac * (0.55 if by == "height" else 0.05) < 0.42) | (frac * (np.pi / 2 if by == "height" else 1.3) > 1.0)
    end = k[down][0]
    assert s.fall_time[0] == pytest.approx(end * DT)
    assert s.distance[0] == pytest.approx(0.5 * 6.2)
    alive = end / T
    low = (0.6 - frac * (0.55 if by == "height" else 0.05) < 0.54)[1:end].mean()  # com below 0.9 x standing
    z = 0.9 - frac * (0.8 if by == "height" else 0.1)
    posture = np.clip(2 - np.abs(z[:end] - 0.9) / 0.1, 0, 1).mean()
    changes = int(s.hip_sign_changes[0])
    assert changes == 12  # 1 Hz hips: sign changes at 0.5, 1.0, ..., 6.0 s before the fall at ~6.3-6.6 s
    expected = 3.1 * (0.5 * alive) * (1 - low) * 1.0 * posture + BONUS * alive
    assert s.fitness[0] == pytest.approx(expected, rel=1e-12)
    assert s.fitness[0] > 1.0 > score(traj(np.zeros(T + 1)), cfg, (0, 3)).fitness[0] == pytest.approx(BONUS)


def test_what_happens_after_the_fall_does_not_count():
    fallen = _realistic_fall(3.0)
    after = _realistic_fall(3.0)
    k = int(np.argmax(after.com[0, :, 2] < 0.42))
    after.base_pos[0, k + 1:, 0] += np.linspace(0, 50, T - k)  # slides 50 m on its back ...
    after.joint_pos[0, k + 1:, 0] = np.sign(np.sin(t[k + 1:] * 40))  # ... kicking its hips ...
    after.base_pos[0, -5:] = np.nan  # ... and blows up at the end
    a, b = score(fallen, FitnessConfig(), (0, 3)), score(after, FitnessConfig(), (0, 3))
    assert not b.diverged[0] and a.row(0) == b.row(0)


def test_blow_up_before_the_fall_is_diverged():
    tr = _realistic_fall(3.0)
    tr.base_pos[0, 100:] = np.nan
    s = score(tr, FitnessConfig(), (0, 3))
    assert s.diverged[0] and not s.fell[0] and s.fitness[0] == WORST_FITNESS


def test_upright_term_counts_the_sagging_samples():
    com_z = np.where((t >= 2.0) & (t < 4.0), 0.5, 0.6)  # below 0.9 x 0.6 for 2 s, above the fall height
    s = score(traj(0.2 * t, com_z=com_z, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert not s.fell[0] and s.low_fraction[0] == pytest.approx(200 / 800)
    assert s.fitness[0] == pytest.approx(1.6 * (1 - 200 / 800) + BONUS)


def test_progress_total_credits_the_whole_distance():
    x = np.where(t < 6.5, 0.0, (t - 6.5) * 1.0)  # a late lunge: 1.5 m
    s = score(traj(x, hips=ALTERNATE), FitnessConfig(progress="total"), (0, 3))
    assert s.fitness[0] == pytest.approx(1.5 + BONUS)


@pytest.mark.parametrize("field,value,walks", [
    ("distance", 1.0, True), ("distance", 0.999, False),
    ("half", 0.3, True), ("half", 0.299, False),
    ("height", 0.1, True), ("height", 0.101, False),
    ("changes", 4, True), ("changes", 3, False),
])
def test_walker_rule_boundaries(field, value, walks):
    """Each of the rule's thresholds, met exactly and just missed, the others comfortably met."""
    total, first_half = 1.4, 0.7
    if field == "distance":
        total, first_half = value, value / 2
    if field == "half":
        first_half = value
    x = np.where(t <= 4.0, first_half * t / 4.0, first_half + (total - first_half) * (t - 4.0) / 4.0)
    z = np.full(T + 1, 0.9)
    if field == "height":
        z[-1] = 0.9 - value
    n = value if field == "changes" else 8  # sign changes of left - right hip, 0.1 rad beyond the dead band
    hips = np.where(np.arange(T + 1) // (T // (n + 1) + 1) % 2 == 0, 0.1, -0.1)
    s = score(traj(x, z=z, hips=hips), FitnessConfig(), (0, 3))
    assert s.hip_sign_changes[0] == n
    assert bool(s.walker[0]) is walks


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
    # Posture: the mean over the samples of clip(2 - |z - z0| / 0.1, 0, 1): 0.5 on the 101 crouched ones.
    assert s.fitness[0] == pytest.approx(1.6 * (1 - 0.5 * 101 / 801) + BONUS)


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
