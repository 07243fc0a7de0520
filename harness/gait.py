"""Fig. 3: the gait of a champion from its recorded link poses and network outputs.

Stance: a foot link's origin (the ankle) nearly still (horizontal and vertical speed
below ``stance_speed``) and within ``stance_clearance`` of its standing height (loose,
because evolved gaits often stand on their toes with the ankle 0.1-0.2 m up). Duty factor: the fraction
of the episode in stance, per foot. Step period: rhythm.hip_period of the hip angles.
Stride length: speed x period. Poses are sampled every ``every`` steps for drawing.
"""
from __future__ import annotations

import numpy as np

from .rhythm import hip_period


def phases(stance: np.ndarray, dt: float) -> list[dict]:
    """Contiguous stance and swing intervals of a boolean (T,) signal."""
    out, start = [], 0
    for k in range(1, len(stance) + 1):
        if k == len(stance) or stance[k] != stance[start]:
            out.append({"phase": "stance" if stance[start] else "swing", "start": start * dt, "end": k * dt})
            start = k
    return out


def analyse(evaluation, joint_names, hip_index, *, drop=0.0, stance_clearance=0.25, stance_speed=0.15,
            every=5) -> dict:
    """``drop``: the world's start height above standing, so that stance is measured from the floor."""
    tr, sc = evaluation.trajectory, evaluation.scores
    if tr.link_pos is None:
        raise ValueError("gait analysis needs a rollout with record_links=True")
    names = list(tr.link_names)
    feet = [i for i, n in enumerate(names) if "foot" in n.lower()][:2]
    if len(feet) < 2:
        raise ValueError(f"gait analysis needs two links named '*foot*'; links: {', '.join(names)}")
    dt = tr.dt
    links = tr.link_pos[0]  # (T+1, L, 3)
    result = {"feet": {}}
    for f in feet:
        z = links[:, f, 2]
        vx, vz = np.gradient(links[:, f, 0], dt), np.gradient(z, dt)
        stance = (z < z[0] - drop + stance_clearance) & (np.abs(vx) < stance_speed) & (np.abs(vz) < stance_speed)
        result["feet"][names[f]] = {"duty_factor": float(stance.mean()), "phases": phases(stance, dt),
                                    "touchdowns": int(np.sum(stance[1:] & ~stance[:-1]))}
    i, j = hip_index
    period = hip_period(tr.joint_pos[0, :, i] - tr.joint_pos[0, :, j], dt)
    duration = float(sc.fall_time[0])
    speed = float(sc.distance[0] / duration) if duration > 0 else 0.0
    outs = evaluation.outputs[:, 0]  # (T, N)
    traces = {n: outs[::every, k].round(4).tolist() for k, n in enumerate(joint_names)
              if "hip" in n.lower() or "knee" in n.lower()}
    result.update({
        "period": period, "speed": speed, "stride_length": None if period is None else speed * period,
        "distance": float(sc.distance[0]), "fell": bool(sc.fell[0]), "walker": bool(sc.walker[0]),
        "fitness": float(sc.fitness[0]), "dt": dt, "every": every, "output_traces": traces,
        "link_names": names, "poses": links[::every][:, :, [0, 2]].round(4).tolist(),  # (S, L, [x, z])
    })
    return result
