"""The speed table's peer: Gymnasium's Walker2d-v5 stepped the way a user would."""

import pytest

from harness.studies.bench import peer

from conftest import REQUIRE_ALL


def test_walker2d_peer_measures_simulated_seconds_per_wall_second():
    p = peer(seconds=0.5)
    if p is None:
        if REQUIRE_ALL:
            pytest.fail("Gymnasium missing in CI: pip install -e '.[peer]'")
        pytest.skip("Gymnasium is not installed: pip install -e '.[peer]'")
    assert p["env"] == "Walker2d-v5" and p["physics_dt"] == 0.002 and p["dt"] == pytest.approx(0.008)
    assert p["steps"] > 0 and p["sim_s_per_wall_s_per_core"] > 0
    assert p["physics_steps_per_s_per_core"] == pytest.approx(p["sim_s_per_wall_s_per_core"] / 0.002)


def test_scaling_measures_one_worker_against_every_core():
    import os

    from harness.studies.bench import scaling

    s = scaling("mujoco", population=4, repeats=1)
    n = os.cpu_count() or 1
    assert s["workers"] == n and set(s["steps_per_s"]) == {"1", str(n)}
    assert s["efficiency"] == s["steps_per_s"][str(n)] / (n * s["steps_per_s"]["1"]) > 0


def test_bench_reports_progress_for_every_timed_call_and_its_ratios_are_its_rates():
    from harness.studies.bench import bench

    heard = []
    r = bench("mujoco", population=2, repeats=2, sensors="proprio", progress=heard.append)
    closed = "closed loop (proprio)"
    order = ["bare engine"] * 2 + ["evaluation", closed] * 2 + ["ended at fall"] * 2 + ["network"] * 2  # rounds: pairs
    assert [h.split(" 1/2")[0].split(" 2/2")[0] for h in heard] == [f"mujoco: {w}" for w in order]
    assert r["ratio"] == r["evaluation_steps_per_s"] / r["bare_steps_per_s"]
    rate = {(w, i): float(h.split(": ")[-1].split()[0]) for h in heard for w in order for i in "12" if f"{w} {i}/" in h}
    per_round = sorted(rate[(closed, i)] / rate[("evaluation", i)] for i in "12")
    assert per_round[0] * 0.99 <= r["closed_loop_ratio"] <= per_round[1] * 1.01  # the median of the rounds' ratios
    fastest = max(rate[(closed, i)] for i in "12") / max(rate[("evaluation", i)] for i in "12")
    assert r["closed_loop_ratio_fastest"] == pytest.approx(fastest, rel=0.01)  # the rates are printed rounded
