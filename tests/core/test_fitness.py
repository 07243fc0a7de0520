"""Fitness terms, the fall rule and the walker classifier on constructed trajectories.

These are kinematic test vectors (no physics is claimed): each describes a motion
whose verdict follows from the rule's definition.
"""

import numpy as np
import pytest

from backends.base import Trajectory
from harness.core.config import FitnessConfig
from harness.core.fitness import WORST_FITNESS, sign_changes, tilt
from harness.core.fitness import score as score_feet
from harness.core.walker import TERMS, WalkerRule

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


def feet(steps=8, slip=0.0, lift=0.03, duration=8.0):
    """(1, T+1, 2, 3) ground points of two feet stepping in anti-phase: ``steps`` swings each
    (a swing lifts the point to ``lift``), every stance sliding forward at ``slip`` m/s."""
    phase = np.clip(t / duration, 0, 1) * steps
    swing = np.stack([(phase % 1 > 0.5) & (phase < steps), ((phase + 0.5) % 1 > 0.5) & (phase > 0.5)], axis=1)
    return points(np.where(swing, lift, 0.0), np.where(swing, 0.0, slip * t[:, None]))


def points(z, x=None):
    """(T+1, F) heights (and forward positions, default 0) -> (1, T+1, F, 3) ground points."""
    x = np.zeros_like(z) if x is None else x
    return np.stack([x, np.zeros_like(z), z], axis=2)[None]


def score(tr, cfg, hips, ground=None, rule=WalkerRule()):
    """The fitness with two feet that step and stay planted unless told otherwise."""
    return score_feet(tr, cfg, hips, feet() if ground is None else ground, rule)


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
    """Hips swinging together (no alternation) keep a fifth; hips held still keep nothing."""
    tr = traj(0.2 * t)
    tr.joint_pos[0, :, 0] = tr.joint_pos[0, :, 3] = ALTERNATE
    s = score(tr, FitnessConfig(), (0, 3))
    assert not s.walker[0] and s.hip_sign_changes[0] == 0
    assert s.fitness[0] == pytest.approx(1.6 / 5 + BONUS)
    still = score(traj(0.2 * t, hips=np.zeros(T + 1)), FitnessConfig(), (0, 3))
    assert still.fitness[0] == pytest.approx(BONUS)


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
    """3 m at 0.5 m/s, then a fall at 6.2 s used to score the alive bonus alone
    (0.156), less than standing still for 8 s (0.2). Every term is now read up to the fall."""
    cfg = FitnessConfig()
    s = score(_realistic_fall(6.2, by=by), cfg, (0, 3))
    assert s.fell[0] and not s.walker[0]
    # The first sample that is down: centre of mass below 0.7 x 0.6 m, or tilt above 1 rad.
    k = np.arange(T + 1)
    frac = np.clip((t - 6.2) / 0.4, 0, 1)
    down = (0.6 - frac * (0.55 if by == "height" else 0.05) < 0.42) | (
        frac * (np.pi / 2 if by == "height" else 1.3) > 1.0
    )
    end = k[down][0]
    assert s.fall_time[0] == pytest.approx(end * DT)
    assert s.distance[0] == pytest.approx(0.5 * 6.2)
    alive = end / T
    low = (0.6 - frac * (0.55 if by == "height" else 0.05) < 0.54)[1:end].mean()  # com below 0.9 x standing
    z = 0.9 - frac * (0.8 if by == "height" else 0.1)
    posture = np.clip(2 - np.abs(z[:end] - 0.9) / 0.1, 0, 1).mean()
    changes = int(s.hip_sign_changes[0])
    assert changes == 12  # 1 Hz hips: sign changes at 0.5, 1.0, ..., 6.0 s before the fall at ~6.3-6.6 s
    x = 0.5 * np.minimum(t, 6.2)
    progress = 2 * min(x[end // 2] - x[0], x[end] - x[end // 2])  # the halves of the time up to the fall
    expected = progress * (0.5 * alive) * (1 - low) * 1.0 * posture + BONUS * alive
    assert s.fitness[0] == pytest.approx(expected, rel=1e-12)
    assert s.fitness[0] > 1.0 > score(traj(np.zeros(T + 1)), cfg, (0, 3)).fitness[0] == pytest.approx(BONUS)


def test_what_happens_after_the_fall_does_not_count():
    fallen = _realistic_fall(3.0)
    after = _realistic_fall(3.0)
    k = int(np.argmax(after.com[0, :, 2] < 0.42))
    after.base_pos[0, k + 1 :, 0] += np.linspace(0, 50, T - k)  # slides 50 m on its back ...
    after.joint_pos[0, k + 1 :, 0] = np.sign(np.sin(t[k + 1 :] * 40))  # ... kicking its hips ...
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


@pytest.mark.parametrize(
    "field,value,walks",
    [
        ("distance", 1.0, True),
        ("distance", 0.999, False),
        ("half", 0.3, True),
        ("half", 0.299, False),
        ("height", 0.1, True),
        ("height", 0.101, False),
        ("changes", 4, True),
        ("changes", 3, False),
    ],
)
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
    hips = np.where(np.arange(T + 1) // (T // (n + 1) + 1) % 2 == 0, 0.15, -0.15)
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


def test_feet_helper_steps_and_stays_planted():
    s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3))
    assert s.steps[0].tolist() == [8, 7] and np.allclose(s.stance_slip[0], 0.0)  # the right foot starts later
    assert s.walker[0] and s.row(0)["walker_failures"] == [] and s.row(0)["walker_rule"] == 2


@pytest.mark.parametrize("slip,walks", [(0.099, True), (0.101, False)])
def test_planted_feet_boundary(slip, walks):
    s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3), feet(slip=slip))
    assert s.stance_slip[0] == pytest.approx([slip, slip])
    assert bool(s.walker[0]) is walks
    assert s.row(0)["walker_failures"] == ([] if walks else ["slip"])


