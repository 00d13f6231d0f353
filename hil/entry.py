"""The ``regen-hil`` console script (and ``python -m hil``): ``hil.cli`` imported inside it, so
a Ctrl-C that comes while the command's modules load (python-can, cantools, numpy: up to a
second on a busy machine) ends it with one line, as a Ctrl-C later does, not with a traceback
out of an import.

SIGTERM and SIGHUP are taken as Ctrl-C from here on, before that import, as ``cli.main`` takes
them while a command runs (``interrupts.terminate_as_interrupt``): by default either would end
the process on the spot, with no word. An interruption that comes before a command has
anything of its own to close exits as one later does, with status 128 + the signal's number
(``interrupts.interrupted_status``).

A node (``regen-hil node ...``) takes Ctrl-C, SIGTERM and SIGHUP as a stop request from its
first line on (``interrupts.take_stop_signals_early``), Ctrl-C included where it was started
with it ignored: a shell that is not interactive starts a background job (``... &``) so, and a
SIGINT sent to such a node before it was ready was lost (it ran on until its link timed out)."""

from __future__ import annotations

import signal
import sys

from hil import interrupts


def main() -> int:
    if sys.argv[1:2] == ["node"]:  # as a harness starts a node, or a user by hand
        interrupts.take_stop_signals_early()
    for sig in (signal.SIGTERM, signal.SIGHUP):
        # Only where it would kill: a node's early stop requests and a SIGHUP ignored under
        # nohup stay as they are.
        if signal.getsignal(sig) is signal.SIG_DFL:
            signal.signal(sig, interrupts.raise_interrupt)
    try:
        from hil.cli import main as cli_main

        return cli_main()
    except KeyboardInterrupt:  # nothing has been read or written yet, or all is closed
        print("regen-hil: interrupted", file=sys.stderr)
        return interrupts.interrupted_status()
    finally:
        interrupts.done_with_signals()
