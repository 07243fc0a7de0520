"""The walker census over (evolved on) cells: parsing, and a small census checked against eval."""
import json

import pytest

from harness.core import genome as genome_mod
from harness.core.config import ConfigError, EvalConfig, to_dict
from harness.core.evaluate import Evaluator
from harness.run.store import Store
from harness.studies import walkers


def test_cells_parse_to_canonical_forms():
    assert walkers.parse_cell("mujoco, ode@mass=0.9:1.1,friction=0.6:1.2") == (
        "mujoco,ode", "friction=0.6:1.2,mass=0.9:1.1")
    assert walkers.parse_cell("ode") == ("ode", "")
    for bad in ("nope", "ode,ode", "ode@friction=3:1"):
        with pytest.raises(ConfigError):
            walkers.parse_cell(bad)


def test_small_census_counts_what_eval_says(tmp_path):
    ev = EvalConfig()
    with Store(tmp_path / "db.sqlite") as store:
        rows = walkers.run(["mujoco", "mujoco,ode"], ("adaptive",), 2, 2, 8, ev, store, tmp_path, progress=False)
        stored = store.experiment("walkers", {"cells": ["mujoco", "mujoco,ode"], "strategies": ["adaptive"],
                                              "runs": 2, "generations": 2, "population": 8, "combine": "min",
                                              "eval": to_dict(ev)})
    assert stored["rows"] == json.loads(json.dumps(rows))
    assert [r["cell"] for r in rows] == ["mujoco", "mujoco,ode"]
    for r in rows:
        assert r["all"] <= min(r["on"].values()) and r["runs"] == 2 and len(r["champions"]) == 2
        assert sum(r["failures"]["mujoco"].values()) >= 2 - r["on"]["mujoco"]
    champion = rows[1]["champions"][0]
    with Evaluator("ode", ev) as e:  # the census's verdict is eval's
        row = e.evaluate_genome(genome_mod.load(champion["champion"])).scores.row(0)
    assert row["fitness"] == champion["scores"]["ode"]["fitness"]
