"""The shipped example genome (examples/walker.json): the main job's champion. It loads, and on
every engine, under the evaluation settings recorded in it, it scores bit for bit what its
provenance recorded and is a walker; the slow test re-evolves it with the main job's defaults."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.cli.common import load_genome
from harness.core.evaluate import Evaluator

from conftest import require

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "walker.json"
FOUR = ("mujoco", "bullet", "dart", "ode")


def _recorded(backend: str) -> dict:
    rows = json.loads(EXAMPLE.read_text())["provenance"]["scores"]["engines"]
    return next(r for r in rows if r["backend"] == backend)


def test_the_example_records_where_it_came_from():
    prov = json.loads(EXAMPLE.read_text())["provenance"]
    assert prov["seed"] == 4 and len(prov["git_commit"]) == 40 and prov["selected_on"] == ",".join(FOUR)
    assert {r["backend"] for r in prov["scores"]["engines"]} == set(FOUR)


@pytest.mark.parametrize("backend", FOUR)
def test_the_example_walks_as_recorded_on_every_engine(backend):
    require(backend)
    g, cfg = load_genome(EXAMPLE)
    with Evaluator(backend, cfg) as ev:
        row = ev.evaluate_genome(g).scores.row(0)
    want = _recorded(backend)
    assert row["walker"] and row["walker_failures"] == [] and row["walker_rule"] == want["walker_rule"]
    assert (row["fitness"], row["distance"], row["steps"]) == (want["fitness"], want["distance"], want["steps"])
    # ... and by biomechanics' names it skips: flight, one foot leading (docs: reference, gaits)
    assert row["gait_class"] == "skip" and not row["walker_v3"]
    assert {"class", "step_symmetry", "trunk"} <= set(row["walker_v3_failures"])
    assert row["gait"]["flight"] > 0.1 and min(row["gait"]["duty_factor"]) < 0.3


def test_eval_json_gives_each_engines_gait_class_and_version_3s_verdict():
    for backend in FOUR:
        require(backend)
    r = subprocess.run(
        [sys.executable, "-m", "harness.cli", "eval", str(EXAMPLE), "--backend", "all", "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert sorted(x["backend"] for x in rows) == sorted(FOUR)
    for x in rows:
        assert x["gait_class"] == "skip" and x["walker"] and x["walker_rule"] == 2 and x["walker_v3"] is False
        assert set(x["gait"]) >= {"duty_factor", "flight", "double_support", "step_time_si", "froude", "mean_pitch"}


@pytest.mark.slow
def test_the_main_job_re_evolves_the_example_bit_for_bit(tmp_path):
    """`gaitbench evolve` with its defaults (about 20 min on 2 cores): the same champion."""
    for backend in FOUR:
        require(backend)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "evolve",
            "--db",
            str(tmp_path / "db.sqlite"),
            "--out",
            str(tmp_path),
            "--quiet",
            "--no-report",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    assert r.returncode == 0, r.stderr
    got, want = (json.loads(Path(p).read_text()) for p in (json.loads(r.stdout)["champion"], EXAMPLE))
    for key in ("weights", "biases", "taus", "sensor_weights"):
        assert np.array_equal(np.asarray(got["network"][key]), np.asarray(want["network"][key])), key
    recorded = want["provenance"]["scores"]["engines"]  # every recorded score, bit for bit (0.3.0 adds measures)
    assert [{k: g[k] for k in w} for g, w in zip(got["provenance"]["scores"]["engines"], recorded)] == recorded
