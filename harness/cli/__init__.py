"""gaitbench: the command line. Every subcommand has --help; --json prints machine output.

A command parses its options, calls a study (``harness.studies``) or a run
(``harness.run``), and prints; it does no work of its own. Errors a user can fix (bad
input, unknown or missing engine, out-of-range parameters) print one line naming the
file, field or option and exit with 2. One module per command group:
``run`` (evolve, resume, runs, eval), ``engines`` (backends, check-urdf, conformance,
bench), ``studies`` (census, phase, gait, coef-sweep, report), ``experiments``.
"""
from __future__ import annotations

from .group import main
from . import engines, experiments, run, studies  # noqa: E402,F401  (each registers its commands on main)

__all__ = ["main"]
