"""The one URDF reader: parse, validate, and build the RobotModel every part uses.

``check(path)`` (``robots.validate``) lists every problem (one line each, naming the file,
the link or joint and the attribute); ``read(path)`` raises ``UrdfError`` on the first of
them, or returns a ``RobotModel``: links with their inertials and collision shapes,
joints, motor order and the base link the fitness follows. ``check-urdf``, every
engine adapter, the ODE shim's rigid model, gait analysis and the conformance reference
read the file only through here, so whatever ``check-urdf`` accepts loads on every engine.

The XML is parsed once, with the standard library's ElementTree: the validator has to see
the raw attribute text to name what is wrong. Rotations come from scipy; the zero-pose
kinematics are in ``robots.rigid``; mesh vertices come from trimesh.

Conventions:
- Collision shapes: box, sphere, cylinder and capsule (both along the shape frame's z,
  ``length`` the cylindrical part), mesh (STL or OBJ, with ``scale``). Visual geometry is
  never read: nothing in it can refuse a robot.
- Fixed joints are merged: the child's mass, inertia (parallel-axis theorem, exact) and
  collision shapes join its parent's, and the moving joints below it hang from the parent.
  A link merged this way may have no mass (an IMU, a toe marker); a link on a moving joint
  needs a real one. Every engine loads the merged robot (``engine_urdf``), so all four
  see the same bodies.
- Motor order is the file's order of the actuated joints: revolute joints, and continuous
  joints below the base (working range CONTINUOUS_RANGE for the motor map). The *base*
  link is the one the fitness follows: from the root down through links that have a
  single prismatic or continuous child joint (a planar carriage), the first link that
  does not; the carriage's joints are passive.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .validate import (
    ACTUATED_TYPES,
    CONTINUOUS_RANGE,
    INERTIA_KEYS,
    _carriage,
    _inertia_matrix,
    _mesh_file,
    _mesh_points,
    _parse,
    _problems,
    check,  # noqa: F401  (robots.model.check: the reader's own validation)
)


class UrdfError(ValueError):
    """A URDF that failed validation; ``problems`` holds every line."""

    def __init__(self, path, problems):
        self.path, self.problems = path, problems
        more = f" (and {len(problems) - 1} more: gaitbench check-urdf {path})" if len(problems) > 1 else ""
        super().__init__(problems[0] + more)


@dataclass(frozen=True)
class Shape:
    """One collision shape. ``size``: box (3,) full edge lengths; sphere (radius,);
    cylinder and capsule (radius, length) along the shape's z; mesh (3,) scale. m."""

    kind: str
    size: np.ndarray
    origin: np.ndarray  # (4, 4) in the link frame
    mesh: str = ""  # absolute path of a mesh file
    points: np.ndarray = None  # (P, 3) box corners or mesh hull vertices (scaled), shape frame; None otherwise

    @property
    def radius(self) -> float:
        return float(self.size[0])

    @property
    def length(self) -> float:
        return float(self.size[1])


@dataclass(frozen=True)
class Link:
    name: str
    mass: float  # kg (0 for a root named 'world', or a massless link merged by a fixed joint)
    com: np.ndarray  # (4, 4) inertial frame in the link frame
    inertia: np.ndarray  # (3, 3) about the COM, in the inertial frame, kg m^2
    shapes: tuple  # collision Shapes


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) child frame in the parent frame at q = 0
    axis: np.ndarray  # (3,) unit, in the child frame
    lower: float
    upper: float
    effort: float
    velocity: float
    limited: bool


@dataclass(frozen=True)
class RobotModel:
    """A validated URDF. Names are tuples in file order."""

    path: Path
    name: str
    links: dict  # name -> Link, file order; the bodies that remain after merging fixed joints
    joints: tuple  # Joint, file order: the moving joints (fixed ones are merged)
    root: str
    base: str
    actuated: tuple  # names of actuated joints, motor order
    limits: tuple  # (lower, upper, effort, velocity) per actuated joint
    passive: tuple  # the other movable joints (carriage, continuous)
    fixed_to_world: bool  # the root link is named 'world'
    subtree: tuple  # the base's subtree in file order: the robot's links (centre of mass, drawing)
    parents: tuple  # parent link of each of ``subtree`` ('' for the base)
    merged: dict  # every link of the file -> (its body, (4, 4) the link frame in the body frame)
    continuous: tuple = ()  # actuated continuous joints (motor range CONTINUOUS_RANGE)

    def shapes(self, link: str) -> tuple:
        return self.links[link].shapes

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)


# -- the model ------------------------------------------------------------------


