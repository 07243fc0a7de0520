"""URDF validation: every problem of a file as one line naming the file, the element and
the attribute (``check``), and the raw parse the reader builds on (``parse``, ``problems``).

The checks refuse what some engine would refuse or read differently; they see the raw
attribute text, which is why the XML is parsed with the standard library's ElementTree
and not a URDF library. ``robots.model`` builds the RobotModel from a file that passes.
"""

from __future__ import annotations

import math
import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
SUPPORTED_GEOMETRY = ("box", "sphere", "cylinder", "capsule", "mesh")  # collision shapes
MESH_FORMATS = (".stl", ".obj")  # what every engine that collides meshes reads
ACTUATED_TYPES = ("revolute", "continuous")  # continuous: only below the base
CARRIAGE_TYPES = ("prismatic", "continuous")  # a planar carriage between 'world' and the base
CONTINUOUS_RANGE = (-math.pi, math.pi)  # rad: the motor map's working range of an actuated continuous joint
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# A link on a moving joint lighter than this fraction of the robot's mass is refused: the
# engines cannot integrate it stably (an IMU or a toe belongs on a fixed joint, merged).
TINY_MASS_FRACTION = 1e-6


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


def _check_inertial(link, where, problems, merged: bool):
    """``merged``: the link hangs on a fixed joint, so it may have no mass at all."""
    inertial = link.find("inertial")
    if inertial is None:
        if not merged:
            problems.append(
                f"{where}: no <inertial>: a link on a moving joint needs a mass "
                f"(only a root named 'world' or a link on a fixed joint may have none)"
            )
        return
    _vector(inertial.find("origin"), "xyz", f"{where}: inertial origin", problems)
    _vector(inertial.find("origin"), "rpy", f"{where}: inertial origin", problems)
    mass_el = inertial.find("mass")
    mass = _number(mass_el.get("value") if mass_el is not None else None, f"{where}: mass value", problems)
    if mass is not None and (mass < 0 or (mass == 0 and not merged)):
        problems.append(f"{where}: mass value: must be > 0{'' if not merged else ' or 0'}, got {mass:g}")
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
        scale = max(abs(ev).max(), 1e-300)
        if merged and ev.min() >= -1e-12 * scale and ev[0] + ev[1] >= ev[2] * (1 - 1e-9) - 1e-12 * scale:
            return  # a merged link may be a point mass (zero inertia)
        if ev.min() <= 0:
            problems.append(
                f"{where}: inertia: not positive definite (principal moments {', '.join(f'{v:.3g}' for v in ev)})"
            )
        elif ev[0] + ev[1] < ev[2] * (1 - 1e-9):
            problems.append(
                f"{where}: inertia: violates the triangle inequality (principal moments "
                f"{', '.join(f'{v:.3g}' for v in ev)}): not a physical body"
            )


def _inertia_matrix(v: dict) -> np.ndarray:
    return np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])


def _positive(shape, attr, w, problems, allow_zero=False):
    text = shape.get(attr)
    if text is None:
        problems.append(f"{w}: {shape.tag} {attr}: missing attribute")
        return None
    v = _number(text, f"{w}: {shape.tag} {attr}", problems)
    if v is not None and (v < 0 or (v == 0 and not allow_zero)):
        problems.append(f"{w}: {shape.tag} {attr}: must be {'>= 0' if allow_zero else 'positive'}, got {text!r}")
    return v


def _mesh_file(path: Path, fn: str) -> Path | None:
    if fn.startswith("file://"):
        fn = fn[len("file://") :]
    if fn.startswith("package://"):
        return None
    return Path(fn) if os.path.isabs(fn) else path.parent / fn


def _check_geometry(path, link, where, problems):
    """Collision geometry only: visual elements are never read (engines do not collide them)."""
    for k, el in enumerate(link.findall("collision")):
        w = f"{where}: collision[{k}]"
        _vector(el.find("origin"), "xyz", f"{w} origin", problems)
        _vector(el.find("origin"), "rpy", f"{w} origin", problems)
        geom = el.find("geometry")
        shape = geom[0] if geom is not None and len(geom) else None
        if shape is None:
            problems.append(f"{w}: no geometry")
            continue
        if shape.tag not in SUPPORTED_GEOMETRY:
            problems.append(
                f"{w}: geometry <{shape.tag}> is not supported for collision "
                f"(supported: {', '.join(SUPPORTED_GEOMETRY)})"
            )
        elif shape.tag == "box":
            if shape.get("size") is None:
                problems.append(f"{w}: box size: missing attribute")
            size = _vector(shape, "size", f"{w} box", problems)
            if size is not None and np.any(size <= 0):
                problems.append(f"{w}: box size: must be positive, got {shape.get('size')!r}")
        elif shape.tag == "sphere":
            _positive(shape, "radius", w, problems)
        elif shape.tag in ("cylinder", "capsule"):
            _positive(shape, "radius", w, problems)
            _positive(shape, "length", w, problems, allow_zero=shape.tag == "capsule")
        else:
            fn = shape.get("filename", "")
            target = _mesh_file(path, fn)
            scale = _vector(shape, "scale", f"{w} mesh", problems, default=np.ones(3))
            if scale is not None and np.any(scale == 0):
                problems.append(f"{w}: mesh scale: must be nonzero, got {shape.get('scale')!r}")
            if target is None:
                problems.append(
                    f"{w}: mesh filename: {fn!r}: package:// paths are not resolved; give a path relative to the URDF"
                )
            elif not target.is_file():
                problems.append(f"{w}: mesh filename: {fn!r} not found")
            elif target.suffix.lower() not in MESH_FORMATS:
                problems.append(
                    f"{w}: mesh filename: {fn!r}: format {target.suffix or '(none)'} is not supported "
                    f"for collision (supported: {', '.join(MESH_FORMATS)})"
                )
            else:
                try:
                    _mesh_points(target, np.ones(3))
                except ValueError as exc:
                    problems.append(f"{w}: mesh filename: {fn!r}: {exc}")


