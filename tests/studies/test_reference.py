"""The reference walking controller: its example walks step-through by the classifier's own
definitions, its policy runs a batch as it runs each episode alone, and its search reproduces."""

import json
import subprocess
import sys

import numpy as np
import pytest

from harness.core.evaluate import Evaluator
from harness.studies import reference

from conftest import require


@pytest.fixture(scope="module")
def mujoco():
    require("mujoco")
    with Evaluator("mujoco", reference.config(), threads=2) as ev:
        yield ev


@pytest.fixture(scope="module")
def example():
    return reference.load(reference.EXAMPLE)


@pytest.mark.parametrize("backend", ["mujoco", "bullet", "dart", "ode"])
def test_the_example_is_a_version_3_walk_on_every_engine(backend, example):
    """The same parameters, one walk by rule 3 on each of the four (docs: findings, reference walk)."""
    require(backend)
    with Evaluator(backend, reference.config(), threads=1) as ev:
        scores, _ = reference.walk(ev, example)
    row = reference.summary(backend, scores.row(0))
    assert row["gait_class"] == "walk" and row["walker_v3"], row["walker_v3_failures"]
    assert min(row["duty_factor"]) >= 0.5  # each foot down at least half the time
    assert row["double_support"] > 0  # both feet down between steps
    assert row["hip_sign_changes"] >= 4  # the legs pass each other (step-through), as no evolved walk has
    assert not row["fell"] and row["distance"] > 1.0


def test_a_batch_walks_each_episode_as_it_walks_alone(mujoco, example):
    """Two worker processes, the example between two random controllers that fall at other
    times: the policy's per-episode state follows its episode through the batch's subsets."""
    others = reference.from_unit(np.random.default_rng(7).random((2, len(reference.NAMES))))
    alone, _ = reference.walk(mujoco, example)
    batch, _ = reference.walk(mujoco, np.stack([others[0], example, others[1]]))
    assert batch.row(1) == alone.row(0)


def test_the_search_reproduces_and_stays_in_the_box(mujoco):
    a = reference.search([mujoco], seed=1, generations=2, popsize=4)
    b = reference.search([mujoco], seed=1, generations=2, popsize=4)
    assert np.array_equal(a["values"], b["values"]) and a["score"] == b["score"]
    assert np.all(a["values"] >= reference.LOW) and np.all(a["values"] <= reference.HIGH)


def test_a_saved_file_loads_back_exactly(tmp_path, example):
    path = tmp_path / "ref.json"
    reference.save(path, example, {"command": "test"})
    assert np.array_equal(reference.load(path), example)


@pytest.mark.parametrize(
    "doc, words",
    [
        ({"format": "other"}, "not a reference-controller file"),
        ({"format": reference.FORMAT, "parameters": {"phi0": 0.1}}, "'parameters' must hold exactly"),
        (
            {"format": reference.FORMAT, "parameters": dict.fromkeys(reference.NAMES, 0.0) | {"cd": 9.0}},
            "outside the controller's box: cd",
        ),
    ],
)
def test_a_bad_file_gets_one_line_naming_it(tmp_path, doc, words):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    r = subprocess.run(
        [sys.executable, "-m", "harness.cli", "reference", str(path), "--backend", "mujoco"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and str(path) in r.stderr and words in r.stderr


def test_a_search_option_without_search_is_refused():
    r = subprocess.run(
        [sys.executable, "-m", "harness.cli", "reference", "--out", "x.json", "--backend", "mujoco"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == "" and "--out: only with --search" in r.stderr


def test_the_world_options_reach_the_walk():
    """The shipped walk is tuned to the flat: uphill at 2 degrees it falls back on MuJoCo
    (docs: findings, reference walk, the margins' table)."""
    require("mujoco")
    r = subprocess.run(
        [sys.executable, "-m", "harness.cli", "reference", "--backend", "mujoco", "--slope", "2", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)["engines"][0]
    assert row["fell"] and row["distance"] < 0
