"""The one URDF reader: parse, validate, and build the RobotModel every part uses.

``check(path)`` lists every problem (one line each, naming the file, the link or joint
and the attribute); ``read(path)`` raises ``UrdfError`` on the first of them, or returns
a ``RobotModel``: links with their inertials and collision boxes, joints, motor order,
the base link the fitness follows, and the zero-pose kinematics. ``check-urdf``, every
engine adapter, the ODE shim's rigid model, gait analysis and the conformance reference
read the file only through here, so whatever ``check-urdf`` accepts loads on every engine.

The XML is parsed once, with the standard library's ElementTree: the validator has to see
the raw attribute text to name what is wrong. Rotations come from scipy; the zero-pose
kinematics are in ``robots.rigid``.

Conventions: motor order is the file's order of revolute joints. The *base* link is the
one the fitness follows: from the root down through links that have a single,
non-actuated child joint (a planar carriage), the first link that does not.
"""
from __future__ import annotations

import math
import os
import stat
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
SUPPORTED_GEOMETRY = ("box",)  # what every adapter can collide (the ODE shim: boxes only)
ACTUATED_TYPES = ("revolute",)
PASSIVE_TYPES = ("prismatic", "continuous", "planar")
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


class UrdfError(ValueError):
    """A URDF that failed validation; ``problems`` holds every line."""

    def __init__(self, path, problems):
        self.path, self.problems = path, problems
        more = f" (and {len(problems) - 1} more: gaitbench check-urdf {path})" if len(problems) > 1 else ""
        super().__init__(problems[0] + more)


@dataclass(frozen=True)
class Box:
    size: np.ndarray  # (3,) full edge lengths, m
    origin: np.ndarray  # (4, 4) in the link frame


@dataclass(frozen=True)
class Link:
    name: str
    mass: float  # kg (0 when the link has no <inertial>: only a root named 'world')
    com: np.ndarray  # (4, 4) inertial frame in the link frame
    inertia: np.ndarray  # (3, 3) about the COM, in the inertial frame, kg m^2
    boxes: tuple  # collision Boxes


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
    links: dict  # name -> Link, file order
    joints: tuple  # Joint, file order
    root: str
    base: str
    actuated: tuple  # names of actuated joints, motor order
    limits: tuple  # (lower, upper, effort, velocity) per actuated joint
    passive: tuple  # the other movable joints (carriage, continuous)
    fixed_to_world: bool  # the root link is named 'world'
    subtree: tuple  # the base's subtree in file order: the robot's links (centre of mass, drawing)
    parents: tuple  # parent link of each of ``subtree`` ('' for the base)

    def boxes(self, link: str) -> tuple:
        return self.links[link].boxes

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)


# -- validation ---------------------------------------------------------------

def _number(text, where, problems):
    try:
        v = float(text)
    except (TypeError, ValueError):
        problems.append(f"{where}: malformed number {text!r}")
        return None
    if not math.isfinite(v):
        problems.append(f"{where}: non-finite number {text!r}")
        return None
    return v


def _vector(el, attr, where, problems, n=3, default=None):
    text = el.get(attr) if el is not None else None
    if text is None:
        return default
    parts = text.split()
    if len(parts) != n:
        problems.append(f"{where}: {attr}: expected {n} numbers, got {text!r}")
        return None
    vals = [_number(p, f"{where}: {attr}", problems) for p in parts]
    return None if any(v is None for v in vals) else np.array(vals)


def _parse(path: Path):
    """The XML root element, or a one-line problem (what a user would need to fix)."""
    f = str(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None, f"{f}: no such file"
    except OSError as exc:
        return None, f"{f}: cannot read: {exc.strerror or exc}"
    if stat.S_ISDIR(mode):
        return None, f"{f}: is a directory, expected a URDF file"
    if not stat.S_ISREG(mode):
        return None, f"{f}: not a regular file"
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        return None, f"{f}: not well-formed XML: {exc}"
    except OSError as exc:
        return None, f"{f}: cannot read: {exc.strerror or exc}"
    if root.tag != "robot":
        return None, f"{f}: root element is <{root.tag}>, expected <robot>"
    if not root.get("name"):  # Bullet's and DART's loaders refuse a nameless robot
        return None, f"{f}: <robot> has no name attribute"
    return root, None


def _check_inertial(link, where, problems):
    inertial = link.find("inertial")
    if inertial is None:
        problems.append(f"{where}: no <inertial>: every link but a root named 'world' needs a mass")
        return
    _vector(inertial.find("origin"), "xyz", f"{where}: inertial origin", problems)
    _vector(inertial.find("origin"), "rpy", f"{where}: inertial origin", problems)
    mass_el = inertial.find("mass")
    mass = _number(mass_el.get("value") if mass_el is not None else None, f"{where}: mass value", problems)
    if mass is not None and mass <= 0:
        problems.append(f"{where}: mass value: must be > 0, got {mass:g}")
    inertia = inertial.find("inertia")
    if inertia is None:
        problems.append(f"{where}: inertial has no <inertia>")
        return
    vals = {}
    for k in INERTIA_KEYS:  # the URDF spec requires all six (MuJoCo's importer rejects a missing one)
        if inertia.get(k) is None:
            problems.append(f"{where}: inertia {k}: missing attribute")
            vals[k] = None
        else:
            vals[k] = _number(inertia.get(k), f"{where}: inertia {k}", problems)
    if all(v is not None for v in vals.values()):
        ev = np.linalg.eigvalsh(_inertia_matrix(vals))
        if ev.min() <= 0:
            problems.append(f"{where}: inertia: not positive definite (principal moments "
                            f"{', '.join(f'{v:.3g}' for v in ev)})")
        elif ev[0] + ev[1] < ev[2] * (1 - 1e-9):
            problems.append(f"{where}: inertia: violates the triangle inequality (principal moments "
                            f"{', '.join(f'{v:.3g}' for v in ev)}): not a physical body")


def _inertia_matrix(v: dict) -> np.ndarray:
    return np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])


