"""Proprioception for the closed loop: read-outs -> sensor values of about [-1, 1].

The same rule on every engine, from what every engine records (``backends.base.Sample``):
- ``q:JOINT``: each actuated joint's angle, 2 (q - mid) / (upper - lower) over its URDF range;
- ``pitch``: the pelvis's pitch (rotation about the world's y axis, forward positive),
  asin(2 (w y - z x)), divided by pi / 2;
- ``pitch_rate``: its change since the last control step, per second, divided by 5 rad/s;
- ``contact:FOOT`` (``proprio+contact`` and ``proprio+contact+com``): +1 when the foot's ground
  point (the walker rule's: the lowest point of its collision shapes) is within 5 mm of the floor,
  else -1;
- ``com_speed`` (``proprio+contact+com`` only): the centre of mass's forward (x) speed since the
  last control step, divided by sqrt(g L) (a Froude-scaled speed, L the leg length standing);
- ``com_ahead:FOOT`` (``proprio+contact+com`` only): how far the centre of mass is ahead of the
  foot link's origin along x, divided by L. These two are what SIMBICON's balance feedback places
  the swing foot from (Yin, Loken and van de Panne 2007; the reference walk,
  ``harness.studies.reference``): a network given them can learn that law, one without them cannot.
Every value is clipped to [-1, 1]. They enter Eq. 1 as I_i = sum_s v_si s_s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backends.base import WorldSpec
from backends.common import arcsin

from .walker import WalkerRule, ground_heights

# Each sensor set: (proprioception, foot contact, centre of mass) read or not.
SENSOR_READS = {
    "none": (False, False, False),
    "proprio": (True, False, False),
    "proprio+contact": (True, True, False),
    "proprio+contact+com": (True, True, True),
}
SENSOR_SETS = tuple(SENSOR_READS)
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
    leg: float = 0.0  # the leg length standing (m), for the centre of mass's read-outs; 0: none
    speed_scale: float = 1.0  # sqrt(g L) (m/s), the centre of mass's speed over it is Froude-scaled

    @classmethod
    def build(
        cls, kind: str, robot, feet: tuple, geometry: list, leg: float | None = None, gravity: float = WorldSpec.gravity
    ) -> SensorMap:
        """``leg`` and ``gravity`` (the world's, m/s^2): the centre of mass's scales (``+com`` only)."""
        if kind not in SENSOR_SETS:
            raise ValueError(f"sensors must be one of {', '.join(SENSOR_SETS)}, got {kind!r}")
        lo = np.array([l[0] for l in robot.limits])
        hi = np.array([l[1] for l in robot.limits])
        proprio, contact, com = SENSOR_READS[kind]
        names = [f"q:{j}" for j in robot.actuated] + ["pitch", "pitch_rate"] if proprio else []
        if contact:
            names += [f"contact:{f}" for f in feet]
        if com:
            if not leg:
                raise ValueError(f"sensors {kind!r} need a leg length (hips above the feet); this robot has none")
            names += ["com_speed"] + [f"com_ahead:{f}" for f in feet]
        return cls(
            kind,
            tuple(names),
            (lo + hi) / 2,
            np.maximum((hi - lo) / 2, 1e-9),
            tuple(robot.subtree.index(f) for f in feet) if contact else (),
            tuple(geometry) if contact else (),
            float(leg) if com else 0.0,
            float(np.sqrt(gravity * leg)) if com else 1.0,
        )

    @property
    def count(self) -> int:
        return len(self.names)

    def read(self, sample, previous: np.ndarray | None, dt: float):
        """(n, S) sensor values, and (n, 2) the pitch and the centre of mass's x to pass back as
        ``previous`` at the next step (None or NaN at the first: the rates read 0 there)."""
        pitch, x = pitch_of(sample.base_quat), sample.com[:, 0]
        prev = np.full((len(pitch), 2), np.nan) if previous is None else previous
        with np.errstate(invalid="ignore"):
            rate = np.where(np.isfinite(prev[:, 0]), (pitch - prev[:, 0]) / dt, 0.0)
        J = len(self.mid)
        out = np.empty((len(pitch), self.count))  # filled in place: this runs at every control step
        np.divide(sample.joint_pos - self.mid, self.half, out=out[:, :J])
        np.divide(pitch, np.pi / 2, out=out[:, J])
        np.divide(rate, PITCH_RATE_SCALE, out=out[:, J + 1])
        idx = list(self.feet)
        if idx:
            z = ground_heights(sample.link_pos[:, idx], sample.link_quat[:, idx], list(self.geometry))
            out[:, J + 2 : J + 2 + len(idx)] = np.where(z < CONTACT_HEIGHT, 1.0, -1.0)
        if self.leg:  # the centre of mass's set (it has the contacts' feet too)
            c = J + 2 + len(idx)
            with np.errstate(invalid="ignore"):
                speed = np.where(np.isfinite(prev[:, 1]), (x - prev[:, 1]) / dt, 0.0)
            out[:, c] = speed / self.speed_scale
            out[:, c + 1 :] = (x[:, None] - sample.link_pos[:, idx, 0]) / self.leg
        return np.clip(out, -1.0, 1.0, out=out), np.stack([pitch, x], axis=1)
