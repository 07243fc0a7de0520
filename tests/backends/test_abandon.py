"""An aborted in-process batch stops at its next control step (``Evaluator.abort`` from
another thread, what an interrupted ensemble does: its engines' threads must not finish
their batches first), and after ``rearm`` the evaluator scores the next batch as before."""

import dataclasses
import threading

import numpy as np
import pytest

from backends.base import Abandoned
from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator

from conftest import require

OPEN = EvalConfig()
CLOSED = dataclasses.replace(OPEN, controller=dataclasses.replace(OPEN.controller, sensors="proprio+contact"))
# every engine's in-process batch, open and closed loop: the loops that step in Python check
# the flag each control step, MuJoCo's open loop between its rollout calls, the ODE shim's
# batch before each episode
CASES = [(e, c) for e in ("mujoco", "bullet", "dart", "ode") for c in (OPEN, CLOSED)]


def _genes(ev, batch):
    n = 42 + ev.sensor_map.count * 6  # 6 neurons: the network's genes, then the sensor weights
    return np.zeros((batch, n))


@pytest.mark.parametrize("name,cfg", CASES, ids=[f"{c[0]}-{c[1].controller.sensors}" for c in CASES])
def test_an_abort_stops_a_running_batch_and_rearm_runs_the_next(name, cfg):
    require(name)
    with Evaluator(name, cfg, threads=1) as ev, Evaluator(name, cfg, threads=1) as fresh:
        ev.early_termination = False  # every episode the full 8 s: 200 of them take minutes
        outcome = []

        def run():
            try:
                outcome.append(ev.evaluate_genes(_genes(ev, 200), "center-crossing", 0.005))
            except Abandoned as exc:
                outcome.append(exc)

        worker = threading.Thread(target=run)
        worker.start()
        worker.join(0.5)
        ev.abort()
        worker.join()
        assert len(outcome) == 1 and isinstance(outcome[0], Abandoned)
        ev.abort()  # an abort with no batch running is kept ...
        with pytest.raises(Abandoned):
            ev.evaluate_genes(_genes(ev, 2), "center-crossing", 0.005)
        ev.rearm()  # ... until rearmed (Ensemble does it before each generation)
        genes = np.random.default_rng(2).uniform(-1, 1, _genes(ev, 3).shape)
        np.testing.assert_array_equal(
            ev.evaluate_genes(genes, "center-crossing", 0.005).scores.fitness,
            fresh.evaluate_genes(genes, "center-crossing", 0.005).scores.fitness,
        )
