"""What the harness and every adapter need to know of a URDF's tree, read once.

Motor order is the file's order of revolute joints. The *base* link is the one the
fitness follows: walking down from the root through links that have a single,
non-actuated child joint (a planar carriage), the first link that does not.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

ACTUATED_TYPES = ("revolute",)


@dataclass(frozen=True)
class UrdfTree:
    path: Path
    name: str
    root: str
    base: str
    actuated: tuple  # names of actuated joints, motor order
    limits: tuple  # (lower, upper, effort, velocity) per actuated joint
    passive: tuple  # names of the other movable joints (carriage, continuous)
    fixed_to_world: bool  # True when the root link is named 'world'
    links: tuple = ()  # the base's subtree in file order: the robot's links (centre of mass, drawing)
    parents: tuple = ()  # parent link of each of ``links`` ('' for the base)


def read_tree(path: Path | str) -> UrdfTree:
    path = Path(path)
    robot = ET.parse(path).getroot()
    links = [l.get("name") for l in robot.findall("link")]
    joints = robot.findall("joint")
    children = {}
    has_parent = set()
    for j in joints:
        parent = j.find("parent").get("link")
        child = j.find("child").get("link")
        children.setdefault(parent, []).append(j)
        has_parent.add(child)
    roots = [l for l in links if l not in has_parent]
    root = roots[0]
    base = root
    while True:
        kids = children.get(base, [])
        if len(kids) == 1 and kids[0].get("type") not in ACTUATED_TYPES:
            base = kids[0].find("child").get("link")
        else:
            break
    motors = [j for j in joints if j.get("type") in ACTUATED_TYPES]
    actuated = tuple(j.get("name") for j in motors)
    limits = tuple(tuple(float(j.find("limit").get(k, 0.0)) for k in ("lower", "upper", "effort", "velocity"))
                   for j in motors)
    passive = tuple(j.get("name") for j in joints if j.get("type") in ("prismatic", "continuous", "planar"))
    subtree, stack = set(), [base]
    while stack:
        link = stack.pop()
        subtree.add(link)
        stack.extend(j.find("child").get("link") for j in children.get(link, []))
    links = tuple(l for l in links if l in subtree)
    parent_of = {j.find("child").get("link"): j.find("parent").get("link") for j in joints}
    parents = tuple("" if l == base else parent_of[l] for l in links)
    return UrdfTree(path, robot.get("name", path.stem), root, base, actuated, limits, passive, root == "world", links,
                    parents)
