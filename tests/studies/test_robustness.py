"""Robustness sweeps: the tolerance's definition, level "none" is eval, reuse from the store."""

import json
import subprocess
import sys

import numpy as np
import pytest

from harness.core.config import ConfigError, EvalConfig, GAConfig, RunConfig
from harness.core.genome import load
from harness.run import tasks
from harness.run.evolve import evolve
from harness.run.store import Store
from harness.studies import robustness
from harness.studies.robustness import PERTURBATIONS, crossing


def test_crossing_interpolates_and_censors():
    levels, walking = [0.2, 0.6, 1.0, 1.5], [0.0, 0.4, 1.0, 1.0]
    assert crossing(levels, walking, 1.0, "low") == (pytest.approx(1.0 - (0.5 / 0.6) * 0.4), False)
    assert crossing(levels, walking, 1.0, "high") == (1.5, True)  # never below 50 % within the range
    assert crossing(levels, [1, 1, 0.2, 1], 1.0, "low") == (1.0, False)  # not walking at nominal


def test_tolerance_interval_brackets_the_estimate():
    p = PERTURBATIONS["mass"]
    rows = [
        {"level": lv, "walkers": [True] * k + [False] * (10 - k)} for lv, k in zip(p.levels, (0, 2, 6, 10, 9, 4, 1))
    ]
    t = robustness.tolerance(p, rows, np.random.default_rng(0), n_boot=300)
    assert t["low_ci"][0] <= t["low"] <= t["low_ci"][1] and 0.8 < t["low"] < 0.9
    assert t["high_ci"][0] <= t["high"] <= t["high_ci"][1] and 1.1 < t["high"] < 1.2


def test_unknown_perturbation_is_refused():
    with pytest.raises(ConfigError, match="--perturb"):
        robustness.check_names(["gusts"])


@pytest.fixture(scope="module")
def champion(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("robust")
    with Store(tmp / "db.sqlite") as store:
        s = evolve(RunConfig(seed=2, ga=GAConfig(population=10, generations=2)), store, tmp, progress=False)
    return tmp, s.champion


def test_level_none_is_eval_and_a_repeat_reuses_the_store(champion, monkeypatch):
    tmp, path = champion
    g, ev = load(path), EvalConfig()
    with Store(tmp / "db.sqlite") as store:
        r = robustness.run(
            g, path, ["mujoco", "ode"], ["motor_noise", "friction", "push", "pose", "soft_start"], ev, 3, 1, store
        )
        out = subprocess.run(
            [sys.executable, "-m", "harness.cli", "eval", path, "--backend", "all", "--json"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        evals = {x["backend"]: x for x in json.loads(out.stdout)}
        for row in r["rows"]:
            if row["perturbation"] == "none":
                assert row["fitness"] == [evals[row["backend"]]["fitness"]]
            if row["perturbation"] in ("motor_noise", "push", "pose") and row["level"] == 0.0:  # nominal, every trial
                none = next(x for x in r["rows"] if x["perturbation"] == "none" and x["backend"] == row["backend"])
                assert row["trials"] == 3 and row["fitness"] == none["fitness"] * 3
            if row["perturbation"] in ("friction", "soft_start"):
                assert row["trials"] == 1  # deterministic: one episode per level
            if row["perturbation"] == "soft_start" and row["level"] == 0.0:  # no soft start: eval itself
                assert row["fitness"] == [evals[row["backend"]]["fitness"]]
        noisy = [x for x in r["rows"] if x["perturbation"] == "motor_noise" and x["level"] == 0.2]
        assert any(
            len(set(x["fitness"])) > 1 for x in noisy
        )  # trials differ (a robot standing still scores 0.2 in each)
        pushed = [x for x in r["rows"] if x["perturbation"] == "push" and x["level"] == -30.0]
        assert any(len(set(x["fitness"])) > 1 for x in pushed)  # each trial pushed at its own moment
        posed = [x for x in r["rows"] if x["perturbation"] == "pose" and x["level"] == 0.3]
        assert all(len(set(x["fitness"])) > 1 for x in posed)  # each trial starts from its own pose
        monkeypatch.setattr(robustness, "level_trials", lambda *a, **k: pytest.fail("recomputed"))
        again = robustness.run(
            g, path, ["mujoco", "ode"], ["motor_noise", "friction", "push", "pose", "soft_start"], ev, 3, 1, store
        )
    assert json.loads(json.dumps(again)) == json.loads(json.dumps(r))


def test_mass_trials_are_the_same_in_parallel_and_alone(champion, monkeypatch):
    """Each trial's robot is drawn in the parent from the trial's seed: spreading the trials over
    processes changes nothing."""
    import tempfile

    tmp, path = champion
    g, p = load(path), PERTURBATIONS["mass"]
    with tempfile.TemporaryDirectory() as d:
        spread = robustness.level_trials(g, "mujoco", p, 1, EvalConfig(), 3, 7, d)
        monkeypatch.setattr(tasks.os, "cpu_count", lambda: 1)
        alone = robustness.level_trials(g, "mujoco", p, 1, EvalConfig(), 3, 7, d)
    assert [r["fitness"] for r in spread] == [r["fitness"] for r in alone]
    assert len({r["fitness"] for r in spread}) > 1 or len({r["distance"] for r in spread}) > 1  # trials differ


def test_a_closed_loop_genome_is_pushed_posed_and_noised(tmp_path):
    """Pushes, posed starts and motor noise reach the closed loop (level 0 is the nominal walk in
    every trial; a pose or noise changes the walk, each trial's its own; a push early in the
    walk, before this champion falls, changes it)."""
    import tempfile

    from harness.core.config import ControllerConfig

    ev = EvalConfig(controller=ControllerConfig(sensors="proprio+contact"))
    with Store(tmp_path / "db.sqlite") as store:
        s = evolve(
            RunConfig(seed=3, eval=ev, ga=GAConfig(strategy="center-crossing", population=6, generations=1)),
            store,
            tmp_path,
            progress=False,
        )
    g = load(s.champion)
    assert g.sensors
    with tempfile.TemporaryDirectory() as d:
        for name in ("push", "pose"):
            p = PERTURBATIONS[name]
            nominal = robustness.level_trials(g, "mujoco", p, p.levels.index(0.0), ev, 2, 1, d)
            assert [r["fitness"] for r in nominal] == [s.best_fitness] * 2
        p = PERTURBATIONS["pose"]
        posed = robustness.level_trials(g, "mujoco", p, p.levels.index(0.3), ev, 2, 1, d)
        assert len({r["distance"] for r in posed} | {s.best_fitness}) == 3  # each trial from its own pose
        p = PERTURBATIONS["motor_noise"]
        assert [r["fitness"] for r in robustness.level_trials(g, "mujoco", p, 0, ev, 2, 1, d)] == [s.best_fitness] * 2
        noisy = robustness.level_trials(g, "mujoco", p, p.levels.index(0.2), ev, 2, 1, d)
        assert len({r["distance"] for r in noisy} | {s.best_fitness}) == 3  # each trial its own noise
    from harness.core.evaluate import Evaluator

    forces = np.zeros((2, ev.physics_steps, 3))
    forces[1, 10:20, 0] = 300.0  # 30 N s forward at 0.1 s
    with Evaluator("mujoco", ev) as judge:
        walks = judge.evaluate_genomes([g, g], forces=forces).trajectory
    assert np.array_equal(walks.base_pos[0, :11], walks.base_pos[1, :11])  # the same walk until the push
    assert walks.base_pos[1, 20, 0] > walks.base_pos[0, 20, 0] + 0.01  # then pushed forward
