"""Evolution end to end on real MuJoCo: improvement, reproducibility, interruption and resume."""

import json
import sqlite3

import numpy as np
import pytest

from harness.core.config import GAConfig, RunConfig
from harness.run.evolve import evolve, resume
from harness.run.store import Store, StoreError


def _cfg(generations=6, seed=7, strategy="adaptive"):
    return RunConfig(seed=seed, ga=GAConfig(strategy=strategy, population=30, generations=generations))


def test_short_evolution_improves_on_generation_zero(tmp_path):
    with Store(tmp_path / "db.sqlite") as store:
        s = evolve(_cfg(generations=10), store, tmp_path, progress=False)
    best = [h["best"] for h in s.history]
    assert best[-1] > best[0]
    assert all(b1 >= b0 for b0, b1 in zip(best, best[1:]))  # elitism: the best is never lost


def test_same_seed_same_history(tmp_path):
    import os

    from harness.run.cost import of_run

    with Store(tmp_path / "a.sqlite") as a, Store(tmp_path / "b.sqlite") as b:
        s1 = evolve(_cfg(generations=3), a, tmp_path / "a", progress=False)
        h1, h2 = s1.history, evolve(_cfg(generations=3), b, tmp_path / "b", progress=False).history
        cost, took = of_run(a, s1.run_id), sum(h["seconds"] for h in a.history(s1.run_id))
    assert h1 == h2
    # Its cost: each phase's wall on this machine's cores, the evaluation's no less than its generations'.
    assert cost == s1.cost and cost["cores"] == cost["evaluation"]["cores"] == (os.cpu_count() or 1)
    assert cost["evaluation"]["wall_s"] >= took * 0.999 > 0 and cost["cpu_s"] > 0
    assert cost["core_s"] == pytest.approx(
        sum(cost[p]["wall_s"] * cost[p]["cores"] for p in ("evaluation", "selection"))
    )
    with Store(tmp_path / "c.sqlite") as c:
        h3 = evolve(_cfg(generations=3, seed=8), c, tmp_path / "c", progress=False).history
    assert h3 != h1


def test_interrupted_run_resumes_to_the_same_result(tmp_path):
    with Store(tmp_path / "full.sqlite") as store:
        full = evolve(_cfg(), store, tmp_path / "full", progress=False)

    def interrupt(generation, scores):
        if generation == 2:
            raise KeyboardInterrupt

    db = tmp_path / "cut.sqlite"
    with Store(db) as store:
        with pytest.raises(KeyboardInterrupt):
            evolve(_cfg(), store, tmp_path / "cut", progress=False, on_generation=interrupt)
        assert [h["generation"] for h in store.history(1)] == [0, 1, 2]
        assert store.run(1)["status"] == "running"
    with sqlite3.connect(db) as conn:  # no half-written generation
        assert conn.execute("SELECT COUNT(*) FROM individuals").fetchone()[0] == 3 * 30
    with Store(db) as store:
        resumed = resume(store, 1, tmp_path / "cut", progress=False)
        assert store.run(1)["status"] == "finished"
    assert resumed.history == full.history
    assert resumed.best_fitness == full.best_fitness
    a = json.loads((tmp_path / "full" / "run-1" / "champion.json").read_text())
    b = json.loads((tmp_path / "cut" / "run-1" / "champion.json").read_text())
    assert a["network"] == b["network"]


def test_store_holds_config_and_individuals(tmp_path):
    with Store(tmp_path / "db.sqlite") as store:
        s = evolve(_cfg(generations=2, strategy="random"), store, tmp_path, progress=False)
        run = store.run(s.run_id)
        assert run["config"]["ga"]["strategy"] == "random" and run["engine_version"] == s.engine_version
        bests = store.generation_bests(s.run_id)
        top = max(bests, key=lambda b: b["fitness"])
        best = store.individual(s.run_id, top["generation"], top["idx"])
    assert [b["generation"] for b in bests] == [0, 1]
    np.testing.assert_array_equal(best["genes"], top["genes"])
    assert best["genes"].shape == (48,)
    assert best["fitness"] == pytest.approx(max(h["best"] for h in s.history))
    assert np.all(np.abs(best["genes"]) <= 1.0)


def test_resume_refuses_another_engine_version_and_a_second_writer(tmp_path):
    db = tmp_path / "db.sqlite"
    with Store(db) as store:
        s = evolve(_cfg(generations=2), store, tmp_path, progress=False)
        store.conn.execute("UPDATE runs SET engine_version = '0.0.1', status = 'running' WHERE id = ?", (s.run_id,))
        store.conn.commit()
        with pytest.raises(StoreError, match="0.0.1"):
            resume(store, s.run_id, tmp_path, progress=False)
        genes = store.genes(s.run_id, 1)
        with pytest.raises(StoreError, match="resumed elsewhere"):  # generation 1 is already there
            store.commit_generation(s.run_id, 1, genes, _Scores(len(genes)), {}, 0.0)


