"""The ``regen-hil`` console script: ``hil.cli`` imported inside it, so a Ctrl-C that comes while
the command's modules load (python-can, cantools, numpy: up to a second on a busy machine) ends
it with one line, as a Ctrl-C later does, not with a traceback out of an import."""

from __future__ import annotations

import sys


def main() -> int:
    try:
        from hil.cli import main as cli_main
    except KeyboardInterrupt:  # nothing has been read or written yet
        print("regen-hil: interrupted", file=sys.stderr)
        return 130
    return cli_main()
