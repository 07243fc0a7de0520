"""Multi-run experiments on real MuJoCo: Fig. 2 summary, resumability, rhythm control."""

import json

import numpy as np
import pytest

from harness.core.config import ConfigError, EvalConfig
from harness.core.evaluate import Evaluator
from harness.core.genome import genome_from_genes, n_genes
from harness.core.profiles import PROFILES
from harness.core.settings import override, to_dict
from harness.core.stats import mean_band, wilson_interval
from harness.run.store import Store
from harness.studies.rhythm import coef_sweep, hip_period
from harness.studies.strategies import compare as strategies
from harness.studies.strategies import summarise


def test_strategies_summary_and_rerun_continues(tmp_path):
    with Store(tmp_path / "db.sqlite") as store:
        kw = dict(
            n_runs=2, generations=3, population=10, ev=EvalConfig(), store=store, out_dir=tmp_path, progress=False
        )
        r = strategies("mujoco", ("random", "adaptive"), **kw)
        n_runs = len(store.runs())
        again = strategies("mujoco", ("random", "adaptive"), **kw)
        assert len(store.runs()) == n_runs == 4  # the rerun reused every stored run
    assert again["strategies"]["random"]["final_best"] == r["strategies"]["random"]["final_best"]
    a = r["strategies"]["adaptive"]
    with Store(tmp_path / "db.sqlite") as store:
        best = np.array([[h["best"] for h in store.history(i)] for i in a["runs"]])
    # Two runs: the 95 % band is Student's t with 1 degree of freedom (12.706), not 1.96.
    half = 12.7062047 * np.abs(best[0] - best[1]) / 2
    np.testing.assert_allclose(np.array(a["curves"]["best_hi"]) - np.array(a["curves"]["best"]), half, rtol=1e-6)
    np.testing.assert_allclose(a["curves"]["best"], best.mean(axis=0), rtol=1e-15)
    (test,) = r["mann_whitney"]  # U of random against adaptive, counted by hand (ties count one half)
    fa, fb = r["strategies"]["random"]["final_best"], a["final_best"]
    assert test["U"] == sum((x > y) + 0.5 * (x == y) for x in fa for y in fb)


def test_a_protocol_grown_through_a_ledger_equals_one_grown_in_one_store(tmp_path):
    """Seeds 1-2 in one store and a ledger, seed 3 in a fresh store continuing from the
    ledger (a new machine): the statistics of the three runs equal one store's; a ledger of
    another protocol or of other code is refused, naming the file."""
    ev = override(EvalConfig(), PROFILES["paper"])  # the cheap setting: 800 physics steps an episode
    kw = dict(generations=3, population=6, ev=ev, progress=False)
    names = ("random", "adaptive")
    ledger = tmp_path / "fig2.json"
    with Store(tmp_path / "a.sqlite") as store:
        strategies("mujoco", names, n_runs=2, store=store, out_dir=tmp_path / "a", ledger=ledger, **kw)
        whole = strategies("mujoco", names, n_runs=3, store=store, out_dir=tmp_path / "a", **kw)
    with Store(tmp_path / "b.sqlite") as store:
        grown = strategies("mujoco", names, n_runs=3, store=store, out_dir=tmp_path / "b", ledger=ledger, **kw)
        assert len(store.runs()) == 2  # only seed 3 of each strategy was run here
    for name in names:
        a, b = whole["strategies"][name], grown["strategies"][name]
        assert {k: v for k, v in a.items() if k not in ("runs", "core_seconds")} == {
            k: v for k, v in b.items() if k not in ("runs", "core_seconds")
        }
    assert grown["mann_whitney"] == whole["mann_whitney"]
    doc = json.loads(ledger.read_text())
    assert sorted((r["strategy"], r["seed"]) for r in doc["runs"]) == [(n, s) for n in sorted(names) for s in (1, 2, 3)]
    with Store(tmp_path / "c.sqlite") as store, pytest.raises(ConfigError, match=r"fig2.json: the ledger's population"):
        strategies(
            "mujoco", names, n_runs=3, store=store, out_dir=tmp_path / "c", ledger=ledger, **{**kw, "population": 7}
        )
    doc["runs"][0]["code_sha256"] = "0" * 64
    ledger.write_text(json.dumps(doc))
    with Store(tmp_path / "c.sqlite") as store:
        with pytest.raises(ConfigError, match=r"fig2.json: runs adaptive/1 were computed by other code"):
            strategies("mujoco", names, n_runs=3, store=store, out_dir=tmp_path / "c", ledger=ledger, **kw)
        mixed = strategies(
            "mujoco",
            names,
            3,
            store=store,
            out_dir=tmp_path / "c",
            ledger=ledger,
            where={"allow_code_change": True},
            **kw,
        )
        assert mixed["strategies"]["random"]["final_best"] == whole["strategies"]["random"]["final_best"]
        assert not store.runs()  # nothing left to run


