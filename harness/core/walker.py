"""The walker rule (version 2) and the foot measures it and the fitness read.

A walker, in the sense a biomechanist would accept: it stays up all episode and ends at
standing height, goes forward >= 1 m in total and >= 0.3 m in each half, its hips
alternate (the sign of left hip - right hip changes >= 4 times), its stance feet are
planted (each foot's median stance slip <= 0.1 m/s) and both legs step (each foot lifts
off and lands >= 3 times, each hip moves through >= 0.25 rad: no prop leg).

Feet are read from the link frames: a foot's ground point is the lowest corner of its
collision boxes. Stance: that point within ``contact_height`` of the floor (z = 0 on every
engine, slopes included). Slip: the horizontal speed of the ground point between two
consecutive stance samples, median over the episode. A step: the ground point rises above
``step_clearance`` and comes back to stance (hysteresis between the two heights, so a
buzzing foot in contact counts nothing).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from backends.common import quat_to_matrix
from robots.rigid import link_transforms, lowest_points

WALKER_RULE_VERSION = 2  # the default; version 3 (a walk by biomechanics' definition) is selectable
WALKER_RULES = (2, 3)
# The rule's terms, in the order they are checked and reported (``walker_failures``); version 3
# adds: the gait is a walk (harness.core.gaits), the step times are symmetric, the trunk is
# upright, the speed is a walking one (Froude number).
TERMS = ("diverged", "fell", "height", "distance", "halves", "alternation", "slip", "steps", "hip_range")
TERMS_V3 = TERMS + ("class", "step_symmetry", "trunk", "froude")


def terms(version: int) -> tuple:
    """The terms of walker rule ``version``."""
    return TERMS_V3 if version >= 3 else TERMS


@dataclass(frozen=True)
class WalkerRule:
    """The only definition of walking that counts; its version is stored with every result."""

    min_distance: float = 1.0  # m in the whole episode
    min_half_distance: float = 0.3  # m in each half
    max_height_error: float = 0.1  # m, |final base height - standing base height|
    min_hip_sign_changes: int = 4  # of (left hip - right hip)
    hip_deadband: float = 0.05  # rad of hysteresis when counting sign changes
    max_stance_slip: float = 0.1  # m/s, each foot's median
    min_steps: int = 3  # lift-offs followed by touch-downs, each foot
    min_hip_range: float = 0.25  # rad, max - min of each hip angle over the episode
    contact_height: float = 0.005  # m: a foot's ground point below this is in stance
    step_clearance: float = 0.01  # m: a lift-off counts once the ground point rises above this
    version: int = WALKER_RULE_VERSION


def sign_changes(signal: np.ndarray, deadband: float) -> np.ndarray:
    """Sign changes along the last axis of (..., T), ignoring excursions within +-deadband."""
    s = np.where(signal > deadband, 1, np.where(signal < -deadband, -1, 0))
    # Carry the last nonzero sign forward over the dead band, then count flips.
    idx = np.where(s != 0, np.arange(s.shape[-1]), 0)
    np.maximum.accumulate(idx, axis=-1, out=idx)
    held = np.take_along_axis(s, idx, axis=-1)
    flips = (held[..., 1:] != held[..., :-1]) & (held[..., :-1] != 0)
    return flips.sum(axis=-1)


@dataclass(frozen=True)
class FootGeometry:
    """A foot link's collision shapes in its link frame: the corners and hull vertices of its
    boxes and meshes (P, 3), and its round shapes (spheres, cylinders, capsules) with their
    origins."""

    points: np.ndarray
    round: tuple  # (Shape, (4, 4) origin in the link frame)


def foot_geometry(robot, feet) -> list:
    """Each foot link's FootGeometry."""
    out = []
    for name in feet:
        shapes = robot.shapes(name)
        pts = [(s.origin[:3, :3] @ s.points.T).T + s.origin[:3, 3] for s in shapes if s.points is not None]
        out.append(
            FootGeometry(
                np.concatenate(pts) if pts else np.zeros((0, 3)),
                tuple((s, s.origin) for s in shapes if s.points is None),
            )
        )
    return out


def leg_length(robot, feet, hips, geometry) -> float | None:
    """The leg length standing, for the Froude number: the mean over the legs of the height of
    the hip joint above its foot's lowest collision point, at the zero pose (None if not
    positive: no leg to speak of)."""
    frames = link_transforms(robot)
    lengths = []
    for foot, hip, geo in zip(feet, hips, geometry):
        T = frames[foot]
        lows = [(T[:3, :3] @ geo.points.T).T[:, 2] + T[2, 3]] if len(geo.points) else []
        for shape, origin in geo.round:
            R, p = T[:3, :3] @ origin[:3, :3], T[:3, 3] + T[:3, :3] @ origin[:3, 3]
            lows.append(np.atleast_1d(lowest_points(shape, R, p)[..., 2]))
        lengths.append(frames[robot.joint(hip).child][2, 3] - min(np.min(x) for x in lows))
    length = float(np.mean(lengths)) if lengths else 0.0
    return length if length > 0 else None


