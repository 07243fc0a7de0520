"""The motor map: outputs to commands, and its inverted joints."""

import dataclasses

import numpy as np
import pytest

from harness.core.config import ConfigError, ControllerConfig
from harness.core.controller import MotorMap

LIMITS = [(-0.5, 2.3, 80.0, 10.0), (-2.3, 0.0, 80.0, 10.0)]
NAMES = ("left_hip", "right_hip")


@pytest.mark.parametrize("model", ["spring", "velocity"])
def test_an_inverted_joint_takes_one_minus_the_output(model):
    plain = MotorMap.build(model, LIMITS, ControllerConfig(), NAMES)
    inv = MotorMap.build(model, LIMITS, ControllerConfig(invert_outputs=("right_hip",)), NAMES)
    o = np.random.default_rng(0).uniform(0, 1, (5, 2))
    np.testing.assert_allclose(inv(o)[:, 0], plain(o)[:, 0], rtol=0, atol=0)
    np.testing.assert_allclose(inv(o)[:, 1], plain(1.0 - o)[:, 1], rtol=0, atol=1e-15)
    if model == "spring":  # the same band, walked the other way
        band = ControllerConfig().spring_band  # joint 1's range [-2.3, 0]: its band [-band, 0]
        assert plain(np.array([0.0, 0.0]))[1] == inv(np.array([1.0, 1.0]))[1] == -band
        assert plain(np.array([1.0, 1.0]))[1] == inv(np.array([0.0, 0.0]))[1] == 0.0


def test_inverting_an_unknown_joint_is_refused():
    with pytest.raises(ConfigError, match="right_knee"):
        MotorMap.build("spring", LIMITS, dataclasses.replace(ControllerConfig(), invert_outputs=("right_knee",)), NAMES)
    with pytest.raises(ConfigError, match="joint names"):
        ControllerConfig(invert_outputs=(1,))


@pytest.mark.parametrize("model", ["spring", "velocity"])
def test_a_soft_start_rises_linearly_from_the_standing_command(model):
    cfg = ControllerConfig(soft_start=0.5)
    plain = MotorMap.build(model, LIMITS, ControllerConfig(), NAMES)
    soft = MotorMap.build(model, LIMITS, cfg, NAMES, dt=0.01)
    assert soft.ramp == 50
    o = np.random.default_rng(1).uniform(0, 1, (3, 80, 2))  # (B, T, J)
    cmd = soft.at(o, np.arange(80))
    np.testing.assert_array_equal(cmd[:, 0], np.broadcast_to(soft.rest, (3, 2)))  # standing, whatever the output
    assert list(soft.rest) == [0.0, 0.0]  # the spring's target angle 0, the velocity's 0
    np.testing.assert_allclose(cmd[:, 25], 0.5 * plain(o[:, 25]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(cmd[:, 50:], plain(o[:, 50:]))
    np.testing.assert_array_equal(soft.at(o[:, 25], 25), cmd[:, 25])  # one step at a time, as the closed loop
    np.testing.assert_array_equal(plain.at(o, np.arange(80)), plain(o))  # no soft start: the map itself


def test_a_soft_start_needs_the_control_step_and_a_sane_length():
    with pytest.raises(ValueError, match="control step"):
        MotorMap.build("spring", LIMITS, ControllerConfig(soft_start=1.0), NAMES)
    for bad in (-1.0, 61.0, "1", True, float("nan")):
        with pytest.raises(ConfigError, match="controller.soft_start"):
            ControllerConfig(soft_start=bad)