def test_the_summary_counts_runs_that_reach_the_threshold_and_ranks_all_strategies():
    """Constructed records: final bests 1-3, 4-6 and 7-9 give Kruskal-Wallis H = 7.2 (rank sums
    6, 15, 24 of N = 9: 12 / 90 * (36 + 225 + 576) / 3 - 30); a run reaches the threshold at the
    first generation whose best is at least it."""
    records = {}
    for i, name in enumerate(("random", "cc-seeded", "adaptive")):
        for seed in (1, 2, 3):
            final = 3 * i + seed
            best = [0.5, min(final, 1.0) if seed > 1 else 0.9, float(final)]
            records[(name, seed)] = {
                "run_id": len(records) + 1,
                "best": best,
                "mean": [0.1, 0.2, 0.3 * seed],
                "walker": False,
                "generation0": {"active": 0.0, "periodic": 0.0},
                "core_seconds": 1.0,
                "gaitbench": "0",
                "commit": "0" * 40,
                "machine": "m",
            }
    r = summarise(records, ("random", "cc-seeded", "adaptive"), 3, 3, 10, "mujoco", threshold=1.0)
    assert r["kruskal_wallis"]["H"] == pytest.approx(7.2)
    # random: seed 1 ends at 1.0 (generation 2), seeds 2 and 3 reach 1.0 at generation 1.
    assert r["strategies"]["random"]["generations_to_threshold"] == [2, 1, 1]
    assert r["strategies"]["random"]["reached_threshold"] == 3
    assert r["strategies"]["adaptive"]["final_mean"] == pytest.approx([0.3, 0.6, 0.9])


def test_wilson_interval():
    lo, hi = wilson_interval(1, 10)  # Wilson (1927) for 1 of 10: 0.0179-0.4042
    assert lo == pytest.approx(0.01788, abs=1e-4) and hi == pytest.approx(0.40415, abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ValueError, match="at least one trial"):
        wilson_interval(0, 0)


def test_mean_band_is_student_t():
    v = np.array([[1.0, 2.0], [3.0, 2.0], [2.0, 5.0]])
    m, lo, hi = mean_band(v)
    np.testing.assert_allclose(hi - m, 4.302653 * v.std(axis=0, ddof=1) / np.sqrt(3), rtol=1e-6)  # t(0.975, 2)
    assert np.all(np.isnan(mean_band(v[:1])[1]))  # one run: no band


def test_hip_period_of_a_sine():
    t = np.arange(800) * 0.01
    assert hip_period(0.5 * np.sin(2 * np.pi * t / 1.6), 0.01) == pytest.approx(1.6, rel=0.02)
    assert hip_period(np.zeros(800), 0.01) is None


def test_coef_sweep_rows():
    cfg = EvalConfig()
    genes = np.random.default_rng(4).uniform(-1, 1, n_genes(6, "adaptive"))
    g = genome_from_genes(genes, 6, "adaptive", 0.005, 0.1, robot="", world="planar", evaluation=to_dict(cfg))
    with Evaluator("mujoco", cfg) as ev:
        rows = coef_sweep(g, ev, [0.0, 0.005])
        at_own_coef = ev.evaluate_genome(g).scores.fitness[0]
    assert [r["coef"] for r in rows] == [0.0, 0.005]
    assert rows[1]["fitness"] == at_own_coef  # the sweep at the genome's own coef is its own evaluation


