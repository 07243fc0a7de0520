"""Trajectory -> fitness with its terms, the fall rule, divergence and the walker classifier.

Works on read-outs only (base pose, centre of mass, joint angles): no engine API.
The forward axis is +x of the floor (along the slope when there is one).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from backends.base import Termination, Trajectory
from backends.common import arccos, is_down, upright_cosine

from . import gaits
from .config import FitnessConfig
from .walker import WalkerRule, failures, foot_stats, sign_changes, terms

# m: any read-out beyond this is a blow-up. Not backends.common.ABSURD (1e6 m): that is where an
# engine stops stepping an episode that has blown up (before floating point overflows); the score
# calls a blow-up much earlier, at a distance no 8 s gait can reach.
ABSURD_POSITION = 1e3
ABSURD_SPEED = 50.0  # m/s of the base between two samples


WORST_FITNESS = -1.0  # a diverged individual: below anything a finite episode can score (>= 0)


def tilt(quat: np.ndarray) -> np.ndarray:
    """Angle (rad) between the base's z axis and the world's z axis; quat (..., 4) w,x,y,z."""
    return arccos(np.clip(upright_cosine(quat), -1.0, 1.0))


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
    failed: np.ndarray  # (B, len(walker.TERMS)) bool: the walker rule's terms each one fails
    stance_slip: np.ndarray  # (B, F) m/s, median per foot (NaN: never two stance samples in a row)
    steps: np.ndarray  # (B, F) complete steps per foot
    hip_range: np.ndarray  # (B, 2) rad
    rule_version: int = 0
    max_tilt: np.ndarray | None = None  # (B,) rad, the pelvis's largest tilt up to the fall (not a rule term)
    antiphase: np.ndarray | None = None  # (B,) the hips' anti-phase share (fitness.antiphase; not a rule term)
    duty: np.ndarray | None = None  # (B, F) each foot's fraction of the scored samples in stance (not a rule term)
    crossing: np.ndarray | None = None  # (B,) the hips' crossing share (fitness.crossing; not a rule term)
    flight: np.ndarray | None = None  # (B,) share of the scored samples with no foot in stance (not a rule term)
    gait_class: list | None = None  # (B,) harness.core.gaits.CLASSES
    gait: gaits.GaitMeasures | None = None  # the measures the class is read from
    walker_v3: np.ndarray | None = None  # (B,) bool: walker rule version 3's verdict, whatever the rule applied
    failed_v3: np.ndarray | None = None  # (B, len(walker.TERMS_V3)) bool
    walk_factor: np.ndarray | None = None  # (B,) walk_factor, whatever the fitness version

    def row(self, i: int) -> dict:
        return {
            "fitness": float(self.fitness[i]),
            "distance": float(self.distance[i]),
            "fell": bool(self.fell[i]),
            "fall_time": float(self.fall_time[i]),
            "low_fraction": float(self.low_fraction[i]),
            "diverged": bool(self.diverged[i]),
            "status": self.reasons[i] or "ok",
            "walker": bool(self.walker[i]),
            "hip_sign_changes": int(self.hip_sign_changes[i]),
            "half_distances": [float(v) for v in self.half_distances[i]],
            "height_error": float(self.height_error[i]),
            "walker_failures": [t for t, f in zip(terms(self.rule_version), self.failed[i]) if f],
            "walker_rule": self.rule_version,
            "stance_slip": [None if not np.isfinite(v) else float(v) for v in self.stance_slip[i]],
            "steps": [int(v) for v in self.steps[i]],
            "hip_range": [float(v) for v in self.hip_range[i]],
            **({} if self.max_tilt is None else {"max_tilt": float(self.max_tilt[i])}),
            **({} if self.antiphase is None else {"antiphase": float(self.antiphase[i])}),
            **(
                {}
                if self.duty is None
                else {
                    "duty_factor": [float(v) for v in self.duty[i]],
                    "duty_balance": float(duty_balance(self.duty[i : i + 1])[0]),
                }
            ),
            **({} if self.crossing is None else {"crossing": float(self.crossing[i])}),
            **({} if self.flight is None else {"flight": float(self.flight[i])}),
            **(
                {}
                if self.gait_class is None
                else {
                    "gait_class": self.gait_class[i],
                    "gait": self.gait.row(i),
                    "walker_v3": bool(self.walker_v3[i]),
                    "walker_v3_failures": [t for t, f in zip(terms(3), self.failed_v3[i]) if f],
                }
            ),
            **({} if self.walk_factor is None else {"walk_factor": float(self.walk_factor[i])}),
        }


def concat_scores(parts: list) -> Scores:
    """Scores of consecutive chunks of one batch, as one (arrays joined along the batch)."""
    out = {}
    for f in dataclasses.fields(Scores):
        values = [getattr(p, f.name) for p in parts]
        if dataclasses.is_dataclass(values[0]):  # GaitMeasures: its arrays joined
            out[f.name] = type(values[0])(
                **{g.name: np.concatenate([getattr(v, g.name) for v in values]) for g in dataclasses.fields(values[0])}
            )
        elif isinstance(values[0], np.ndarray):
            out[f.name] = np.concatenate(values)
        elif isinstance(values[0], list):
            out[f.name] = [v for chunk in values for v in chunk]
        else:
            out[f.name] = values[0]
    return Scores(**out)


def score(
    traj: Trajectory,
    cfg: FitnessConfig,
    hip_index: tuple,
    feet: np.ndarray,
    rule: WalkerRule = WalkerRule(),
    hip_weights=None,
    leg_length: float | None = None,
    gravity: float = 9.81,
    version: int = 3,
) -> Scores:
    """feet (B, T+1, F, 3): each foot's ground point (walker.ground_points); hip_weights:
    the alternation signal is joint_pos[hip_index] @ hip_weights (default: the first hip
    minus the second; robots.legs.alternation_weights for any number of legs); leg_length and
    gravity: the Froude number's L and g (harness.core.gaits; None: no Froude number); version:
    the fitness version (config.FITNESS_VERSIONS; 4 multiplies in ``walk_factor``).

    Every term is read from the samples up to the fall: what a robot does after it has
    fallen, including blowing up, does not count, so an episode that the engine ended at the
    fall (``Trajectory.ended``) scores exactly as the full one."""
    B, T = traj.batch, traj.steps
    duration = T * traj.dt
    k = np.arange(T + 1)
    # Divergence, per sample: non-finite or absurd read-outs (the adapters fill a diverged
    # episode with NaN from the sample where the engine gave up).
    with np.errstate(invalid="ignore"):
        finite = (
            np.all(np.isfinite(traj.base_pos), axis=2)
            & np.all(np.isfinite(traj.com), axis=2)
            & np.all(np.isfinite(traj.joint_pos), axis=2)
        )
        safe_pos = np.nan_to_num(traj.base_pos, nan=np.inf)
        absurd = np.any(np.abs(safe_pos) > ABSURD_POSITION, axis=2)
        speed = np.linalg.norm(np.diff(safe_pos, axis=1), axis=2) / traj.dt
        absurd[:, 1:] |= ~(speed < ABSURD_SPEED)
    bad = ~finite | absurd
    first_bad = np.where(bad.any(axis=1), np.argmax(bad, axis=1), T + 1)
    # Fall rule (the same test the engines apply to end an episode early).
    com_z0 = traj.com[:, :1, 2]
    with np.errstate(invalid="ignore"):
        down = is_down(traj.com[:, :, 2], com_z0, traj.base_quat, Termination(cfg.fall_height, cfg.fall_tilt))
    fell_at = np.where(down.any(axis=1), np.argmax(down, axis=1), T + 1)
    diverged = first_bad <= np.minimum(fell_at, T)  # a blow-up before (or at) the fall
    fell = ~diverged & (fell_at <= T)
    end = np.where(fell, fell_at, T)  # the last sample that counts
    reasons = [
        (
            traj.reasons[i]
            if traj.reasons and traj.reasons[i]
            else "non-finite state"
            if not finite[i, first_bad[i]]
            else "absurd state"
        )
        if diverged[i]
        else ""
        for i in range(B)
    ]
    ok = ~diverged[:, None, None]
    pos = np.where(ok, np.nan_to_num(traj.base_pos), 0.0)
    com = np.where(ok, np.nan_to_num(traj.com), 0.0)
    scored = (k[None] <= end[:, None]) & ~(fell[:, None] & (k[None] == end[:, None]))  # up to, not at, a fall
    rows = np.arange(B)
    distance = pos[rows, end, 0] - pos[:, 0, 0]
    alive = end / T
    low = com[:, :, 2] < cfg.low_height * com[:, :1, 2]
    low_fraction = (low & scored)[:, 1:].sum(axis=1) / np.maximum(scored[:, 1:].sum(axis=1), 1)
    last = np.maximum(np.where(fell, end - 1, end), 0)
    weights = np.array([1.0, -1.0]) if hip_weights is None else np.asarray(hip_weights, float)
    hips = traj.joint_pos[:, :, list(hip_index)] @ weights
    hips = np.where(scored, np.nan_to_num(hips), np.nan_to_num(hips[rows, last])[:, None])  # held after
    changes = sign_changes(hips, rule.hip_deadband)
    hip_angles = np.where(
        scored[:, :, None],
        np.nan_to_num(traj.joint_pos[:, :, list(hip_index)]),
        np.nan_to_num(traj.joint_pos[rows, last][:, None, list(hip_index)]),
    )
    hip_range = hip_angles.max(axis=1) - hip_angles.min(axis=1)
    fs = foot_stats(np.where(ok[..., None], np.nan_to_num(feet), 0.0), scored, traj.dt, rule)
    # The walker rule's terms (a walker never falls; after a fall they hold the fall's sample).
    pos = np.where(k[None, :, None] <= end[:, None, None], pos, pos[rows, end][:, None, :])
    mid = T // 2
    halves = np.stack([pos[:, mid, 0] - pos[:, 0, 0], pos[:, T, 0] - pos[:, mid, 0]], axis=1)
    height_error = np.abs(pos[:, T, 2] - pos[:, 0, 2])
    survival = np.where(fell, cfg.fall_factor * alive, 1.0)
    upright = np.maximum(0.0, 1.0 - cfg.low_penalty * low_fraction)
    stepping = np.minimum(1.0, (1.0 + changes) / (1.0 + cfg.alternation_target)) ** cfg.alternation_power
    # 'halves': the halves of the time up to the end (the fall, or 8 s), so that neither a lunge
    # at the start nor one into a fall at the end earns more than steady progress.
    mid_up = end // 2
    up_halves = np.stack([pos[rows, mid_up, 0] - pos[:, 0, 0], pos[rows, end, 0] - pos[rows, mid_up, 0]], axis=1)
    credited = distance if cfg.progress == "total" else 2.0 * up_halves.min(axis=1)
    tol = cfg.end_height_tolerance
    if tol > 0:  # the mean over the scored samples of clip(2 - |z - z0| / tol, 0, 1)
        per_sample = np.clip(2.0 - np.abs(pos[:, :, 2] - pos[:, :1, 2]) / tol, 0.0, 1.0)
        posture = (per_sample * scored).sum(axis=1) / np.maximum(scored.sum(axis=1), 1)
    else:
        posture = 1.0
    phase = antiphase(hip_angles, scored, weights)
    cross = crossing(hips, scored, rule.hip_deadband)
    legs = _legs(cfg, fs, HipStats(hip_range, phase, cross))
    quat = np.where(ok, np.nan_to_num(traj.base_quat), [1.0, 0.0, 0.0, 0.0])
    pitch = tilt(quat)
    max_tilt = np.where(scored, pitch, 0.0).max(axis=1)
    ground = np.where(ok[..., None], np.nan_to_num(feet), 0.0)
    gait = gaits.measure(
        ground, scored, traj.dt, rule.contact_height, rule.step_clearance, distance, pitch, leg_length, gravity
    )
    walk = walk_factor(gait)
    if version >= 4:
        legs = legs * walk
    fitness = np.maximum(credited, 0.0) * survival * upright * stepping * posture * legs + cfg.alive_bonus * alive
    fitness = np.where(diverged, WORST_FITNESS, fitness)
    classes = gaits.classify(
        gait,
        fell=fell,
        diverged=diverged,
        distance=distance,
        steps=fs.steps,
        min_steps=rule.min_steps,
        min_distance=rule.min_half_distance,
    )
    terms_in = dict(
        diverged=diverged,
        fell=fell,
        height_error=height_error,
        distance=pos[:, T, 0] - pos[:, 0, 0],
        halves=halves,
        hip_changes=changes,
        feet=fs,
        hip_range=hip_range,
        gait_class=classes,
        gait=gait,
        gait_rule=gaits.GaitRule(),
    )
    failed_v3 = failures(rule, version=3, **terms_in)
    # Version 3's terms begin with version 2's, in order: its columns are version 2's verdict too.
    failed = failed_v3[:, : len(terms(rule.version))]
    return Scores(
        fitness,
        distance,
        fell,
        np.where(fell, end * traj.dt, duration),
        low_fraction,
        diverged,
        reasons,
        ~failed.any(axis=1),
        changes,
        halves,
        height_error,
        failed,
        fs.slip,
        fs.steps,
        hip_range,
        rule.version,
        max_tilt,
        phase,
        fs.duty,
        cross,
        fs.flight,
        classes,
        gait,
        ~failed_v3.any(axis=1),
        failed_v3,
        walk,
    )


def antiphase(hip_angles: np.ndarray, scored: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """How much of the hips' motion is alternation about equal angles: var(d) / (mean(d^2) +
    var(s)) over the scored samples, d = hip_angles @ weights (the alternation signal: left -
    right), s = hip_angles @ |weights| (the in-phase signal: left + right). 0 for hips moving
    together (a bound) or held apart (one leg always ahead: mean(d) != 0 with no swing), 1 for
    hips mirroring each other about equal angles (a walk); for two hips of equal amplitude and
    no offset it is (1 - r) / 2, r their correlation; one hip still gives 1/2 less its offset.
    It is what the walker rule's sign-change count (alternation) asks for, made continuous:
    d crosses zero only when its swing outweighs its offset. Shape (B,); 0 where the hips do not
    move at all."""
    n = np.maximum(scored.sum(axis=1), 1)

    def moments(x):
        mean = (x * scored).sum(axis=1) / n
        return mean, (((x - mean[:, None]) ** 2) * scored).sum(axis=1) / n

    d_mean, vd = moments(hip_angles @ weights)
    _, vs = moments(hip_angles @ np.abs(weights))
    total = vd + d_mean**2 + vs
    return np.divide(vd, total, out=np.zeros_like(vd), where=total > 1e-12)


def crossing(signal: np.ndarray, scored: np.ndarray, deadband: float) -> np.ndarray:
    """The alternation signal's time on its rarer side: 2 * min(share above +deadband, share below
    -deadband) over the scored samples, (B, T+1) -> (B,). 1 for a signal spending half its time on
    each side (a walk's hips swinging about equal angles), 0 for one that never leaves one side
    (one leg always ahead: a hobble) or never leaves the dead band. Unlike the anti-phase share it
    cannot be earned without the crossings the walker rule counts (alternation): a signal that is
    ever on both sides has crossed; unlike their count it grows with every sample spent across."""
    n = np.maximum(scored.sum(axis=1), 1)
    above = ((signal > deadband) & scored).sum(axis=1) / n
    below = ((signal < -deadband) & scored).sum(axis=1) / n
    return 2.0 * np.minimum(above, below)


def walk_factor(g: gaits.GaitMeasures, rule: gaits.GaitRule = gaits.GaitRule()) -> np.ndarray:
    """Fitness version 4's factor, (B,): what walker rule version 3 adds to version 2 made a cost,
    as version 3's legs factor made version 2's terms one, each term at the rule's own threshold
    (gaits.GaitRule) and each 1 where the rule is met:
    feet on the ground clip(2 - flight / max_flight, 0, 1) (a walk has a foot down at all times);
    double support min(1, d / min_duty), d the smaller foot's duty factor (each foot down at least
    half the time, so that both are down between steps); even steps clip(2 - SI / max_step_time_si,
    0, 1), SI the step-time symmetry index (1 while it is undefined: a foot that does not step is
    the stepping factors' to price); upright trunk clip(2 - p / max_mean_pitch, 0, 1), p the mean
    pitch. The upper bounds follow the slip factor's law (full credit to the threshold, none from
    twice it). The Froude bound is left out: at the biped's leg length it is 2 m/s, beyond any gait
    evolved here, and a cost on speed would work against the progress term."""
    flight = np.clip(2.0 - g.flight / rule.max_flight, 0.0, 1.0)
    double = np.minimum(1.0, g.duty.min(axis=1) / rule.min_duty)
    si = np.where(np.isfinite(g.step_time_si), g.step_time_si, 0.0)
    even = np.clip(2.0 - si / rule.max_step_time_si, 0.0, 1.0)
    upright = np.clip(2.0 - g.mean_pitch / rule.max_mean_pitch, 0.0, 1.0)
    return flight * double * even * upright


def duty_balance(duty: np.ndarray) -> np.ndarray:
    """(B, F) duty factors -> (B,): the smallest over the largest, 1 for feet in stance equally
    long (a symmetric walk or two planted feet), 0 when a foot is never down (or none is)."""
    top = duty.max(axis=1)
    return np.divide(duty.min(axis=1), top, out=np.zeros(len(duty)), where=top > 0)


class HipStats(NamedTuple):
    """The hips' measures the leg factors read, each (B,) or (B, 2)."""

    range: np.ndarray  # (B, 2) rad, each hip's range of motion up to the fall
    antiphase: np.ndarray  # (B,) anti-phase share (antiphase)
    crossing: np.ndarray  # (B,) crossing share (crossing)