def test_slip_costs_fitness_linearly_beyond_the_limit():
    """Factor clip(2 - slip / 0.1, 0, 1): full at 0.1 m/s, half at 0.15, none from 0.2."""
    base = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3)).fitness[0] - BONUS
    for slip, factor in ((0.1, 1.0), (0.15, 0.5), (0.25, 0.0)):
        s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3), feet(slip=slip))
        assert s.fitness[0] - BONUS == pytest.approx(base * factor)


@pytest.mark.parametrize("steps,walks", [(4, True), (3, False)])
def test_each_foot_must_step_three_times(steps, walks):
    """feet(steps=n): n swings of the left foot, n - 1 of the right (it starts half a step later)."""
    s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3), feet(steps=steps))
    assert s.steps[0].tolist() == [steps, steps - 1]
    assert bool(s.walker[0]) is walks


def test_a_buzzing_foot_takes_no_steps():
    """Lifting to 8 mm (below the 1 cm clearance) a hundred times is not stepping."""
    s = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3), feet(steps=100, lift=0.008))
    assert s.steps[0].tolist() == [0, 0] and s.row(0)["walker_failures"] == ["steps"]


@pytest.mark.parametrize("amplitude,walks", [(0.126, True), (0.124, False)])
def test_prop_leg_boundary(amplitude, walks):
    """One hip swings +-amplitude (range 2 amplitude against 0.25 rad), the other +-0.3."""
    tr = traj(0.2 * t, hips=ALTERNATE)
    tr.joint_pos[0, :, 3] = amplitude * np.sin(2 * np.pi * t + 0.1)
    s = score(tr, FitnessConfig(), (0, 3))
    assert s.hip_range[0, 1] == pytest.approx(2 * amplitude, abs=2e-4)
    assert bool(s.walker[0]) is walks
    assert s.row(0)["walker_failures"] == ([] if walks else ["hip_range"])


