"""Evolution end to end on real MuJoCo: improvement, reproducibility, interruption and resume."""
import json
import sqlite3

import numpy as np
import pytest

from harness.core.config import GAConfig, RunConfig
from harness.run.evolve import evolve, resume
from harness.run.store import Store


def _cfg(generations=6, seed=7, strategy="adaptive"):
    return RunConfig(seed=seed, ga=GAConfig(strategy=strategy, population=30, generations=generations))


def test_short_evolution_improves_on_generation_zero(tmp_path):
    with Store(tmp_path / "db.sqlite") as store:
        s = evolve(_cfg(generations=10), store, tmp_path, progress=False)
    best = [h["best"] for h in s.history]
    assert best[-1] > best[0]
    assert all(b1 >= b0 for b0, b1 in zip(best, best[1:]))  # elitism: the best is never lost


def test_same_seed_same_history(tmp_path):
    with Store(tmp_path / "a.sqlite") as a, Store(tmp_path / "b.sqlite") as b:
        h1 = evolve(_cfg(), a, tmp_path / "a", progress=False).history
        h2 = evolve(_cfg(), b, tmp_path / "b", progress=False).history
    assert h1 == h2
    with Store(tmp_path / "c.sqlite") as c:
        h3 = evolve(_cfg(seed=8), c, tmp_path / "c", progress=False).history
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
        best = store.best_individual(s.run_id)
    assert best["genes"].shape == (48,)
    assert best["fitness"] == pytest.approx(max(h["best"] for h in s.history))
    assert np.all(np.abs(best["genes"]) <= 1.0)
