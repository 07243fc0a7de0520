"""The one URDF reader: what check-urdf accepts loads on all four engines with the model the
reader describes; what it rejects is one line naming the element, on every path."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from backends.common import quat_from_matrices, quat_to_matrix
from harness.studies.conformance import import_parity
from robots.biped import urdf_path
from robots.model import UrdfError, check, read
from robots.rigid import link_transforms, rigid_model

from conftest import ENGINES, require


def _mutant(tmp_path, name, edit):
    root = ET.fromstring(urdf_path("3d").read_text())
    find = lambda tag, n: next(e for e in root.findall(tag) if e.get("name") == n)  # noqa: E731
    edit(root, find)
    path = tmp_path / f"{name}.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


# Valid variations of the biped that exercise the reader's kinematics (rotated frames, file
# order, defaults) against each engine's own URDF importer.
ACCEPTED = {
    "joint_rpy": lambda r, f: f("joint", "left_hip").find("origin").set("rpy", "0 0 0.3"),
    "inertial_rpy": lambda r, f: f("link", "left_thigh").find("inertial/origin").set("rpy", "0.2 0 0"),
    "collision_rpy": lambda r, f: f("link", "left_foot").find("collision/origin").set("rpy", "0 0.1 0"),
    "oblique_axis": lambda r, f: f("joint", "left_knee").find("axis").set("xyz", "0.6 -0.8 0"),
    "no_joint_origin": lambda r, f: f("joint", "left_ankle").remove(f("joint", "left_ankle").find("origin")),
    "links_reversed": lambda r, f: [(r.remove(l), r.insert(0, l)) for l in list(r.findall("link"))],
    "foot_without_collision": lambda r, f: f("link", "left_foot").remove(f("link", "left_foot").find("collision")),
}

# Mutants that an engine refused, or silently read differently, before the reader rejected them.
REJECTED = {
    "pelvis_without_inertial": (
        lambda r, f: f("link", "pelvis").remove(f("link", "pelvis").find("inertial")),
        "link 'pelvis': no <inertial>",
    ),
    "zero_effort": (
        lambda r, f: f("joint", "left_hip").find("limit").set("effort", "0"),
        "joint 'left_hip': limit effort: an actuated joint needs effort > 0",
    ),
    "no_robot_name": (lambda r, f: r.attrib.pop("name"), "<robot> has no name attribute"),
    "frozen_joint": (
        lambda r, f: f("joint", "left_ankle").find("limit").set("lower", "0.0"),
        "joint 'left_ankle': limit: lower = upper = 0",
    ),
    "unnormalised_axis": (
        lambda r, f: f("joint", "left_knee").find("axis").set("xyz", "0 -2 0"),
        "joint 'left_knee': axis xyz: must be a unit vector",
    ),
}


@pytest.mark.parametrize("name", ACCEPTED)
def test_accepted_mutants_load_with_the_same_model_on_every_engine(tmp_path, name):
    path = _mutant(tmp_path, name, ACCEPTED[name])
    assert check(path) == []
    for e in ENGINES:
        require(e)
    for row in import_parity(list(ENGINES), path, "3d"):
        assert row["passed"], row


@pytest.mark.parametrize("name", REJECTED)
def test_rejected_mutants_name_the_element(tmp_path, name):
    edit, message = REJECTED[name]
    path = _mutant(tmp_path, name, edit)
    problems = check(path)
    assert problems and problems[0].startswith(f"{path}: ") and message in problems[0], problems
    with pytest.raises(UrdfError, match=message.replace("(", r"\(")):
        read(path)


def test_not_a_file(tmp_path):
    assert check(tmp_path) == [f"{tmp_path}: is a directory, expected a URDF file"]
    assert check(tmp_path / "nope.urdf") == [f"{tmp_path / 'nope.urdf'}: no such file"]


def test_biped_model_and_standing_lift():
    robot = read(urdf_path("planar"))
    assert robot.root == "world" and robot.base == "pelvis" and robot.fixed_to_world
    assert robot.actuated == ("left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle")
    assert robot.subtree[0] == "pelvis" and robot.parents[0] == ""
    rigid = rigid_model(read(urdf_path("3d")))
    # Standing: pelvis centre 0.9 m up, plus the 1 mm clearance (docs: reference, model).
    assert rigid.body_pos[rigid.body_names.index("pelvis"), 2] == pytest.approx(0.901, abs=1e-12)
    assert rigid.body_mass.sum() == pytest.approx(15.92, rel=1e-12)


def test_rotated_joint_frames_compose_as_urdf_rpy(tmp_path):
    path = _mutant(tmp_path, "rpy", lambda r, f: f("joint", "left_hip").find("origin").set("rpy", "0.1 0.2 0.3"))
    robot = read(path)
    T = link_transforms(robot)
    hip = robot.joint("left_hip")
    # URDF rpy: fixed axes x, y, z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
    Rz, Ry, Rx = (Rotation.from_rotvec(a * np.eye(3)[k]).as_matrix() for a, k in ((0.3, 2), (0.2, 1), (0.1, 0)))
    np.testing.assert_allclose(T["left_thigh"][:3, :3], T[hip.parent][:3, :3] @ Rz @ Ry @ Rx, atol=1e-15)


def test_quaternions_round_trip_random_rotations_and_half_turns():
    R = Rotation.random(500, random_state=3).as_matrix()
    q = quat_from_matrices(R)
    assert np.all(q[:, 0] >= 0) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-12)
    # A half-turn about an axis with mixed-sign components (the old hand-written conversion got it wrong).
    half = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(quat_to_matrix(quat_from_matrices(half)), half, atol=1e-15)
    np.testing.assert_allclose(np.abs(quat_from_matrices(half)), [0, np.sqrt(0.5), np.sqrt(0.5), 0], atol=1e-15)
