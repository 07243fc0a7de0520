"""Trajectory -> fitness with its terms, the fall rule, divergence and the walker classifier.

Works on read-outs only (base pose, centre of mass, joint angles): no engine API.
The forward axis is +x of the floor (along the slope when there is one).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backends.base import Trajectory

from .config import FitnessConfig

ABSURD_POSITION = 1e3  # m: any read-out beyond this is a blow-up
ABSURD_SPEED = 50.0  # m/s of the base between two samples


@dataclass(frozen=True)
class WalkerRule:
    """The only definition of walking that counts (issue 2)."""

    min_distance: float = 1.0  # m in the whole episode
    min_half_distance: float = 0.3  # m in each half
    max_height_error: float = 0.1  # m, |final base height - standing base height|
    min_hip_sign_changes: int = 4  # of (left hip - right hip)
    hip_deadband: float = 0.05  # rad of hysteresis when counting sign changes


WORST_FITNESS = -1.0  # a diverged individual: below anything a finite episode can score (>= 0)


def tilt(quat: np.ndarray) -> np.ndarray:
    """Angle (rad) between the base's z axis and the world's z axis; quat (..., 4) w,x,y,z."""
    x, y = quat[..., 1], quat[..., 2]
    zz = 1.0 - 2.0 * (x * x + y * y)
    return np.arccos(np.clip(zz, -1.0, 1.0))


def sign_changes(signal: np.ndarray, deadband: float) -> np.ndarray:
    """Sign changes along the last axis of (..., T), ignoring excursions within +-deadband."""
    s = np.where(signal > deadband, 1, np.where(signal < -deadband, -1, 0))
    # Carry the last nonzero sign forward over the dead band, then count flips.
    idx = np.where(s != 0, np.arange(s.shape[-1]), 0)
    np.maximum.accumulate(idx, axis=-1, out=idx)
    held = np.take_along_axis(s, idx, axis=-1)
    flips = (held[..., 1:] != held[..., :-1]) & (held[..., :-1] != 0)
    return flips.sum(axis=-1)


@dataclass
class Scores:
    """Per-individual results, each an array of shape (B,)."""

    fitness: np.ndarray
    distance: np.ndarray  # m, base forward displacement up to the fall (or the end)
    fell: np.ndarray  # bool
    fall_time: np.ndarray  # s (duration when it did not fall)
    low_fraction: np.ndarray  # fraction of the episode with the com below low_height
    diverged: np.ndarray  # bool
    reasons: list
    walker: np.ndarray  # bool, WalkerRule
    hip_sign_changes: np.ndarray
    half_distances: np.ndarray  # (B, 2)
    height_error: np.ndarray  # m

    def row(self, i: int) -> dict:
        return {
            "fitness": float(self.fitness[i]), "distance": float(self.distance[i]), "fell": bool(self.fell[i]),
            "fall_time": float(self.fall_time[i]), "low_fraction": float(self.low_fraction[i]),
            "diverged": bool(self.diverged[i]), "status": self.reasons[i] or "ok",
            "walker": bool(self.walker[i]), "hip_sign_changes": int(self.hip_sign_changes[i]),
            "half_distances": [float(v) for v in self.half_distances[i]],
            "height_error": float(self.height_error[i]),
        }


def score(traj: Trajectory, cfg: FitnessConfig, hip_index: tuple, rule: WalkerRule = WalkerRule()) -> Scores:
    B, T = traj.batch, traj.steps
    duration = T * traj.dt
    pos, com = traj.base_pos, traj.com
    # Divergence: the engine's own flags, non-finite or absurd read-outs.
    with np.errstate(invalid="ignore"):
        finite = np.all(np.isfinite(pos), axis=(1, 2)) & np.all(np.isfinite(com), axis=(1, 2)) & \
            np.all(np.isfinite(traj.joint_pos), axis=(1, 2))
        safe_pos = np.nan_to_num(pos, nan=np.inf)
        absurd = np.any(np.abs(safe_pos) > ABSURD_POSITION, axis=(1, 2))
        speed = np.linalg.norm(np.diff(safe_pos, axis=1), axis=2) / traj.dt
        absurd |= np.any(~(speed < ABSURD_SPEED), axis=1)
    diverged = traj.diverged | ~finite | absurd
    reasons = [
        (traj.reasons[i] if traj.reasons and traj.reasons[i] else
         "non-finite state" if not finite[i] else "absurd state" if absurd[i] else "") if diverged[i] else ""
        for i in range(B)
    ]
    pos = np.where(diverged[:, None, None], 0.0, pos)
    com = np.where(diverged[:, None, None], 0.0, com)
    quat = np.where(diverged[:, None, None], np.array([1.0, 0, 0, 0]), traj.base_quat)
    # Fall rule.
    com_z0 = com[:, :1, 2]
    down = (com[:, :, 2] < cfg.fall_height * com_z0) | (tilt(quat) > cfg.fall_tilt)
    fell = np.any(down, axis=1)
    end = np.where(fell, np.argmax(down, axis=1), T)
    fall_time = end * traj.dt
    rows = np.arange(B)
    distance = pos[rows, end, 0] - pos[:, 0, 0]
    alive = end / T
    low = com[:, :, 2] < cfg.low_height * com_z0
    low_fraction = low[:, 1:].mean(axis=1)
    # Walker classifier.
    mid = T // 2
    halves = np.stack([pos[:, mid, 0] - pos[:, 0, 0], pos[:, T, 0] - pos[:, mid, 0]], axis=1)
    height_error = np.abs(pos[:, T, 2] - pos[:, 0, 2])
    hips = traj.joint_pos[:, :, hip_index[0]] - traj.joint_pos[:, :, hip_index[1]]
    changes = sign_changes(np.nan_to_num(hips), rule.hip_deadband)
    survival = np.where(fell, cfg.fall_factor * alive, 1.0)
    upright = np.maximum(0.0, 1.0 - cfg.low_penalty * low_fraction)
    stepping = np.minimum(1.0, (1.0 + changes) / (1.0 + cfg.alternation_target))
    credited = distance if cfg.progress == "total" else np.where(fell, distance, 2.0 * halves.min(axis=1))
    tol = cfg.end_height_tolerance
    posture = np.clip(2.0 - height_error / tol, 0.0, 1.0) if tol > 0 else 1.0
    fitness = np.maximum(credited, 0.0) * survival * upright * stepping * posture + cfg.alive_bonus * alive
    fitness = np.where(diverged, WORST_FITNESS, fitness)
    walker = (~diverged & ~fell & (height_error <= rule.max_height_error)
              & (pos[:, T, 0] - pos[:, 0, 0] >= rule.min_distance)
              & np.all(halves >= rule.min_half_distance, axis=1)
              & (changes >= rule.min_hip_sign_changes))
    return Scores(fitness, distance, fell, np.where(fell, fall_time, duration), low_fraction, diverged,
                  reasons, walker, changes, halves, height_error)
