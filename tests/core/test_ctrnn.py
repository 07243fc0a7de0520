"""CTRNN (Eq. 1-3) against hand computation, an analytic solution and invariants."""

import numpy as np
import pytest

from harness.core.ctrnn import center_crossing_biases, sigmoid, simulate


def test_two_steps_by_hand():
    w = np.array([[1.0, -2.0], [3.0, 0.5]])  # w[j, i] = w_ji
    theta = np.array([0.1, -0.2])
    tau = np.array([1.0, 2.0])
    y0 = np.array([0.5, -0.5])
    dt = 0.1
    s = lambda x: 1.0 / (1.0 + np.exp(-x))  # noqa: E731
    y = y0.copy()
    expected = [y.copy()]
    for _ in range(2):
        o = s(y + theta)
        inp = np.array([w[0, 0] * o[0] + w[1, 0] * o[1], w[0, 1] * o[0] + w[1, 1] * o[1]])
        y = y + dt / tau * (-y + inp)
        expected.append(y.copy())
    traj = simulate(w, theta, tau, y0, 2, dt=dt)
    np.testing.assert_allclose(traj.states, np.array(expected), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(traj.outputs, s(np.array(expected) + theta), rtol=1e-14)


def test_isolated_neuron_relaxes_exponentially():
    tau, dt, steps = 2.0, 0.001, 4000
    traj = simulate(np.zeros((1, 1)), np.zeros(1), np.array([tau]), np.array([3.0]), steps, dt=dt)
    t = np.arange(steps + 1) * dt
    # Euler's exact discrete solution ...
    np.testing.assert_allclose(traj.states[:, 0], 3.0 * (1 - dt / tau) ** np.arange(steps + 1), rtol=1e-12)
    # ... and the continuous one, within Euler's O(dt) global error (3 * t/tau * dt/(2 tau) * e^{-t/tau}).
    err = np.abs(traj.states[:, 0] - 3.0 * np.exp(-t / tau))
    assert err.max() < 3.0 * dt / (2 * tau) * 1.01


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(0)
    w = rng.uniform(-16, 16, (3, 4, 6, 6))
    b = rng.uniform(-16, 16, (3, 4, 6))
    tau = rng.uniform(0.5, 5, (3, 4, 6))
    batch = simulate(w, b, tau, 0.0, 50, bias_mode="adaptive", coef=0.01)
    assert batch.states.shape == (51, 3, 4, 6)
    one = simulate(w[2, 1], b[2, 1], tau[2, 1], 0.0, 50, bias_mode="adaptive", coef=0.01)
    np.testing.assert_allclose(batch.states[:, 2, 1], one.states, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(batch.biases[:, 2, 1], one.biases, rtol=1e-12, atol=1e-12)


def test_center_crossing_condition():
    rng = np.random.default_rng(1)
    w = rng.uniform(-16, 16, (10, 6, 6))
    theta = center_crossing_biases(w)
    # Eq. 2: with every output at 0.5 the net input of each neuron is exactly zero.
    net = 0.5 * w.sum(axis=-2) + theta
    np.testing.assert_allclose(net, 0.0, atol=1e-12)
    traj = simulate(w, np.zeros((10, 6)), np.ones((10, 6)), 0.0, 3, bias_mode="center-crossing")
    np.testing.assert_allclose(traj.biases[0], theta)


def test_eq3_as_printed_both_facts():
    """Eq. 3 as printed integrates -y into theta (docs: reference, model, "Eq. 3 as printed"). Fact 1: the
    time-averaged output over the controller's window (steps 100-900) moves toward 0.5.
    Fact 2: the per-step distance from 0.5 does not shrink: |theta| grows to tens and the
    outputs sit near 0 or 1 most of the time, switching now and then."""
    rng = np.random.default_rng(2)
    n = 400
    w = rng.uniform(-16, 16, (n, 6, 6))
    b = rng.uniform(-16, 16, (n, 6))
    tau = rng.uniform(0.5, 5, (n, 6))
    fixed = simulate(w, b, tau, 0.0, 900, bias_mode="fixed")
    adapt = simulate(w, b, tau, 0.0, 900, bias_mode="adaptive", coef=0.005)
    dev_fixed = np.abs(fixed.outputs[100:].mean(axis=0) - 0.5).mean()
    dev_adapt = np.abs(adapt.outputs[100:].mean(axis=0) - 0.5).mean()
    assert dev_adapt < 0.8 * dev_fixed  # fact 1 (measured 0.32 against 0.45)
    step_fixed = np.abs(fixed.outputs[100:] - 0.5).mean()
    step_adapt = np.abs(adapt.outputs[100:] - 0.5).mean()
    assert step_adapt >= step_fixed  # fact 2 (measured 0.47 against 0.45) ...
    assert np.median(np.abs(adapt.biases[-1])) > 20.0  # ... |theta| drifts far from its start (+-16)
    assert (np.abs(adapt.outputs[100:] - 0.5) > 0.45).mean() > 0.8  # ... and outputs are saturated


def test_eq3_literally():
    w = np.array([[2.0, -1.0], [0.5, 1.5]])
    theta0 = np.array([0.3, -0.7])
    tau = np.array([0.8, 1.7])
    y0 = np.array([0.2, 0.4])
    dt, coef = 0.1, 0.01
    traj = simulate(w, theta0, tau, y0, 1, dt=dt, bias_mode="adaptive", coef=coef)
    o = sigmoid(y0 + theta0)
    inp = o @ w
    expected = theta0 - coef * (dt / tau * (-y0 + inp) + y0)
    np.testing.assert_allclose(traj.biases[1], expected, rtol=1e-14)


def test_sigmoid_never_overflows():
    x = np.array([-1e308, -1e4, -800.0, 0.0, 800.0, 1e4, 1e308])
    with np.errstate(all="raise"):
        y = sigmoid(x)
    assert np.all(np.isfinite(y)) and y[0] == 0.0 and y[-1] == 1.0 and y[3] == 0.5
    with np.errstate(all="raise"):
        traj = simulate(np.full((2, 2), 1e300), np.zeros(2), np.ones(2), 1e300, 2)
    assert np.all((traj.outputs >= 0) & (traj.outputs <= 1))


def test_bad_arguments():
    with pytest.raises(ValueError, match="bias_mode"):
        simulate(np.zeros((2, 2)), 0, 1, 0, 1, bias_mode="nope")
    with pytest.raises(ValueError, match="shape"):
        simulate(np.zeros((2, 3)), 0, 1, 0, 1)
