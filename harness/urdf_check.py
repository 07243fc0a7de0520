"""Validate a URDF before any engine sees it. One problem per line, each naming the
file, the element (link or joint) and the attribute.

Engines disagree on broken files (pybullet accepts silently, MuJoCo and DART reject
with messages that name no element), so the harness checks first, the same way for all.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
SUPPORTED_GEOMETRY = ("box",)  # what every adapter can collide (the ODE shim: boxes only)


class UrdfError(ValueError):
    """A URDF that failed validation; ``problems`` holds every line."""

    def __init__(self, path, problems):
        self.path, self.problems = path, problems
        more = f" (and {len(problems) - 1} more: gaitbench check-urdf {path})" if len(problems) > 1 else ""
        super().__init__(problems[0] + more)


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


def check(path: Path | str) -> list[str]:
    """All problems found in the URDF at ``path`` (empty when it is usable)."""
    path = Path(path)
    f = str(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        return [f"{f}: no such file"]
    except ET.ParseError as exc:
        return [f"{f}: not well-formed XML: {exc}"]
    if root.tag != "robot":
        return [f"{f}: root element is <{root.tag}>, expected <robot>"]
    problems: list[str] = []
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        where = f"{f}: link '{name}'"
        if not name:
            problems.append(f"{f}: a <link> has no name")
            continue
        if name in links:
            problems.append(f"{where}: defined twice")
        links[name] = link
        inertial = link.find("inertial")
        if inertial is not None:
            _vector(inertial.find("origin"), "xyz", f"{where}: inertial origin", problems)
            _vector(inertial.find("origin"), "rpy", f"{where}: inertial origin", problems)
            mass_el = inertial.find("mass")
            mass = _number(mass_el.get("value") if mass_el is not None else None, f"{where}: mass value", problems)
            if mass is not None and mass <= 0:
                problems.append(f"{where}: mass value: must be > 0, got {mass:g}")
            inertia = inertial.find("inertia")
            if inertia is None:
                problems.append(f"{where}: inertial has no <inertia>")
            else:
                keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
                vals = {}
                for k in keys:  # the URDF spec requires all six (MuJoCo's importer rejects a missing one)
                    if inertia.get(k) is None:
                        problems.append(f"{where}: inertia {k}: missing attribute")
                        vals[k] = None
                    else:
                        vals[k] = _number(inertia.get(k), f"{where}: inertia {k}", problems)
                if all(v is not None for v in vals.values()):
                    I = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]], [vals["ixy"], vals["iyy"], vals["iyz"]],
                                  [vals["ixz"], vals["iyz"], vals["izz"]]])
                    ev = np.linalg.eigvalsh(I)
                    if ev.min() <= 0:
                        problems.append(f"{where}: inertia: not positive definite (principal moments "
                                        f"{', '.join(f'{v:.3g}' for v in ev)})")
                    elif ev[0] + ev[1] < ev[2] * (1 - 1e-9):
                        problems.append(f"{where}: inertia: violates the triangle inequality (principal moments "
                                        f"{', '.join(f'{v:.3g}' for v in ev)}): not a physical body")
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
                    if target is None or not target.exists():
                        problems.append(f"{w}: mesh filename: {fn!r} not found")
                elif shape.tag == "box":
                    size = _vector(shape, "size", f"{w} box", problems)
                    if size is not None and np.any(size <= 0):
                        problems.append(f"{w}: box size: must be positive, got {shape.get('size')!r}")
                if tag == "collision" and shape.tag not in SUPPORTED_GEOMETRY:
                    problems.append(f"{w}: geometry <{shape.tag}> is not supported for collision "
                                    f"(supported: {', '.join(SUPPORTED_GEOMETRY)})")
    parents = {}
    children = {}
    for joint in root.findall("joint"):
        name = joint.get("name")
        where = f"{f}: joint '{name}'"
        jtype = joint.get("type")
        if jtype not in SUPPORTED_JOINTS:
            problems.append(f"{where}: type {jtype!r} is not supported (supported: {', '.join(SUPPORTED_JOINTS)})")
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
        _vector(joint.find("origin"), "xyz", f"{where}: origin", problems)
        _vector(joint.find("origin"), "rpy", f"{where}: origin", problems)
        axis = _vector(joint.find("axis"), "xyz", f"{where}: axis", problems, default=np.array([1.0, 0, 0]))
        if axis is not None and np.linalg.norm(axis) == 0:
            problems.append(f"{where}: axis xyz: must not be zero")
        limit = joint.find("limit")
        if jtype in ("revolute", "prismatic"):
            if limit is None:
                problems.append(f"{where}: a {jtype} joint needs a <limit>")
            else:
                lo = _number(limit.get("lower", "0"), f"{where}: limit lower", problems)
                hi = _number(limit.get("upper", "0"), f"{where}: limit upper", problems)
                eff = _number(limit.get("effort"), f"{where}: limit effort", problems)
                _number(limit.get("velocity"), f"{where}: limit velocity", problems)
                if lo is not None and hi is not None and lo > hi:
                    problems.append(f"{where}: limit: lower {lo:g} > upper {hi:g}")
                if eff is not None and eff < 0:
                    problems.append(f"{where}: limit effort: must be >= 0, got {eff:g}")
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


def validate(path: Path | str) -> None:
    """Raise UrdfError (its message: the first problem) if the URDF is not usable."""
    problems = check(path)
    if problems:
        raise UrdfError(path, problems)