class _Scores:
    """The fields the store reads, for a write that must be refused before it counts."""

    def __init__(self, n):
        self.fitness = self.distance = np.zeros(n)
        self.fell = self.diverged = self.walker = np.zeros(n, bool)
        self.reasons = [""] * n


def test_champion_paths_are_stored_relative_to_the_store(tmp_path):
    import shutil

    from harness.run.records import load_study

    with Store(tmp_path / "a" / "db.sqlite") as store:
        evolve(_cfg(generations=1), store, tmp_path / "a" / "out", progress=False)
        assert store.run(1)["champion"] == "out/run-1/champion.json"
    shutil.move(tmp_path / "a", tmp_path / "b")  # store and results moved together
    study = load_study(tmp_path / "b" / "db.sqlite")
    assert study["runs"][0]["champion_scores"]["fitness"] == study["runs"][0]["history"][0]["best"]


def test_resume_refuses_a_changed_robot_file_and_not_another_commit_of_the_same_code(tmp_path):
    """Resume once ignored the URDF's content; then refused any other commit, documentation too."""
    import dataclasses
    import shutil

    from harness.core.config import EvalConfig

    urdf = tmp_path / "biped.urdf"
    shutil.copy(EvalConfig().robot_path(), urdf)
    cfg = dataclasses.replace(_cfg(generations=3), eval=EvalConfig(robot=str(urdf)))
    db = tmp_path / "db.sqlite"
    with Store(db) as store:
        with pytest.raises(KeyboardInterrupt):
            evolve(cfg, store, tmp_path, progress=False, on_generation=_stop_after(0))
        assert len(store.run_meta(1)["robot_sha256"]) == 64
        urdf.write_text(urdf.read_text().replace('<mass value="6.0"', '<mass value="6.5"'))
        with pytest.raises(StoreError, match="robot file .* changed"):
            resume(store, 1, tmp_path, progress=False)
        shutil.copy(EvalConfig().robot_path(), urdf)  # the same content again: resumable
        store.conn.execute("UPDATE runs SET git_commit = 'f00d' || substr(git_commit, 5) WHERE id = 1")
        store.conn.commit()  # another commit (of documentation, say) with the same code: resumable
        assert len(resume(store, 1, tmp_path, progress=False).history) == 3


def test_a_code_change_blocks_a_resume_unless_allowed_and_an_old_run_falls_back_to_its_commit(tmp_path):
    db = tmp_path / "db.sqlite"
    with Store(db) as store:
        with pytest.raises(KeyboardInterrupt):
            evolve(_cfg(generations=3), store, tmp_path, progress=False, on_generation=_stop_after(0))
        assert len(store.run_meta(1)["code_sha256"]) == 64
        store.conn.execute("UPDATE run_meta SET value = 'f00d' WHERE key = 'code_sha256'")
        store.conn.commit()
        with pytest.raises(StoreError, match="code changed .*--allow-code-change"):
            resume(store, 1, tmp_path, progress=False)
        store.conn.execute("DELETE FROM run_meta WHERE key = 'code_sha256'")  # a run stored before the digest
        store.conn.execute("UPDATE runs SET git_commit = 'f00d' || substr(git_commit, 5) WHERE id = 1")
        store.conn.commit()
        from harness.run.provenance import git_commit

        if git_commit() != "unknown":
            with pytest.raises(StoreError, match="started at commit f00d.*--allow-code-change"):
                resume(store, 1, tmp_path, progress=False)
        s = resume(store, 1, tmp_path, progress=False, allow_code_change=True)
    assert len(s.history) == 3


def _stop_after(at):
    def stop(generation, _):
        if generation == at:
            raise KeyboardInterrupt

    return stop


def test_a_symmetric_run_resumes_bit_identical_and_writes_a_symmetric_champion(tmp_path):
    import dataclasses

    from harness.core import genome as genome_mod
    from harness.core.config import EvalConfig
    from harness.core.settings import override

    from conftest import interrupted_and_resumed

    ev = override(EvalConfig(), ["controller.initial_state=[1, 1, 1, -1, -1, -1]"])
    cfg = dataclasses.replace(
        _cfg(generations=3),
        eval=ev,
        ga=GAConfig(strategy="cc-seeded", population=12, generations=3, symmetry="bilateral"),
    )
    with Store(tmp_path / "db.sqlite") as store:
        whole = evolve(cfg, store, tmp_path / "whole", progress=False)
    resumed = interrupted_and_resumed(cfg, tmp_path / "cut.sqlite", tmp_path / "cut")
    assert resumed.history == whole.history
    g = genome_mod.load(whole.champion)
    m = [3, 4, 5, 0, 1, 2]
    np.testing.assert_array_equal(g.weights[np.ix_(m, m)], g.weights)
    assert g.evaluation["controller"]["initial_state"] == [1, 1, 1, -1, -1, -1]