def _mesh_points(target: Path, scale: np.ndarray) -> np.ndarray:
    """The convex hull's vertices of a mesh file, scaled (P, 3); ValueError if unreadable."""
    import trimesh

    try:
        mesh = trimesh.load(str(target), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a broken file
        raise ValueError(f"unreadable mesh ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    v = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), float)
    if len(v) < 4 or not np.all(np.isfinite(v)):
        raise ValueError(f"mesh has {len(v)} usable vertices; a collision mesh needs at least 4")
    try:
        v = np.asarray(mesh.convex_hull.vertices, float)
    except Exception:  # a flat mesh has no hull: its vertices are its support points
        pass
    return v * scale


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
    "link": ("inertial",),
    "inertial": ("origin", "mass", "inertia"),
    "collision": ("origin", "geometry"),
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
    parent_type = {c.get("link"): j.get("type") for j in root.findall("joint") for c in j.findall("child")}
    has_parent = set(parent_type)
    welded = {p.get("link") for j in root.findall("joint[@type='fixed']") for p in j.findall("parent")}
    for name, link in links.items():
        where = f"{f}: link '{name}'"
        if not (name == "world" and name not in has_parent and link.find("inertial") is None):
            # a link welded to others (either side of a fixed joint) may be massless: the body they make needs mass
            _check_inertial(link, where, problems, merged=parent_type.get(name) == "fixed" or name in welded)
        _check_geometry(path, link, where, problems)
    parents, children, joint_names, joint_of = {}, {}, set(), {}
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
        if joint.get("type") == "fixed" and parent == "world" and parent not in has_parent:
            problems.append(
                f"{where}: fixes '{child}' to 'world': a legged robot is free (no 'world' link) "
                f"or rides a planar carriage of prismatic and continuous joints"
            )
        parents[child] = name
        joint_of[child] = joint
        children.setdefault(parent, []).append(joint)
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
            stack.extend(j.find("child").get("link") for j in children.get(link, []) if j.find("child") is not None)
        unreached = [l for l in links if l not in seen]
        if unreached:
            problems.append(f"{f}: links not connected to the root '{roots[0]}': {', '.join(unreached)}")
    if problems:
        return problems
    carriage = _carriage(
        roots[0],
        {k: [(j.get("type"), j.find("child").get("link"), j.get("name")) for j in v] for k, v in children.items()},
    )[1]
    for joint in root.findall("joint[@type='continuous']"):
        if joint.get("name") in carriage:
            continue
        where = f"{f}: joint '{joint.get('name')}'"
        limit = joint.find("limit")
        eff = _number(limit.get("effort"), f"{where}: limit effort", problems) if limit is not None else None
        if limit is None or (eff is not None and eff <= 0):
            problems.append(f"{where}: an actuated continuous joint needs <limit effort> > 0 (its motor's torque cap)")
    if not any(
        j.get("type") == "revolute" or (j.get("type") == "continuous" and j.get("name") not in carriage)
        for j in root.findall("joint")
    ):
        problems.append(f"{f}: no revolute or continuous joint: nothing for the network to drive")
    masses = {
        n: float(l.find("inertial/mass").get("value")) for n, l in links.items() if l.find("inertial/mass") is not None
    }
    total = sum(masses.values())
    fixed_children = {}
    for j in root.findall("joint[@type='fixed']"):
        fixed_children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    for name in links:
        if parent_type.get(name) == "fixed" or (name == "world" and name not in has_parent):
            continue
        group, stack = [], [name]
        while stack:
            link = stack.pop()
            group.append(link)
            stack.extend(fixed_children.get(link, []))
        if len(group) > 1 and sum(masses.get(l, 0.0) for l in group) <= 0:
            problems.append(
                f"{f}: link '{name}': neither it nor the links fixed to it ({', '.join(group[1:])}) "
                f"have mass: a body needs some"
            )
    for name, m in masses.items():
        jtype = parent_type.get(name)
        if jtype is not None and jtype != "fixed" and 0 < m < TINY_MASS_FRACTION * total:
            problems.append(
                f"{f}: link '{name}': mass {m:g} kg on moving joint '{parents[name]}' is below "
                f"{TINY_MASS_FRACTION:g} of the robot's {total:g} kg: engines cannot integrate it "
                f"(attach it with a fixed joint, or give it a real mass)"
            )
    return problems


def _carriage(root: str, children: dict) -> tuple[str, set]:
    """(base, carriage joint names): from a root named 'world' down through links with a
    single prismatic or continuous child joint. ``children``: link -> [(type, child, name)]."""
    base, joints = root, set()
    while root == "world" and len(children.get(base, [])) == 1 and children[base][0][0] in CARRIAGE_TYPES:
        jtype, child, name = children[base][0]
        joints.add(name)
        base = child
    return base, joints


def check(path: Path | str) -> list[str]:
    """All problems found in the URDF at ``path`` (empty when it is usable)."""
    path = Path(path)
    root, problem = _parse(path)
    return [problem] if problem else _problems(path, root)
