"""Fig. 1 of the paper: one network from K initial states, fixed against adaptive biases.

For each bias mode: the output trajectories of two chosen neurons (for a phase plot)
and the fraction of initial states that end on the same attractor. Two initial
states share an attractor when the final point of one lies within ``tol`` (max-norm,
output space) of the other's late trajectory; the fraction is the largest group over K.
"""

from __future__ import annotations

import numpy as np

from ..core.config import ConfigError
from ..core.ctrnn import center_crossing_biases, simulate


def attractor_groups(late: np.ndarray, tol: float) -> np.ndarray:
    """late (L, K, N) late outputs per initial state -> group label per initial state (K,)."""
    L, K, _ = late.shape
    labels = np.arange(K)
    final = late[-1]  # (K, N)
    for a in range(K):
        for b in range(K):
            if labels[a] != labels[b] and np.abs(late[:, b] - final[a]).max(axis=-1).min() < tol:
                old, new = max(labels[a], labels[b]), min(labels[a], labels[b])
                labels[labels == old] = new
    return labels


def phase(
    weights,
    taus,
    k: int = 20,
    neurons=(0, 1),
    steps: int = 3000,
    coef: float = 0.005,
    seed: int = 1,
    tol: float = 0.01,
    dt: float = 0.1,
) -> dict:
    w, tau = np.asarray(weights, float), np.asarray(taus, float)
    n = w.shape[0]
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    y0 = rng.uniform(-16, 16, (k, n))
    theta = center_crossing_biases(w)
    out = {"neurons": list(neurons), "k": k, "steps": steps, "coef": coef, "modes": {}}
    for mode in ("center-crossing", "adaptive"):
        tr = simulate(np.broadcast_to(w, (k, n, n)), theta, tau, y0, steps, dt=dt, bias_mode=mode, coef=coef)
        late = tr.outputs[-steps // 4 :]
        labels = attractor_groups(late, tol)
        counts = np.bincount(labels, minlength=k)
        moving = np.ptp(late, axis=0).max(axis=-1) > 10 * tol
        out["modes"][mode] = {
            "same_attractor_fraction": float(counts.max() / k),
            "attractors": int((counts > 0).sum()),
            "fraction_on_cycles": float(moving.mean()),
            "trajectories": tr.outputs[::5][:, :, list(neurons)].transpose(1, 0, 2).round(4).tolist(),
        }
    return out


def random_center_crossing(n: int, seed: int):
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])
    return rng.uniform(-16, 16, (n, n)), rng.uniform(0.5, 5, n)


def run(
    store,
    genome=None,
    *,
    k: int = 20,
    neurons=(0, 1),
    steps: int = 3000,
    coef: float = 0.005,
    seed: int = 1,
    genome_file: str = "",
) -> dict:
    """Fig. 1 for ``genome`` (a Genome; default a random center-crossing network), stored."""
    w, tau = (genome.weights, genome.taus) if genome is not None else random_center_crossing(6, seed)
    for i in neurons:
        if not 0 <= i < w.shape[0]:
            raise ConfigError(f"--neurons: {i} is not a neuron of a {w.shape[0]}-neuron network")
    r = phase(w, tau, k=k, neurons=neurons, steps=steps, coef=coef, seed=seed)
    store.save_experiment(
        "phase",
        {"genome": genome_file, "k": k, "neurons": list(neurons), "steps": steps, "coef": coef, "seed": seed},
        r,
    )
    return r
