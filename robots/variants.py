"""A robot with its bodies' masses (and its joints' torque caps) scaled: the robot of a
randomised or perturbed condition.

The robot is read by the one reader (``robots.model.read``: fixed joints merged, so a factor
scales a whole body) and written by the one writer (``robots.canonical.urdf_text``: what every
engine loads). Each scaled body keeps its centre of mass; its mass and its inertia tensor are
multiplied by its factor (a uniformly denser body). Files are named by a hash of their
content: one file per distinct variant.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from .canonical import urdf_text, write_once
from .model import RobotModel, read


def scaled(robot: RobotModel, scales: dict, effort_scale: float = 1.0) -> RobotModel:
    """``robot`` with each named body's mass and inertia times ``scales[name]`` (the bodies not
    named, and a massless root, unchanged) and every joint's effort limit times ``effort_scale``."""
    unknown = sorted(set(scales) - set(robot.links))
    if unknown:
        raise ValueError(f"{robot.path}: no body named {', '.join(unknown)} (bodies: {', '.join(robot.links)})")
    links = {
        name: dataclasses.replace(link, mass=link.mass * scales[name], inertia=link.inertia * scales[name])
        if name in scales and link.mass > 0
        else link
        for name, link in robot.links.items()
    }
    if effort_scale == 1.0:
        return dataclasses.replace(robot, links=links)
    joints = tuple(dataclasses.replace(j, effort=j.effort * effort_scale) for j in robot.joints)
    limits = tuple((lo, hi, effort * effort_scale, v) for lo, hi, effort, v in robot.limits)
    return dataclasses.replace(robot, links=links, joints=joints, limits=limits)


def with_masses(path: Path | str, scales: dict, out_dir: Path | str, effort_scale: float = 1.0) -> Path:
    """The URDF at ``path`` as ``scaled`` makes it, written into ``out_dir``."""
    text = urdf_text(scaled(read(path), scales, effort_scale))
    return write_once(Path(out_dir) / f"{Path(path).stem}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf", text)
