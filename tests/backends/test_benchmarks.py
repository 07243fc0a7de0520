"""Speed, measured with pytest-benchmark (never asserted as a time).

Each engine's population evaluation is measured beside its bare engine loop on the
same model and controls; `gaitbench bench --backend all` prints the ratios.
Run only these: pytest -m benchmark tests/backends/test_benchmarks.py --benchmark-only
"""

import numpy as np
import pytest

from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator

from conftest import ENGINES, require

pytestmark = pytest.mark.benchmark
POP = {"mujoco": 100, "ode": 20, "bullet": 4, "dart": 4}  # the Python-loop engines get small batches


def _genes(n):
    return np.random.default_rng(0).uniform(-1, 1, (n, 42))


def test_ctrnn_population(benchmark):
    with Evaluator("mujoco", EvalConfig()) as ev:
        nets = ev.networks(_genes(100), "adaptive", 0.005)
        commands = benchmark.pedantic(ev.commands, args=(nets,), rounds=5)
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
    commands = evaluator.commands(evaluator.networks(_genes(POP[evaluator.backend_name]), "adaptive", 0.005))
    benchmark.pedantic(evaluator.sim.bare_rollout, args=(commands,), rounds=3)
