"""Batches of a single-threaded engine spread over worker processes, one engine per worker.

Bullet and DART step in a Python loop and the ODE shim runs its batch on one thread;
splitting a population over the cores is what "as fast as the engine allows" means for
them. Episodes are independent (each starts from a freshly built world), so the split
does not change any result: tests compare it bit for bit with one process.
The pool starts lazily, on the first batch of two or more episodes, and is owned by the
simulation (``close`` ends it). A worker that dies ends its batch with a BackendError.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from .base import BackendError, Trajectory

_SIM = None  # the worker's own simulation


def _init(simulation, urdf, world, actuator, parent: int | None = None):
    global _SIM
    _die_with_parent(parent)
    _SIM = simulation(urdf, world, actuator)


def _die_with_parent(parent: int | None = None) -> None:
    """A worker ends when its parent (``parent``, the pid that started the pool: it may have
    died while the worker was still importing) ends, however it ended (SIGKILL included), and
    leaves Ctrl-C and SIGTERM to the parent, which shuts the pool down. A watcher thread sees
    the worker re-parented (PR_SET_PDEATHSIG would fire when the *thread* that spawned the
    worker ends: the ensemble's engine threads come and go)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid() if parent is None else parent

    def watch():
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


@contextlib.contextmanager
def interrupts_held():
    """Ctrl-C and SIGTERM arriving inside the block take effect when it ends. Python runs a
    signal's handler in the main thread between bytecodes; one that raises while a spawned
    worker is being handed its pickled start-up data (after the child exists, before the write
    ends) leaves the child reading a closed pipe and printing an EOFError traceback. Hold them
    around starting workers. Off the main thread no handler can raise: nothing to hold."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    kinds = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in kinds}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        if pending:
            signal.raise_signal(pending[0])  # now handled as it would have been


def _rollout(args):
    commands, record_links, termination, forces, initial = args
    return _SIM.rollout(commands, record_links=record_links, termination=termination, forces=forces, initial=initial)


def _closed(args):
    policy, batch, steps, termination, forces, initial = args
    return _SIM.closed_loop(policy, batch, steps, termination, forces, initial)


def _bare(commands):
    _SIM.bare_rollout(commands)


def worker_count(threads: int | None) -> int:
    return max(1, threads if threads else (os.cpu_count() or 1))


def _concat(parts, record_links: bool) -> Trajectory:
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    return Trajectory(
        parts[0].dt,
        cat("base_pos"),
        cat("base_quat"),
        cat("com"),
        cat("joint_pos"),
        cat("diverged"),
        [r for p in parts for r in p.reasons],
        parts[0].link_names,
        cat("link_pos") if record_links else None,
        cat("link_quat") if record_links else None,
        cat("ended"),
    )


class ParallelRollout:
    def __init__(self, inner, spec: tuple, workers: int):
        self._inner, self._spec, self._workers, self._pool = inner, spec, workers, None
        # An engine whose open loop is a batch in its own native threads (MuJoCo's rollout) says
        # so: its open loop stays in ``inner``; only its closed loop (a policy in Python) goes out.
        self._native_open_loop = bool(getattr(inner, "native_open_loop", False))

    @classmethod
    def load(cls, simulation, urdf, world, actuator, threads: int | None, inner=None):
        """``simulation(urdf, world, actuator)`` here (or ``inner``, built by the caller), plus one
        more per worker when threads > 1. An ``inner`` with ``native_open_loop`` true keeps the
        open loop (and the bare rollout) to itself: only closed loops go to the workers."""
        urdf = Path(urdf)
        inner = simulation(urdf, world, actuator) if inner is None else inner
        workers = worker_count(threads)
        spec = (simulation, urdf, world, actuator)
        return inner if workers == 1 else cls(inner, spec, workers)

    def __getattr__(self, name):  # model_info, reset, step, joint_names, dt, tree, ...
        return getattr(self._inner, name)

    def _chunks(self, commands: np.ndarray):
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self._workers,
                mp_context=mp.get_context("spawn"),
                initializer=_init,
                initargs=(*self._spec, os.getpid()),
            )
        return [c for c in np.array_split(commands, min(self._workers, len(commands))) if len(c)]

    def rollout(
        self, commands: np.ndarray, record_links: bool = False, termination=None, forces=None, initial=None
    ) -> Trajectory:
        commands = np.asarray(commands, dtype=np.float64)
        if self._native_open_loop or commands.ndim != 3 or commands.shape[0] < 2:
            return self._inner.rollout(
                commands, record_links=record_links, termination=termination, forces=forces, initial=initial
            )
        chunks = self._chunks(commands)
        split = lambda a: [None] * len(chunks) if a is None else np.array_split(np.asarray(a, float), len(chunks))  # noqa: E731
        return _concat(
            self._pool_map(
                _rollout,
                [(c, record_links, termination, f, q) for c, f, q in zip(chunks, split(forces), split(initial))],
            ),
            record_links,
        )

    def closed_loop(self, policy, batch: int, steps: int, termination=None, forces=None, initial=None) -> Trajectory:
        """Each worker steps its share of the batch with its share of the policy (and of
        ``forces`` and ``initial``)."""
        if batch < 2:
            return self._inner.closed_loop(policy, batch, steps, termination, forces, initial)
        shares = self._chunks(np.arange(batch))
        part = lambda a, i: None if a is None else np.asarray(a, float)[i]  # noqa: E731
        return _concat(
            self._pool_map(
                _closed,
                [(policy.subset(i), len(i), steps, termination, part(forces, i), part(initial, i)) for i in shares],
            ),
            True,
        )

    def bare_rollout(self, commands: np.ndarray) -> None:
        if self._native_open_loop or commands.shape[0] < 2:
            return self._inner.bare_rollout(commands)
        self._pool_map(_bare, self._chunks(commands))

    def _pool_map(self, fn, items):
        """Each item to a worker, results in order. A worker that dies (killed, or the engine
        aborting) ends the batch with one clear error instead of a wait that never ends; an
        interrupt (Ctrl-C, SIGTERM) kills the workers instead of waiting for their batch."""
        pool = self._pool
        try:
            with interrupts_held():  # map submits every item at once; a submit may start a worker
                results = pool.map(fn, items)
            return list(results)
        except BrokenProcessPool:
            pool.shutdown(wait=False, cancel_futures=True)
            if self._pool is pool:
                self._pool = None
            raise BackendError(
                f"a {self._spec[0].__name__} worker process died during a batch (killed, or the "
                "engine aborted); finished generations are stored: resume the run"
            ) from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Kill the workers now, abandoning a batch in progress (its results would be thrown
        away): an interrupted run must not wait up to a generation to end. Safe from another
        thread; the next batch starts new workers."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        workers = list((getattr(pool, "_processes", None) or {}).values())  # no public kill before Python 3.14
        results = getattr(pool, "_result_queue", None)  # (shutdown forgets it)
        pool.shutdown(wait=False, cancel_futures=True)
        for w in workers:
            w.kill()
        for w in workers:
            w.join()
        # A worker killed while it sent a result leaves the pool's reader waiting for the rest of
        # that message for good (this process holds the pipe's write end too, so no end of file
        # comes): close that end, and the reader sees the pool broken and fails its futures.
        writer = getattr(results, "_writer", None)
        if writer is not None:
            writer.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        self._inner.close()
