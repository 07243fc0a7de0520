"""Generator of the paper's planar-gait biped as URDF.

The robot (Campo & Santos 2010, section 4): a pelvis and two legs (thigh, shank,
foot), six pitch hinges with the paper's ranges, every body a box of one density
so that masses are proportional to volume.

Conventions (SI units, radians): x forward, y left, z up. Every hinge turns about
-y, so a positive hip angle swings the thigh forward (flexion), a negative knee
angle bends the shank back and a negative ankle angle points the toes down. All
joints at 0 is the standing posture: legs straight, feet flat.

Two worlds are written from one body description:
- ``3d``: the pelvis is the root link; every engine gives it a floating base.
- ``planar``: a ``world`` link, two prismatic joints (x, then z) and a pitch hinge
  hold the pelvis in the sagittal plane, inside the URDF, so that every engine
  gets the same constraint. The two carriage links weigh 1 g each.

Run ``python -m robots.biped`` to rewrite the committed URDFs.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

ROBOT_DIR = Path(__file__).resolve().parent
WORLDS = ("3d", "planar")
PI = math.pi


@dataclass(frozen=True)
class Box:
    """A box body: size (x, y, z) in m and the offset of its centre from the link frame."""

    size: tuple[float, float, float]
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def volume(self) -> float:
        sx, sy, sz = self.size
        return sx * sy * sz


@dataclass(frozen=True)
class BipedSpec:
    """Every number that defines the biped. One density: mass is volume * density."""

    density: float = 1000.0  # kg/m^3 (water)
    pelvis: Box = Box((0.20, 0.30, 0.10))
    thigh: Box = Box((0.08, 0.08, 0.40), (0.0, 0.0, -0.20))
    shank: Box = Box((0.06, 0.06, 0.40), (0.0, 0.0, -0.20))
    foot: Box = Box((0.24, 0.10, 0.04), (0.05, 0.0, -0.03))
    hip_y: float = 0.10  # lateral offset of each hip from the pelvis centre (m)
    hip_z: float = -0.05  # hips at the bottom face of the pelvis (m)
    # Paper, section 4: joint ranges (rad).
    limits: dict = field(
        default_factory=lambda: {"hip": (-PI / 6, 0.75 * PI), "knee": (-0.75 * PI, 0.0), "ankle": (-0.25 * PI, 0.0)}
    )
    effort: dict = field(default_factory=lambda: {"hip": 80.0, "knee": 80.0, "ankle": 40.0})  # N m
    velocity: dict = field(default_factory=lambda: {"hip": 10.0, "knee": 10.0, "ankle": 10.0})  # rad/s
    carriage_mass: float = 0.001  # kg, each of the two planar carriage links

    def mass(self, box: Box) -> float:
        return self.density * box.volume


def _fmt(v: float) -> str:
    return repr(round(float(v), 12))


def _vec(values) -> str:
    return " ".join(_fmt(v) for v in values)


def box_inertia(mass: float, size) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of a solid box about its centre."""
    sx, sy, sz = size
    return (mass * (sy**2 + sz**2) / 12.0, mass * (sx**2 + sz**2) / 12.0, mass * (sx**2 + sy**2) / 12.0)


def _inertial(link: ET.Element, mass: float, xyz, moments) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_vec(xyz), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_fmt(mass))
    ixx, iyy, izz = moments
    ET.SubElement(inertial, "inertia", ixx=_fmt(ixx), ixy="0", ixz="0", iyy=_fmt(iyy), iyz="0", izz=_fmt(izz))


def _box_link(robot: ET.Element, name: str, box: Box, spec: BipedSpec) -> None:
    link = ET.SubElement(robot, "link", name=name)
    mass = spec.mass(box)
    _inertial(link, mass, box.offset, box_inertia(mass, box.size))
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        ET.SubElement(el, "origin", xyz=_vec(box.offset), rpy="0 0 0")
        geom = ET.SubElement(el, "geometry")
        ET.SubElement(geom, "box", size=_vec(box.size))


