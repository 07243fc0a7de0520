"""Independent tasks of a study, computed here in worker processes or on a Ray cluster.

A study that has many pure, independent computations (a robustness sweep per champion and
engine, a trial per robot variant) hands them to ``map_tasks`` and gets each result with its
index as it arrives; where they run is the caller's ``executor`` (``local``: spawned worker
processes on this machine's cores, or in this process when one worker suffices; ``ray``: one
Ray task per call on the cluster at ``address``). The results do not depend on where they
ran: each task is a function of its arguments alone. A new study gets both executors by
calling this one function.

The evolution's own parallelism is elsewhere: a population is split over Ray actors that
keep their engines loaded (``harness.run.executor``), a multi-run experiment streams each
run's generations from a Ray generator task (``harness.run.campaign``), and an engine batch
is split over worker processes below the harness (``backends.parallel``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from backends.parallel import interrupts_held

EXECUTORS = ("local", "ray")


def map_tasks(
    fn: Callable,
    calls: Sequence[tuple],
    *,
    executor: str = "local",
    workers: int | None = None,
    address: str = "auto",
    retries: int = 0,
) -> Iterator[tuple[int, object]]:
    """``(i, fn(*calls[i]))`` for every call, in the order they finish. ``fn`` must be a
    module-level function (it is pickled). ``workers``: local processes (default: the cores,
    at most one per call). ``retries``: on Ray, how often a task whose worker died is run
    again (a pure task can be)."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if not calls:
        return
    if executor == "ray":
        yield from _on_ray(fn, calls, address, retries)
        return
    workers = min(len(calls), workers or os.cpu_count() or 1)
    if workers <= 1:
        for i, args in enumerate(calls):
            yield i, fn(*args)
        return
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
        with interrupts_held():  # the submits start the workers
            pending = {pool.submit(fn, *args): i for i, args in enumerate(calls)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield pending.pop(future), future.result()


def ordered(fn: Callable, calls: Sequence[tuple], **options) -> list:
    """``map_tasks``'s results in the order of ``calls``."""
    out = [None] * len(calls)
    for i, result in map_tasks(fn, calls, **options):
        out[i] = result
    return out


def _on_ray(fn, calls, address: str, retries: int):
    from .executor import connect

    ray = connect(address)
    task = ray.remote(num_cpus=1, max_retries=retries)(fn)
    pending = {task.remote(*args): i for i, args in enumerate(calls)}
    while pending:
        (ref,), _ = ray.wait(list(pending), num_returns=1)
        yield pending.pop(ref), ray.get(ref)
