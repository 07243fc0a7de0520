"""Kill and resume: ``gaitbench evolve`` killed with SIGKILL at seeded random moments (the
process, or one of its engine worker processes), resumed each time, ends with exactly the
history, stored individuals and champion of an uninterrupted run; the store passes
``PRAGMA integrity_check`` after every kill, and no kill leaves a process waiting forever.

CI kills each run a few times; ``GAITBENCH_KILLS=100`` is the long profile.
"""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import require

KILLS = int(os.environ.get("GAITBENCH_KILLS", "4"))
RUN = {
    "mujoco": ["--population", "60", "--generations", "6"],
    "bullet": ["--population", "6", "--generations", "5", "--threads", "2"],
    "mujoco-cma": ["--optimizer", "cma", "--generations", "12"],  # CMA-ES: its pickled state, generator in it
}


def _cli(*args) -> list:
    return [sys.executable, "-m", "harness.cli", *map(str, args)]


def _start(args, db, out):
    return subprocess.Popen(
        _cli(*args, "--db", db, "--out", out, "--quiet", "--no-report")
        if args[0] == "evolve"
        else _cli(*args, "--db", db, "--out", out, "--quiet"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _workers(pid: int) -> list:
    """The engine worker processes of ``pid`` (multiprocessing's spawned children, started by
    any of its threads: an ensemble starts its pools from engine threads)."""
    kids = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            kids += (task / "children").read_text().split()
    except OSError:
        return []
    out = []
    for k in kids:
        try:
            if "spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace"):
                out.append(int(k))
        except OSError:
            continue
    return out


def _contents(db) -> dict:
    with sqlite3.connect(db) as conn:
        return {
            "runs": conn.execute("SELECT status, backend, seed, config FROM runs").fetchall(),
            "generations": conn.execute(
                "SELECT run_id, generation, best, mean, std, walkers, diverged FROM generations ORDER BY generation"
            ).fetchall(),
            "individuals": conn.execute(
                "SELECT generation, idx, genes, fitness, distance, fell, diverged, walker, "
                "status FROM individuals ORDER BY generation, idx"
            ).fetchall(),
        }


def _champion(out) -> dict:
    doc = json.loads((Path(out) / "run-1" / "champion.json").read_text())
    return {"network": doc["network"], "fitness": doc["provenance"]["fitness"]}


@pytest.mark.slow  # 30-110 s a case (KILLS runs killed at seeded moments); make test keeps the interrupt tests
@pytest.mark.parametrize("case", ["mujoco", "bullet", "mujoco-cma"])
def test_killed_at_random_and_resumed_equals_uninterrupted(tmp_path, case):
    engine = case.split("-")[0]
    require(engine)
    args = ["evolve", "--preset", "open-loop", "--backend", engine, "--seed", "11", *RUN[case]]
    ref_db, ref_out = tmp_path / "ref.sqlite", tmp_path / "ref"
    t0 = time.perf_counter()
    ref = _start(args, ref_db, ref_out)
    assert ref.wait(timeout=600) == 0, ref.stderr.read()
    duration = time.perf_counter() - t0

    rng = np.random.default_rng(2026)  # the kill moments: seeded, so a failure can be replayed
    db, out = tmp_path / "cut.sqlite", tmp_path / "cut"
    kills, worker_kills, rounds = 0, 0, 0
    while True:
        rounds += 1
        assert rounds < KILLS + 20, "the run never finished"
        status = db.exists() and sqlite3.connect(db).execute("SELECT status FROM runs").fetchone()
        proc = _start(["resume", "1"] if status else args, db, out)
        if kills < KILLS and status != ("finished",):  # a finished run has nothing left to interrupt
            if engine == "bullet" and kills % 2:  # every other kill: a worker dies mid-generation
                workers = []
                for _ in range(2400):  # up to 2 min for the workers to start (a loaded machine is slow)
                    workers = _workers(proc.pid)
                    if workers or proc.poll() is not None:
                        break
                    time.sleep(0.05)
                time.sleep(rng.uniform(0.0, 0.5))
            else:
                time.sleep(rng.uniform(0.2, 1.0) * duration)
                workers = []
            if workers:
                os.kill(workers[0], signal.SIGKILL)
                worker_kills += 1
                code = proc.wait(timeout=120)  # no hang: the run stops with one line, resumable
                assert code in (0, 2), proc.stderr.read()
            else:
                proc.kill()
                proc.wait(timeout=60)
            kills += 1
            if db.exists():
                with sqlite3.connect(db) as conn:
                    assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
            continue
        assert proc.wait(timeout=600) == 0, proc.stderr.read()
        break
    # Each kill lands at a seeded moment; the run may finish before all of them (a slow
    # machine makes the reference run, and so every moment, longer).
    assert kills >= min(KILLS, 2)
    assert engine != "bullet" or worker_kills >= 1
    cut, full = _contents(db), _contents(ref_db)
    assert cut["generations"] == full["generations"]
    assert cut["individuals"] == full["individuals"]
    assert [r[0] for r in cut["runs"]] == ["finished"]
    assert _champion(out) == _champion(ref_out)


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_a_terminated_run_ends_its_workers(tmp_path, how):
    """SIGTERM ends evolve as Ctrl-C does (one line, exit 2, resumable) instead of four worker
    tracebacks; after SIGKILL of the parent its workers do not linger (they die with it)."""
    require("bullet")
    for attempt in range(3):  # the signal lands the moment the second worker exists: often while the
        # parent is still writing that worker's start-up data (3 of 10 tracebacks before it was held)
        proc = _start(
            [
                "evolve",
                "--preset",
                "open-loop",
                "--backend",
                "bullet",
                "--population",
                "6",
                "--generations",
                "50",
                "--threads",
                "2",
            ],
            tmp_path / f"db{attempt}.sqlite",
            tmp_path / str(attempt),
        )
        workers = []
        deadline = time.monotonic() + 60
        while len(workers) < 2 and proc.poll() is None and time.monotonic() < deadline:
            workers = _workers(proc.pid)
            time.sleep(0.001)
        assert len(workers) == 2
        proc.send_signal(getattr(signal, how))
        code = proc.wait(timeout=60)
        err = proc.stderr.read()
        if how == "SIGTERM":
            assert code == 2 and len(err.strip().splitlines()) == 1 and "interrupted" in err, err
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if Path(f"/proc/{w}").exists()]