@pytest.mark.parametrize("world,duty", [("planar", 1.0), ("fixed", 0.0)])
def test_gait_duty_factor_standing_and_hanging(world, duty):
    """Zero spring targets: standing feet are in stance all the time, never in flight; hanging feet
    never in stance, always in flight."""
    import dataclasses

    from backends.base import WorldSpec
    from harness.core.controller import Networks
    from harness.studies.gait import analyse

    cfg = dataclasses.replace(
        EvalConfig(), world=WorldSpec(world=world, drop=1.0 if world == "fixed" else 0.0), duration=2.0
    )
    with Evaluator("mujoco", cfg) as ev:
        # A network whose outputs sit at the spring band's zero target: no weights, biases
        # chosen so that o = -lo / (hi - lo) for every joint.
        o = np.clip(-ev.motor.offset / ev.motor.scale, 1e-3, 1 - 1e-3)
        theta = np.log(o / (1 - o))
        nets = Networks(np.zeros((1, 6, 6)), theta[None], np.ones((1, 6)), "fixed", 0.0)
        r = analyse(ev.evaluate_networks(nets, record_links=True), ev)
    for foot in r["feet"].values():
        assert foot["duty_factor"] == pytest.approx(duty, abs=0.02)
        assert foot["stance_slip"] is None if duty == 0 else foot["stance_slip"] < 0.01  # planted feet
    assert r["flight"] == pytest.approx(1.0 - duty, abs=0.02)
    assert r["period"] is None and r["stride_period"] is None and abs(r["speed"]) < 0.01
    assert np.array(r["poses"]).shape[1:] == (7, 2)


def test_touchdowns_are_the_walker_rules_steps_and_give_the_stride_period():
    from harness.core.walker import WalkerRule
    from harness.studies.gait import touchdowns

    rule = WalkerRule()
    t = np.arange(800) * 0.01
    z = np.maximum(0.0, 0.05 * np.sin(2 * np.pi * t / 0.8))  # lifts 5 cm every 0.8 s, in stance half the time
    down = touchdowns(z, rule)
    assert len(down) == 10 and np.allclose(np.diff(down) * 0.01, 0.8)
    buzz = np.where(np.arange(800) % 2, 0.5 * (rule.contact_height + rule.step_clearance), 0.0)  # never clears
    assert len(touchdowns(buzz, rule)) == 0


def test_parting_time_is_the_first_sample_a_joint_is_further_apart_than_the_tolerance():
    from harness.studies.gait import parting_time

    a = np.zeros((801, 6))
    b = a.copy()
    b[:, 2] = 0.01 * np.arange(801)  # one joint drifting 0.01 rad per sample: 0.1 rad apart at 10, beyond at 11
    assert parting_time(a, a, 0.01) is None
    assert parting_time(a, b, 0.01) == parting_time(b, a, 0.01) == pytest.approx(0.11)
    b[:5, 2], b[5, 4] = 0.0, np.nan  # a non-finite angle counts as apart
    assert parting_time(a, b, 0.01) == pytest.approx(0.05)
    assert parting_time(a, b[:3], 0.01) is None  # compared over the shorter walk


def test_gait_on_two_engines_says_when_they_part(tmp_path):
    """Each engine's record names when the other's walk of the same genome parts from it, the
    same time both ways, read from the recorded joint angles."""
    from harness.studies import gait

    from conftest import require

    require("ode")
    cfg = EvalConfig()
    genes = np.random.default_rng(4).uniform(-1, 1, n_genes(6, "cc-seeded"))
    g = genome_from_genes(genes, 6, "cc-seeded", 0.0, 0.1, robot="", world="planar", evaluation=to_dict(cfg))
    with Store(tmp_path / "db.sqlite") as store:
        mu, od = gait.run(g, "g.json", ["mujoco", "ode"], cfg, "flat", store)
    assert mu["parted_from"] == {"ode": od["parted_from"]["mujoco"]} and mu["part_tolerance"] == 0.1
    t = mu["parted_from"]["ode"]  # this genome: 1.29 s here, both up for the whole 8 s
    assert t is None or 0 < t <= cfg.duration
    with Evaluator("mujoco", cfg) as a, Evaluator("ode", cfg) as b:
        qa, qb = (e.evaluate_genome(g, record_links=True).trajectory.joint_pos[0] for e in (a, b))
    assert t == gait.parting_time(qa, qb, cfg.world.dt)


