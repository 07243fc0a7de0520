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
