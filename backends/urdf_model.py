"""A URDF read with yourdfpy into plain arrays an engine without a URDF loader can use.

Used by the ODE adapter (ODE has no URDF loader). Everything is expressed in the
world frame at the zero joint configuration, lifted so that the lowest collision
point sits ``clearance`` above the floor.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .base import BackendError, quat_from_matrices


@dataclass
class RigidModel:
    body_names: list
    body_mass: np.ndarray  # (nb,)
    body_inertia: np.ndarray  # (nb, 3, 3) about the COM, in the body frame
    body_pos: np.ndarray  # (nb, 3) COM in the world
    body_quat: np.ndarray  # (nb, 4) w, x, y, z
    body_com_weight: np.ndarray  # (nb,) mass if part of the robot's centre of mass, else 0
    geom_body: np.ndarray  # (ng,) int
    geom_size: np.ndarray  # (ng, 3) box full sizes
    geom_pos: np.ndarray  # (ng, 3) offset from the body COM, body frame
    geom_quat: np.ndarray  # (ng, 4)
    joint_names: list
    joint_type: np.ndarray  # 0 hinge, 1 slider, 2 fixed
    joint_parent: np.ndarray  # body index, -1 world
    joint_child: np.ndarray
    joint_anchor: np.ndarray  # (nj, 3) world
    joint_axis: np.ndarray  # (nj, 3) world
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    joint_effort: np.ndarray
    joint_limited: np.ndarray  # int
    joint_motor: np.ndarray  # motor index or -1
    base_body: int
    lift: float  # m added to every z so the lowest collision point is `clearance` above the floor
    subtree: tuple  # links of the base's subtree: the robot's centre of mass
    link_offset: np.ndarray  # (nb, 3) link frame origin relative to the body (COM) frame, body frame
    link_rotation: np.ndarray  # (nb, 3, 3) link frame orientation relative to the body frame


def load_robot(urdf: Path, world):
    """The URDF's tree (checked against ``world``) and its rigid model lifted for that world."""
    from .base import check_world_matches
    from .urdf_info import read_tree

    tree = read_tree(urdf)
    check_world_matches(urdf, world, tree)
    return tree, rigid_model(urdf, tree.actuated, tree.base, drop=world.drop)


def rigid_model(path: Path, actuated: tuple, base: str, clearance: float = 1e-3, drop: float = 0.0) -> RigidModel:
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True,
                                  build_collision_scene_graph=False)
    except Exception as exc:  # noqa: BLE001 - yourdfpy raises many kinds
        raise BackendError(f"{path}: could not parse the URDF: {exc}") from None
    robot = urdf.robot
    root = urdf.base_link

    def world_T(link: str) -> np.ndarray:
        return np.eye(4) if link == root else urdf.get_transform(link, root)

    links = [l for l in robot.links if l.inertial is not None and l.inertial.mass > 0]
    index = {l.name: i for i, l in enumerate(links)}
    nb = len(links)
    body_T = np.zeros((nb, 4, 4))
    mass, inertia, link_offset, link_rotation = np.zeros(nb), np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros(
        (nb, 3, 3))
    for i, l in enumerate(links):
        origin = l.inertial.origin if l.inertial.origin is not None else np.eye(4)
        link_offset[i] = -origin[:3, :3].T @ origin[:3, 3]
        link_rotation[i] = origin[:3, :3].T
        body_T[i] = world_T(l.name) @ origin
        mass[i] = l.inertial.mass
        inertia[i] = l.inertial.inertia
    g_body, g_size, g_T = [], [], []
    for l in links:
        for c in l.collisions:
            if c.geometry.box is None:
                raise BackendError(f"{path}: link '{l.name}': the ODE adapter supports box collisions only")
            origin = c.origin if c.origin is not None else np.eye(4)
            g_body.append(index[l.name])
            g_size.append(np.asarray(c.geometry.box.size, float))
            g_T.append(np.linalg.inv(body_T[index[l.name]]) @ world_T(l.name) @ origin)
    # Lift: the lowest box corner at `clearance` above z = 0.
    signs = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5) for sz in (-.5, .5)])
    lowest = np.inf
    for b, size, T in zip(g_body, g_size, g_T):
        W = body_T[b] @ T
        corners = W[:3, 3] + (signs * size) @ W[:3, :3].T
        lowest = min(lowest, corners[:, 2].min())
    lift = clearance - lowest + drop
    body_T[:, 2, 3] += lift
    # Joints, and the subtree of the base for the centre of mass.
    children = {}
    jn, jt, jp, jc, ja, jx, lo, hi, eff, lim, mot = ([] for _ in range(11))
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j.child)
        if j.child not in index:
            raise BackendError(f"{path}: joint '{j.name}': child link '{j.child}' has no mass")
        kind = {"revolute": 0, "continuous": 0, "prismatic": 1, "fixed": 2}.get(j.type)
        if kind is None:
            raise BackendError(f"{path}: joint '{j.name}': type '{j.type}' is not supported")
        T = world_T(j.parent) @ (j.origin if j.origin is not None else np.eye(4))
        T[2, 3] += lift
        axis = np.asarray(j.axis if j.axis is not None else [1.0, 0, 0], float)
        jn.append(j.name)
        jt.append(kind)
        jp.append(index.get(j.parent, -1))
        jc.append(index[j.child])
        ja.append(T[:3, 3])
        jx.append(T[:3, :3] @ axis / np.linalg.norm(axis))
        limited = j.type in ("revolute", "prismatic") and j.limit is not None
        lo.append(j.limit.lower if limited else 0.0)
        hi.append(j.limit.upper if limited else 0.0)
        eff.append(j.limit.effort if j.limit is not None and j.limit.effort is not None else 0.0)
        lim.append(int(limited))
        mot.append(actuated.index(j.name) if j.name in actuated else -1)
    subtree, stack = set(), [base]
    while stack:
        link = stack.pop()
        subtree.add(link)
        stack.extend(children.get(link, []))
    weight = np.array([mass[i] if l.name in subtree else 0.0 for i, l in enumerate(links)])
    arr = lambda x, dt=float: np.ascontiguousarray(np.asarray(x, dtype=dt))  # noqa: E731
    return RigidModel(
        [l.name for l in links], arr(mass), arr(inertia),
        arr(body_T[:, :3, 3]), quat_from_matrices(body_T[:, :3, :3]), arr(weight),
        arr(g_body, np.int32), arr(g_size).reshape(-1, 3), arr([T[:3, 3] for T in g_T]).reshape(-1, 3),
        quat_from_matrices(np.array(g_T).reshape(-1, 4, 4)[:, :3, :3]).reshape(-1, 4),
        jn, arr(jt, np.int32), arr(jp, np.int32), arr(jc, np.int32), arr(ja).reshape(-1, 3),
        arr(jx).reshape(-1, 3), arr(lo), arr(hi), arr(eff), arr(lim, np.int32), arr(mot, np.int32),
        index[base], float(lift), tuple(l.name for l in links if l.name in subtree), arr(link_offset),
        arr(link_rotation),
    )