def test_transfer_matrix_diagonal_is_each_champions_stored_fitness(tmp_path):
    from harness.studies.transfer import matrix as transfer

    from conftest import ENGINES, require

    for e in ENGINES:
        require(e)
    with Store(tmp_path / "db.sqlite") as store:
        r = transfer(list(ENGINES), 1, 2, 4, "adaptive", EvalConfig(), store, tmp_path, progress=False)
        stored = {run["backend"]: run["best"] for run in store.runs()}
    for e in ENGINES:
        (cell,) = r["cells"][f"{e}->{e}"]
        assert cell["fitness"] == stored[e]  # walked from its file on its own engine: bit for bit
        assert r["kept"][e][e] == 1.0 or stored[e] <= 0
    assert set(r["fitness"]) == set(ENGINES) and all(set(row) == set(ENGINES) for row in r["fitness"].values())


def test_a_curriculum_source_in_transfer_is_the_walker_census_cell_run_for_run(tmp_path):
    """Transfer's curriculum row is the walker census's cell of that name: the same stored runs
    (none evolved again), its champions judged alike on each engine (under the last stage's
    own settings)."""
    from harness.studies import walkers
    from harness.studies.transfer import matrix as transfer

    cell = "mujoco>mujoco,ode{fitness.antiphase_target=1.0}"
    with Store(tmp_path / "db.sqlite") as store:
        (row,) = walkers.run(
            [cell], ["center-crossing"], 2, 2, 6, EvalConfig(), store, tmp_path, progress=False, stage_generations=1
        )
        n = len(store.runs())
        r = transfer(
            ["mujoco", "ode"],
            2,
            2,
            6,
            "center-crossing",
            EvalConfig(),
            store,
            tmp_path,
            progress=False,
            sources=[cell.replace(">", " > ")],
            stage_generations=1,
        )
        assert len(store.runs()) == n
    assert r["sources"] == [cell] and r["champions"][cell] == [str(i) for i in row["run_ids"]]
    for e in ("mujoco", "ode"):
        got = [c["fitness"] for c in r["cells"][f"{cell}->{e}"]]
        assert got == [c["scores"][e]["fitness"] for c in row["champions"]]
        assert r["walkers"][cell][e] == row["on"][e]


@pytest.mark.slow  # 60-85 s; make test keeps robustness_experiment.run through the coef-control test
def test_robustness_experiment_sweeps_each_census_champion_and_ranks_them(tmp_path, monkeypatch):
    """A tiny walker census (two strategies, two runs each), its champions swept on a slope on
    three engines: every champion once, the standing areas are the sweep's own fractions, the
    rank tests are scipy's on those areas, and a rerun reuses every stored sweep."""
    from scipy import stats

    from harness.studies import robustness, robustness_experiment, walkers

    engines = ["mujoco", "ode", "bullet"]
    with Store(tmp_path / "db.sqlite") as store:
        walkers.run(["mujoco"], ["cc-seeded", "adaptive"], 2, 1, 4, EvalConfig(), store, tmp_path, progress=False)
        r = robustness_experiment.run(store, engines, ["slope"], trials=1)
        assert sorted(c["run_id"] for c in r["champions"]) == [1, 2, 3, 4]
        for c in r["champions"]:
            rows = robustness.sweep(*_sweep_args(c), engines, ["slope"], EvalConfig(), 1, 1, store)["rows"]
            for e in engines:
                levels = [x["standing"] for x in rows if x["backend"] == e and x["perturbation"] == "slope"]
                assert c["areas"][e]["slope"]["standing"] == pytest.approx(np.mean(levels), abs=0)
        area = {c["run_id"]: np.mean([c["areas"][e]["slope"]["standing"] for e in engines]) for c in r["champions"]}
        by = {s: [area[c["run_id"]] for c in r["champions"] if c["strategy"] == s] for s in ("adaptive", "cc-seeded")}
        mw = next(x for x in r["comparisons"] if x["test"] == "Mann-Whitney adaptive vs cc-seeded")
        assert mw["statistic"] == stats.mannwhitneyu(by["adaptive"], by["cc-seeded"]).statistic
        judges = next(x for x in r["comparisons"] if x["question"] == "engines as judges")
        cols = [[c["areas"][e]["slope"]["standing"] for c in r["champions"]] for e in engines]
        if len({tuple(col) for col in cols}) > 1:
            assert judges["statistic"] == pytest.approx(stats.friedmanchisquare(*cols).statistic)
        monkeypatch.setattr(robustness, "level_trials", lambda *a, **k: pytest.fail("recomputed"))
        assert robustness_experiment.run(store, engines, ["slope"], trials=1)["champions"] == r["champions"]


