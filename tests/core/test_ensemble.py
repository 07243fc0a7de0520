"""Evolution across engines and conditions: the combination, the draws, the store, resume."""

import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from harness.core.config import ConfigError, EvalConfig, GAConfig, RunConfig
from harness.core.ensemble import Ensemble, combine, draw_conditions, parse_randomize
from harness.core.evaluate import Evaluator
from harness.run.evolve import evolve
from harness.run.store import Store
from robots.model import read
from robots.variants import with_masses

from conftest import interrupted_and_resumed

GENES = np.random.default_rng(3).uniform(-1, 1, (6, 42))


def test_parse_randomize_sorts_and_checks():
    assert parse_randomize("mass=0.9:1.1,friction=0.6:1.2") == (("friction", 0.6, 1.2), ("mass", 0.9, 1.1))
    for bad, word in (
        ("foo=1:2", "unknown"),
        ("friction=1.2:0.6", "LOW <= HIGH"),
        ("friction=a:b", "LOW:HIGH"),
        ("friction=0.01:1", "0.05"),
        ("mass=1:1,mass=1:1", "twice"),
    ):
        with pytest.raises(ConfigError, match=word):
            parse_randomize(bad)


def test_draws_depend_on_seed_and_generation_only():
    r = parse_randomize("friction=0.6:1.2,mass=0.9:1.1")
    a = draw_conditions(r, 3, seed=5, generation=7, links=("a", "b"))
    assert a == draw_conditions(r, 3, seed=5, generation=7, links=("a", "b"))
    assert a != draw_conditions(r, 3, seed=5, generation=8, links=("a", "b"))
    assert a != draw_conditions(r, 3, seed=6, generation=7, links=("a", "b"))
    assert all(0.6 <= c["friction"] <= 1.2 and all(0.9 <= v <= 1.1 for v in c["mass"].values()) for c in a)
    assert len({c["mass"]["a"] for c in a} | {c["mass"]["b"] for c in a}) == 6  # each link drawn on its own


def test_a_randomised_start_is_the_evaluation_with_that_soft_start():
    r = parse_randomize("soft_start=0:0.2")
    with Ensemble(["mujoco"], EvalConfig(), randomize=r, seed=3) as ens:
        (condition,) = ens.conditions(5)
        assert 0 <= condition["soft_start"] <= 0.2 and set(condition) == {"soft_start"}
        a = ens.evaluate_genes(GENES, "adaptive", 0.005, generation=5).parts[0][2]
        nominal = ens.evaluate_genes(GENES, "adaptive", 0.005).parts[0][2]
    soft = dataclasses.replace(EvalConfig().controller, soft_start=condition["soft_start"])
    with Evaluator("mujoco", dataclasses.replace(EvalConfig(), controller=soft)) as ev:
        b = ev.evaluate_genes(GENES, "adaptive", 0.005).scores
    np.testing.assert_array_equal(a.fitness, b.fitness)
    assert not np.array_equal(a.distance, nominal.distance)  # the start matters to these networks


def test_combine():
    v = np.array([[1.0, 0.2], [0.4, 0.6]])
    np.testing.assert_allclose(combine(v, "min"), [0.4, 0.2])
    np.testing.assert_allclose(combine(v, "mean"), [0.7, 0.4])
    np.testing.assert_allclose(combine(v, "blend"), [0.55, 0.3])


def test_min_of_means_averages_each_engines_conditions_then_takes_the_least_engine():
    # rows: (mujoco, c0), (mujoco, c1), (ode, c0), (ode, c1); two individuals
    v = np.array([[1.0, 0.0], [3.0, 0.2], [1.5, 0.4], [1.7, 0.0]])
    engines = ["mujoco", "mujoco", "ode", "ode"]
    np.testing.assert_allclose(combine(v, "min-of-means", engines), [1.6, 0.1])  # min(2.0, 1.6), min(0.1, 0.2)
    one_condition = v[[0, 2]]
    np.testing.assert_array_equal(
        combine(one_condition, "min-of-means", ["mujoco", "ode"]), combine(one_condition, "min")
    )
    np.testing.assert_array_equal(combine(v[:2], "min-of-means", engines[:2]), combine(v[:2], "mean"))
    with pytest.raises(ValueError, match="engine names"):
        combine(v, "min-of-means", engines[:3])


