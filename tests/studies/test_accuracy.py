"""The speed-accuracy curve: first-order convergence where the explicit law is stable, and
the engines agree with each other at the default physics step."""

import numpy as np

from harness.studies.accuracy import run_curve

from conftest import ENGINES, require


def test_error_shrinks_with_the_step_and_engines_agree_at_the_default():
    for e in ENGINES:
        require(e)
    r = run_curve(list(ENGINES), dts=(0.002, 0.001, 0.0005))
    for e in ENGINES:
        err = {row["physics_dt"]: row for row in r["rows"] if row["backend"] == e}
        assert err[0.001]["error"] < err[0.002]["error"] / 10  # the explicit feet damping is stable below ~1.6 ms
        assert err[0.0005]["error"] < 0.8 * err[0.001]["error"]  # and converges from there (first order: ~1/2)
        assert err[0.001]["cross_engine_error"] < 1e-3  # rad: the four engines agree at the default step
        assert all(np.isfinite(row["steps_per_s"]) and row["steps_per_s"] > 0 for row in err.values())
