"""The click group every command registers on, and the one-line error policy."""

from __future__ import annotations

import sqlite3

import click

from .common import USER_ERRORS, fail
from .signals import INTERRUPTED, install, interrupted


class _Group(click.Group):
    """Turns the user-fixable errors of any subcommand into one line and exit status 2."""

    def invoke(self, ctx):
        # Ctrl-C, SIGTERM and SIGHUP end a command alike: one line, exit 2 (harness.cli.signals).
        install()
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            fail(INTERRUPTED)
        except USER_ERRORS as exc:
            if interrupted():  # an error the interrupt itself caused (an import cut short)
                fail(INTERRUPTED)
            fail(str(exc))
        except sqlite3.Error as exc:  # the store's file refused a write (read-only, locked too long, disk full)
            fail(f"the store: {exc}")
        except OSError as exc:  # the file system said no (permissions, a file where a folder must be, disk full)
            where = exc.filename if exc.filename is not None else "a file"
            fail(f"{where}: {exc.strerror or exc}")
        except click.UsageError as exc:  # click's own (bad option values): one line too, not its usage block
            where = f"{exc.ctx.command_path} --help" if exc.ctx is not None else "--help"
            fail(f"{exc.format_message()} (see {where})")
        except Exception:
            if interrupted():  # anything the interrupt cut short in the clean-up it started
                fail(INTERRUPTED)
            raise


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
def main():
    """Evolve CTRNN gaits for a URDF biped and compare them across physics engines."""