def test_scaled_masses_keep_the_com_and_scale_the_inertia(tmp_path):
    cfg = EvalConfig()
    robot = read(cfg.robot_path())
    out = read(with_masses(cfg.robot_path(), {"pelvis": 1.25}, tmp_path))
    a, b = robot.links["pelvis"], out.links["pelvis"]
    assert b.mass == pytest.approx(1.25 * a.mass)
    np.testing.assert_allclose(b.inertia, 1.25 * a.inertia)
    np.testing.assert_allclose(b.com, a.com)
    assert out.links["left_shank"].mass == robot.links["left_shank"].mass
    assert ET.parse(with_masses(cfg.robot_path(), {"pelvis": 1.25}, tmp_path)).getroot().get("name")


def test_single_engine_is_the_evaluator_unchanged():
    cfg = EvalConfig()
    with Ensemble(["mujoco"], cfg) as ens, Evaluator("mujoco", cfg) as ev:
        a = ens.evaluate_genes(GENES, "adaptive", 0.005, generation=3)
        b = ev.evaluate_genes(GENES, "adaptive", 0.005).scores
        parts = ens.evaluate_parts(GENES, "adaptive", 0.005)
    np.testing.assert_array_equal(a.fitness, b.fitness)
    # evaluate_parts: the same scores as one engine's part, combined by the rule (min of one)
    assert [(e, k) for e, k, _ in parts.parts] == [("mujoco", 0)]
    np.testing.assert_array_equal(parts.fitness, b.fitness)
    assert parts.row(0)["engines"][0]["backend"] == "mujoco"


def test_two_engines_at_once_score_what_each_scores_alone():
    """MuJoCo and ODE rolled out in two threads at once give each engine's own scores, and
    the combined fitness is their minimum."""
    cfg = EvalConfig()
    with Ensemble(["mujoco", "ode"], cfg) as ens:
        s = ens.evaluate_genes(GENES, "adaptive", 0.005)
    for name, _, part in s.parts:
        with Evaluator(name, cfg) as ev:
            np.testing.assert_array_equal(part.fitness, ev.evaluate_genes(GENES, "adaptive", 0.005).scores.fitness)
    np.testing.assert_array_equal(s.fitness, np.minimum(s.parts[0][2].fitness, s.parts[1][2].fitness))
    assert s.row(0)["engines"][1]["backend"] == "ode"


def _cfg(**kw):
    return RunConfig(backend="mujoco,ode", seed=3, ga=GAConfig(population=12, generations=4), **kw)


@pytest.mark.slow  # 30-40 s: two engines evolved, interrupted and resumed (make test-slow)
def test_randomised_run_across_engines_resumes_bit_identical(tmp_path):
    cfg = _cfg(randomize="friction=0.6:1.2,mass=0.9:1.1", conditions=2, combine="mean")
    with Store(tmp_path / "full.sqlite") as store:
        full = evolve(cfg, store, tmp_path / "full", progress=False)
        scores = store.engine_scores(full.run_id, 1)
    assert {(r["backend"], r["condition"]) for r in scores} == {(e, k) for e in ("mujoco", "ode") for k in (0, 1)}
    assert len(scores) == 4 * 12

    resumed = interrupted_and_resumed(cfg, tmp_path / "cut.sqlite", tmp_path / "cut")
    assert resumed.history == full.history
    champion = json.loads((tmp_path / "cut" / "run-1" / "champion.json").read_text())
    assert [e["backend"] for e in champion["provenance"]["scores"]["engines"]] == ["mujoco", "ode"]
    assert champion["provenance"]["randomize"] == "friction=0.6:1.2,mass=0.9:1.1"


