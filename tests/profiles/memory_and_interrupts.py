"""The long profile of two promises: memory bounded whatever the population, and an interrupt
honoured within seconds whatever the population (docs: reference, guarantees).

For each population: ``evolve --preset open-loop --backend ENGINE --population P`` runs for
``--wait`` seconds, the peak resident memory of its process tree sampled every 50 ms; then
SIGINT is sent and the time to its exit measured (the one line and exit 2 checked).

    .venv/bin/python tests/profiles/memory_and_interrupts.py --population 100 3000 20000
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def tree_rss(pid: int) -> int:
    """Resident bytes of ``pid`` and its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
        rss[int(entry)] = next(
            (int(line.split()[1]) * 1024 for line in status.splitlines() if line.startswith("VmRSS:")), 0
        )
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo.extend(children.get(p, []))
    return total


def measure(population: int, engine: str, wait: float, folder: Path) -> dict:
    db, out = folder / f"p{population}.sqlite", folder / f"out-{population}"
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        "evolve",
        "--preset",
        "open-loop",
        "--backend",
        engine,
        "--population",
        str(population),
        "--generations",
        "100000",
        "--db",
        str(db),
        "--out",
        str(out),
        "--quiet",
        "--no-report",
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    start, peak = time.monotonic(), 0
    while proc.poll() is None and time.monotonic() - start < wait:
        peak = max(peak, tree_rss(proc.pid))
        time.sleep(0.05)
    finished = proc.poll() is not None
    latency = None
    if not finished:
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        while proc.poll() is None:
            peak = max(peak, tree_rss(proc.pid))
            time.sleep(0.01)
        latency = time.monotonic() - sent
    _, err = proc.communicate()
    return {
        "population": population,
        "engine": engine,
        "seconds_run": round(time.monotonic() - start, 1),
        "finished": finished,
        "exit": proc.returncode,
        "peak_mb": round(peak / 2**20),
        "interrupt_to_exit_s": None if latency is None else round(latency, 2),
        "last_line": err.strip().splitlines()[-1] if err.strip() else "",
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, nargs="+", default=[100, 3000])
    ap.add_argument("--engine", default="mujoco")
    ap.add_argument("--wait", type=float, default=30.0, help="seconds before the interrupt")
    args = ap.parse_args()
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        platform.machine(),
    )
    print(f"# {cpu}, {os.cpu_count()} cores", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="gaitbench-profile-") as tmp:
        for p in args.population:
            print(json.dumps(measure(p, args.engine, args.wait, Path(tmp))), flush=True)


if __name__ == "__main__":
    main()
