"""gaitbench: the command line. Every subcommand has --help; --json prints machine output.

A command parses its options, calls a study (``harness.studies``) or a run
(``harness.run``), and prints; it does no work of its own. Errors a user can fix (bad
input, unknown or missing engine, out-of-range parameters) print one line naming the
file, field or option and exit with 2; so does an interrupt. One module per command group:
``run`` (evolve, resume, runs, eval), ``engines`` (backends, check-urdf, conformance,
bench), ``studies`` (census, phase, gait, coef-sweep, report), ``experiments``.

This module imports nothing heavy: ``entry()`` (the ``gaitbench`` command) installs the interrupt
handling first, then imports the commands; ``main`` (the click group) is imported on first use.
"""

from __future__ import annotations

import sys


def entry() -> None:
    """The ``gaitbench`` command."""
    from . import signals

    signals.install()
    try:
        from .commands import main
    except KeyboardInterrupt:  # during start-up: the same line as any other interrupt
        signals.ignore()
        sys.stderr.write(f"gaitbench: error: {signals.INTERRUPTED}\n")
        sys.exit(2)
    main(prog_name="gaitbench")


def __getattr__(name: str):
    if name == "main":
        from .commands import main

        return main
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["entry", "main"]
