"""Bullet's and DART's closed loop steps its episodes side by side, each in a world of its own
(backends.stepped.LOCKSTEP): the same scores and trajectories, bit for bit, as one at a time."""

import dataclasses

import numpy as np
import pytest

from backends import stepped
from harness.core import genome as genome_mod
from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator
from harness.core.settings import from_dict

from conftest import require

EXAMPLE = "examples/walker.json"


@pytest.mark.parametrize("engine", ["bullet", "dart"])
def test_side_by_side_worlds_are_one_world_at_a_time(engine, monkeypatch):
    require(engine)
    g = genome_mod.load(EXAMPLE)
    cfg = from_dict(EvalConfig, g.evaluation, "evaluation")
    rng = np.random.default_rng(7)
    genomes = [g] + [dataclasses.replace(g, weights=g.weights + rng.normal(0, 0.1, g.weights.shape)) for _ in range(4)]
    monkeypatch.setattr(stepped, "LOCKSTEP", 3)  # two groups, the second one short
    with Evaluator(engine, cfg, threads=1) as ev:
        side = ev.evaluate_genomes(genomes, record_links=True)
        monkeypatch.setattr(stepped, "LOCKSTEP", 1)
        alone = ev.evaluate_genomes(genomes, record_links=True)
    np.testing.assert_array_equal(side.scores.fitness, alone.scores.fitness)
    np.testing.assert_array_equal(side.trajectory.link_pos, alone.trajectory.link_pos)
    assert len(set(side.scores.fitness.tolist())) > 1  # the genomes walk differently
