"""Fig. 3: the gait of a champion from its recorded link poses and network outputs.

Stance and slip are the walker rule's (harness.core.walker): the lowest point of the
foot's collision shapes within contact_height of the floor; slip, the median horizontal
speed of that point between stance samples (a planted foot has ~0; a gliding one does
not). Duty factor: the fraction of the episode in stance, per foot; flight: the fraction with no
foot in stance (0 for a walk; a run or a hop leaves the ground). Stride period: the mean time
between one foot's successive touchdowns (a touchdown: the foot back in stance after rising above
the rule's step clearance, the walker rule's step), averaged over the feet; stride length: speed x
stride period (a biomechanist's stride, one cycle of one foot). Hip period (``period``):
rhythm.hip_period of the alternation signal, two of its sign changes (with one leg held ahead the
signal crosses zero only on some steps, and this period reads long). Poses are sampled every
``every`` steps for drawing. On several engines, ``parted_from``: when each pair of engines' walks
first differ by more than PART_TOLERANCE rad at some actuated joint (parting_time), the time the
engines agree on one gait.
"""

from __future__ import annotations

import numpy as np

from ..core.config import ConfigError
from ..core.evaluate import Evaluator
from ..core.walker import WalkerRule
from .rhythm import hip_period

PART_TOLERANCE = 0.1  # rad: a tenth of the hips' range in a walk (0.5-1.1 rad), 5x the engines' hanging agreement


def parting_time(a: np.ndarray, b: np.ndarray, dt: float, tol: float = PART_TOLERANCE) -> float | None:
    """The first time (s) at which two walks' joint angles, (T+1, J) each, differ by more than
    ``tol`` rad at any joint (a non-finite angle counts as apart); None if they never do. Symmetric."""
    n = min(len(a), len(b))
    apart = ~(np.abs(a[:n] - b[:n]) <= tol).all(axis=1)
    return float(np.argmax(apart) * dt) if apart.any() else None


def phases(stance: np.ndarray, dt: float) -> list[dict]:
    """Contiguous stance and swing intervals of a boolean (T,) signal."""
    out, start = [], 0
    for k in range(1, len(stance) + 1):
        if k == len(stance) or stance[k] != stance[start]:
            out.append({"phase": "stance" if stance[start] else "swing", "start": start * dt, "end": k * dt})
            start = k
    return out


def touchdowns(z: np.ndarray, rule: WalkerRule) -> np.ndarray:
    """Sample indices where a foot's ground point height z (T,) comes back below contact_height
    after having risen above step_clearance since its last stance (the walker rule's step)."""
    out, lifted = [], False
    for k, h in enumerate(z):
        if h > rule.step_clearance:
            lifted = True
        elif h < rule.contact_height and lifted:
            out.append(k)
            lifted = False
    return np.array(out, dtype=int)


def analyse(evaluation, evaluator, *, every=5) -> dict:
    """evaluation: an Evaluation recorded with link frames; evaluator: the Evaluator that made it."""
    joint_names, hip_index, robot = evaluator.robot.actuated, evaluator.hip_index, evaluator.robot
    tr, sc = evaluation.trajectory, evaluation.scores
    if tr.link_pos is None or tr.link_quat is None:
        raise ValueError("gait analysis needs a rollout with record_links=True")
    names = list(tr.link_names)
    dt, rule = tr.dt, WalkerRule()
    links = tr.link_pos[0]  # (T+1, L, 3)
    ground = evaluator.ground_points(tr)[0]  # (T+1, F, 3)
    result = {"feet": {}}
    strides = []
    stances = ground[:, :, 2] < rule.contact_height  # (T+1, F)
    for f, name in enumerate(evaluator.feet):
        stance = stances[:, f]
        slip = sc.stance_slip[0, f]
        down = touchdowns(ground[:, f, 2], rule)
        stride = float(np.mean(np.diff(down)) * dt) if len(down) >= 2 else None
        if stride is not None:
            strides.append(stride)
        result["feet"][name] = {
            "duty_factor": float(stance.mean()),
            "phases": phases(stance, dt),
            "touchdowns": int(np.sum(stance[1:] & ~stance[:-1])),
            "steps": int(sc.steps[0, f]),
            "stance_slip": float(slip) if np.isfinite(slip) else None,
            "stride_period": stride,
        }
    period = hip_period(evaluator.alternation(tr.joint_pos[0]), dt)
    stride_period = float(np.mean(strides)) if strides else None
    duration = float(sc.fall_time[0])
    speed = float(sc.distance[0] / duration) if duration > 0 else 0.0
    outs = evaluation.outputs[:, 0]  # (T, N)
    traces = {
        n: outs[::every, k].round(4).tolist()
        for k, n in enumerate(joint_names)
        if "hip" in n.lower() or "knee" in n.lower() or k in hip_index
    }  # the legs' hips by structure too
    result.update(
        {
            "period": period,
            "stride_period": stride_period,
            "speed": speed,
            "stride_length": None if stride_period is None else speed * stride_period,
            "flight": float((~stances.any(axis=1)).mean()),
            "distance": float(sc.distance[0]),
            "fell": bool(sc.fell[0]),
            "walker": bool(sc.walker[0]),
            "walker_failures": sc.row(0)["walker_failures"],
            "walker_rule": sc.row(0)["walker_rule"],
            "gait_class": sc.row(0)["gait_class"],
            "gait": sc.row(0)["gait"],
            "walker_v3": sc.row(0)["walker_v3"],
            "walker_v3_failures": sc.row(0)["walker_v3_failures"],
            "hip_range": sc.row(0)["hip_range"],
            "fitness": float(sc.fitness[0]),
            "dt": dt,
            "every": every,
            "output_traces": traces,
            "link_names": names,
            "link_parents": list(robot.parents),
            "poses": links[::every][:, :, [0, 2]].round(4).tolist(),  # (S, L, [x, z])
        }
    )
    return result


def parse_terrain(terrain: str) -> float:
    """'flat' -> 0; 'slope:DEG' -> DEG (uphill along +x)."""
    if terrain == "flat":
        return 0.0
    kind, _, deg = terrain.partition(":")
    try:
        slope = float(deg)
    except ValueError:
        slope = None
    if kind != "slope" or slope is None or not np.isfinite(slope):
        raise ConfigError(f"--terrain: expected flat or slope:DEG, got {terrain!r}")
    return slope


def run(genome, genome_file: str, engines, cfg, terrain: str, store) -> list[dict]:
    """The gait of ``genome`` on each engine under ``cfg`` (its slope set from ``terrain``), with
    when it parts from each other engine's walk of it, stored."""
    out, angles = [], {}
    for name in engines:
        with Evaluator(name, cfg) as ev:
            evaluation = ev.evaluate_genome(genome, record_links=True)
            r = analyse(evaluation, ev)
        angles[name] = np.asarray(evaluation.trajectory.joint_pos[0], dtype=float)
        r["backend"], r["terrain"] = name, terrain
        out.append(r)
    parted = {
        frozenset((a, b)): parting_time(angles[a], angles[b], cfg.world.dt)  # symmetric: once per pair
        for i, a in enumerate(engines)
        for b in engines[i + 1 :]
    }
    for r in out:
        if len(engines) > 1:
            r["parted_from"] = {o: parted[frozenset((r["backend"], o))] for o in engines if o != r["backend"]}
            r["part_tolerance"] = PART_TOLERANCE
        store.save_experiment("gait", {"genome": genome_file, "backend": r["backend"], "terrain": terrain}, r)
    return out