def _sweep_args(c):
    import hashlib
    import json

    from harness.core.genome import load

    g = load(c["path"])
    return g, hashlib.sha256(json.dumps(g.to_json()["network"], sort_keys=True).encode()).hexdigest()[:16]


def test_coef_control_at_the_evolved_coef_is_the_slope_sweep_and_its_test_is_scipys(tmp_path, monkeypatch):
    """Coef as a run-time control: at multiplier 1 each adaptive champion's fraction
    of slopes walking and standing is the robustness sweep's own slope rows (two code paths,
    one physics); raising coef changes only coef; the comparison is scipy's Wilcoxon on the
    pairs; a rerun reuses the store."""
    from scipy import stats

    from harness.studies import coef_control, rhythm, robustness, robustness_experiment, walkers

    engines = ["mujoco", "ode"]
    with Store(tmp_path / "db.sqlite") as store:
        walkers.run(["mujoco"], ["cc-seeded", "adaptive"], 2, 1, 4, EvalConfig(), store, tmp_path, progress=False)
        r = robustness_experiment.run(store, engines, ["slope"], trials=1, coef_control=True)
        cc = r["coef_control"]
        adaptive = [c for c in r["champions"] if c["strategy"] == "adaptive"]
        assert [c["run_id"] for c in cc["champions"]] == [c["run_id"] for c in adaptive]
        for c, a in zip(adaptive, cc["champions"]):
            rows = robustness.sweep(*_sweep_args(c), engines, ["slope"], EvalConfig(), 1, 1, store)["rows"]
            for e in engines:
                mine = [x for x in rows if x["backend"] == e and x["perturbation"] == "slope" and x["level"] != 0]
                assert a["fractions"][e]["1.0"]["walking"] == pytest.approx(
                    np.mean([x["walking"] for x in mine]), abs=0
                )
                assert a["fractions"][e]["1.0"]["standing"] == pytest.approx(
                    np.mean([x["standing"] for x in mine]), abs=0
                )
        for comp in cc["comparisons"]:
            base = [a["fractions"][e]["1.0"][comp["measure"]] for a in cc["champions"] for e in engines]
            raised = [
                a["fractions"][e][str(comp["multiplier"])][comp["measure"]] for a in cc["champions"] for e in engines
            ]
            d = np.subtract(raised, base)
            if np.any(d != 0):
                assert comp["statistic"] == pytest.approx(stats.wilcoxon(d).statistic)
            else:
                assert np.isnan(comp["p"])
        monkeypatch.setattr(rhythm, "coef_sweep", lambda *a, **k: pytest.fail("recomputed"))
        monkeypatch.setattr(coef_control, "coef_sweep", lambda *a, **k: pytest.fail("recomputed"))
        again = robustness_experiment.run(store, engines, ["slope"], trials=1, coef_control=True)["coef_control"]
        assert json.dumps(again, sort_keys=True) == json.dumps(cc, sort_keys=True)  # NaN p-values compare equal
