"""Shared fixtures: every engine, real; in CI a missing engine fails instead of skipping."""

import os

import pytest

import backends
from backends.base import BackendUnavailable

ENGINES = backends.known()
REQUIRE_ALL = bool(os.environ.get("CI") or os.environ.get("GAITBENCH_REQUIRE_ALL_ENGINES"))


def require(name: str):
    """The backend ``name``; skip locally (with the install hint) or fail in CI when missing."""
    backend = backends.get(name)
    try:
        backend.version()
    except BackendUnavailable as exc:
        if REQUIRE_ALL:
            pytest.fail(f"engine {name} missing in CI: {exc}")
        pytest.skip(str(exc))
    return backend


@pytest.fixture(params=ENGINES)
def engine(request):
    require(request.param)
    return request.param


def interrupted_and_resumed(cfg, db, out, at: int = 1):
    """Evolve ``cfg`` into store ``db``, interrupted after generation ``at``, then resume it:
    the resumed run's summary (to compare with an uninterrupted one)."""
    from harness.run.evolve import evolve, resume
    from harness.run.store import Store

    def interrupt(generation, _):
        if generation == at:
            raise KeyboardInterrupt

    with Store(db) as store:
        with pytest.raises(KeyboardInterrupt):
            evolve(cfg, store, out, progress=False, on_generation=interrupt)
        return resume(store, 1, out, progress=False)


def proc_stat(pid) -> list[str]:
    """/proc/PID/stat's fields after the command name (state, ppid, ..., utime at [11])."""
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()


def cpu_used(pid, tree: bool = False) -> float:
    """CPU seconds process ``pid`` has used so far (utime + stime, from /proc); ``tree``: with
    its live descendants' (an engine's worker processes do the work of a batch)."""
    pids, todo = [], [int(pid)]
    children = {}
    if tree:
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    children.setdefault(int(proc_stat(entry)[1]), []).append(int(entry))
                except OSError:
                    pass
    while todo:
        p = todo.pop()
        pids.append(p)
        todo.extend(children.get(p, []))
    total = 0
    for p in pids:
        try:
            fields = proc_stat(p)
        except OSError:  # ended meanwhile
            continue
        total += int(fields[11]) + int(fields[12])
    return total / os.sysconf("SC_CLK_TCK")


def kill_when_busy(pid: int, cpu_seconds: float = 0.1, limit: float = 120.0):
    """A thread that SIGKILLs process ``pid`` once it has used ``cpu_seconds`` of CPU (read from
    /proc): it is then mid-batch, whatever the machine's speed (a fixed delay raced a fast
    batch). Join the returned thread after the batch."""
    import signal
    import threading
    import time

    def run():
        start, deadline = cpu_used(pid), time.monotonic() + limit
        while cpu_used(pid) - start < cpu_seconds and time.monotonic() < deadline:
            time.sleep(0.005)
        os.kill(pid, signal.SIGKILL)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread
