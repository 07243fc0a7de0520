"""Oscillation census of random CTRNNs (Mathayomchan & Beer 2002; Beer 2006's protocol).

A circuit: weights and biases uniform in +-16 (biases by Eq. 2 for center-crossing and
as the start of Eq. 3 for adaptive), time constants uniform in ``tau_range``. From
``initial_states`` random states in +-16: ``transient`` time units, then ``window``
measured at dt 0.1. *Active*: some neuron's summed |change of output| over the window
exceeds ``threshold``, from some initial state. *Periodic* (stricter): from the state
after the transient the outputs leave a ball of radius 10 * ``epsilon`` and come back
within ``epsilon`` (max-norm) within ``max_period`` time units: a limit cycle with a
measured period, not drift. A second window matches the controller: from y = 0, the
warm-up, then the episode; there, *alternating*: o_0 - o_{N/2} (the biped's two hips for
N = 6) changes sign as often as the walker rule asks of the hips (4 times, 0.05 dead band
on the outputs): a network-level prior for stepping, before any physics.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..core.config import EvalConfig
from ..core.ctrnn import center_crossing_biases, euler_step, sigmoid
from ..core.genome import bias_mode_of, decode, neurons_for
from ..core.stats import wilson_interval
from ..core.walker import WalkerRule, sign_changes

MODES = ("random", "center-crossing", "adaptive")


@dataclass(frozen=True)
class CensusConfig:
    mode: str = "center-crossing"
    n: int = 10000
    neurons: int = 5
    coef: float = 0.005
    tau_range: tuple = (0.5, 10.0)
    initial_states: int = 10
    transient: float = 500.0
    window: float = 50.0
    threshold: float = 0.05
    epsilon: float = 1e-3
    max_period: float = 100.0
    dt: float = 0.1
    controller_warmup: int = 100  # network steps
    controller_steps: int = 800
    seed: int = 1
    chunk: int = 2000  # circuits per batch (memory)


def _sample(cfg: CensusConfig, rng: np.random.Generator, n: int):
    N = cfg.neurons
    w = rng.uniform(-16, 16, (n, N, N))
    b = center_crossing_biases(w) if cfg.mode != "random" else rng.uniform(-16, 16, (n, N))
    tau = rng.uniform(*cfg.tau_range, (n, N))
    return w, b, tau


def run_circuits(w, b, tau, y0, steps_before, steps_window, cfg, max_period_steps=0, pair=None):
    """Integrate circuits (any batch shape) ``steps_before`` steps, then return the summed
    |change of output| per neuron over ``steps_window`` steps and the period (time units,
    NaN when none) of a return within ``max_period_steps``; with ``pair`` (i, j), also the
    sign changes of o_i - o_j over the window (the walker rule's hip count, its dead band)."""
    coef = cfg.coef if cfg.mode == "adaptive" else None
    rate = cfg.dt / tau
    y, theta = y0, np.broadcast_to(b, y0.shape).copy()
    o = sigmoid(y + theta)
    for _ in range(steps_before):
        y, theta, o = euler_step(w, y, theta, o, rate, coef=coef)
    activity = np.zeros(y.shape)
    ref = o.copy()
    left = np.zeros(y.shape[:-1], dtype=bool)
    period = np.full(y.shape[:-1], np.nan)
    diff = np.empty(y.shape[:-1] + (steps_window,)) if pair else None
    for k in range(1, max(steps_window, max_period_steps) + 1):
        y, theta, o_next = euler_step(w, y, theta, o, rate, coef=coef)
        if k <= steps_window:
            activity += np.abs(o_next - o)
            if pair:
                diff[..., k - 1] = o_next[..., pair[0]] - o_next[..., pair[1]]
        o = o_next
        if k <= max_period_steps:
            d = np.abs(o - ref).max(axis=-1)
            back = left & (d < cfg.epsilon) & np.isnan(period)
            period[back] = k * cfg.dt
            left |= d > 10 * cfg.epsilon
    if pair:
        return activity, period, sign_changes(diff, WalkerRule().hip_deadband)
    return activity, period


def census(cfg: CensusConfig) -> dict:
    if cfg.mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {cfg.mode!r}")
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(1)[0])
    active = periodic = c_active = c_periodic = c_alternating = 0
    pair, need = (0, cfg.neurons // 2), WalkerRule().min_hip_sign_changes
    periods = []
    K, N = cfg.initial_states, cfg.neurons
    for start in range(0, cfg.n, cfg.chunk):
        n = min(cfg.chunk, cfg.n - start)
        w, b, tau = _sample(cfg, rng, n)
        y0 = rng.uniform(-16, 16, (n, K, N))
        act, per = run_circuits(
            w[:, None],
            b[:, None],
            tau[:, None],
            y0,
            int(round(cfg.transient / cfg.dt)),
            int(round(cfg.window / cfg.dt)),
            cfg,
            int(round(cfg.max_period / cfg.dt)),
        )
        is_active = (act > cfg.threshold).any(axis=(-1, -2))
        is_periodic = (~np.isnan(per)).any(axis=-1)
        active += int(is_active.sum())
        periodic += int(is_periodic.sum())
        periods += [float(np.nanmin(p)) for p in per[is_periodic]]
        # The controller's window: y = 0, warm-up, then the episode.
        res = run_circuits(
            w,
            b,
            tau,
            np.zeros((n, N)),
            cfg.controller_warmup,
            cfg.controller_steps,
            cfg,
            cfg.controller_steps,
            pair=pair if N > 1 else None,
        )
        act_c, per_c = res[:2]
        flips = res[2] if N > 1 else np.zeros(n)
        c_alternating += int((flips >= need).sum())
        c_active += int((act_c > cfg.threshold).any(axis=-1).sum())
        c_periodic += int((~np.isnan(per_c)).sum())
    frac = lambda k: (k / cfg.n, wilson_interval(k, cfg.n))  # noqa: E731
    out = {"mode": cfg.mode, "n": cfg.n, "neurons": N, "config": asdict(cfg)}
    for key, k in (
        ("active", active),
        ("periodic", periodic),
        ("controller_active", c_active),
        ("controller_periodic", c_periodic),
        ("controller_alternating", c_alternating),
    ):
        out[f"{key}_fraction"], out[f"{key}_ci95"] = frac(k)
    out["median_period"] = float(np.median(periods)) if periods else None
    return out


def oscillating_fraction(genes: np.ndarray, strategy: str, coef: float, ev: EvalConfig) -> dict:
    """Fractions of a population whose network outputs move (Beer's activity criterion) and
    are periodic (a measured return) during the controller's window: warm-up, then the episode."""
    w, b, tau = decode(genes, neurons_for(genes.shape[1], strategy), strategy)
    mode = "adaptive" if bias_mode_of(strategy) == "adaptive" else "random"
    cfg = CensusConfig(mode=mode, coef=coef, dt=ev.controller.network_dt)
    steps = ev.physics_steps // ev.controller.physics_per_network_step
    act, per = run_circuits(w, b, tau, np.zeros(b.shape), ev.controller.warmup, steps, cfg, steps)
    return {"active": float((act > cfg.threshold).any(axis=-1).mean()), "periodic": float(np.isfinite(per).mean())}


def run(cfg: CensusConfig, store) -> dict:
    """The census of ``cfg``, computed once and stored; a rerun returns the stored result."""
    key = asdict(cfg)
    result = store.experiment("census", key)
    if result is None:
        result = census(cfg)
        store.save_experiment("census", key, result)
    return result
