"""How every command ends on an interrupt: Ctrl-C, SIGTERM (a scheduler, a timeout, kill) and
SIGHUP (a closed terminal) alike. Standard library only, so that it is in place before the
commands' heavy imports: an interrupt during start-up ends the same way."""

from __future__ import annotations

import signal

INTERRUPTS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
INTERRUPTED = "interrupted; what was stored is kept: run the command again to go on from it"
_interrupted = False


def interrupted() -> bool:
    """Whether an interrupt has been received (its clean-up may be running)."""
    return _interrupted


def install() -> None:
    """Route the interrupts to ``_terminate``. A signal the process inherited as ignored (nohup,
    a background job) stays ignored; SIGTERM is always handled."""
    for kind in INTERRUPTS:
        if kind == signal.SIGTERM or signal.getsignal(kind) not in (signal.SIG_IGN, None):
            signal.signal(kind, _terminate)


def _terminate(signum, frame):
    """The first interrupt raises KeyboardInterrupt (the command's clean-up: worker pools shut
    down, an interrupted run left resumable); later ones are ignored, so that the clean-up runs to
    its end (two Ctrl-C's 0.01-0.1 s apart used to cut it short: a crash in the interpreter's exit
    while an engine thread still ran, or a hang)."""
    global _interrupted
    if _interrupted:
        return
    _interrupted = True
    ignore()
    raise KeyboardInterrupt


def ignore() -> None:
    """Ignore the interrupts from now on: the operating system's own SIG_IGN, which the
    interpreter's exit keeps (a Python handler is reset to the default there, and a second
    Ctrl-C then killed the process by SIGINT after its one line)."""
    for kind in INTERRUPTS:
        signal.signal(kind, signal.SIG_IGN)