def test_failures_name_every_term_a_fall_breaks():
    pitch = np.where(t < 1.0, 0.0, 1.2)
    s = score(traj(0.2 * t, hips=ALTERNATE, pitch=pitch), FitnessConfig(), (0, 3))
    failed = s.row(0)["walker_failures"]
    assert failed[0] == "fell" and set(failed) <= set(TERMS) and "distance" in failed and "steps" in failed


def test_foot_factors_can_be_disabled():
    cfg = FitnessConfig(slip_limit=0, step_target=0, hip_range_target=0)
    a = score(traj(0.2 * t, hips=ALTERNATE), cfg, (0, 3), feet(slip=0.5, steps=1))
    b = score(traj(0.2 * t, hips=ALTERNATE), cfg, (0, 3))
    assert a.fitness[0] == b.fitness[0] and not a.walker[0] and b.walker[0]


def test_a_lunge_into_a_fall_earns_nothing_more_than_the_steady_part():
    """0.1 m/s for 7.8 s, then ~0.9 m lunged into a fall: credited as twice the first half's
    0.4 m (the smaller half of the time up to the fall), not the 1.7 m total (version 2's
    exploit): a lunge is worth no more than keeping the first half's pace."""
    x = np.where(t < 7.8, 0.1 * t, 0.78 + 6.0 * (t - 7.8))
    pitch = np.where(t < 7.95, 0.0, 1.2)
    s = score(traj(x, hips=ALTERNATE, pitch=pitch), FitnessConfig(), (0, 3))
    end = int(np.argmax(pitch > 1.0))
    assert s.fell[0] and s.distance[0] > 1.5
    first_half = 0.1 * (end // 2) * DT
    assert s.fitness[0] == pytest.approx(2 * first_half * 0.5 * end / T + BONUS * end / T, rel=1e-9)


def test_alternation_power_sharpens_the_stepping_factor():
    """A scoot with hips in phase keeps (1/5)^p of its credit; a walker keeps all of it."""
    tr = traj(0.2 * t)
    tr.joint_pos[0, :, 0] = tr.joint_pos[0, :, 3] = ALTERNATE
    for p in (1.0, 2.0):
        s = score(tr, FitnessConfig(alternation_power=p), (0, 3))
        assert s.fitness[0] == pytest.approx(1.6 * 0.2**p + BONUS)
    walk = score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(alternation_power=3.0), (0, 3))
    assert walk.fitness[0] == pytest.approx(score(traj(0.2 * t, hips=ALTERNATE), FitnessConfig(), (0, 3)).fitness[0])
    with pytest.raises(Exception, match="alternation_power"):
        FitnessConfig(alternation_power=0.5)


@pytest.mark.parametrize("lag, share", [(0.0, 0.0), (np.pi / 2, 0.5), (2 * np.pi / 3, 0.75), (np.pi, 1.0)])
def test_antiphase_share_of_two_equal_hips_is_one_minus_their_correlation_over_two(lag, share):
    """Hips 0.3 sin(wt) and 0.3 sin(wt - lag) over whole periods: correlation cos(lag), share
    (1 - cos lag) / 2: 0 for a bound (in phase), 1 for a walk (mirrored)."""
    tr = traj(0.2 * t)
    tr.joint_pos[0, :, 0] = 0.3 * np.sin(2 * np.pi * t)
    tr.joint_pos[0, :, 3] = 0.3 * np.sin(2 * np.pi * t - lag)
    assert score(tr, FitnessConfig(), (0, 3)).antiphase[0] == pytest.approx(share, abs=2e-3)


def test_antiphase_counts_an_offset_against_it_as_the_rule_does():
    """Mirrored hips swinging 0.3 rad about +-m: d = 2m + 0.6 sin(wt), share 0.18 / (0.18 + 4m^2);
    the hips cross (alternation) only while the swing outweighs the offset (m < 0.3)."""
    for m, crosses in [(0.0, True), (0.1, True), (0.4, False)]:
        tr = traj(0.2 * t)
        tr.joint_pos[0, :, 0] = m + ALTERNATE
        tr.joint_pos[0, :, 3] = -m - ALTERNATE
        s = score(tr, FitnessConfig(), (0, 3))
        assert s.antiphase[0] == pytest.approx(0.18 / (0.18 + 4 * m**2), rel=1e-3)
        assert (s.hip_sign_changes[0] >= 4) == crosses


