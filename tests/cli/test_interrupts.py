"""Every interrupt ends every command alike: Ctrl-C once or twice in quick succession, SIGTERM
and SIGHUP give one line ("interrupted ..."), exit status 2, within seconds, and a store that is
whole and resumable. Two Ctrl-C's 0.01-0.1 s apart once crashed the interpreter mid clean-up
(exit 139) or hung on ODE; census and robustness printed click's "Aborted!" and exited 1."""

import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import cpu_used, require

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "walker.json"


def _cli(*args) -> list:
    return [sys.executable, "-m", "harness.cli", *map(str, args)]


def _as_from_a_terminal():
    """The child's interrupts at their defaults, as a command started from a terminal has them (a
    process started in the background, as CI may be, inherits SIGINT ignored, and keeps it so)."""
    for kind in (signal.SIGINT, signal.SIGHUP):
        signal.signal(kind, signal.SIG_DFL)


def _interrupt_when_busy(proc, signals, gap: float, cpu_seconds: float = 1.0, limit: float = 120.0) -> float:
    """Send ``signals`` ``gap`` s apart once ``proc`` and its workers have used ``cpu_seconds`` of
    CPU (it is then mid-work whatever the machine's speed); the seconds from the first signal to
    its exit."""
    start, deadline = cpu_used(proc.pid, tree=True), time.monotonic() + limit
    while cpu_used(proc.pid, tree=True) - start < cpu_seconds and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.005)
    assert proc.poll() is None, "the command ended before it could be interrupted"
    t0 = time.monotonic()
    for k, s in enumerate(signals):
        if k:
            time.sleep(gap)
        proc.send_signal(s)
    proc.wait(timeout=60)
    return time.monotonic() - t0


def _one_line(proc) -> str:
    err = proc.stderr.read().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gaitbench: error: interrupted"), err
    return err[0]


@pytest.mark.parametrize("engine,gap", [("mujoco", 0.01), ("mujoco", 0.1), ("ode", 0.05)])
def test_two_quick_ctrl_c_end_evolve_with_one_line_and_a_resumable_store(tmp_path, engine, gap):
    require(engine)
    db = tmp_path / "db.sqlite"
    proc = subprocess.Popen(
        _cli(
            "evolve",
            "--preset",
            "open-loop",
            "--backend",
            engine,
            "--population",
            "40",
            "--generations",
            "30",
            "--db",
            db,
            "--out",
            tmp_path,
            "--quiet",
            "--no-report",
        ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )
    seconds = _interrupt_when_busy(proc, [signal.SIGINT, signal.SIGINT], gap, cpu_seconds=3.0)
    assert proc.returncode == 2, proc.returncode
    assert "resume" in _one_line(proc) and seconds < 10
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert conn.execute("SELECT status FROM runs").fetchone()[0] != "finished"


@pytest.mark.parametrize("kind", [signal.SIGHUP, signal.SIGTERM])
def test_sighup_and_sigterm_end_evolve_as_ctrl_c_does(tmp_path, kind):
    require("mujoco")
    proc = subprocess.Popen(
        _cli(
            "evolve",
            "--preset",
            "open-loop",
            "--population",
            "40",
            "--generations",
            "30",
            "--db",
            tmp_path / "db.sqlite",
            "--out",
            tmp_path,
            "--quiet",
            "--no-report",
        ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )
    _interrupt_when_busy(proc, [kind], 0.0, cpu_seconds=4.0)
    assert proc.returncode == 2 and "resume" in _one_line(proc)


@pytest.mark.parametrize(
    "command",
    [
        ["census", "--mode", "center-crossing", "--n", "200000", "--neurons", "6"],
        ["robustness", EXAMPLE, "--backend", "mujoco", "--perturb", "push", "--trials", "20"],
    ],
)
def test_studies_end_an_interrupt_with_the_same_line(tmp_path, command):
    require("mujoco")
    proc = subprocess.Popen(
        _cli(*command, "--db", tmp_path / "db.sqlite"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )
    _interrupt_when_busy(proc, [signal.SIGINT, signal.SIGINT], 0.02, cpu_seconds=2.0)
    assert proc.returncode == 2, (proc.returncode, proc.stderr.read())  # what it printed, if it died otherwise
    _one_line(proc)


def test_the_first_interrupt_raises_and_the_later_ones_are_ignored():
    """In a fresh interpreter: the command's handler raises once, then every interrupt is ignored
    at the operating system's level (SIG_IGN, which the interpreter's exit keeps)."""
    script = textwrap.dedent("""
        import signal
        from harness.cli import signals
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as from a terminal
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        signals.install()
        steps = []
        for kind in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM, signal.SIGINT):
            try:
                signal.raise_signal(kind)
                steps.append("ignored")
            except KeyboardInterrupt:
                steps.append("raised")
        print(steps, signals.interrupted(), all(signal.getsignal(k) == signal.SIG_IGN for k in signals.INTERRUPTS))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "['raised', 'ignored', 'ignored', 'ignored'] True True", out.stderr
