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
