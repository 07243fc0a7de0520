"""The walker census over (evolved on) cells: parsing, and a small census checked against eval."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from harness.core import genome as genome_mod
from harness.core.config import ConfigError, EvalConfig
from harness.core.evaluate import Evaluator
from harness.core.settings import to_dict
from harness.run.store import Store
from harness.studies import walkers


def test_cells_parse_to_canonical_forms():
    assert walkers.parse_cell("mujoco, ode@mass=0.9:1.1,friction=0.6:1.2") == (
        "mujoco,ode",
        "friction=0.6:1.2,mass=0.9:1.1",
        "",
        "",
    )
    assert walkers.parse_cell("ode") == ("ode", "", "", "")
    four = ",".join(walkers.backends.known())
    assert walkers.parse_cell("mujoco{fitness.antiphase_target=0.75} ~ all") == (
        "mujoco",
        "",
        "fitness.antiphase_target=0.75",
        four,
    )
    assert walkers.stages_name("ode>mujoco~ode, mujoco") == "ode>mujoco~ode,mujoco"
    for bad in ("nope", "ode,ode", "ode@friction=3:1", "mujoco~havok", "mujoco~ode,ode"):
        with pytest.raises(ConfigError):
            walkers.parse_cell(bad)


def test_small_census_counts_what_eval_says(tmp_path):
    ev = EvalConfig()
    with Store(tmp_path / "db.sqlite") as store:
        rows = walkers.run(["mujoco", "mujoco,ode"], ("adaptive",), 2, 2, 8, ev, store, tmp_path, progress=False)
        stored = store.experiment(
            "walkers",
            {
                "cells": ["mujoco", "mujoco,ode"],
                "strategies": ["adaptive"],
                "runs": 2,
                "generations": 2,
                "population": 8,
                "combine": "min",
                "eval": to_dict(ev),
            },
        )
    assert stored["rows"] == json.loads(json.dumps(rows))
    assert [r["cell"] for r in rows] == ["mujoco", "mujoco,ode"]
    for r in rows:
        assert r["all"] <= min(r["on"].values()) and r["runs"] == 2 and len(r["champions"]) == 2
        assert sum(r["failures"]["mujoco"].values()) >= 2 - r["on"]["mujoco"]
    champion = rows[1]["champions"][0]
    with Evaluator("ode", ev) as e:  # the census's verdict is eval's
        row = e.evaluate_genome(genome_mod.load(champion["champion"])).scores.row(0)
    assert row["fitness"] == champion["scores"]["ode"]["fitness"]


def test_stage_settings_parse_to_one_canonical_form_and_are_checked_as_set_is():
    stage = walkers.parse_cell("mujoco@friction=0.6:1.2{ fitness.antiphase_target = 0.75; controller.spring_band=0.8 }")
    assert stage == ("mujoco", "friction=0.6:1.2", "controller.spring_band=0.8;fitness.antiphase_target=0.75", "")
    assert (
        walkers.cell_name(stage) == "mujoco@friction=0.6:1.2{controller.spring_band=0.8;fitness.antiphase_target=0.75}"
    )
    assert walkers.stages_name(walkers.cell_name(stage)) == walkers.cell_name(stage)
    ev = stage.eval_config(EvalConfig())
    assert (ev.fitness.antiphase_target, ev.controller.spring_band) == (0.75, 0.8)
    assert walkers.parse_cell("ode").eval_config(ev) is ev
    for bad, says in (
        ("mujoco{fitness.nope=1}", "no such setting"),
        ("mujoco{fitness.antiphase_target=2}", "[0, 1]"),
        ("mujoco{fitness.antiphase_target=0.5", "braces"),
        ("mujoco{a.b=1;a.b=2}", "each field once"),
        ("mujoco{fitness.antiphase_target}", "SECTION.FIELD=VALUE"),
    ):
        with pytest.raises(ConfigError, match=re.escape(says)):
            walkers.parse_cell(bad)


def test_stages_parse_and_all_names_the_four():
    assert walkers.parse_stages("mujoco > all") == [
        ("mujoco", "", "", ""),
        (",".join(walkers.backends.known()), "", "", ""),
    ]
    assert walkers.stages_name("ode>mujoco, ode@friction=0.6:1.2") == "ode>mujoco,ode@friction=0.6:1.2"
    for bad in ("mujoco>", "mujoco>>ode", "mujoco>nope", "mujoco~ode>ode"):
        with pytest.raises(ConfigError):
            walkers.parse_stages(bad)


def test_a_curriculum_cell_starts_each_seed_from_its_own_first_stage(tmp_path):
    """Stage 2 of seed S starts from stage 1 of seed S (its config says so, its generation 0
    is that run's bred population), the row judges the last stage, and a rerun reuses all."""
    ev = EvalConfig()
    args = (["mujoco>mujoco,ode"], ("center-crossing",), 2, 2, 6, ev)
    with Store(tmp_path / "db.sqlite") as store:
        (row,) = walkers.run(*args, store, tmp_path, progress=False, stage_generations=1)
        first, last = row["stage_run_ids"]
        assert row["cell"] == "mujoco>mujoco,ode" and last == row["run_ids"] and len(first) == 2
        for seed, (a, b) in enumerate(zip(first, last), start=1):
            src, dst = store.run(a), store.run(b)
            assert (src["backend"], dst["backend"], src["seed"], dst["seed"]) == ("mujoco", "mujoco,ode", seed, seed)
            assert dst["config"]["init_from"] == f"{(tmp_path / 'db.sqlite').resolve()}:{a}"
            assert dst["config"]["ga"]["generations"] == 1 and src["config"]["ga"]["generations"] == 2
            bred = np.asarray(src["ga_state"]["population"])
            assert np.array_equal(store.genes(b, 0), bred[np.arange(6) % len(bred)])
        n = len(store.runs())
        (again,) = walkers.run(*args, store, tmp_path, progress=False, stage_generations=1)
        assert len(store.runs()) == n and again["run_ids"] == row["run_ids"]


def test_a_curriculum_in_the_fitness_runs_each_stage_under_its_settings_and_judges_the_last(tmp_path):
    ev = EvalConfig()
    cell = "mujoco{fitness.antiphase_target=0.5}>mujoco{fitness.antiphase_target=1}"
    with Store(tmp_path / "db.sqlite") as store:
        (row,) = walkers.run(
            [cell], ("center-crossing",), 1, 2, 6, ev, store, tmp_path, progress=False, stage_generations=1
        )
        (first,), (last,) = row["stage_run_ids"]
        targets = [store.run(r)["config"]["eval"]["fitness"]["antiphase_target"] for r in (first, last)]
    assert targets == [0.5, 1.0] and row["cell"] == cell and row["settings"] == []
    champion = row["champions"][0]
    judge = walkers.parse_stages(cell)[-1].eval_config(ev)
    with Evaluator("mujoco", judge) as e:  # judged under the last stage's fitness
        assert (
            e.evaluate_genome(genome_mod.load(champion["champion"])).scores.row(0)["fitness"]
            == champion["scores"]["mujoco"]["fitness"]
        )


def test_conditions_reach_the_randomised_stage_and_a_run_evolved_alone_is_reused(tmp_path):
    """--conditions K is the evolve run's conditions in a randomised stage only (a plain stage
    keeps 1), the row says so, and a run evolved before with the same command is found, not redone."""
    from harness.core.config import GAConfig, RunConfig
    from harness.run.evolve import evolve

    ev = EvalConfig()
    alone = RunConfig(
        backend="mujoco",
        seed=1,
        eval=ev,
        combine="mean",
        randomize="soft_start=0:0.2",
        conditions=2,
        ga=GAConfig(strategy="center-crossing", generations=2, population=6),
    )
    with Store(tmp_path / "db.sqlite") as store:
        before = evolve(alone, store, tmp_path, progress=False)
        rows = walkers.run(
            ["mujoco@soft_start=0:0.2", "mujoco>mujoco@soft_start=0:0.2"],
            ("center-crossing",),
            1,
            2,
            6,
            ev,
            store,
            tmp_path,
            combine="mean",
            progress=False,
            stage_generations=2,
            conditions=2,
        )
        runs = {r["id"]: store.run(r["id"])["config"] for r in store.runs()}
        stored = store.experiment(
            "walkers",
            {
                "cells": ["mujoco@soft_start=0:0.2", "mujoco>mujoco@soft_start=0:0.2"],
                "strategies": ["center-crossing"],
                "runs": 1,
                "generations": 2,
                "population": 6,
                "combine": "mean",
                "eval": to_dict(ev),
                "conditions": 2,
            },
        )
    assert rows[0]["run_ids"] == [before.run_id] and stored is not None
    (first,), (last,) = rows[1]["stage_run_ids"]
    assert runs[first]["conditions"] == 1 and runs[last]["conditions"] == 2 == runs[before.run_id]["conditions"]
    assert len(runs) == 3 and all(r["settings"] == ["combine=mean", "conditions=2"] for r in rows)


def test_a_selecting_cell_reuses_the_plain_cells_runs_and_ranks_walkers_first(tmp_path):
    """A '~ENGINES' cell's runs are its plain stage's (evolved once, found again), each champion
    selected as `gaitbench select --by walkers` writes it; the row's settings say so; a census
    with no selecting cell is refused before a store is made."""
    ev = EvalConfig()
    with Store(tmp_path / "db.sqlite") as store:
        plain, chosen = walkers.run(
            ["mujoco", "mujoco~mujoco"],
            ("center-crossing",),
            2,
            2,
            6,
            ev,
            store,
            tmp_path,
            progress=False,
            select_by="walkers",
        )
        configs = [store.run(r["id"])["config"] for r in store.runs()]
    assert chosen["run_ids"] == plain["run_ids"] and len(configs) == 2
    assert all(c["select_on"] == "" for c in configs)
    for c in chosen["champions"]:
        doc = json.loads(open(c["champion"]).read())
        assert c["champion"].endswith(f"run-{c['run_id']}/champion-on-mujoco-walkers.json")
        assert doc["provenance"]["selected_by"].startswith("walk on mujoco (walkers first, then min)")
    assert chosen["settings"] == ["select_by=walkers"] and plain["settings"] == []
    assert chosen["core_hours"] > plain["core_hours"]  # the selecting cell's walk is its runs' cost too
    walkers.check_selection(["mujoco", "mujoco>ode~all"], "walkers")
    with pytest.raises(ConfigError, match="no --cell ends in '~ENGINES'"):
        walkers.check_selection(["mujoco", "mujoco>ode"], "walkers")
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "experiment",
            "walkers",
            "--cell",
            "mujoco",
            "--select-by",
            "walkers",
            "--db",
            str(tmp_path / "no.sqlite"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "--select-by walkers" in out.stderr and len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "no.sqlite").exists()
