"""How far a command of many cases (sweep, split-report, reproduce) is: a progress bar on a
terminal; where stderr is none (nohup, a log file, CI), where a bar would show nothing, plain
``regen-hil: N of M cases finished`` lines instead."""

from __future__ import annotations

import sys
from typing import Any, Callable, Optional

#: Up to this many cases, a line per case; past it, a line per 5 % of the cases.
EVERY_CASE_UP_TO = 20


def progress_lines(unit: str = "cases", verb: str = "finished") -> Callable[[int, int], None]:
    """``update(done, total)`` printing ``regen-hil: DONE of TOTAL UNIT VERB`` on stderr per
    finished case, or, for more than 20, each time another 5 % of them has (20 lines); none
    for 0 done (a stage just starting)."""
    def line(done: int, total: int) -> None:
        steps = min(total, EVERY_CASE_UP_TO)
        if done > 0 and (done == total or done * steps // total > (done - 1) * steps // total):
            print(f"regen-hil: {done} of {total} {unit} {verb}", file=sys.stderr, flush=True)

    return line


def case_progress(enabled: bool, cases: int, unit: str = "case", desc: str = "riding cases",
                  verb: str = "finished"
                  ) -> tuple[Any, Optional[Callable[[int, int], None]]]:
    """A progress bar over the cases and its update function ``update(done, total)``
    (``progress_lines`` where stderr is no terminal; (None, None) when not ``enabled``)."""
    if not enabled:
        return None, None
    if not sys.stderr.isatty():
        return None, progress_lines(f"{unit}s", verb)
    from tqdm import tqdm

    bar = tqdm(total=cases, unit=unit, desc=desc)

    def update(done: int, total: int) -> None:
        bar.update(done - bar.n)

    return bar, update


class Stage:
    """One stage of a command (a sweep's check of its cases, then its rides) as
    ``update(done, total)``: its bar (or plain lines, :func:`case_progress`) opens at the first
    update, done 0 included, and closes once every case is done, so the next stage's bar
    follows it; ``close()`` ends one stopped early. Nothing when not ``enabled``."""

    def __init__(self, enabled: bool, desc: str = "riding cases", verb: str = "finished",
                 unit: str = "case") -> None:
        self.enabled, self.desc, self.verb, self.unit = enabled, desc, verb, unit
        self._bar: Any = None
        self._update: Optional[Callable[[int, int], None]] = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self._update is None:
            self._bar, self._update = case_progress(True, total, self.unit, self.desc, self.verb)
        assert self._update is not None
        self._update(done, total)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._bar = None
        self.enabled = False  # a stage ends once
