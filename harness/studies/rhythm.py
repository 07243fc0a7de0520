"""Rhythm control (the paper's Fig. 3 text): a champion's step period and speed as the
adaptation coefficient of Eq. 3 changes at run time.

Period: twice the mean interval between sign changes of (left hip - right hip),
counted with the walker rule's hysteresis; None with fewer than two changes. The
network's own period is the same measure on the left hip neuron's output about its
episode mean, so the rhythm is seen even when the body fails to follow it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.controller import Networks
from ..core.evaluate import Evaluator
from ..core.fitness import WalkerRule
from ..core.genome import Genome


def hip_period(hips: np.ndarray, dt: float, deadband: float = WalkerRule().hip_deadband):
    """hips (T,) left - right hip angle -> period (s) or None."""
    s = np.where(hips > deadband, 1, np.where(hips < -deadband, -1, 0))
    nz = np.flatnonzero(s)
    flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]
    if len(flips) < 2:
        return None
    return float(2.0 * np.mean(np.diff(flips)) * dt)


def coef_sweep(genome: Genome, evaluator: Evaluator, coefs) -> list[dict]:
    if genome.bias_mode != "adaptive":
        raise ValueError(f"coef-sweep needs an adaptive genome; this one's bias mode is {genome.bias_mode!r}")
    nets = Networks(
        np.repeat(genome.weights[None], len(coefs), 0),
        np.repeat(genome.biases[None], len(coefs), 0),
        np.repeat(genome.taus[None], len(coefs), 0),
        "adaptive",
        0.0,
    )
    rows = []
    for k, coef in enumerate(coefs):
        ev = evaluator.evaluate_networks(
            dataclasses.replace(
                nets,
                weights=nets.weights[k : k + 1],
                biases=nets.biases[k : k + 1],
                taus=nets.taus[k : k + 1],
                coef=float(coef),
            )
        )
        tr, sc = ev.trajectory, ev.scores
        period = hip_period(evaluator.alternation(tr.joint_pos[0]), tr.dt)
        hip = ev.outputs[:, 0, evaluator.hip_index[0]]
        net_period = hip_period(hip - hip.mean(), tr.dt)
        duration = tr.steps * tr.dt
        rows.append(
            {
                "coef": float(coef),
                "period": period,
                "network_period": net_period,
                "speed": float(sc.distance[0] / sc.fall_time[0]),
                "distance": float(sc.distance[0]),
                "fell": bool(sc.fell[0]),
                "walker": bool(sc.walker[0]),
                "fitness": float(sc.fitness[0]),
                "duration": duration,
            }
        )
    return rows


def run(genome: Genome, genome_file: str, engines, cfg, coefs, store) -> list[dict]:
    """The coef sweep of an adaptive genome on each engine, stored per engine."""
    out = []
    for name in engines:
        with Evaluator(name, cfg) as ev:
            rows = coef_sweep(genome, ev, coefs)
        r = {"backend": name, "genome": genome_file, "rows": rows}
        store.save_experiment("coef-sweep", {"genome": genome_file, "backend": name, "coefs": list(coefs)}, r)
        out.append(r)
    return out