def test_randomised_champion_is_the_best_generation_best_at_nominal_conditions(tmp_path):
    """Under randomisation each generation is scored under its own draw: the champion is not
    the luckiest stored score but the generation best that walks best under the nominal
    conditions, and its recorded scores are that nominal walk."""
    cfg = RunConfig(
        backend="mujoco", seed=5, randomize="friction=0.3:1.5,slope=-5:5", ga=GAConfig(population=12, generations=5)
    )
    with Store(tmp_path / "s.sqlite") as store:
        run = evolve(cfg, store, tmp_path / "out", progress=False)
        bests = store.generation_bests(run.run_id)
        history = store.history(run.run_id)
    assert [b["fitness"] for b in bests] == [h["best"] for h in history]
    with Evaluator("mujoco", cfg.eval) as ev:
        nominal = ev.evaluate_genes(np.stack([b["genes"] for b in bests]), cfg.ga.strategy, cfg.ga.coef).scores.fitness
    k = int(np.argmax(nominal))
    provenance = json.loads(Path(run.champion).read_text())["provenance"]
    assert provenance["generation"] == bests[k]["generation"]
    assert provenance["fitness"] == bests[k]["fitness"]  # the score it was selected on in evolution
    assert provenance["scores"]["fitness"] == nominal[k]
    assert provenance["selected_by"] == "nominal re-walk of each generation's best"


def test_min_combination_changes_the_search():
    with Ensemble(["mujoco", "ode"], EvalConfig(), how="min") as a:
        s = a.evaluate_genes(GENES, "adaptive", 0.005)
    assert np.all(s.fitness <= s.parts[0][2].fitness) and np.all(s.fitness <= s.parts[1][2].fitness)


def test_another_fitness_or_rule_version_is_refused():
    """A genome file or stored run of another fitness or walker-rule version is not comparable."""
    with pytest.raises(ConfigError, match="fitness_version 2"):
        EvalConfig(fitness_version=2)
    with pytest.raises(ConfigError, match="walker_rule 1"):
        EvalConfig(walker_rule=1)


@pytest.mark.parametrize("sensors", ["none", "proprio+contact"])
@pytest.mark.parametrize("engine", ["mujoco", "bullet", "dart", "ode"])
def test_a_population_scored_in_slices_scores_as_one_batch(engine, sensors):
    """score_genes bounds memory and interrupt latency by slicing the population, and a
    selection re-walks its champion alone; each episode is independent of its batch, so the
    slices' scores are one call's, bit for bit, open and closed loop, on every engine."""
    from conftest import require

    require(engine)
    cfg = dataclasses.replace(EvalConfig(), controller=dataclasses.replace(EvalConfig().controller, sensors=sensors))
    with Evaluator(engine, cfg) as ev:
        genes = np.random.default_rng(8).uniform(-1, 1, (5, 42 + ev.sensor_map.count * ev.n_joints))
        whole = ev.evaluate_genes(genes, "adaptive", 0.005).scores
        sliced = ev.score_genes(genes, "adaptive", 0.005, batch=2 if engine in ("mujoco", "ode") else 1)
    for name in ("fitness", "distance", "fell", "diverged", "walker"):
        np.testing.assert_array_equal(getattr(sliced, name), getattr(whole, name), err_msg=name)
    assert sliced.reasons == whole.reasons


def test_a_conditions_simulation_carries_over_to_the_next_generation_only_when_its_engine_model_is_the_same():
    """A launch drawn anew changes no engine model: the condition's simulation (and its worker
    processes) is taken over; a friction drawn anew is a new world, so a new simulation."""
    with Ensemble(["mujoco"], EvalConfig(), randomize=parse_randomize("soft_start=0:0.2"), conditions=2) as ens:
        first = [ev.sim for _, _, ev in ens._evaluators(0)[0]]
        pairs, conds = ens._evaluators(1)
        assert [ev.sim for _, _, ev in pairs] == first and len(set(map(id, first))) == 2
        assert [ev.cfg.controller.soft_start for _, _, ev in pairs] == [c["soft_start"] for c in conds]
    with Ensemble(["mujoco"], EvalConfig(), randomize=parse_randomize("friction=0.6:1.2"), conditions=1) as ens:
        first = ens._evaluators(0)[0][0][2].sim
        assert ens._evaluators(1)[0][0][2].sim is not first
