"""The legs of a legged robot, found from its structure (never from joint names): its feet,
each leg's hip (the joint that swings it fore and aft) and the groups of legs that step
together (the walker rule's and the fitness's alternation signal)."""

from __future__ import annotations

import numpy as np

from .rigid import link_transforms


class LegError(ValueError):
    """The robot's legs cannot be found from its structure; the message says what to set."""


def default_feet(robot) -> tuple:
    """The walker rule's feet: the links whose name contains 'foot', else the ends of the
    legs (the base's descendants with collision shapes and no child link), in the robot's
    order."""
    named = tuple(n for n in robot.subtree if "foot" in n.lower() and robot.shapes(n))
    parents = set(robot.parents)
    return named or tuple(n for n in robot.subtree if n != robot.base and n not in parents and robot.shapes(n))


def leg_hips(robot, feet) -> tuple:
    """Per foot, the joint that swings its leg fore and aft: of the actuated joints on the
    chain from the base to the foot, the one nearest the base whose axis (zero pose) is
    within 45 degrees of lateral (y); else the chain's first actuated joint."""
    frames = link_transforms(robot)
    parent_joint = {j.child: j for j in robot.joints}
    hips = []
    for foot in feet:
        chain, link = [], foot
        while link in parent_joint and link != robot.base:
            j = parent_joint[link]
            if j.name in robot.actuated:
                chain.append(j)
            link = j.parent
        chain.reverse()
        if not chain:
            raise LegError(
                f"{robot.path}: foot '{foot}' has no actuated joint between it and the base "
                f"'{robot.base}' (set fitness.foot_links and fitness.hip_joints)"
            )
        lateral = [j for j in chain if abs((frames[j.child][:3, :3] @ j.axis)[1]) >= np.sqrt(0.5)]
        hips.append((lateral or chain)[0].name)
    if len(set(hips)) != len(hips):
        raise LegError(
            f"{robot.path}: feet {', '.join(feet)} share hip joints {', '.join(hips)} "
            f"(set fitness.foot_links and fitness.hip_joints)"
        )
    return tuple(hips)


def alternation_weights(robot, hips) -> np.ndarray:
    """Weights w with (joint angles of ``hips``) @ w the signal whose sign changes count as
    stepping. Legs are grouped by side (y of the hip's anchor at the zero pose: left > 0)
    and, on each side, by rank from the front (x); group (side + rank) mod 2, the mean of
    group 0 minus the mean of group 1: left - right for two legs, the diagonal pairs for
    four (a trot), the alternating tripods for six. One group only: its mean."""
    frames = link_transforms(robot)
    anchor = {j.name: frames[j.parent] @ j.origin for j in robot.joints}
    pos = np.array([anchor[h][:3, 3] for h in hips])
    side = (pos[:, 1] < 0).astype(int)
    group = np.empty(len(hips), int)
    for s in (0, 1):
        idx = np.flatnonzero(side == s)
        order = idx[np.argsort(-pos[idx, 0], kind="stable")]
        group[order] = (s + np.arange(len(order))) % 2
    w = np.zeros(len(hips))
    for g, sign in ((0, 1.0), (1, -1.0)):
        n = int(np.sum(group == g))
        if n:
            w[group == g] = sign / n
    return w
