"""How far a command of many cases (sweep, split-report, reproduce) is: a progress bar on a
terminal; where stderr is none (nohup, a log file, CI), where a bar would show nothing, plain
``regen-hil: N of M cases finished`` lines instead."""

from __future__ import annotations

import sys
from typing import Any, Callable, Optional

#: Up to this many cases, a line per case; past it, a line per 5 % of the cases.
EVERY_CASE_UP_TO = 20


def progress_lines(unit: str = "cases") -> Callable[[int, int], None]:
    """``update(done, total)`` printing ``regen-hil: DONE of TOTAL UNIT finished`` on stderr
    per finished case, or, for more than 20, each time another 5 % of them has (20 lines)."""
    def line(done: int, total: int) -> None:
        steps = min(total, EVERY_CASE_UP_TO)
        if done == total or done * steps // total > (done - 1) * steps // total:
            print(f"regen-hil: {done} of {total} {unit} finished", file=sys.stderr, flush=True)

    return line


def case_progress(enabled: bool, cases: int, unit: str = "case"
                  ) -> tuple[Any, Optional[Callable[[int, int], None]]]:
    """A progress bar over the cases and its update function ``update(done, total)``
    (``progress_lines`` where stderr is no terminal; (None, None) when not ``enabled``)."""
    if not enabled:
        return None, None
    if not sys.stderr.isatty():
        return None, progress_lines(f"{unit}s")
    from tqdm import tqdm

    bar = tqdm(total=cases, unit=unit, desc="riding cases")

    def update(done: int, total: int) -> None:
        bar.update(done - bar.n)

    return bar, update
