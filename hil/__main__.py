"""``python -m hil`` is ``regen-hil``."""

import sys

if sys.argv[1:2] == ["node"]:  # as a harness starts a node: a stop request from the start
    from hil.interrupts import take_stop_signals_early

    take_stop_signals_early()

from hil.entry import main  # noqa: E402  (after the line above: hil.cli imports for a second)

sys.exit(main())