@pytest.mark.slow  # 30-40 s; make test keeps the curriculum cell of tests/studies/test_walkers.py
def test_init_from_continues_another_runs_population_on_another_engine(tmp_path):
    """--init-from (a curriculum): generation 0 is the source run's next population, in rank
    order, repeated to the population size; the run is reproducible; a source of another
    strategy or without a finished generation is refused before anything is stored."""
    from harness.core.config import ConfigError

    with Store(tmp_path / "src.sqlite") as src:
        evolve(_cfg(generations=2, strategy="center-crossing"), src, tmp_path / "src", progress=False)
        bred = np.array(src.run(1)["ga_state"]["population"])
    init = f"{tmp_path / 'src.sqlite'}:1"
    cfg = RunConfig(
        backend="ode", seed=3, init_from=init, ga=GAConfig(strategy="center-crossing", population=45, generations=2)
    )
    with Store(tmp_path / "a.sqlite") as a, Store(tmp_path / "b.sqlite") as b:
        ha = evolve(cfg, a, tmp_path / "a", progress=False).history
        hb = evolve(cfg, b, tmp_path / "b", progress=False).history
        np.testing.assert_array_equal(a.genes(1, 0), bred[np.arange(45) % 30])
    assert ha == hb
    with Store(tmp_path / "c.sqlite") as c:
        with pytest.raises(ConfigError, match="evolved with --strategy center-crossing"):
            evolve(
                RunConfig(init_from=init, ga=GAConfig(strategy="adaptive", population=30, generations=1)),
                c,
                tmp_path / "c",
                progress=False,
            )
        with pytest.raises(ConfigError, match="no run with id 9"):
            evolve(
                RunConfig(
                    init_from=init[:-1] + "9", ga=GAConfig(strategy="center-crossing", population=30, generations=1)
                ),
                c,
                tmp_path / "c",
                progress=False,
            )
        assert c.runs() == []


def test_the_recorded_commit_names_uncommitted_code_edits_and_ignores_the_readme(tmp_path):
    import subprocess

    from harness.run.provenance import git_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    assert git_commit(tmp_path) == "unknown"  # not a checkout: nothing to name
    (tmp_path / "harness").mkdir()
    (tmp_path / "harness" / "m.py").write_text("A = 1\n")
    (tmp_path / "README.md").write_text("manual\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = git_commit(tmp_path)
    assert len(head) == 40 and int(head, 16) >= 0
    (tmp_path / "README.md").write_text("manual, edited\n")
    assert git_commit(tmp_path) == head  # documentation does not change a result
    (tmp_path / "harness" / "m.py").write_text("A = 2\n")
    one = git_commit(tmp_path)
    (tmp_path / "harness" / "m.py").write_text("A = 3\n")
    other = git_commit(tmp_path)
    assert one.startswith(head + "+dirty.") and other.startswith(head + "+dirty.") and one != other
    (tmp_path / "harness" / "m.py").write_text("A = 2\n")
    assert git_commit(tmp_path) == one  # the same edit, the same name
    (tmp_path / "harness" / "n.py").write_text("B = 1\n")  # a module not yet added counts too
    assert git_commit(tmp_path) not in (head, one)
    (tmp_path / "harness" / "n.py").unlink()
    (tmp_path / "notes.txt").write_text("not code\n")
    assert git_commit(tmp_path) == one


def test_the_code_digest_ignores_documentation_and_caches_and_names_every_code_edit(tmp_path):
    from harness.run.provenance import code_digest

    (tmp_path / "harness" / "__pycache__").mkdir(parents=True)
    (tmp_path / "backends").mkdir()
    (tmp_path / "robots").mkdir()
    (tmp_path / "harness" / "m.py").write_text("A = 1\n")
    (tmp_path / "pyproject.toml").write_text("[project]\n")
    (tmp_path / "setup.py").write_text("")
    (tmp_path / "README.md").write_text("manual\n")
    one = code_digest(tmp_path)
    assert len(one) == 64 and code_digest(tmp_path) == one
    (tmp_path / "README.md").write_text("manual, edited\n")
    (tmp_path / "harness" / "__pycache__" / "m.cpython-311.pyc").write_bytes(b"\0")
    (tmp_path / "backends" / "_shim.so").write_bytes(b"\0")
    assert code_digest(tmp_path) == one  # documentation, caches and builds change no result
    (tmp_path / "harness" / "m.py").write_text("A = 2\n")
    two = code_digest(tmp_path)
    (tmp_path / "robots" / "r.urdf").write_text("<robot/>")
    three = code_digest(tmp_path)
    (tmp_path / "robots" / "r.urdf").rename(tmp_path / "robots" / "s.urdf")
    assert len({one, two, three, code_digest(tmp_path)}) == 4  # an edit, a new file, a renamed one
