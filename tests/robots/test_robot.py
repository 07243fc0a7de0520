"""The biped generator: committed URDFs, masses, the paper's joint ranges."""

import math
import xml.etree.ElementTree as ET

import pytest

from robots.biped import WORLDS, BipedSpec, actuated_joint_names, build_urdf, total_mass, urdf_path


@pytest.mark.parametrize("world", WORLDS)
def test_committed_urdf_is_generator_output(world):
    assert urdf_path(world).read_text() == build_urdf(world), "run: python -m robots.biped"


@pytest.mark.parametrize("world", WORLDS)
def test_masses_are_density_times_volume(world):
    spec = BipedSpec()
    root = ET.fromstring(build_urdf(world))
    masses = {
        l.get("name"): float(l.find("inertial/mass").get("value"))
        for l in root.findall("link")
        if l.find("inertial") is not None
    }
    for link in masses:
        box = root.find(f"link[@name='{link}']/collision/geometry/box")
        if box is None:
            assert masses[link] == spec.carriage_mass
            continue
        sx, sy, sz = (float(v) for v in box.get("size").split())
        assert masses[link] == pytest.approx(spec.density * sx * sy * sz, rel=1e-12)
    assert sum(masses.values()) == pytest.approx(total_mass(spec, world), rel=1e-12)


def test_paper_joint_ranges_and_order():
    root = ET.fromstring(build_urdf("3d"))
    revolute = [j for j in root.findall("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in revolute] == actuated_joint_names()
    expected = {"hip": (-math.pi / 6, 0.75 * math.pi), "knee": (-0.75 * math.pi, 0.0), "ankle": (-0.25 * math.pi, 0.0)}
    for j in revolute:
        lim = j.find("limit")
        lo, hi = expected[j.get("name").split("_")[1]]
        assert float(lim.get("lower")) == pytest.approx(lo, abs=1e-11)
        assert float(lim.get("upper")) == pytest.approx(hi, abs=1e-11)
        assert j.find("axis").get("xyz") == "0.0 -1.0 0.0"


def test_unknown_world():
    with pytest.raises(ValueError, match="unknown world 'moon'"):
        build_urdf("moon")
