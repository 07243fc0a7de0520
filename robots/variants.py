"""A URDF with its link masses (and its joints' torque caps) scaled: the robot of a
randomised or perturbed condition.

Each scaled link keeps its centre of mass; its mass and its inertia tensor are multiplied by
the link's factor (a uniformly denser link). Relative mesh paths are made absolute, so the
variant loads from any folder. Files are named by a hash of their content: one file per
distinct variant.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path

INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def with_masses(path: Path | str, scales: dict, out_dir: Path | str, effort_scale: float = 1.0) -> Path:
    """``path`` with each named link's mass and inertia times ``scales[link]`` (the links not
    named unchanged) and every joint's effort limit times ``effort_scale``, written into
    ``out_dir``."""
    path = Path(path).resolve()
    tree = ET.parse(path)
    for limit in tree.getroot().iter("limit"):
        if effort_scale != 1.0 and limit.get("effort") is not None:
            limit.set("effort", repr(float(limit.get("effort")) * effort_scale))
    for link in tree.getroot().iter("link"):
        factor = scales.get(link.get("name"))
        inertial = link.find("inertial")
        if factor is None or inertial is None:
            continue
        mass = inertial.find("mass")
        mass.set("value", repr(float(mass.get("value")) * factor))
        inertia = inertial.find("inertia")
        for key in INERTIA:
            if inertia is not None and inertia.get(key) is not None:
                inertia.set(key, repr(float(inertia.get(key)) * factor))
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str(path.parent / name))
    text = ET.tostring(tree.getroot(), encoding="unicode")
    out = Path(out_dir) / f"{path.stem}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(out)
    return out