def _legs(cfg: FitnessConfig, fs, hip: HipStats) -> np.ndarray:
    """The factors against what the walker rule rejects (fitness version 3) and the optional shape
    factors, each 1 where met and 0 disabling it: planted feet clip(2 - slip / slip_limit, 0, 1) on
    the worse foot; both legs stepping min(1, (1 + steps) / (1 + step_target)) on the foot with
    fewer steps; no prop leg min(1, range / hip_range_target) on the hip that moves less. Off by
    default: hips alternating min(1, antiphase / antiphase_target); feet sharing the stance
    min(1, balance / duty_balance_target), balance the smaller duty factor over the larger; hips
    crossing min(1, crossing / crossing_target), the alternation signal's time share on its rarer
    side; feet on the ground clip(2 - flight / flight_limit, 0, 1), flight the share with no foot
    in stance (the slip factor's law: full credit up to the limit, none beyond twice it; a walk's
    flight is 0, a hop's or a run's is not)."""
    out = np.ones(len(hip.range))
    if cfg.slip_limit > 0:
        out *= np.clip(2.0 - np.nan_to_num(fs.slip, nan=0.0).max(axis=1) / cfg.slip_limit, 0.0, 1.0)
    if cfg.step_target > 0:
        out *= np.minimum(1.0, (1.0 + fs.steps.min(axis=1)) / (1.0 + cfg.step_target))
    if cfg.hip_range_target > 0:
        out *= np.minimum(1.0, hip.range.min(axis=1) / cfg.hip_range_target)
    if cfg.antiphase_target > 0:
        out *= np.minimum(1.0, hip.antiphase / cfg.antiphase_target)
    if cfg.duty_balance_target > 0:
        out *= np.minimum(1.0, duty_balance(fs.duty) / cfg.duty_balance_target)
    if cfg.crossing_target > 0:
        out *= np.minimum(1.0, hip.crossing / cfg.crossing_target)
    if cfg.flight_limit > 0:
        out *= np.clip(2.0 - fs.flight / cfg.flight_limit, 0.0, 1.0)
    return out
