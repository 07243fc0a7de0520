"""Selection on other engines (evolve --select-on, gaitbench select): the candidates, the
choice, what is recorded, and that the run itself is left alone."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.core.config import GAConfig, RunConfig
from harness.core.ensemble import Ensemble
from harness.run.evolve import evolve, reselect
from harness.run.select import candidates, first
from harness.run.store import Store

from conftest import require

CFG = RunConfig(backend="mujoco", seed=7, ga=GAConfig(population=8, generations=4))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    require("mujoco")
    tmp = tmp_path_factory.mktemp("select")
    with Store(tmp / "s.sqlite") as store:
        summary = evolve(CFG, store, tmp / "out", progress=False)
    return tmp, summary


def test_candidates_are_the_last_generation_and_each_generation_best(run):
    tmp, summary = run
    with Store(tmp / "s.sqlite") as store:
        pool = candidates(store, summary.run_id)
        bests = store.generation_bests(summary.run_id)
        last = store.genes(summary.run_id, CFG.ga.generations - 1)
    keys = [(c["generation"], c["idx"]) for c in pool]
    assert keys == sorted(set(keys))  # each once, in (generation, index) order
    assert {(b["generation"], b["idx"]) for b in bests} <= set(keys)
    assert [c["idx"] for c in pool if c["generation"] == CFG.ga.generations - 1] == list(range(len(last)))
    assert len(pool) == len(last) + CFG.ga.generations - 1
    assert all(np.array_equal(c["genes"], g) for c, g in zip(pool[-len(last) :], last))


def test_selecting_on_the_own_engine_gives_the_default_champion(run):
    """A walk on the engine it evolved on scores each candidate as stored, and the run's best
    is a generation's best: the same champion as without selection."""
    tmp, summary = run
    with Store(tmp / "s.sqlite") as store:
        path, scores = reselect(store, summary.run_id, ["mujoco"], tmp / "again")
        default = json.loads(Path(summary.champion).read_text())
    chosen = json.loads(path.read_text())
    assert chosen["network"] == default["network"]
    assert scores["fitness"] == default["provenance"]["fitness"] == summary.best_fitness
    assert chosen["provenance"]["selected_on"] == "mujoco"


def test_selection_on_other_engines_takes_the_best_candidate_there_and_leaves_the_run(run):
    require("ode")
    tmp, summary = run
    db = tmp / "s.sqlite"
    with Store(db) as store:
        before = store.run(summary.run_id)
        pool = candidates(store, summary.run_id)
    with Ensemble(["mujoco", "ode"], CFG.eval, how=CFG.combine) as judge:
        walked = judge.evaluate_genes(np.stack([c["genes"] for c in pool]), CFG.ga.strategy, CFG.ga.coef)
    k = int(np.argmax(walked.fitness))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "select",
            str(summary.run_id),
            "--on",
            "mujoco,ode",
            "--db",
            str(db),
            "--out",
            str(tmp / "sel"),
            "--json",
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    doc = json.loads(Path(result["champion"]).read_text())
    assert Path(result["champion"]).name == "champion-on-mujoco+ode.json"
    assert (doc["provenance"]["generation"], result["fitness"]) == (pool[k]["generation"], walked.fitness[k])
    assert [e["backend"] for e in result["engines"]] == ["mujoco", "ode"]
    assert doc["provenance"]["selected_by"].startswith("walk on mujoco,ode (min)")
    with Store(db) as store:
        assert store.run(summary.run_id) == before  # the run, its champion included, is unchanged
        walks = store.selection_walks(summary.run_id, "mujoco,ode")  # every candidate's walk, kept
    assert len(walks) == 2 * len(pool)
    ode = [w for w in walks if w["backend"] == "ode"]
    assert [(w["generation"], w["idx"]) for w in ode] == [(c["generation"], c["idx"]) for c in pool]
    assert [w["fitness"] for w in ode] == walked.parts[1][2].fitness.tolist()
    assert result["candidates"] == len(pool)
    assert result["walkers"] == {e: int(part.walker.sum()) for e, _, part in walked.parts}
    assert result["walkers_on_all"] == int(walked.walker.sum())


def test_an_unknown_selecting_engine_is_named(run):
    tmp, summary = run
    for args in (
        ["select", str(summary.run_id), "--on", "mujoco,havok"],
        ["evolve", "--select-on", "havok", "--generations", "1"],
    ):
        out = subprocess.run(
            [sys.executable, "-m", "harness.cli", *args, "--db", str(tmp / "s.sqlite"), "--out", str(tmp / "x")],
            capture_output=True,
            text=True,
        )
        assert out.returncode == 2 and "havok" in out.stderr and "--" in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_walkers_first_without_engines_to_walk_on_is_refused(run):
    tmp, _ = run
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "evolve",
            "--select-on",
            "",
            "--select-by",
            "walkers",
            "--generations",
            "1",
            "--db",
            str(tmp / "refused.sqlite"),
            "--out",
            str(tmp / "x"),
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "--select-on" in out.stderr, out.stderr
    assert not (tmp / "refused.sqlite").exists()


