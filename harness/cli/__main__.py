"""python -m harness.cli: the same as the gaitbench command."""

from . import entry

entry()
