"""Gaits named as biomechanics names them, from the feet's contacts, up to the fall.

Measures, per episode (``GaitMeasures``), from each foot's ground point (the walker rule's:
stance below ``contact_height``, a step a rise above ``step_clearance`` and a return) over the
scored samples:

- duty factor per foot: the share of the samples in stance; flight: the share with no foot
  down; double support: the share with every foot down;
- touchdowns per foot (the walker rule's steps); step time: from one foot's touchdown to the
  other foot's next one, averaged per foot (the step that foot ends); step length: the forward
  distance from the other foot's ground point to the landing foot's at its touchdown;
- symmetry indices SI = |X_a - X_b| / |0.5 (X_a + X_b)| of the two feet's step times and
  step lengths (Herzog et al. 1989; ~10 % is the usual cut-off for a symmetric gait; a step
  length is negative when the foot lands behind the other);
- the touchdown phase: where a second foot's touchdown falls in the first foot's stride (the
  circular mean over its touchdowns, in [0, 1): 0.5 alternate, 0 together);
- trunk pitch: the base's tilt from vertical, mean and max;
- Froude number Fr = v^2 / (g L), v the mean forward speed, L the leg length standing (hip
  joint to the floor): walk-to-run near 0.5 (Kram, Domingo and Ferris 1997), the
  inverted-pendulum limit of walking 1.

Classes (``CLASSES``), tried in this order:

- ``diverged``: the engine blew up before the fall; ``fall``: the fall rule ended it;
- ``stand``: a foot takes fewer than the walker rule's ``min_steps`` steps and the base goes
  less than its ``min_half_distance``; ``shuffle``: the same feet, but it goes further (it
  slides or scoots instead of stepping);
- ``hop``: the feet touch down together (touchdown phase within ``hop_phase`` of 0);
- ``walk``: no flight (at most ``max_flight``) and every foot's duty factor >= 0.5, so that
  there is double support between steps (the literature's walk);
- ``limp``: no flight, but a foot's duty factor below 0.5: one leg carries the body while the
  other touches down briefly (an asymmetric walk, clinical gait analysis's limp);
- ``run``: flight, no double support (at most ``max_flight``) and every duty factor < 0.5;
- ``skip``: flight mixed with double support, or one foot's duty >= 0.5 and another's below
  (Minetti 1998: an asymmetric gait mixing walking's double support and running's flight).

The tolerance on "no flight" is what the read-out resolves, not a fit: a contact is read
once per 10 ms control sample, and a change of support at a step can leave one sample with
both ground points above the 5 mm contact height; one such sample per 0.5 s step is 2 % of
the samples (``max_flight`` 0.02). The main job's champion flies 12-15 % of the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CLASSES = ("walk", "limp", "run", "skip", "hop", "shuffle", "stand", "fall", "diverged")


@dataclass(frozen=True)
class GaitRule:
    """The thresholds of the classes and of walker rule version 3's extra terms."""

    max_flight: float = 0.02  # share of samples: one 10 ms sample per 0.5 s step (see above)
    min_duty: float = 0.5  # each foot's duty factor in a walk (double support between steps)
    hop_phase: float = 0.125  # touchdown phase within this of 0 (45 degrees of the stride): together
    max_step_time_si: float = 0.25  # walker rule v3: step-time symmetry index
    max_mean_pitch: float = 0.5  # rad, walker rule v3: mean trunk pitch (bent-over walking studies go to 0.7)
    max_froude: float = 0.5  # walker rule v3: the walk-to-run transition (Kram, Domingo and Ferris 1997)


@dataclass
class GaitMeasures:
    """Per episode (B,) or per episode and foot (B, F); NaN where a measure is undefined (a
    step time without touchdowns of both feet, a Froude number without a leg length)."""

    duty: np.ndarray  # (B, F)
    flight: np.ndarray
    double_support: np.ndarray
    touchdowns: np.ndarray  # (B, F)
    step_time: np.ndarray  # (B, F) s, mean time to this foot's touchdown from the other's last
    step_length: np.ndarray  # (B, F) m, mean forward distance of this foot ahead of the other at its touchdown
    step_time_si: np.ndarray
    step_length_si: np.ndarray
    phase: np.ndarray  # second foot's touchdowns in the first foot's stride, circular mean in [0, 1)
    mean_pitch: np.ndarray  # rad
    max_pitch: np.ndarray  # rad
    speed: np.ndarray  # m/s, forward, up to the fall
    froude: np.ndarray

    def row(self, i: int) -> dict:
        def num(v):
            return None if not np.isfinite(v) else float(v)

        return {
            "duty_factor": [num(v) for v in self.duty[i]],
            "flight": num(self.flight[i]),
            "double_support": num(self.double_support[i]),
            "touchdowns": [int(v) for v in self.touchdowns[i]],
            "step_time": [num(v) for v in self.step_time[i]],
            "step_length": [num(v) for v in self.step_length[i]],
            "step_time_si": num(self.step_time_si[i]),
            "step_length_si": num(self.step_length_si[i]),
            "touchdown_phase": num(self.phase[i]),
            "mean_pitch": num(self.mean_pitch[i]),
            "max_pitch": num(self.max_pitch[i]),
            "speed": num(self.speed[i]),
            "froude": num(self.froude[i]),
        }


