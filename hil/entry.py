"""The ``regen-hil`` console script: ``hil.cli`` imported inside it, so a Ctrl-C that comes while
the command's modules load (python-can, cantools, numpy: up to a second on a busy machine) ends
it with one line, as a Ctrl-C later does, not with a traceback out of an import.

SIGTERM and SIGHUP are taken as Ctrl-C from here on, before that import, as ``cli.main`` takes
them while a command runs (``interrupts.terminate_as_interrupt``): by default either would end
the process on the spot, with no word and exit status 143 or 129. An interruption that comes
before a command has anything of its own to close exits as one later does, with status 1."""

from __future__ import annotations

import signal
import sys
from typing import Any

#: The exit status of an interrupted command, whenever the signal comes (README "Commands").
INTERRUPTED = 1


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def main() -> int:
    for sig in (signal.SIGTERM, signal.SIGHUP):
        # Only where it would kill: a node's early stop requests (hil/__main__.py) and a
        # SIGHUP ignored under nohup stay as they are.
        if signal.getsignal(sig) is signal.SIG_DFL:
            signal.signal(sig, _interrupt)
    try:
        from hil.cli import main as cli_main

        return cli_main()
    except KeyboardInterrupt:  # nothing has been read or written yet, or all is closed
        print("regen-hil: interrupted", file=sys.stderr)
        return INTERRUPTED
