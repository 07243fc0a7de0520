"""Gait classes from constructed foot-contact sequences, the measures against hand-computed
values, and walker rule version 3's thresholds met exactly and missed by a hair."""

import dataclasses

import numpy as np
import pytest

from harness.core.gaits import GaitMeasures, GaitRule, classify, measure, symmetry_index
from harness.core.walker import TERMS_V3, FootStats, WalkerRule, failures, foot_stats

DT = 0.01
RULE = WalkerRule()
DOWN, UP = 0.0, 0.02  # a foot's ground point in stance and in swing (contact 5 mm, clearance 10 mm)


def _feet(left, right, periods: int = 8, period: int = 100, stride: float = 0.2):
    """(1, S, 2, 3) ground points of two feet whose stance, within each period of ``period``
    samples, is the set of sample offsets ``left`` and ``right``; each foot moves ``stride`` m
    forward at each of its touchdowns (the right foot starting half a stride back)."""
    S = periods * period + 1
    pts = np.zeros((1, S, 2, 3))
    k = np.arange(S)
    for f, stance in enumerate((left, right)):
        down = np.isin(k % period, list(stance))
        pts[0, :, f, 2] = np.where(down, DOWN, UP)
        landed = np.concatenate([[0], np.cumsum(down[1:] & ~down[:-1])])
        pts[0, :, f, 0] = stride * landed - (0.5 * stride if f else 0.0)
    return pts


def _classify(points, distance=0.8):
    B, S = points.shape[:2]
    scored = np.ones((B, S), bool)
    dist = np.full(B, distance)
    m = measure(points, scored, DT, RULE.contact_height, RULE.step_clearance, dist, np.zeros((B, S)), 0.85)
    fs = foot_stats(points, scored, DT, RULE)
    cls = classify(
        m,
        fell=np.zeros(B, bool),
        diverged=np.zeros(B, bool),
        distance=dist,
        steps=fs.steps,
        min_steps=RULE.min_steps,
        min_distance=RULE.min_half_distance,
    )
    return cls[0], m


WALK = (range(0, 60), range(50, 110))  # 60 % stance each, half a period apart: 2 x 10 % double support
RUN = (range(0, 30), range(50, 80))
SKIP = (range(0, 75), range(70, 95))  # one foot leading: double support and flight in one stride
HOP = (range(0, 40), range(0, 40))
LIMP = (range(0, 90), range(80, 100))


@pytest.mark.parametrize(
    "pattern,expected",
    [(WALK, "walk"), (RUN, "run"), (SKIP, "skip"), (HOP, "hop"), (LIMP, "limp")],
)
def test_constructed_contact_sequences_are_named_as_the_literature_names_them(pattern, expected):
    left, right = pattern
    right = [r % 100 for r in right]
    assert _classify(_feet(left, right))[0] == expected


def test_no_steps_is_a_stand_or_a_shuffle_by_how_far_it_goes():
    planted = _feet(range(100), range(100))
    assert _classify(planted, distance=0.0)[0] == "stand"
    assert _classify(planted, distance=1.0)[0] == "shuffle"


def test_a_walks_measures_are_the_hand_computed_ones():
    left, right = WALK
    cls, m = _classify(_feet(left, [r % 100 for r in right]))
    S = 801
    assert cls == "walk"
    # Each foot down at 60 offsets of each 100 (8 periods), both at offset 0 (sample 800 too).
    np.testing.assert_allclose(m.duty[0], [481 / S, 481 / S])
    assert m.flight[0] == 0.0
    assert m.double_support[0] == pytest.approx(161 / S)  # offsets 0-9 and 50-59, and sample 800
    # Touchdowns: left at 100, 200, ..., 800 (lifted at offset 60), right at 50, 150, ..., 750 (lifted at 10).
    np.testing.assert_array_equal(m.touchdowns[0], [8, 8])
    np.testing.assert_allclose(m.step_time[0], [0.5, 0.5])
    assert m.step_time_si[0] == 0.0 and m.phase[0] == pytest.approx(0.5)
    # At each touchdown the landing foot is half a stride (0.1 m) ahead of the other.
    np.testing.assert_allclose(m.step_length[0], [0.1, 0.1], atol=1e-12)
    assert m.step_length_si[0] == pytest.approx(0.0, abs=1e-9)
    speed = 0.8 / 8.0
    assert m.speed[0] == pytest.approx(speed) and m.froude[0] == pytest.approx(speed**2 / (9.81 * 0.85))


def test_the_symmetry_index_is_herzogs():
    np.testing.assert_allclose(symmetry_index(np.array([0.4, 1.0]), np.array([0.6, 1.0])), [0.4, 0.0])
    assert np.isnan(symmetry_index(np.array([np.nan]), np.array([1.0]))[0])
    assert symmetry_index(np.array([-0.3]), np.array([0.6]))[0] == pytest.approx(0.9 / 0.15)  # a foot behind


def _measures(**kw):
    base = dict(
        duty=np.array([[0.6, 0.6]]),
        flight=np.array([0.0]),
        double_support=np.array([0.2]),
        touchdowns=np.array([[8, 8]]),
        step_time=np.array([[0.5, 0.5]]),
        step_length=np.array([[0.3, 0.3]]),
        step_time_si=np.array([0.0]),
        step_length_si=np.array([0.0]),
        phase=np.array([0.5]),
        mean_pitch=np.array([0.1]),
        max_pitch=np.array([0.2]),
        speed=np.array([0.5]),
        froude=np.array([0.03]),
    )
    base.update({k: np.array([v]) if np.ndim(v) == 0 else np.array([v]) for k, v in kw.items()})
    return GaitMeasures(**base)


