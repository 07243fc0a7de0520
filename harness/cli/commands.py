"""The click group with every command registered on it (each command module registers its own
commands on ``main`` when it is imported)."""

from __future__ import annotations

import harness.cli.engines  # noqa: F401
import harness.cli.experiments  # noqa: F401
import harness.cli.robustness  # noqa: F401
import harness.cli.run  # noqa: F401
import harness.cli.studies  # noqa: F401

from .group import main

__all__ = ["main"]