def test_antiphase_of_one_still_hip_is_a_half_and_the_factor_scales_in_phase_credit():
    tr = traj(0.2 * t)
    tr.joint_pos[0, :, 0] = ALTERNATE  # the right hip still: independent, neither bound nor walk
    assert score(tr, FitnessConfig(), (0, 3)).antiphase[0] == pytest.approx(0.5)
    bound = traj(0.2 * t)
    bound.joint_pos[0, :, 0] = bound.joint_pos[0, :, 3] = ALTERNATE + 0.01 * np.sin(7 * t)
    off, on = (score(bound, FitnessConfig(antiphase_target=a), (0, 3)) for a in (0.0, 0.5))
    assert on.antiphase[0] < 0.01
    assert on.fitness[0] - BONUS == pytest.approx((off.fitness[0] - BONUS) * on.antiphase[0] / 0.5)
    walk = traj(0.2 * t, hips=ALTERNATE)  # mirrored hips: the factor is 1, the score unchanged
    assert score(walk, FitnessConfig(antiphase_target=0.5), (0, 3)).fitness[0] == pytest.approx(1.6 + BONUS)
    with pytest.raises(Exception, match="antiphase_target"):
        FitnessConfig(antiphase_target=1.5)


def _leaning_feet(left_stance: float, right_stance: float, steps: int = 8):
    """Two feet stepping ``steps`` times each, in stance for the given fractions of each cycle."""
    cycle = t / 8.0 * steps % 1
    swing = np.stack([cycle >= left_stance, (cycle + 0.5) % 1 >= right_stance], axis=1)
    return points(np.where(swing, 0.03, 0.0))


def test_duty_balance_is_the_smaller_duty_over_the_larger_and_scales_a_one_footed_gait():
    walk = traj(0.2 * t, hips=ALTERNATE)
    lean = _leaning_feet(0.75, 0.25)
    off, on = (score(walk, FitnessConfig(duty_balance_target=b), (0, 3), lean) for b in (0.0, 0.6))
    assert off.duty[0] == pytest.approx([0.75, 0.25], abs=0.01)
    balance = off.row(0)["duty_balance"]
    assert balance == pytest.approx(1 / 3, abs=0.02)
    assert off.walker[0] and on.walker[0]  # not a rule term: the verdict is unchanged
    assert on.fitness[0] - BONUS == pytest.approx((off.fitness[0] - BONUS) * balance / 0.6)
    even = score(walk, FitnessConfig(duty_balance_target=0.6), (0, 3), _leaning_feet(0.6, 0.6))
    assert even.row(0)["duty_balance"] == pytest.approx(1.0, abs=0.01)
    assert even.fitness[0] == pytest.approx(1.6 + BONUS)  # balanced feet: full credit
    with pytest.raises(Exception, match="duty_balance_target"):
        FitnessConfig(duty_balance_target=-0.1)