def test_an_interrupt_while_workers_start_takes_effect_after():
    """Inside ``interrupts_held`` a Ctrl-C or SIGTERM waits for the block to end, then raises as
    the command's handlers make it (KeyboardInterrupt); the handlers are the old ones afterwards.
    In a fresh interpreter with the handlers a command started from a terminal has: started in
    the background (as CI may be), a process inherits SIGINT ignored, and the block then rightly
    leaves it ignored."""
    script = textwrap.dedent("""
        import signal
        from backends.parallel import interrupts_held
        def _terminate(signum, frame):  # as a command's handler raises (harness.cli.signals: the first time)
            raise KeyboardInterrupt
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _terminate)
        handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
        for kind in (signal.SIGINT, signal.SIGTERM):
            steps = []
            try:
                with interrupts_held():
                    signal.raise_signal(kind)
                    steps.append("went on")
            except KeyboardInterrupt:
                steps.append("raised after")
            print(kind.name, steps)
        print((signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers)
        with interrupts_held():
            pass
        print("quiet")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.stdout.split("\n") == [
        "SIGINT ['went on', 'raised after']",
        "SIGTERM ['went on', 'raised after']",
        "True",
        "quiet",
        "",
    ], out.stderr


@pytest.mark.parametrize("engines", ["dart", "mujoco,dart"])
def test_sigterm_mid_generation_does_not_wait_for_the_generation(tmp_path, engines):
    """SIGTERM mid-batch kills the engine workers instead of waiting for their batch (on one
    engine, and in an ensemble, whose engine threads would otherwise finish theirs first): the
    command ends in well under the generation's own time, measured here by an uninterrupted
    run of the same generation, and stores nothing of it."""
    from conftest import cpu_used

    for e in engines.split(","):
        require(e)
    args = [
        "evolve",
        "--preset",
        "open-loop",
        "--backend",
        engines,
        "--population",
        "60",
        "--generations",
        "1",
        "--threads",
        "2",
    ]
    ref = tmp_path / "ref.sqlite"
    assert (
        subprocess.run(
            _cli(*args, "--db", ref, "--out", tmp_path / "ref", "--quiet", "--no-report"), capture_output=True
        ).returncode
        == 0
    )
    with sqlite3.connect(ref) as conn:
        (generation_seconds,) = conn.execute("SELECT seconds FROM generations").fetchone()
    db = tmp_path / "db.sqlite"
    proc = _start(args, db, tmp_path)
    first, workers = {}, []
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline:  # until a worker is 0.5 s into its batch
        workers = _workers(proc.pid)
        try:
            now = {w: cpu_used(w) for w in workers}
        except OSError:  # a pool that came and went (an evaluator's set-up)
            continue
        if any(u - first.setdefault(w, u) >= 0.5 for w, u in now.items()):
            break
        time.sleep(0.01)
    assert len(workers) == 2
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=600)
    took = time.monotonic() - sent
    assert code == 2 and "interrupted" in proc.stderr.read()
    assert took < generation_seconds / 2, (took, generation_seconds)
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM generations").fetchone() == (0,)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.1)
    assert not [w for w in workers if Path(f"/proc/{w}").exists()]
