"""The URDF every engine loads: the robot as the one reader understood it.

``engine_urdf(robot)`` writes the merged ``RobotModel`` (fixed joints folded into their
parents, visual geometry dropped, mesh paths made absolute) to a file named by its
content's hash, and returns its path. MuJoCo, Bullet and DART load that file and the ODE
shim builds the same bodies from ``robots.rigid``, so the four engines never disagree
about which bodies exist, what they weigh or what collides. Numbers are written with
``repr`` (they read back bit for bit); a diagonal inertia keeps its frame, another is
written in its principal axes (every engine's importer diagonalises it anyway).
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .model import RobotModel, Shape

CACHE = Path(tempfile.gettempdir()) / f"gaitbench-urdf-{os.getuid()}"


def _num(v) -> str:
    return repr(float(v))


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _rpy(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    if np.array_equal(R, np.eye(3)):
        return np.zeros(3)
    with warnings.catch_warnings():  # at pitch +-90 degrees any split of roll and yaw is the same rotation
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(R).as_euler("xyz")


def _origin(parent, T: np.ndarray) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(T[:3, 3]), rpy=_vec(_rpy(T[:3, :3])))


def _principal(com: np.ndarray, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inertial frame, 3x3 inertia) with the inertia diagonal unless it already has no products."""
    if not np.any(inertia - np.diag(np.diag(inertia))):
        return com, inertia
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    T = com.copy()
    T[:3, :3] = com[:3, :3] @ axes
    return T, np.diag(moments)


def inertial_frame(link) -> np.ndarray:
    """(4, 4) the link's inertial frame as written for the engines (Bullet reports its
    links' poses and joint axes in this frame)."""
    return _principal(link.com, link.inertia)[0]


def _geometry(parent, shape: Shape) -> None:
    geom = ET.SubElement(ET.SubElement(parent, "collision"), "geometry")
    parent[-1].insert(0, ET.Element("origin", xyz=_vec(shape.origin[:3, 3]), rpy=_vec(_rpy(shape.origin[:3, :3]))))
    if shape.kind == "box":
        ET.SubElement(geom, "box", size=_vec(shape.size))
    elif shape.kind == "sphere":
        ET.SubElement(geom, "sphere", radius=_num(shape.radius))
    elif shape.kind in ("cylinder", "capsule"):
        ET.SubElement(geom, shape.kind, radius=_num(shape.radius), length=_num(shape.length))
    else:
        ET.SubElement(geom, "mesh", filename=shape.mesh, scale=_vec(shape.size))


def urdf_text(robot: RobotModel, omit: tuple = ()) -> str:
    """The merged robot as URDF text; shapes whose kind is in ``omit`` are left out (an
    adapter that builds them itself)."""
    root = ET.Element("robot", name=robot.name)
    for link in robot.links.values():
        el = ET.SubElement(root, "link", name=link.name)
        if link.mass > 0:  # only a root named 'world' has none
            T, inertia = _principal(link.com, link.inertia)
            inertial = ET.SubElement(el, "inertial")
            _origin(inertial, T)
            ET.SubElement(inertial, "mass", value=_num(link.mass))
            ET.SubElement(
                inertial,
                "inertia",
                **{
                    k: _num(inertia[i, j])
                    for k, (i, j) in zip(
                        ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
                    )
                },
            )
        for shape in link.shapes:
            if shape.kind not in omit:
                _geometry(el, shape)
    for j in robot.joints:
        el = ET.SubElement(root, "joint", name=j.name, type=j.type)
        ET.SubElement(el, "parent", link=j.parent)
        ET.SubElement(el, "child", link=j.child)
        _origin(el, j.origin)
        ET.SubElement(el, "axis", xyz=_vec(j.axis))
        if j.type in ("revolute", "prismatic"):
            ET.SubElement(
                el, "limit", lower=_num(j.lower), upper=_num(j.upper), effort=_num(j.effort), velocity=_num(j.velocity)
            )
        elif j.type == "continuous" and (j.effort > 0 or j.velocity > 0):
            ET.SubElement(el, "limit", effort=_num(j.effort), velocity=_num(j.velocity))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def engine_urdf(robot: RobotModel, omit: tuple = ()) -> Path:
    """The path of the merged robot's URDF (written once per content, atomically)."""
    text = urdf_text(robot, omit)
    path = (
        CACHE
        / f"{re.sub(r'[^A-Za-z0-9_-]', '_', robot.name)[:40]}-{hashlib.sha256(text.encode()).hexdigest()[:20]}.urdf"
    )
    return write_once(path, text)


def write_once(path: Path, text: str) -> Path:
    """``text`` at ``path`` unless a file is there (the name is the content's hash), written
    atomically: a reader never sees half a file, and processes writing the same one race safely."""
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return path
