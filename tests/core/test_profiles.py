"""The paper profile: the paper's step and actuation on every engine, and its fitness the
straight-line distance times the centre-of-gravity penalties (sagging, and the time a fallen
robot is down), nothing else."""

import numpy as np
import pytest

from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator
from harness.core.genome import n_genes
from harness.core.profiles import PROFILES
from harness.core.settings import override

from conftest import require

PAPER = override(EvalConfig(), PROFILES["paper"])


@pytest.mark.parametrize("engine", ["mujoco", "bullet", "dart", "ode"])
def test_the_paper_profile_runs_its_step_on_every_engine_and_scores_distance_times_the_penalty(engine):
    require(engine)
    assert PAPER.world.physics_dt == 0.01 and PAPER.physics_steps == 800 and PAPER.profile == "paper"
    genes = np.random.default_rng(3).uniform(-1, 1, (6, n_genes(6, "adaptive")))
    with Evaluator(engine, PAPER) as ev:
        s = ev.score_genes(genes, "adaptive", 0.005)
    assert np.all(np.isfinite(s.fitness)) and not s.diverged.any()
    up = np.where(s.fell, s.fall_time / PAPER.duration, 1.0)  # a fall: the share of the 8 s it was up
    np.testing.assert_allclose(s.fitness, np.maximum(s.distance, 0.0) * up * (1.0 - s.low_fraction), rtol=1e-12)