def _joint(robot, name, jtype, parent, child, xyz, axis, limit=None) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=jtype)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_vec(xyz), rpy="0 0 0")
    ET.SubElement(joint, "axis", xyz=_vec(axis))
    if limit is not None:
        lower, upper, effort, velocity = limit
        ET.SubElement(
            joint, "limit", lower=_fmt(lower), upper=_fmt(upper), effort=_fmt(effort), velocity=_fmt(velocity)
        )


def _carriage_link(robot: ET.Element, name: str, spec: BipedSpec) -> None:
    link = ET.SubElement(robot, "link", name=name)
    m = spec.carriage_mass
    _inertial(link, m, (0, 0, 0), (1e-6, 1e-6, 1e-6))


def actuated_joint_names() -> list[str]:
    """Motor order: one neuron per joint, in this order (the URDF's joint order)."""
    return [f"{side}_{j}" for side in ("left", "right") for j in ("hip", "knee", "ankle")]


def build_urdf(world: str, spec: BipedSpec = BipedSpec()) -> str:
    """The URDF text of the biped in ``world`` ('3d' or 'planar')."""
    if world not in WORLDS:
        raise ValueError(f"unknown world {world!r}; known: {', '.join(WORLDS)}")
    robot = ET.Element("robot", name=f"campo_santos_biped_{world}")
    if world == "planar":
        ET.SubElement(robot, "link", name="world")
        _carriage_link(robot, "planar_x", spec)
        _carriage_link(robot, "planar_z", spec)
        free = (-1000.0, 1000.0, 0.0, 1000.0)
        _joint(robot, "planar_slide_x", "prismatic", "world", "planar_x", (0, 0, 0), (1, 0, 0), free)
        _joint(robot, "planar_slide_z", "prismatic", "planar_x", "planar_z", (0, 0, 0), (0, 0, 1), free)
        _joint(robot, "planar_pitch", "continuous", "planar_z", "pelvis", (0, 0, 0), (0, 1, 0))
    _box_link(robot, "pelvis", spec.pelvis, spec)
    axis = (0, -1, 0)
    leg_top = (spec.thigh.offset[2] * 2, spec.shank.offset[2] * 2)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        _box_link(robot, f"{side}_thigh", spec.thigh, spec)
        _box_link(robot, f"{side}_shank", spec.shank, spec)
        _box_link(robot, f"{side}_foot", spec.foot, spec)
        lim = lambda j: (*spec.limits[j], spec.effort[j], spec.velocity[j])  # noqa: E731
        _joint(
            robot,
            f"{side}_hip",
            "revolute",
            "pelvis",
            f"{side}_thigh",
            (0, sign * spec.hip_y, spec.hip_z),
            axis,
            lim("hip"),
        )
        _joint(
            robot, f"{side}_knee", "revolute", f"{side}_thigh", f"{side}_shank", (0, 0, leg_top[0]), axis, lim("knee")
        )
        _joint(
            robot, f"{side}_ankle", "revolute", f"{side}_shank", f"{side}_foot", (0, 0, leg_top[1]), axis, lim("ankle")
        )
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def urdf_path(world: str) -> Path:
    """Path of the committed URDF for ``world``."""
    if world not in WORLDS:
        raise ValueError(f"unknown world {world!r}; known: {', '.join(WORLDS)}")
    return ROBOT_DIR / f"biped_{world}.urdf"


def total_mass(spec: BipedSpec = BipedSpec(), world: str = "3d") -> float:
    """Mass of the robot in ``world`` (kg), carriage links included for 'planar'."""
    legs = 2 * (spec.mass(spec.thigh) + spec.mass(spec.shank) + spec.mass(spec.foot))
    extra = 2 * spec.carriage_mass if world == "planar" else 0.0
    return spec.mass(spec.pelvis) + legs + extra


def write_all() -> list[Path]:
    paths = []
    for world in WORLDS:
        path = urdf_path(world)
        path.write_text(build_urdf(world))
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in write_all():
        print(p)