def _check_geometry(path, link, where, problems):
    for tag in ("collision", "visual"):
        for k, el in enumerate(link.findall(tag)):
            w = f"{where}: {tag}[{k}]"
            _vector(el.find("origin"), "xyz", f"{w} origin", problems)
            _vector(el.find("origin"), "rpy", f"{w} origin", problems)
            geom = el.find("geometry")
            shape = geom[0] if geom is not None and len(geom) else None
            if shape is None:
                problems.append(f"{w}: no geometry")
                continue
            if shape.tag == "mesh":
                fn = shape.get("filename", "")
                target = (path.parent / fn) if not fn.startswith(("package://", "file://")) else None
                if target is None or not target.is_file():
                    problems.append(f"{w}: mesh filename: {fn!r} not found")
            elif shape.tag == "box":
                if shape.get("size") is None:
                    problems.append(f"{w}: box size: missing attribute")
                size = _vector(shape, "size", f"{w} box", problems)
                if size is not None and np.any(size <= 0):
                    problems.append(f"{w}: box size: must be positive, got {shape.get('size')!r}")
            if tag == "collision" and shape.tag not in SUPPORTED_GEOMETRY:
                problems.append(f"{w}: geometry <{shape.tag}> is not supported for collision "
                                f"(supported: {', '.join(SUPPORTED_GEOMETRY)})")


def _check_joint(joint, where, problems):
    jtype = joint.get("type")
    if jtype not in SUPPORTED_JOINTS:
        problems.append(f"{where}: type {jtype!r} is not supported (supported: {', '.join(SUPPORTED_JOINTS)})")
    _vector(joint.find("origin"), "xyz", f"{where}: origin", problems)
    _vector(joint.find("origin"), "rpy", f"{where}: origin", problems)
    if joint.find("axis") is not None and joint.find("axis").get("xyz") is None:
        problems.append(f"{where}: axis xyz: missing attribute (an <axis> must give its direction)")
    axis = _vector(joint.find("axis"), "xyz", f"{where}: axis", problems, default=np.array([1.0, 0, 0]))
    if axis is not None and abs(np.linalg.norm(axis) - 1.0) > 1e-3:  # engines disagree on normalising it
        problems.append(f"{where}: axis xyz: must be a unit vector, got norm {np.linalg.norm(axis):.6g}")
    limit = joint.find("limit")
    if jtype in ("revolute", "prismatic"):
        if limit is None:
            problems.append(f"{where}: a {jtype} joint needs a <limit>")
            return
        lo = _number(limit.get("lower", "0"), f"{where}: limit lower", problems)
        hi = _number(limit.get("upper", "0"), f"{where}: limit upper", problems)
        eff = _number(limit.get("effort"), f"{where}: limit effort", problems)
        _number(limit.get("velocity"), f"{where}: limit velocity", problems)
        if lo is not None and hi is not None and lo > hi:
            problems.append(f"{where}: limit: lower {lo:g} > upper {hi:g}")
        elif lo is not None and lo == hi and jtype in ACTUATED_TYPES:  # MuJoCo would drop the limit silently
            problems.append(f"{where}: limit: lower = upper = {lo:g}: the joint cannot move (make it fixed)")
        if eff is not None and eff < 0:
            problems.append(f"{where}: limit effort: must be >= 0, got {eff:g}")
        elif eff == 0 and jtype in ACTUATED_TYPES:  # a motor with no torque (MuJoCo rejects its force range)
            problems.append(f"{where}: limit effort: an actuated joint needs effort > 0, got 0")


# Child elements the URDF allows once in their parent (engines disagree on a repeat: MuJoCo
# refuses it, others take the first or the last).
SINGULAR = {
    "link": ("inertial",), "inertial": ("origin", "mass", "inertia"), "collision": ("origin", "geometry"),
    "joint": ("origin", "parent", "child", "axis", "limit", "dynamics", "calibration", "mimic", "safety_controller"),
}


def _repeats(f: str, root) -> list[str]:
    out = []
    for owner in list(root.findall("link")) + list(root.findall("joint")):
        where = f"{f}: {owner.tag} '{owner.get('name')}'"
        for el in [owner, *owner.findall("inertial"), *owner.findall("collision")]:
            for tag in SINGULAR[el.tag]:
                n = len(el.findall(tag))
                if n > 1:
                    inside = "" if el is owner else f" {el.tag}"
                    out.append(f"{where}{inside}: <{tag}> given {n} times; the URDF allows one")
    return out