def test_walkers_first_ranks_the_most_engines_walked_on_then_fitness_earliest_on_ties():
    """The fitness alone takes its maximum; walkers first takes a walker on more engines over
    any fitness, the fitness among equal counts, the earliest of equals, a NaN fitness last."""
    fitness = np.array([5.0, 1.0, 2.0, 2.0, np.nan, 9.0])
    walkers = np.array(
        [
            [0, 1, 1, 1, 1, 0],  # engine a
            [0, 0, 1, 1, 1, 0],
        ]
    )  # engine b
    assert first(fitness, walkers) == 5
    assert first(fitness, walkers, "walkers") == 2  # two engines, fitness 2 (3 ties it: later)
    assert first(fitness, walkers[:1], "walkers") == 2  # one engine: 1, 2, 3, 4 walk; 2 is fitter than 1
    assert first(fitness, np.zeros_like(walkers), "walkers") == first(fitness, walkers) == 5
    assert first(np.array([np.nan, 0.0]), np.zeros((1, 2))) == 1
    with pytest.raises(ValueError, match="luck"):
        first(fitness, walkers, "luck")


def test_selection_walkers_first_names_its_rule_and_file(run):
    """With no walker among the candidates (four generations of eight), walkers first is the
    fitness's choice; it is written under its own name and says how it chose."""
    tmp, summary = run
    with Store(tmp / "s.sqlite") as store:
        path, scores = reselect(store, summary.run_id, ["mujoco"], tmp / "w", by="walkers")
        walks = store.selection_walks(summary.run_id, "mujoco")
    assert not any(w["walker"] for w in walks)
    doc = json.loads(path.read_text())
    assert path.name == "champion-on-mujoco-walkers.json"
    assert doc["provenance"]["selected_by"].startswith("walk on mujoco (walkers first, then min)")
    assert scores["fitness"] == summary.best_fitness == max(w["fitness"] for w in walks)


def test_a_selection_already_written_is_read_back_and_one_that_does_not_match_is_walked_again(run):
    """A second reselect of the same run, engines and rule reads the file the first wrote (its
    scores, the file untouched); a file whose provenance names another seed is walked again and
    rewritten."""
    tmp, summary = run
    with Store(tmp / "s.sqlite") as store:
        path, scores = reselect(store, summary.run_id, ["mujoco"], tmp / "kept")
        stamp = path.stat().st_mtime_ns
        assert reselect(store, summary.run_id, ["mujoco"], tmp / "kept") == (path, scores)
        assert path.stat().st_mtime_ns == stamp
        doc = json.loads(path.read_text())
        doc["provenance"]["seed"] += 1
        path.write_text(json.dumps(doc))
        again, rescored = reselect(store, summary.run_id, ["mujoco"], tmp / "kept")
    assert again == path and rescored == scores
    assert json.loads(path.read_text())["provenance"]["seed"] == CFG.seed


@pytest.mark.parametrize("first_full", [1, 3, 8])
def test_a_walkers_first_selection_walks_only_contenders_and_picks_the_full_walks_champion(run, first_full):
    """The contender walk (select._contender) against every candidate walked on every engine:
    the same candidate, whatever the incumbent it starts from; no more walks than the full one."""
    import dataclasses

    from harness.run.select import _contender, walk_on

    require("ode")
    tmp, summary = run
    engines = ["ode", "mujoco"]
    cfg = dataclasses.replace(CFG, select_by="walkers", combine="min", select_on=",".join(engines))
    with Store(tmp / "s.sqlite") as store:
        pool = candidates(store, summary.run_id)
        genes = np.stack([c["genes"] for c in pool])
        full = walk_on(engines, cfg, genes)
        expected = first(full.fitness, np.stack([p[2].walker for p in full.parts]), "walkers")
        label = f"ode,mujoco,{first_full}"  # each case's walks stored apart
        assert _contender(cfg, store, summary.run_id, engines, pool, genes, None, first_full) == expected
        store.conn.execute("UPDATE selection_walks SET engines = ? WHERE engines = 'ode,mujoco'", (label,))
        walks = store.selection_walks(summary.run_id, label)
    assert len([w for w in walks if w["backend"] == "ode"]) == len(pool)  # the first engine: every candidate
    assert len(walks) <= 2 * len(pool)
    by = {(w["generation"], w["idx"], w["backend"]): w["fitness"] for w in walks}
    for e, (_, _, part) in zip(engines, full.parts):  # each stored walk is the full walk's score
        for c, f in zip(pool, part.fitness):
            assert by.get((c["generation"], c["idx"], e), f) == f