def _class_of(m):
    return classify(
        m,
        fell=np.array([False]),
        diverged=np.array([False]),
        distance=np.array([1.0]),
        steps=np.array([[5, 5]]),
        min_steps=3,
        min_distance=0.3,
    )[0]


def test_the_class_thresholds_are_met_exactly_and_missed_by_a_hair():
    rule, hair = GaitRule(), 1e-12
    assert _class_of(_measures(flight=rule.max_flight)) == "walk"
    assert _class_of(_measures(flight=rule.max_flight + hair)) == "skip"  # flight with double support
    assert _class_of(_measures(duty=[rule.min_duty, 0.7])) == "walk"
    assert _class_of(_measures(duty=[rule.min_duty - hair, 0.7])) == "limp"
    assert _class_of(_measures(phase=rule.hop_phase)) == "hop"
    assert _class_of(_measures(phase=rule.hop_phase + hair)) == "walk"
    assert _class_of(_measures(phase=1 - rule.hop_phase)) == "hop"


def _v3_failures(m, cls="walk"):
    fs = FootStats(np.zeros((1, 2)), np.full((1, 2), 5), m.duty, m.flight)
    failed = failures(
        WalkerRule(),
        version=3,
        diverged=np.array([False]),
        fell=np.array([False]),
        height_error=np.array([0.0]),
        distance=np.array([2.0]),
        halves=np.array([[1.0, 1.0]]),
        hip_changes=np.array([8]),
        feet=fs,
        hip_range=np.array([[0.5, 0.5]]),
        gait_class=[cls],
        gait=m,
        gait_rule=GaitRule(),
    )
    return [t for t, f in zip(TERMS_V3, failed[0]) if f]


def test_walker_rule_3s_terms_are_met_exactly_and_missed_by_a_hair():
    rule, hair = GaitRule(), 1e-12
    assert _v3_failures(_measures()) == []
    assert _v3_failures(_measures(), cls="skip") == ["class"]
    for field, term, limit in (
        ("step_time_si", "step_symmetry", rule.max_step_time_si),
        ("mean_pitch", "trunk", rule.max_mean_pitch),
        ("froude", "froude", rule.max_froude),
    ):
        assert _v3_failures(_measures(**{field: limit})) == [], field
        assert _v3_failures(_measures(**{field: limit + hair})) == [term], field
        assert _v3_failures(_measures(**{field: np.nan})) == [term], field  # undefined fails


def test_version_2_is_the_default_and_3_is_selectable():
    from harness.core.config import ConfigError, EvalConfig

    assert EvalConfig().walker_rule == 2 == WalkerRule().version
    assert EvalConfig(walker_rule=3).walker_rule == 3
    with pytest.raises(ConfigError, match="version 2 or 3"):
        EvalConfig(walker_rule=4)
    assert dataclasses.replace(WalkerRule(), version=3).version == 3


def test_fitness_version_4s_walk_factor_is_one_where_rule_3_is_met_and_none_at_twice_its_bounds():
    from harness.core.fitness import walk_factor

    rule, hair = GaitRule(), 1e-9
    assert walk_factor(_measures())[0] == 1.0
    for field, limit in (
        ("flight", rule.max_flight),
        ("step_time_si", rule.max_step_time_si),
        ("mean_pitch", rule.max_mean_pitch),
    ):
        assert walk_factor(_measures(**{field: limit}))[0] == 1.0, field
        assert walk_factor(_measures(**{field: limit * (1 + hair)}))[0] < 1.0, field
        assert walk_factor(_measures(**{field: 1.5 * limit}))[0] == pytest.approx(0.5), field
        assert walk_factor(_measures(**{field: 2.0 * limit}))[0] == 0.0, field
    assert walk_factor(_measures(duty=[rule.min_duty, 0.9]))[0] == 1.0
    assert walk_factor(_measures(duty=[rule.min_duty * (1 - hair), 0.9]))[0] < 1.0
    assert walk_factor(_measures(duty=[0.5 * rule.min_duty, 0.9]))[0] == pytest.approx(0.5)
    assert walk_factor(_measures(duty=[0.0, 0.9]))[0] == 0.0  # a foot never down
    assert walk_factor(_measures(step_time_si=np.nan))[0] == 1.0  # no steps: the stepping factors' to price
    # The main job's champion (flight 0.12-0.15, right duty 0.22-0.28, mean pitch 0.56-0.63) earns nothing.
    assert walk_factor(_measures(flight=0.12, duty=[0.8, 0.25], step_time_si=0.5, mean_pitch=0.6))[0] == 0.0


def test_fitness_versions_3_and_4_are_computed_and_3_is_the_default():
    from harness.core.config import ConfigError, EvalConfig

    assert EvalConfig().fitness_version == 3
    assert EvalConfig(fitness_version=4).fitness_version == 4
    with pytest.raises(ConfigError, match="version 3 or 4"):
        EvalConfig(fitness_version=5)
