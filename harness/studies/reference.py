"""A reference walking controller: a finite-state machine with balance feedback (SIMBICON: Yin,
Loken and van de Panne 2007) on the harness's own biped, actuators and command band, its 17
parameters tuned by CMA-ES (pycma) on the harness's own scores.

Why: the evolved CTRNN controllers find walks by contact pattern but not a step-through walk
(docs: findings, walks). This controller tells whether the biped can walk step-through at all
when its controller switches legs at touchdown and places the swing foot from where the centre
of mass is and how fast it moves, and it gives the gait classifier a known walk on every engine.

The law, per control step (the stance leg switches at the swing foot's touchdown after ``t_min``,
or at ``t_max``): swing hip to the world-frame leg angle phi0 + cd d + cv v (d the centre of mass
ahead of the stance ankle, v its speed: SIMBICON's balance feedback); stance hip holding the
pelvis at pitch ``pd`` (a pitch error of e moves its target by -kpitch e - dpitch e'); swing knee
bent to ``knee_sw`` for ``t_knee`` then ``knee_late``; stance knee ``knee_st``; stance ankle
passive (target = its angle) until ``t_push``, then ``push`` (toes down: push-off). For the first
``t_start`` seconds both ankles take ``start_push`` and the swing leg stays at 0 (the launch).
Every target is clipped to the spring band the networks command in (MotorMap), so the controller
has no joint range a network lacks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.config import ConfigError, EvalConfig
from ..core.evaluate import Evaluator
from ..core.sensors import CONTACT_HEIGHT, pitch_of
from ..core.walker import ground_heights

FORMAT = "gaitbench-reference-1"
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "reference-walk.json"
# name: (low, high), the search's box (rad, s, m^-1 or s/m as the law above reads them)
PARAMETERS = {
    "phi0": (0.0, 0.6),
    "cd": (0.0, 1.5),
    "cv": (0.0, 0.6),
    "pd": (-0.1, 0.3),
    "kpitch": (0.0, 2.0),
    "dpitch": (0.0, 0.2),
    "knee_sw": (-0.8, 0.0),
    "knee_late": (-0.8, 0.0),
    "knee_st": (-0.4, 0.0),
    "t_knee": (0.05, 0.4),
    "t_min": (0.1, 0.4),
    "t_max": (0.3, 1.0),
    "push": (-0.79, 0.0),
    "t_push": (0.0, 0.6),
    "ankle_sw": (-0.79, 0.0),
    "start_push": (-0.79, 0.0),
    "t_start": (0.0, 0.5),
}
NAMES = tuple(PARAMETERS)
LOW = np.array([PARAMETERS[k][0] for k in NAMES])
HIGH = np.array([PARAMETERS[k][1] for k in NAMES])
LEGS = (("left_hip", "left_knee", "left_ankle"), ("right_hip", "right_knee", "right_ankle"))


class ReferenceError(ConfigError):
    """A reference-controller file or robot this controller cannot use."""


def to_unit(values: np.ndarray) -> np.ndarray:
    return (np.asarray(values, dtype=np.float64) - LOW) / (HIGH - LOW)


def from_unit(x: np.ndarray) -> np.ndarray:
    """(B, 17) in the unit box -> (B, 17) parameter values (clipped to the box, as the search's bounds)."""
    return LOW + np.clip(np.atleast_2d(x), 0.0, 1.0) * (HIGH - LOW)


class ReferencePolicy:
    """The law above as a backends.base.Policy over a batch: ``values`` (B, 17), one row per episode."""

    def __init__(self, evaluator: Evaluator, values: np.ndarray):
        robot = evaluator.robot
        missing = [j for leg in LEGS for j in leg if j not in robot.actuated]
        if missing:
            raise ReferenceError(f"{evaluator.urdf}: the reference controller needs joints {', '.join(missing)}")
        index = {name: i for i, name in enumerate(robot.actuated)}
        self.hip, self.knee, self.ankle = (np.array([index[leg[k]] for leg in LEGS]) for k in range(3))
        self.feet = np.array([robot.subtree.index(f) for f in evaluator.feet])
        self.geometry = list(evaluator.foot_geometry)
        lo, scale = evaluator.motor.offset, evaluator.motor.scale
        self.lo, self.hi = np.minimum(lo, lo + scale), np.maximum(lo, lo + scale)
        self.dt, self.joints = evaluator.cfg.world.dt, len(robot.actuated)
        self.values = np.asarray(values, dtype=np.float64)  # (B, 17), columns in NAMES' order
        n = len(values)
        self.stance, self.tau = np.zeros(n, dtype=int), np.zeros(n)
        self.prev_x, self.prev_pitch = np.full(n, np.nan), np.full(n, np.nan)

    def subset(self, indices) -> ReferencePolicy:
        i = np.asarray(indices)
        sub = object.__new__(ReferencePolicy)
        sub.__dict__.update(self.__dict__)
        for name in ("values", "stance", "tau", "prev_x", "prev_pitch"):
            setattr(sub, name, getattr(self, name)[i].copy())
        return sub

    def __call__(self, indices, t, sample):
        i = np.asarray(indices)
        n, rows = len(i), np.arange(len(i))
        p = dict(zip(NAMES, self.values[i].T))
        pitch, x = pitch_of(sample.base_quat), sample.com[:, 0]
        with np.errstate(invalid="ignore"):
            v = np.where(np.isfinite(self.prev_x[i]), (x - self.prev_x[i]) / self.dt, 0.0)
            rate = np.where(np.isfinite(self.prev_pitch[i]), (pitch - self.prev_pitch[i]) / self.dt, 0.0)
        self.prev_x[i], self.prev_pitch[i] = x, pitch
        down = ground_heights(sample.link_pos[:, self.feet], sample.link_quat[:, self.feet], self.geometry)
        down = down < CONTACT_HEIGHT
        launch = t * self.dt < p["t_start"]
        stance = self.stance[i]
        tau = np.where(launch, 0.0, self.tau[i] + self.dt)
        switch = ((tau > p["t_min"]) & down[rows, 1 - stance]) | (tau > p["t_max"])
        stance = np.where(switch, 1 - stance, stance)
        tau = np.where(switch, 0.0, tau)
        self.stance[i], self.tau[i] = stance, tau
        swing, q = 1 - stance, sample.joint_pos
        ahead = x - sample.link_pos[rows, self.feet[stance], 0]
        cmd = np.zeros((n, self.joints))
        # a leg's world-frame angle (forward +) is its hip angle minus the pelvis pitch
        swing_hip = p["phi0"] + p["cd"] * ahead + p["cv"] * v + pitch
        cmd[rows, self.hip[swing]] = np.where(launch, 0.0, swing_hip)
        cmd[rows, self.hip[stance]] = q[rows, self.hip[stance]] - p["kpitch"] * (pitch - p["pd"]) - p["dpitch"] * rate
        knee = np.where(tau < p["t_knee"], p["knee_sw"], p["knee_late"])
        cmd[rows, self.knee[swing]] = np.where(launch, 0.0, knee)
        cmd[rows, self.knee[stance]] = p["knee_st"]
        cmd[rows, self.ankle[swing]] = np.where(launch, p["start_push"], p["ankle_sw"])
        stance_ankle = np.where(tau > p["t_push"], p["push"], q[rows, self.ankle[stance]])
        cmd[rows, self.ankle[stance]] = np.where(launch, p["start_push"], stance_ankle)
        return np.clip(cmd, self.lo, self.hi)


def config() -> EvalConfig:
    """The settings the reference walks under: the defaults, judged by walker rule 3."""
    return EvalConfig(walker_rule=3, fitness_version=4)


def walk(evaluator: Evaluator, values: np.ndarray):
    """(B, 17) parameter values -> (Scores, Trajectory) of B closed-loop episodes, ended at the fall."""
    values = np.atleast_2d(values)
    traj = evaluator.sim.closed_loop(
        ReferencePolicy(evaluator, values),
        len(values),
        evaluator.cfg.physics_steps,
        termination=evaluator.termination(),
    )
    return evaluator.score_trajectory(traj), traj


def objective(row: dict, duration: float) -> float:
    """The search's score of one episode (higher is better): the distance walked, weighted by
    fitness version 4's walk factor (a quarter of the credit without it) and by the share of the
    episode survived, plus 0.05 per episode survived (a stand beats an early fall)."""
    alive = (row["fall_time"] if row["fell"] else duration) / duration
    factor = row["walk_factor"] or 0.0
    return max(row["distance"], 0.0) * (0.25 + 0.75 * factor) * alive + 0.05 * alive


def search(
    evaluators: list, seed: int, generations: int, popsize: int = 24, x0=None, sigma0: float = 0.25, progress=None
):
    """CMA-ES (pycma's ask/tell, box bounds) on the worst engine's ``objective``. Kept: the best
    parameter values seen, walks first (a version-3 walk on every engine searched, then the
    objective: the objective alone pays a skip with little flight nearly as well), with the
    generation they came from, their score and whether they walk."""
    import cma

    start = np.full(len(NAMES), 0.5) if x0 is None else to_unit(x0)
    es = cma.CMAEvolutionStrategy(start, sigma0, {"bounds": [0, 1], "seed": seed, "popsize": popsize, "verbose": -9})
    best = {"key": (False, -np.inf)}
    for g in range(generations):
        x = np.array(es.ask())
        scores, walks = [], []
        for ev in evaluators:
            sc, _ = walk(ev, from_unit(x))
            rows = [sc.row(k) for k in range(len(x))]
            scores.append([objective(r, ev.cfg.duration) for r in rows])
            walks.append([r["walker_v3"] for r in rows])
        worst, walks = np.min(scores, axis=0), np.all(walks, axis=0)
        es.tell(list(x), list(-worst))
        k = max(range(len(x)), key=lambda i: (walks[i], worst[i]))
        if (walks[k], worst[k]) > best["key"]:
            best = {"key": (bool(walks[k]), float(worst[k])), "generation": g, "values": from_unit(x[k])[0]}
        if progress is not None:
            progress(g, float(worst.max()), best["key"][1], best["key"][0])
    return {
        "generation": best["generation"],
        "values": best["values"],
        "score": best["key"][1],
        "walks": best["key"][0],
    }


def summary(backend: str, row: dict) -> dict:
    """One engine's verdict on the reference walk: class, walker rule 3, the gait's measures."""
    g = row["gait"]
    keep = ("duty_factor", "flight", "double_support", "step_time_si", "mean_pitch", "froude", "speed")
    return {
        "backend": backend,
        "gait_class": row["gait_class"],
        "walker_v3": row["walker_v3"],
        "walker_v3_failures": row["walker_v3_failures"],
        "distance": row["distance"],
        "fell": row["fell"],
        "steps": row["steps"],
        "hip_sign_changes": row["hip_sign_changes"],
        **{k: g[k] for k in keep},
    }


def save(path: Path, values: np.ndarray, provenance: dict) -> None:
    doc = {"format": FORMAT, "parameters": dict(zip(NAMES, map(float, values))), "provenance": provenance}
    Path(path).write_text(json.dumps(doc, indent=2) + "\n")


def load(path: Path) -> np.ndarray:
    """A reference-controller file -> its (17,) parameter values; one clear error otherwise."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ReferenceError(f"{path}: not a readable JSON file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ReferenceError(f"{path}: not a reference-controller file (format {FORMAT!r})")
    params = doc.get("parameters")
    if not isinstance(params, dict) or sorted(params) != sorted(NAMES):
        raise ReferenceError(f"{path}: 'parameters' must hold exactly {', '.join(NAMES)}")
    values = np.array([params[k] for k in NAMES], dtype=np.float64)
    outside = [k for k, v, lo, hi in zip(NAMES, values, LOW, HIGH) if not lo <= v <= hi]
    if outside:
        raise ReferenceError(f"{path}: parameters outside the controller's box: {', '.join(outside)}")
    return values
