"""Speed, measured with pytest-benchmark (never asserted as a time).

Each engine's population evaluation is measured beside its bare engine loop on the
same model and controls; `gaitbench bench --backend all` prints the ratios.
Run only these: pytest tests/test_benchmarks.py --benchmark-only
"""
import numpy as np
import pytest

from conftest import ENGINES, require
from harness.config import EvalConfig
from harness.controller import Networks, command_sequences
from harness.evaluate import Evaluator
from harness.genome import decode

POP = {"mujoco": 100, "ode": 20, "bullet": 4, "dart": 4}  # the Python-loop engines get small batches


def _genes(n):
    return np.random.default_rng(0).uniform(-1, 1, (n, 42))


def test_ctrnn_population(benchmark):
    cfg = EvalConfig()
    with Evaluator("mujoco", cfg) as ev:
        w, b, t = decode(_genes(100), 6, "adaptive")
        nets = Networks(w, b, t, "adaptive", 0.005)
        commands, _ = benchmark.pedantic(command_sequences, args=(nets, cfg.controller, ev.motor, 800), rounds=5)
    assert commands.shape == (100, 800, 6) and np.all(np.isfinite(commands))


@pytest.fixture(scope="module", params=ENGINES)
def evaluator(request):
    require(request.param)
    with Evaluator(request.param, EvalConfig()) as ev:
        yield ev


def test_population_evaluation(benchmark, evaluator):
    genes = _genes(POP[evaluator.backend_name])
    result = benchmark.pedantic(evaluator.evaluate_genes, args=(genes, "adaptive", 0.005), rounds=3)
    assert np.all(np.isfinite(result.scores.fitness))


def test_bare_engine(benchmark, evaluator):
    genes = _genes(POP[evaluator.backend_name])
    w, b, t = decode(genes, 6, "adaptive")
    commands, _ = command_sequences(Networks(w, b, t, "adaptive", 0.005), evaluator.cfg.controller,
                                    evaluator.motor, 800)
    benchmark.pedantic(evaluator.sim.bare_rollout, args=(commands,), rounds=3)