def symmetry_index(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| / |0.5 (a + b)|, NaN where either is undefined or their mean is 0 (a signed step
    length, a foot landing behind the other, counts as what it is: far from symmetric)."""
    mean = np.abs(0.5 * (a + b))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mean > 0, np.abs(a - b) / np.where(mean > 0, mean, 1.0), np.nan)


def touchdown_mask(z: np.ndarray, scored: np.ndarray, contact_height: float, clearance: float) -> np.ndarray:
    """(B, S, F) bool: the samples where a foot's ground point height z (B, S, F) comes back below
    ``contact_height`` after rising above ``clearance`` (the walker rule's step), scored ones only."""
    state = np.where(z > clearance, 1, np.where(z < contact_height, -1, 0))
    idx = np.where(state != 0, np.arange(z.shape[1])[None, :, None], 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    held = np.take_along_axis(state, idx, axis=1)  # the last state outside the band, carried over it
    down = np.zeros(z.shape, bool)
    down[:, 1:] = (held[:, 1:] == -1) & (held[:, :-1] == 1)
    return down & scored[:, :, None]


def _steps(times_a, times_b, x_a, x_b, dt):
    """Mean step time and length of the steps foot a ends (a's touchdowns after one of b's)."""
    if len(times_a) == 0 or len(times_b) == 0:
        return np.nan, np.nan
    prior = np.searchsorted(times_b, times_a, side="left") - 1  # b's last touchdown before each of a's
    ok = prior >= 0
    if not ok.any():
        return np.nan, np.nan
    t = (times_a[ok] - times_b[prior[ok]]) * dt
    return float(t.mean()), float(np.mean(x_a[times_a[ok]] - x_b[times_a[ok]]))


def _phase(times_a, times_b) -> float:
    """Where b's touchdowns fall in a's strides: circular mean of (t_b - t_a0) / (t_a1 - t_a0)."""
    if len(times_a) < 2 or len(times_b) == 0:
        return np.nan
    k = np.searchsorted(times_a, times_b, side="right") - 1
    ok = (k >= 0) & (k < len(times_a) - 1)
    if not ok.any():
        return np.nan
    frac = (times_b[ok] - times_a[k[ok]]) / (times_a[k[ok] + 1] - times_a[k[ok]])
    angle = np.angle(np.mean(np.exp(2j * np.pi * frac)))
    return float((angle / (2 * np.pi)) % 1.0)


def measure(
    points: np.ndarray,
    scored: np.ndarray,
    dt: float,
    contact_height: float,
    clearance: float,
    distance: np.ndarray,
    pitch: np.ndarray,
    leg_length: float | None = None,
    gravity: float = 9.81,
) -> GaitMeasures:
    """points (B, S, F, 3) the feet's ground points; scored (B, S) the samples that count (up to,
    not at, a fall); distance (B,) forward, up to the fall; pitch (B, S) the trunk's tilt (rad);
    leg_length: hip joint to floor, standing (m; None: no Froude number)."""
    B, S, F = points.shape[:3]
    z = points[..., 2]
    stance = (z < contact_height) & scored[:, :, None]
    n = np.maximum(scored.sum(axis=1), 1)
    duty = stance.sum(axis=1) / n[:, None]
    flight = (scored & ~stance.any(axis=2)).sum(axis=1) / n
    double = (scored & stance.all(axis=2)).sum(axis=1) / n
    down = touchdown_mask(z, scored, contact_height, clearance)
    step_time, step_length = np.full((B, F), np.nan), np.full((B, F), np.nan)
    phase = np.full(B, np.nan)
    if F == 2:
        for b in range(B):
            t0, t1 = np.flatnonzero(down[b, :, 0]), np.flatnonzero(down[b, :, 1])
            x0, x1 = points[b, :, 0, 0], points[b, :, 1, 0]
            step_time[b, 0], step_length[b, 0] = _steps(t0, t1, x0, x1, dt)
            step_time[b, 1], step_length[b, 1] = _steps(t1, t0, x1, x0, dt)
            phase[b] = _phase(t0, t1)
    seconds = np.maximum(scored.sum(axis=1) - 1, 1) * dt
    speed = distance / seconds
    froude = speed**2 / (gravity * leg_length) if leg_length else np.full(B, np.nan)
    tilt = np.where(scored, pitch, 0.0)
    return GaitMeasures(
        duty=duty,
        flight=flight,
        double_support=double,
        touchdowns=down.sum(axis=1),
        step_time=step_time,
        step_length=step_length,
        step_time_si=symmetry_index(step_time[:, 0], step_time[:, -1]) if F == 2 else np.full(B, np.nan),
        step_length_si=symmetry_index(step_length[:, 0], step_length[:, -1]) if F == 2 else np.full(B, np.nan),
        phase=phase,
        mean_pitch=tilt.sum(axis=1) / n,
        max_pitch=tilt.max(axis=1),
        speed=speed,
        froude=froude,
    )


def classify(
    m: GaitMeasures,
    *,
    fell: np.ndarray,
    diverged: np.ndarray,
    distance: np.ndarray,
    steps: np.ndarray,
    min_steps: int,
    min_distance: float,
    rule: GaitRule = GaitRule(),
) -> list[str]:
    """Each episode's class (``CLASSES``, in the order of the module's definitions); steps (B, F):
    the walker rule's complete steps per foot."""
    out = []
    for b in range(len(fell)):
        duty = m.duty[b]
        if diverged[b]:
            c = "diverged"
        elif fell[b]:
            c = "fall"
        elif np.any(steps[b] < min_steps):
            c = "stand" if abs(distance[b]) < min_distance else "shuffle"
        elif np.isfinite(m.phase[b]) and min(m.phase[b], 1.0 - m.phase[b]) <= rule.hop_phase:
            c = "hop"
        elif m.flight[b] <= rule.max_flight:
            c = "walk" if np.all(duty >= rule.min_duty) else "limp"
        elif m.double_support[b] <= rule.max_flight and np.all(duty < rule.min_duty):
            c = "run"
        else:
            c = "skip"
        out.append(c)
    return out
