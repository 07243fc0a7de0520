"""The command line as a user runs it: JSON outputs and one-line errors with exit status 2."""
import json
import sqlite3
import subprocess
import sys

import pytest


def gaitbench(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


@pytest.fixture(scope="module")
def evolved(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    r = gaitbench("evolve", "--backend", "mujoco", "--strategy", "cc-seeded", "--world", "planar",
                  "--generations", "3", "--population", "20", "--seed", "5", "--db", str(tmp / "db.sqlite"),
                  "--out", str(tmp), "--json")
    assert r.returncode == 0, r.stderr
    return tmp, json.loads(r.stdout)


def test_evolve_json(evolved):
    _, s = evolved
    assert {"run_id", "best_fitness", "history", "champion"} <= set(s)
    assert [h["generation"] for h in s["history"]] == [0, 1, 2]
    assert set(s["history"][0]) == {"generation", "best", "mean"}
    assert s["best_fitness"] == max(h["best"] for h in s["history"])


def test_eval_gives_back_the_stored_fitness(evolved):
    _, s = evolved
    r = gaitbench("eval", s["champion"], "--backend", "mujoco", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"backend", "fitness", "distance", "fell"} <= set(out)
    assert out["fitness"] == s["best_fitness"]  # bit for bit


def test_backends_json():
    r = gaitbench("backends", "--json")
    rows = json.loads(r.stdout)
    mujoco = next(row for row in rows if row["name"] == "mujoco")
    assert mujoco["available"] and mujoco["version"]


def test_help_lists_every_subcommand():
    r = gaitbench("--help")
    for cmd in ("backends", "evolve", "eval", "resume", "runs", "experiment"):
        assert cmd in r.stdout


def _one_error_line(r, *fragments):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def test_unknown_backend_lists_known(tmp_path):
    r = gaitbench("evolve", "--backend", "havok", "--db", str(tmp_path / "db.sqlite"))
    _one_error_line(r, "unknown backend 'havok'", "known: mujoco")


def test_out_of_range_parameter_writes_nothing(tmp_path):
    db = tmp_path / "db.sqlite"
    r = gaitbench("evolve", "--population", "1", "--db", str(db))
    _one_error_line(r, "ga.population", "got 1")
    assert not db.exists() or sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0


def test_broken_genome_file(tmp_path):
    bad = tmp_path / "g.json"
    bad.write_text('{"format": "gaitbench-genome", "version": 1, "network": {"neurons": 6}}')
    r = gaitbench("eval", str(bad))
    _one_error_line(r, str(bad), "network", "weights")


def test_resume_unknown_run(tmp_path):
    r = gaitbench("resume", "42", "--db", str(tmp_path / "db.sqlite"))
    _one_error_line(r, "no run with id 42")
