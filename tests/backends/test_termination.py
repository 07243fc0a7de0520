"""Episodes end at the fall on every engine (a dm_control-style termination) and score
exactly what the full episodes score; the samples after the end repeat the last one."""

import dataclasses

import numpy as np

from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator


def test_early_termination_scores_equal_the_full_episodes(engine):
    cfg = dataclasses.replace(EvalConfig(), duration=3.0)
    genes = np.random.default_rng(11).uniform(-1, 1, (8, 48))
    genes[0, :36], genes[0, 36:42] = 0.0, [0, 1, 1, 0, 1, 1]  # no weights; biases hold the standing pose
    out = {}
    for early in (True, False):
        with Evaluator(engine, cfg, early_termination=early) as ev:
            out[early] = ev.evaluate_genes(genes, "random", 0.0)
    cut, full = out[True], out[False]
    T = cfg.physics_steps
    assert all(cut.scores.row(i) == full.scores.row(i) for i in range(len(genes)))
    ended = cut.trajectory.ended
    fell = cut.scores.fell
    assert fell.any() and (~fell).any()  # the probe has both
    np.testing.assert_array_equal(ended[~fell], T)
    np.testing.assert_array_equal(ended[fell], np.round(cut.scores.fall_time[fell] / cfg.world.dt).astype(int))
    np.testing.assert_array_equal(full.trajectory.ended, T)
    for b in np.flatnonzero(fell):  # held after the end; the same up to it
        e = ended[b]
        np.testing.assert_array_equal(
            cut.trajectory.base_pos[b, e:], np.broadcast_to(cut.trajectory.base_pos[b, e], (T + 1 - e, 3))
        )
        np.testing.assert_array_equal(cut.trajectory.joint_pos[b, : e + 1], full.trajectory.joint_pos[b, : e + 1])
