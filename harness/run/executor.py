"""Where a generation's population is evaluated: here (``local``) or on a Ray cluster (``ray``).

``local`` is the run's own Ensemble (its engines' threads and worker processes). ``ray``
keeps the GA and the store in the driver and splits each population over Ray actors, each
holding its own loaded Ensemble (loaded once, many chunks evaluated). Episodes are
independent and a generation's conditions depend only on (seed, generation), so the split
changes no result: the two executors give bit-identical histories, champions and stored
individuals (tested on a real local cluster). An actor that dies is noticed; its chunk is
retried once on a fresh actor; if that fails too the run stops with one line and resumes.

Ray is an optional extra: ``pip install -e '.[cluster]'``.
"""

from __future__ import annotations

import os
import socket

import numpy as np

from ..core.ensemble import Ensemble, EnsembleScores
from ..core.fitness import concat_scores
from .store import StoreError

RAY_HINT = "Ray is not installed: pip install -e '.[cluster]' (into .venv)"


class LocalExecutor:
    """The run's own Ensemble evaluates the whole population."""

    def __init__(self, ensemble: Ensemble):
        self.ensemble = ensemble

    def evaluate(self, genes, strategy, coef, generation):
        return self.ensemble.evaluate_genes(genes, strategy, coef, generation)

    def close(self) -> None:
        pass


def _ray():
    try:
        import ray
    except ImportError as exc:
        raise StoreError(RAY_HINT) from exc
    return ray


def check_reachable(address: str, timeout: float = 3.0) -> None:
    """A HOST:PORT cluster address must have something listening: checked in seconds, before
    anything is created (Ray itself retries an address where nothing listens for minutes)."""
    host, sep, port = address.rpartition(":")
    if address in ("auto", "local") or "://" in address or not sep:
        return  # Ray's own forms: the cluster this machine runs, or a client address
    if not port.isdigit():
        raise StoreError(f"--address {address}: expected HOST:PORT, e.g. 127.0.0.1:6379")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise StoreError(
            f"--address {address}: nothing answers there ({exc.strerror or exc}); start a cluster "
            f"with 'ray start --head --port {port}'"
        ) from None


def connect(address: str = "auto"):
    """The ray module, connected to the cluster at ``address`` (once per process)."""
    ray = _ray()
    check_reachable(address)
    try:
        if not ray.is_initialized():
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise StoreError(
            f"--address {address}: no Ray cluster there ({' '.join(str(exc).split())[:200]}); "
            "start one with 'ray start --head'"
        ) from None
    return ray


class _Worker:
    """One Ray actor: an Ensemble of the run's engines and settings (Ensemble's keyword
    arguments), on one core."""

    def __init__(self, ensemble_args: dict):
        self.ensemble = Ensemble(**ensemble_args, threads=1)

    def evaluate(self, genes, strategy, coef, generation):
        return self.ensemble.evaluate_genes(genes, strategy, coef, generation)

    def pid(self) -> int:
        return os.getpid()


class RayExecutor:
    """The population split over ``workers`` actors (default: the cluster's CPUs)."""

    def __init__(self, ensemble_args: dict, address: str = "auto", workers: int | None = None):
        ray = self.ray = connect(address)
        self.args = ensemble_args
        self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._cls = ray.remote(num_cpus=1, max_restarts=0)(_Worker)
        self.actors = [self._spawn() for _ in range(self.workers)]

    def _spawn(self):
        return self._cls.remote(self.args)

    def evaluate(self, genes, strategy, coef, generation):
        ray = self.ray
        chunks = [c for c in np.array_split(genes, min(self.workers, len(genes))) if len(c)]
        futures = [self.actors[i].evaluate.remote(c, strategy, coef, generation) for i, c in enumerate(chunks)]
        parts = []
        for i, (c, f) in enumerate(zip(chunks, futures)):
            try:
                parts.append(ray.get(f))
            except ray.exceptions.RayActorError:
                self.actors[i] = self._spawn()  # the actor died: its chunk again, once, on a fresh one
                try:
                    parts.append(ray.get(self.actors[i].evaluate.remote(c, strategy, coef, generation)))
                except ray.exceptions.RayActorError:
                    raise StoreError(
                        "a Ray worker died twice on the same chunk; finished generations are stored: resume the run"
                    ) from None
        return concat_scores(parts) if not isinstance(parts[0], EnsembleScores) else EnsembleScores.concat(parts)

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []
