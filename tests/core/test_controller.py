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
