"""A robot variant is the model the one reader read, scaled, written by the one writer."""

import numpy as np
import pytest

from robots.canonical import urdf_text
from robots.model import read
from robots.variants import scaled, with_masses

BIPEDS = ["robots/biped_planar.urdf", "robots/biped_3d.urdf"]


@pytest.mark.parametrize("path", BIPEDS)
def test_a_variant_reads_back_as_the_scaled_model(path, tmp_path):
    robot = read(path)
    rng = np.random.default_rng(3)
    scales = {name: float(rng.uniform(0.9, 1.1)) for name in robot.subtree}
    back = read(with_masses(path, scales, tmp_path, effort_scale=0.75))
    for name, link in robot.links.items():
        factor = scales.get(name, 1.0) if link.mass > 0 else 1.0
        assert back.links[name].mass == link.mass * factor
        np.testing.assert_array_equal(back.links[name].inertia, link.inertia * factor)
        np.testing.assert_array_equal(back.links[name].com, link.com)
    assert [lim[2] for lim in back.limits] == [lim[2] * 0.75 for lim in robot.limits]
    assert [lim[:2] for lim in back.limits] == [lim[:2] for lim in robot.limits]
    assert back.actuated == robot.actuated and back.subtree == robot.subtree


@pytest.mark.parametrize("path", BIPEDS)
def test_the_unit_variant_is_the_robot_every_engine_loads(path, tmp_path):
    """Written by the one writer, a variant at factor 1 is the original's engine URDF to the byte."""
    robot = read(path)
    assert urdf_text(read(with_masses(path, {n: 1.0 for n in robot.subtree}, tmp_path))) == urdf_text(robot)


def test_one_file_per_variant_and_an_unknown_body_is_named(tmp_path):
    a = with_masses(BIPEDS[0], {"pelvis": 1.25}, tmp_path)
    assert with_masses(BIPEDS[0], {"pelvis": 1.25}, tmp_path) == a
    assert with_masses(BIPEDS[0], {"pelvis": 1.5}, tmp_path) != a
    with pytest.raises(ValueError, match="no body named pelvsi"):
        scaled(read(BIPEDS[0]), {"pelvsi": 1.1})
