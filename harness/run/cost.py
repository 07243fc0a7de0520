"""What a run costs: wall seconds, CPU seconds of the process tree (the engines' threads and
worker processes included), and core-seconds (wall x the cores the run holds: what a cluster
allocation is billed). Recorded per run in the store's ``run_meta`` (summed over resumes), so
that a census can say how many four-engine gaits a core-hour buys."""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

PHASES = ("evaluation", "selection")


def _live_children_cpu(pid: int) -> float:
    """CPU seconds of ``pid``'s live descendants (Linux /proc; 0 elsewhere)."""
    proc = Path("/proc")
    if not proc.is_dir():
        return 0.0
    children: dict[int, list[int]] = {}
    ticks: dict[int, int] = {}
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(entry.name))
        ticks[int(entry.name)] = int(fields[11]) + int(fields[12])
    total, todo = 0, list(children.get(pid, []))
    while todo:
        p = todo.pop()
        total += ticks.get(p, 0)
        todo.extend(children.get(p, []))
    return total / os.sysconf("SC_CLK_TCK")


def cpu_seconds() -> float:
    """CPU seconds used so far by this process, its finished children and its live descendants."""
    done = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + done.ru_utime + done.ru_stime + _live_children_cpu(os.getpid())


class Meter:
    """Wall and CPU seconds of a block: ``with Meter() as m: ...; m.wall, m.cpu``."""

    def __enter__(self):
        self._wall, self._cpu = time.perf_counter(), cpu_seconds()
        self.wall = self.cpu = 0.0
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self._wall, cpu_seconds() - self._cpu


def metered(items):
    """Each item of an iterator with the Meter of the wall and CPU seconds its production took:
    (item, meter) pairs (a generation's cost, from the GA's ask to its tell)."""
    it = iter(items)
    while True:
        with Meter() as m:
            item = next(it, None)
        if item is None:
            return
        yield item, m


def record(store, run_id: int, phase: str, meter, cores: int) -> None:
    """Add a phase's wall and CPU seconds (``meter.wall``, ``meter.cpu``) to the run's (a resumed
    run's phases add up)."""
    meta = store.run_meta(run_id)
    values = {
        f"{phase}_wall_s": float(meta.get(f"{phase}_wall_s", 0.0)) + meter.wall,
        f"{phase}_cpu_s": float(meta.get(f"{phase}_cpu_s", 0.0)) + meter.cpu,
        f"{phase}_cores": cores,  # a Ray task's evaluation holds one core, its selection the driver's
        "cores": cores,
    }
    store.set_run_meta(run_id, values)


def of_run(store, run_id: int) -> dict | None:
    """The run's recorded cost: per phase wall and CPU seconds and the cores it held, the
    core-seconds (each phase's wall x its cores) in total; None for a run stored before costs
    were recorded."""
    meta = store.run_meta(run_id)
    if "cores" not in meta:
        return None
    cores = int(meta["cores"])
    out = {"cores": cores}
    for phase in PHASES:
        out[phase] = {
            "wall_s": float(meta.get(f"{phase}_wall_s", 0.0)),
            "cpu_s": float(meta.get(f"{phase}_cpu_s", 0.0)),
            "cores": int(meta.get(f"{phase}_cores", cores)),
        }
    out["wall_s"] = sum(out[p]["wall_s"] for p in PHASES)
    out["cpu_s"] = sum(out[p]["cpu_s"] for p in PHASES)
    out["core_s"] = sum(out[p]["wall_s"] * out[p]["cores"] for p in PHASES)
    return out