def test_crossing_share_is_the_time_on_the_rarer_side_and_zero_for_one_leg_always_ahead():
    """Mirrored hips swinging 0.3 rad about +-m: d = 2m + 0.6 sin(wt), above the dead band e
    (the rule's) for 1/2 - asin((e - 2m) / 0.6) / pi of the time, below it for
    1/2 - asin((e + 2m) / 0.6) / pi; the share is twice the smaller. A hobble (m = 0.4: d never
    below zero, no crossing) gets 0 and the factor takes all its credit; a walk keeps it."""
    e = WalkerRule().hip_deadband
    grid = 2 * 16 / (T + 1)  # sampling: at most a sample at each of the 16 band edges on one side
    for m in (0.0, 0.05, 0.1, 0.4):
        tr = traj(0.2 * t)
        tr.joint_pos[0, :, 0] = m + ALTERNATE
        tr.joint_pos[0, :, 3] = -m - ALTERNATE
        off, on = (score(tr, FitnessConfig(crossing_target=x), (0, 3)) for x in (0.0, 0.5))
        side = [0.5 - np.arcsin(np.clip(a / 0.6, -1, 1)) / np.pi for a in (e - 2 * m, e + 2 * m)]
        share = 2 * min(side)
        assert off.crossing[0] == pytest.approx(share, abs=grid)
        assert off.row(0)["crossing"] == off.crossing[0]
        assert (off.hip_sign_changes[0] >= 4) == (share > 0)  # the share is never earned without crossing
        factor = min(1.0, off.crossing[0] / 0.5)
        assert on.fitness[0] - BONUS == pytest.approx((off.fitness[0] - BONUS) * factor)
        assert on.walker[0] == off.walker[0]  # not a rule term: the verdict is unchanged
    assert off.crossing[0] == 0 and on.fitness[0] == pytest.approx(BONUS)
    with pytest.raises(Exception, match="crossing_target"):
        FitnessConfig(crossing_target=1.5)


HOP_UP = (t * 2 % 1) >= 0.5  # both feet lift together, 16 hops: airborne half the time
HOP = points(np.where(HOP_UP, 0.03, 0.0)[:, None].repeat(2, axis=1))


def test_flight_is_the_share_with_no_foot_down_zero_for_a_walk_and_a_half_for_a_hop():
    walk = traj(0.2 * t, hips=ALTERNATE)
    assert score(walk, FitnessConfig(), (0, 3)).flight[0] == 0  # feet(): one foot always down
    s = score(walk, FitnessConfig(), (0, 3), HOP)
    assert s.row(0)["flight"] == pytest.approx(HOP_UP.mean()) and HOP_UP.mean() == pytest.approx(0.5, abs=0.01)


def test_flight_limit_charges_a_hop_by_the_slip_factor_law_and_leaves_a_walk_alone():
    """clip(2 - flight / limit, 0, 1): the hop above (flight 1/2) keeps 2 - 0.5 / 0.4 = 3/4 of its
    credit at limit 0.4 and none at 0.05 (beyond twice the limit); the walk (flight 0) all of it."""
    walk = traj(0.2 * t, hips=ALTERNATE)
    off = score(walk, FitnessConfig(), (0, 3), HOP)
    assert off.fitness[0] > BONUS + 1.0  # the hop earns its distance without the factor
    for limit in (0.4, 0.05):
        on = score(walk, FitnessConfig(flight_limit=limit), (0, 3), HOP)
        factor = float(np.clip(2 - off.flight[0] / limit, 0, 1))
        assert on.fitness[0] - BONUS == pytest.approx((off.fitness[0] - BONUS) * factor)
        assert on.walker[0] == off.walker[0]  # not a rule term: the verdict is unchanged
    assert on.fitness[0] == pytest.approx(BONUS)
    assert score(walk, FitnessConfig(flight_limit=0.05), (0, 3)).fitness[0] == pytest.approx(1.6 + BONUS)
    with pytest.raises(Exception, match="flight_limit"):
        FitnessConfig(flight_limit=1.5)


def test_fitness_version_4_is_version_3s_progress_times_the_walk_factor():
    tr = traj(0.2 * t, hips=ALTERNATE, pitch=np.full(T + 1, 0.75))  # bent over: the upright term is 0.5
    v3 = score_feet(tr, FitnessConfig(), (0, 3), feet(), WalkerRule())
    v4 = score_feet(tr, FitnessConfig(), (0, 3), feet(), WalkerRule(), version=4)
    assert v3.walk_factor[0] == v4.walk_factor[0] and 0.0 < v4.walk_factor[0] <= 0.5
    assert v4.fitness[0] - BONUS == pytest.approx((v3.fitness[0] - BONUS) * v3.walk_factor[0])
    assert v4.walker[0] == v3.walker[0] and v4.row(0)["walk_factor"] == v4.walk_factor[0]
