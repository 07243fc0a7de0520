"""evolve's presets: what the default (the main job) fills in, and that a given option wins."""

import json
import sqlite3
import subprocess
import sys

import pytest

from harness.core.settings import to_dict
from harness.run import presets
from harness.run.presets import DEFAULT_PRESET, PRESETS, main_job, resolve

from conftest import require

FOUR = ("mujoco", "bullet", "dart", "ode")


def test_resolve_fills_in_only_what_is_not_given():
    walker = PRESETS["walker"]
    got = resolve("walker", sensors=None, randomize="", conditions=None, combine="min", select_on=None, select_by=None)
    assert got == {
        "sensors": walker.sensors,
        "randomize": "",
        "conditions": walker.conditions,
        "combine": "min",
        "select_on": "all",
        "select_by": "walkers",
    }
    # no engines to walk on: the preset's walkers-first ranking has nothing to rank, the fitness chooses
    assert resolve("walker", select_on="", select_by=None) == {"select_on": "", "select_by": "fitness"}
    assert resolve("walker", select_on="", select_by="walkers")["select_by"] == "walkers"  # given: kept (and refused)
    assert resolve("open-loop", sensors=None, select_on=None) == {"sensors": "none", "select_on": ""}
    with pytest.raises(KeyError, match="seed"):
        resolve("walker", seed=None)


def test_the_default_evolve_is_the_walker_preset_selected_walkers_first_on_the_four(tmp_path):
    """A small run with no options but its size: stored as the walker preset says, the champion
    walked on the four engines and combined by the least of them (one condition each)."""
    for engine in FOUR:
        require(engine)
    assert DEFAULT_PRESET == "walker"
    db = tmp_path / "db.sqlite"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "evolve",
            "--generations",
            "1",
            "--population",
            "4",
            "--db",
            str(db),
            "--out",
            str(tmp_path),
            "--quiet",
            "--no-report",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    with sqlite3.connect(db) as conn:
        cfg = json.loads(conn.execute("SELECT config FROM runs").fetchone()[0])
    w = PRESETS["walker"]
    assert (
        cfg["eval"]["controller"]["sensors"],
        cfg["randomize"],
        cfg["conditions"],
        cfg["combine"],
        cfg["select_by"],
    ) == (w.sensors, w.randomize, w.conditions, w.combine, w.select_by)
    assert sorted(cfg["select_on"].split(",")) == sorted(FOUR)
    expected = json.loads(json.dumps(to_dict(main_job())))  # as stored: tuples are lists
    expected["ga"].update(generations=1, population=4)
    assert cfg == expected  # the main job's settings, the size aside
    c = json.loads(r.stdout)["champion_scores"]
    assert sorted(e["backend"] for e in c["engines"]) == sorted(FOUR)
    assert c["combine"] == "min-of-means" and c["fitness"] == min(e["fitness"] for e in c["engines"])
    genome = json.loads((tmp_path / "run-1" / "champion.json").read_text())
    assert genome["network"]["sensors"][-2:] == ["contact:left_foot", "contact:right_foot"]


def test_evolve_with_no_options_is_main_job_and_its_help_shows_main_jobs_values(tmp_path):
    """One source for the defaults: the settings ``evolve`` resolves with no options are
    ``presets.main_job()`` (and --print-config creates nothing); every default --help shows is
    main_job's value."""
    from harness.cli.run import evolve

    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness.cli",
            "evolve",
            "--print-config",
            "--db",
            str(tmp_path / "s"),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == json.loads(json.dumps(to_dict(main_job())))
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    job = main_job()
    fields = {
        "backend": job.backend,
        "seed": job.seed,
        "strategy": job.ga.strategy,
        "generations": job.ga.generations,
        "optimizer": job.ga.optimizer,
        "population": job.ga.population,
        "coef": job.ga.coef,
        "symmetry": job.ga.symmetry,
        "mutation_probability": job.ga.mutation_probability,
        "preset": DEFAULT_PRESET,
    }
    shown = {p.name: p.default for p in evolve.params if p.name in fields}
    shown["population"] = presets.population(shown["optimizer"], shown["population"])  # None: the optimiser's
    assert shown == fields
