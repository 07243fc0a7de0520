"""Proprioception for the closed loop: read-outs -> sensor values of about [-1, 1].

The same rule on every engine, from what every engine records (``backends.base.Sample``):
- ``q:JOINT``: each actuated joint's angle, 2 (q - mid) / (upper - lower) over its URDF range;
- ``pitch``: the pelvis's pitch (rotation about the world's y axis, forward positive),
  asin(2 (w y - z x)), divided by pi / 2;
- ``pitch_rate``: its change since the last control step, per second, divided by 5 rad/s;
- ``contact:FOOT`` (``proprio+contact`` only): +1 when the foot's ground point (the walker
  rule's: the lowest point of its collision shapes) is within 5 mm of the floor, else -1.
Every value is clipped to [-1, 1]. They enter Eq. 1 as I_i = sum_s v_si s_s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backends.common import arcsin

from .walker import WalkerRule, ground_heights

SENSOR_SETS = ("none", "proprio", "proprio+contact")
PITCH_RATE_SCALE = 5.0  # rad/s
CONTACT_HEIGHT = WalkerRule().contact_height  # m, the walker rule's stance height


def pitch_of(quat: np.ndarray) -> np.ndarray:
    """(..., 4) w, x, y, z -> the rotation about y (rad)."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))


@dataclass(frozen=True)
class SensorMap:
    kind: str
    names: tuple
    mid: np.ndarray  # (J,) joint range centres
    half: np.ndarray  # (J,) joint range half-widths
    feet: tuple = ()  # indices into the Sample's links
    geometry: tuple = ()  # each foot's collision shapes (walker.foot_geometry)

    @classmethod
    def build(cls, kind: str, robot, feet: tuple, geometry: list) -> SensorMap:
        if kind not in SENSOR_SETS:
            raise ValueError(f"sensors must be one of {', '.join(SENSOR_SETS)}, got {kind!r}")
        lo = np.array([l[0] for l in robot.limits])
        hi = np.array([l[1] for l in robot.limits])
        names = ([f"q:{j}" for j in robot.actuated] + ["pitch", "pitch_rate"]) if kind != "none" else []
        contact = kind == "proprio+contact"
        if contact:
            names += [f"contact:{f}" for f in feet]
        return cls(
            kind,
            tuple(names),
            (lo + hi) / 2,
            np.maximum((hi - lo) / 2, 1e-9),
            tuple(robot.subtree.index(f) for f in feet) if contact else (),
            tuple(geometry) if contact else (),
        )

    @property
    def count(self) -> int:
        return len(self.names)

    def read(self, sample, previous_pitch: np.ndarray | None, dt: float):
        """(n, S) sensor values and the pitch (n,) to pass back at the next step."""
        pitch = pitch_of(sample.base_quat)
        prev = np.full_like(pitch, np.nan) if previous_pitch is None else previous_pitch
        with np.errstate(invalid="ignore"):
            rate = np.where(np.isfinite(prev), (pitch - prev) / dt, 0.0)  # 0 at the first step
        J = len(self.mid)
        out = np.empty((len(pitch), self.count))  # filled in place: this runs at every control step
        np.divide(sample.joint_pos - self.mid, self.half, out=out[:, :J])
        np.divide(pitch, np.pi / 2, out=out[:, J])
        np.divide(rate, PITCH_RATE_SCALE, out=out[:, J + 1])
        if self.feet:
            idx = list(self.feet)
            z = ground_heights(sample.link_pos[:, idx], sample.link_quat[:, idx], list(self.geometry))
            out[:, J + 2 :] = np.where(z < CONTACT_HEIGHT, 1.0, -1.0)
        return np.clip(out, -1.0, 1.0, out=out), pitch