def ground_points(link_pos: np.ndarray, link_quat: np.ndarray, feet: list) -> np.ndarray:
    """link_pos (..., F, 3) and link_quat (..., F, 4) of the foot links -> (..., F, 3): each
    foot's lowest collision point (NaN where the frames are: a diverged episode)."""
    q = link_quat.reshape(-1, 4)
    good = np.all(np.isfinite(q), axis=1) & (np.linalg.norm(np.nan_to_num(q), axis=1) > 0)
    q = np.where(good[:, None], q, [1.0, 0.0, 0.0, 0.0])
    R = quat_to_matrix(q).reshape(link_quat.shape[:-1] + (3, 3))
    out = np.empty(link_pos.shape)
    for f, geo in enumerate(feet):
        Rf, pf = R[..., f, :, :], link_pos[..., f, :]
        candidates = []
        if len(geo.points):
            world = pf[..., None, :] + np.einsum("...ij,cj->...ci", Rf, geo.points)
            low = np.argmin(world[..., 2], axis=-1)
            candidates.append(np.take_along_axis(world, low[..., None, None], axis=-2)[..., 0, :])
        for shape, T in geo.round:
            candidates.append(lowest_points(shape, Rf @ T[:3, :3], pf + np.einsum("...ij,j->...i", Rf, T[:3, 3])))
        if len(candidates) == 1:
            out[..., f, :] = candidates[0]
        else:
            stack = np.stack(candidates, axis=-2)
            low = np.argmin(stack[..., 2], axis=-1)
            out[..., f, :] = np.take_along_axis(stack, low[..., None, None], axis=-2)[..., 0, :]
    return out


def ground_heights(link_pos: np.ndarray, link_quat: np.ndarray, feet: list) -> np.ndarray:
    """(n, F, 3) and (n, F, 4) -> (n, F): the height of each foot's lowest collision point, as
    ground_points' z (equal to rounding), for the closed loop's contact sensor at every control
    step: a foot of corner points (boxes, meshes) needs only the third row of its rotation,
    (2 (xz - wy), 2 (yz + wx), w^2 - x^2 - y^2 + z^2) / |q|^2, not the whole matrix; round
    shapes take ground_points' path."""
    if any(geo.round for geo in feet):
        return ground_points(link_pos, link_quat, feet)[..., 2]
    w, x, y, z = link_quat[..., 0], link_quat[..., 1], link_quat[..., 2], link_quat[..., 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = 1.0 / (w * w + x * x + y * y + z * z)
    row = np.empty(link_quat.shape[:-1] + (3,))
    row[..., 0], row[..., 1], row[..., 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z
    row *= scale[..., None]
    out = np.empty(link_pos.shape[:-1])
    for f, geo in enumerate(feet):
        out[..., f] = link_pos[..., f, 2] + (row[..., f, :] @ geo.points.T).min(axis=-1)
    return out


@dataclass
class FootStats:
    """Per individual and foot, (B, F): median stance slip (m/s, NaN without two consecutive
    stance samples), complete steps, and the fraction of the scored samples in stance; flight
    (B,): the fraction of the scored samples with no foot in stance (0 for a walk, which always
    has a foot down; a run or a hop spends time in the air)."""

    slip: np.ndarray
    steps: np.ndarray
    duty: np.ndarray
    flight: np.ndarray


def foot_stats(points: np.ndarray, scored: np.ndarray, dt: float, rule: WalkerRule) -> FootStats:
    """points (B, S, F, 3) ground points; scored (B, S) the samples that count (before a fall)."""
    z = points[..., 2]
    stance = (z < rule.contact_height) & scored[:, :, None]
    both = stance[:, 1:] & stance[:, :-1]
    speed = np.linalg.norm(np.diff(points[..., :2], axis=1), axis=-1) / dt
    with warnings.catch_warnings():  # a foot never in stance has no slip: NaN, not a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        slip = np.nanmedian(np.where(both, speed, np.nan), axis=1)
    # Steps: hysteresis between contact_height and step_clearance, held after the last scored sample.
    mid = 0.5 * (rule.contact_height + rule.step_clearance)
    last = np.maximum(scored.sum(axis=1) - 1, 0)
    held = np.where(scored[:, :, None], z, z[np.arange(len(z)), last][:, None, :])
    flips = sign_changes(np.moveaxis(held - mid, 1, -1), 0.5 * (rule.step_clearance - rule.contact_height))
    n = np.maximum(scored.sum(axis=1), 1)
    duty = stance.sum(axis=1) / n[:, None]
    flight = (scored & ~stance.any(axis=2)).sum(axis=1) / n
    return FootStats(slip, flips // 2, duty, flight)


def failures(
    rule: WalkerRule,
    *,
    diverged,
    fell,
    height_error,
    distance,
    halves,
    hip_changes,
    feet: FootStats,
    hip_range,
    version: int | None = None,
    gait_class=None,
    gait=None,
    gait_rule=None,
) -> np.ndarray:
    """(B, len(terms(version))) bool: which terms of the rule (``version``, default the rule's)
    each individual fails; version 3 reads ``gait_class`` (B,), ``gait`` (gaits.GaitMeasures)
    and ``gait_rule`` (gaits.GaitRule). An undefined measure (NaN) fails its term."""
    version = rule.version if version is None else version
    slip = np.nan_to_num(feet.slip, nan=0.0)  # no stance at all fails 'steps', not 'slip'
    cols = {
        "diverged": diverged,
        "fell": fell,
        "height": ~(height_error <= rule.max_height_error),
        "distance": ~(distance >= rule.min_distance),
        "halves": ~np.all(halves >= rule.min_half_distance, axis=1),
        "alternation": hip_changes < rule.min_hip_sign_changes,
        "slip": np.any(slip > rule.max_stance_slip, axis=1),
        "steps": np.any(feet.steps < rule.min_steps, axis=1),
        "hip_range": np.any(hip_range < rule.min_hip_range, axis=1),
    }
    if version >= 3:
        cols.update(
            {
                "class": np.array([c != "walk" for c in gait_class], bool),
                "step_symmetry": ~(gait.step_time_si <= gait_rule.max_step_time_si),
                "trunk": ~(gait.mean_pitch <= gait_rule.max_mean_pitch),
                "froude": ~(gait.froude <= gait_rule.max_froude),
            }
        )
    return np.stack([np.asarray(cols[t], bool) for t in terms(version)], axis=1)
