"""Beer's continuous-time recurrent neural network, batched over any leading axes.

Eq. numbers are Campo & Santos (2010).
Convention: ``weights[..., j, i]`` is w_ji, the weight from neuron j to neuron i.
Shapes: weights (*batch, N, N); biases, taus, y0 (*batch, N) (broadcast allowed).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

BIAS_MODES = ("fixed", "center-crossing", "adaptive")


def sigmoid(x):
    """Logistic function, 1 / (1 + exp(-x)), written with tanh: no overflow, no warning."""
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


def center_crossing_biases(weights) -> np.ndarray:
    """Eq. 2: theta_i = -sum_j w_ji / 2 (sum over the inputs of neuron i)."""
    return -0.5 * np.sum(np.asarray(weights, dtype=np.float64), axis=-2)


def synaptic_input(weights, outputs) -> np.ndarray:
    """sum_j w_ji * o_j for every neuron i; outputs (*batch, N) -> (*batch, N)."""
    return np.einsum("...j,...ji->...i", outputs, weights)


class CTRNNTrajectory(NamedTuple):
    """States y, outputs sigma(y + theta) and biases theta, each (steps + 1, *batch, N)."""

    states: np.ndarray
    outputs: np.ndarray
    biases: np.ndarray


def simulate(
    weights, biases, taus, y0, steps: int, dt: float = 0.1, bias_mode: str = "fixed", coef: float = 0.0, inputs=None
) -> CTRNNTrajectory:
    """Integrate Eq. 1 with synchronous Euler steps of ``dt``.

    bias_mode 'fixed' uses ``biases`` as given; 'center-crossing' replaces them by
    Eq. 2; 'adaptive' starts from ``biases`` and applies Eq. 3 after every step:
    theta_i <- theta_i - coef * (dt / tau_i * (-y_i + sum_j w_ji o_j) + y_i).
    ``inputs`` (optional) is I_i, broadcastable to (*batch, N), held constant.
    Row k of every returned array is the network after k steps.
    """
    if bias_mode not in BIAS_MODES:
        raise ValueError(f"bias_mode must be one of {BIAS_MODES}, got {bias_mode!r}")
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    w = np.asarray(weights, dtype=np.float64)
    n = w.shape[-1]
    if w.ndim < 2 or w.shape[-2] != n:
        raise ValueError(f"weights must have shape (..., N, N), got {w.shape}")
    if bias_mode == "center-crossing":
        biases = center_crossing_biases(w)
    batch = w.shape[:-2]
    shape = batch + (n,)
    theta = np.broadcast_to(np.asarray(biases, dtype=np.float64), shape).copy()
    tau = np.broadcast_to(np.asarray(taus, dtype=np.float64), shape)
    if np.any(tau <= 0):
        raise ValueError("time constants must be > 0")
    y = np.broadcast_to(np.asarray(y0, dtype=np.float64), shape).copy()
    ext = 0.0 if inputs is None else np.broadcast_to(np.asarray(inputs, dtype=np.float64), shape)
    rate = dt / tau
    states = np.empty((steps + 1,) + shape)
    outputs = np.empty_like(states)
    thetas = np.empty_like(states)
    o = sigmoid(y + theta)
    states[0], outputs[0], thetas[0] = y, o, theta
    adaptive = bias_mode == "adaptive"
    for k in range(1, steps + 1):
        y, theta, o = euler_step(w, y, theta, o, rate, ext, coef if adaptive else None)
        states[k], outputs[k], thetas[k] = y, o, theta
    return CTRNNTrajectory(states, outputs, thetas)


def euler_step(w, y, theta, o, rate, ext=0.0, coef=None):
    """One synchronous Euler step of Eq. 1 (and Eq. 3 when ``coef`` is given).

    o is sigma(y + theta) at the current step; returns (y, theta, o) of the next one.
    """
    free = y + rate * (-y + synaptic_input(w, o))  # y_i(t+1) without external inputs
    if coef is not None:
        theta = theta - coef * free  # Eq. 3
    y = free + rate * ext
    return y, theta, sigmoid(y + theta)