def _origin(el) -> np.ndarray:
    """4x4 of an <origin> (URDF rpy: fixed-axis roll, pitch, yaw)."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    if el is None:
        return T
    rpy = np.array([float(v) for v in el.get("rpy", "0 0 0").split()])
    if np.any(rpy != 0):
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
    return T


def _shape(path: Path, el) -> Shape:
    origin, shape = _origin(el.find("origin")), el.find("geometry")[0]
    num = lambda k: float(shape.get(k))  # noqa: E731
    if shape.tag == "box":
        size = np.array([float(v) for v in shape.get("size").split()])
        return Shape("box", size, origin, points=_CORNER_SIGNS * size)
    if shape.tag == "sphere":
        return Shape("sphere", np.array([num("radius")]), origin)
    if shape.tag in ("cylinder", "capsule"):
        return Shape(shape.tag, np.array([num("radius"), num("length")]), origin)
    scale = np.array([float(v) for v in shape.get("scale", "1 1 1").split()])
    target = _mesh_file(path, shape.get("filename")).resolve()
    return Shape("mesh", scale, origin, mesh=str(target), points=_mesh_points(target, scale))


_CORNER_SIGNS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


def _link(path: Path, el) -> Link:
    inertial = el.find("inertial")
    if inertial is None:
        mass, com, inertia = 0.0, np.eye(4), np.zeros((3, 3))
    else:
        mass, com = float(inertial.find("mass").get("value")), _origin(inertial.find("origin"))
        inertia = _inertia_matrix({k: float(inertial.find("inertia").get(k)) for k in INERTIA_KEYS})
    return Link(el.get("name"), mass, com, inertia, tuple(_shape(path, c) for c in el.findall("collision")))


def merge_links(a: Link, b: Link, T_ab: np.ndarray) -> Link:
    """Link ``b`` (its frame at T_ab in ``a``'s frame) welded into ``a``: mass summed, the
    inertia about the joint centre of mass by the parallel-axis theorem (exact), in a's axes
    at that centre; b's shapes carried into a's frame."""
    mass = a.mass + b.mass
    parts = [(a.mass, a.com, a.inertia), (b.mass, T_ab @ b.com, b.inertia)]
    if mass > 0:
        c = sum(m * T[:3, 3] for m, T, _ in parts) / mass
        inertia = np.zeros((3, 3))
        for m, T, I in parts:
            R, d = T[:3, :3], T[:3, 3] - c
            inertia += R @ I @ R.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        com = np.eye(4)
        com[:3, 3] = c
        if mass == a.mass and b.mass == 0 and not np.any(b.inertia):  # a massless marker: a's inertial unchanged
            com, inertia = a.com, a.inertia
    else:
        com, inertia = np.eye(4), np.zeros((3, 3))
    shapes = a.shapes + tuple(dataclasses.replace(sh, origin=T_ab @ sh.origin) for sh in b.shapes)
    return Link(a.name, mass, com, inertia, shapes)


def _joint(el) -> Joint:
    axis_el, limit = el.find("axis"), el.find("limit")
    axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
    lim = {k: float(limit.get(k, 0.0)) if limit is not None else 0.0 for k in ("lower", "upper", "effort", "velocity")}
    return Joint(
        el.get("name"),
        el.get("type"),
        el.find("parent").get("link"),
        el.find("child").get("link"),
        _origin(el.find("origin")),
        axis / np.linalg.norm(axis),
        lim["lower"],
        lim["upper"],
        lim["effort"],
        lim["velocity"],
        el.get("type") in ("revolute", "prismatic") and limit is not None,
    )


def read(path: Path | str) -> RobotModel:
    """The validated robot at ``path``, fixed joints merged; UrdfError (naming the element)
    if it is not usable."""
    path = Path(path)
    root, problem = _parse(path)
    problems = [problem] if problem else _problems(path, root)
    if problems:
        raise UrdfError(path, problems)
    raw = {el.get("name"): _link(path, el) for el in root.findall("link")}
    all_joints = tuple(_joint(el) for el in root.findall("joint"))
    by_child = {j.child: j for j in all_joints}
    merged = {}  # link -> (body, T body<-link)

    def body_of(link):
        if link not in merged:
            j = by_child.get(link)
            if j is None or j.type != "fixed":
                merged[link] = (link, np.eye(4))
            else:
                body, T = body_of(j.parent)
                merged[link] = (body, T @ j.origin)
        return merged[link]

    for name in raw:
        body_of(name)
    links = {}
    for name in raw:  # file order: a body's merged links come after it in the tree, in any file order
        body, T = merged[name]
        if body == name:
            links[name] = links.get(name, raw[name])
    for name in raw:
        body, T = merged[name]
        if body != name:
            links[body] = merge_links(links[body], raw[name], T)
    joints = []
    for j in all_joints:
        if j.type == "fixed":
            continue
        body, T = merged[j.parent]
        joints.append(dataclasses.replace(j, parent=body, origin=T @ j.origin) if body != j.parent else j)
    joints = tuple(joints)
    children = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    has_parent = {j.child for j in joints}
    top = next(l for l in links if l not in has_parent)
    base, carriage = _carriage(top, {k: [(j.type, j.child, j.name) for j in v] for k, v in children.items()})
    sub, stack = set(), [base]
    while stack:
        link = stack.pop()
        sub.add(link)
        stack.extend(j.child for j in children.get(link, []))
    motors = [j for j in joints if j.type == "revolute" or (j.type == "continuous" and j.name not in carriage)]
    continuous = tuple(j.name for j in motors if j.type == "continuous")
    subtree = tuple(l for l in links if l in sub)
    parent_of = {j.child: j.parent for j in joints}
    limits = tuple(
        (*(CONTINUOUS_RANGE if j.type == "continuous" else (j.lower, j.upper)), j.effort, j.velocity) for j in motors
    )
    return RobotModel(
        path,
        root.get("name", path.stem),
        links,
        joints,
        top,
        base,
        tuple(j.name for j in motors),
        limits,
        tuple(j.name for j in joints if j.name in carriage or (j.type not in ACTUATED_TYPES)),
        top == "world",
        subtree,
        tuple("" if l == base else parent_of[l] for l in subtree),
        merged,
        continuous,
    )