def _problems(path: Path, root) -> list[str]:
    f = str(path)
    problems: list[str] = _repeats(f, root)
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            problems.append(f"{f}: a <link> has no name")
            continue
        if name in links:
            problems.append(f"{f}: link '{name}': defined twice")
        links[name] = link
    has_parent = {c.get("link") for c in root.findall("joint/child")}
    for name, link in links.items():
        where = f"{f}: link '{name}'"
        if not (name == "world" and name not in has_parent and link.find("inertial") is None):
            _check_inertial(link, where, problems)
        _check_geometry(path, link, where, problems)
    parents, children, joint_names = {}, {}, set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        where = f"{f}: joint '{name}'"
        if not name:
            problems.append(f"{f}: a <joint> has no name")
        elif name in joint_names:
            problems.append(f"{where}: defined twice")
        joint_names.add(name)
        p_el, c_el = joint.find("parent"), joint.find("child")
        parent = p_el.get("link") if p_el is not None else None
        child = c_el.get("link") if c_el is not None else None
        for role, link in (("parent", parent), ("child", child)):
            if link not in links:
                problems.append(f"{where}: {role} link: {link!r} is not a link of this robot")
        if child in parents:
            problems.append(f"{where}: child link: '{child}' already has parent joint '{parents[child]}'")
        parents[child] = name
        children.setdefault(parent, []).append(child)
        _check_joint(joint, where, problems)
    roots = [l for l in links if l not in parents]
    if len(roots) != 1:
        problems.append(f"{f}: links are not connected into one tree (roots: {', '.join(roots) or 'none'})")
    else:
        seen, stack = set(), [roots[0]]
        while stack:
            link = stack.pop()
            if link in seen:
                continue
            seen.add(link)
            stack.extend(children.get(link, []))
        unreached = [l for l in links if l not in seen]
        if unreached:
            problems.append(f"{f}: links not connected to the root '{roots[0]}': {', '.join(unreached)}")
    if not root.findall("joint[@type='revolute']"):
        problems.append(f"{f}: no revolute joint: nothing for the network to drive")
    return problems


def check(path: Path | str) -> list[str]:
    """All problems found in the URDF at ``path`` (empty when it is usable)."""
    path = Path(path)
    root, problem = _parse(path)
    return [problem] if problem else _problems(path, root)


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


def _link(el) -> Link:
    inertial = el.find("inertial")
    if inertial is None:
        mass, com, inertia = 0.0, np.eye(4), np.zeros((3, 3))
    else:
        mass, com = float(inertial.find("mass").get("value")), _origin(inertial.find("origin"))
        inertia = _inertia_matrix({k: float(inertial.find("inertia").get(k)) for k in INERTIA_KEYS})
    boxes = tuple(Box(np.array([float(v) for v in c.find("geometry/box").get("size").split()]), _origin(c.find("origin")))
                  for c in el.findall("collision"))
    return Link(el.get("name"), mass, com, inertia, boxes)


def _joint(el) -> Joint:
    axis_el, limit = el.find("axis"), el.find("limit")
    axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
    lim = {k: float(limit.get(k, 0.0)) if limit is not None else 0.0 for k in ("lower", "upper", "effort", "velocity")}
    return Joint(el.get("name"), el.get("type"), el.find("parent").get("link"), el.find("child").get("link"),
                 _origin(el.find("origin")), axis / np.linalg.norm(axis), lim["lower"], lim["upper"], lim["effort"],
                 lim["velocity"], el.get("type") in ("revolute", "prismatic") and limit is not None)


def read(path: Path | str) -> RobotModel:
    """The validated robot at ``path``; UrdfError (naming the element) if it is not usable."""
    path = Path(path)
    root, problem = _parse(path)
    problems = [problem] if problem else _problems(path, root)
    if problems:
        raise UrdfError(path, problems)
    links = {el.get("name"): _link(el) for el in root.findall("link")}
    joints = tuple(_joint(el) for el in root.findall("joint"))
    children = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    has_parent = {j.child for j in joints}
    top = next(l for l in links if l not in has_parent)
    base = top
    while len(children.get(base, [])) == 1 and children[base][0].type not in ACTUATED_TYPES:
        base = children[base][0].child
    motors = [j for j in joints if j.type in ACTUATED_TYPES]
    sub, stack = set(), [base]
    while stack:
        link = stack.pop()
        sub.add(link)
        stack.extend(j.child for j in children.get(link, []))
    subtree = tuple(l for l in links if l in sub)
    parent_of = {j.child: j.parent for j in joints}
    return RobotModel(
        path, root.get("name", path.stem), links, joints, top, base, tuple(j.name for j in motors),
        tuple((j.lower, j.upper, j.effort, j.velocity) for j in motors),
        tuple(j.name for j in joints if j.type in PASSIVE_TYPES), top == "world", subtree,
        tuple("" if l == base else parent_of[l] for l in subtree))
