"""How far a command is: a progress bar on a terminal; where stderr is none (nohup, a log
file, CI), where a bar would show nothing, plain lines instead: ``regen-hil: N of M cases
finished`` for a command of many cases (sweep, split-report, reproduce), ``regen-hil: 6.0 of
20.0 sim s ridden`` for a ride (run, sil, replay)."""

from __future__ import annotations

import os
import sys
from typing import Any, Callable, Optional

#: Up to this many cases, a line per case; past it, a line per 5 % of the cases.
EVERY_CASE_UP_TO = 20
#: A ride without a terminal: a line per 10 % of it.
RIDE_LINES = 10
#: A bar's width where the terminal gives none (a pty of 0 columns, as `script -qc` makes
#: one).
FALLBACK_COLUMNS = 80


def progress_lines(unit: str = "cases", verb: str = "finished", lines: int = EVERY_CASE_UP_TO,
                   say: Optional[Callable[[int, int], str]] = None
                   ) -> Callable[[int, int], None]:
    """``update(done, total)`` printing ``regen-hil: DONE of TOTAL UNIT VERB`` (or
    ``regen-hil: `` and ``say(done, total)``) on stderr each time another 1/``lines`` of the
    total is done (per case for ``lines`` cases or fewer, ``lines`` lines in all, the last at
    ``total``), however seldom it is called; none for 0 done (a stage just starting)."""
    shown = [0]  # how many shares have been said

    def line(done: int, total: int) -> None:
        share = done * min(total, lines) // total if total > 0 else 0
        if done > 0 and share > shown[0]:
            shown[0] = share
            text = say(done, total) if say is not None else f"{done} of {total} {unit} {verb}"
            print(f"regen-hil: {text}", file=sys.stderr, flush=True)

    return line


def terminal_bar(**kwargs: Any) -> Any:
    """A tqdm bar on stderr, ``kwargs`` as tqdm's, at ``FALLBACK_COLUMNS`` wide (and tqdm's
    own 20 lines) where the terminal says it has no columns (no lines): tqdm drew nothing."""
    from tqdm import tqdm

    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (OSError, ValueError, AttributeError):  # (no file descriptor: a test's capture)
        size = os.terminal_size((0, 0))
    return tqdm(file=sys.stderr, ncols=None if size.columns > 0 else FALLBACK_COLUMNS,
                nrows=None if size.lines > 0 else 20, **kwargs)


def ride_progress(enabled: bool, total_s: Optional[float] = None,
                  period_s: Optional[float] = None, desc: str = "riding", verb: str = "ridden"
                  ) -> tuple[Any, Optional[Callable[[int, int], None]]]:
    """A ride's progress bar in simulated seconds and its ``update(steps_done, steps_total)``:
    the steps are shares of ``total_s``, or (``total_s`` None: a length the first update
    tells) steps of ``period_s``; where stderr is no terminal, ``progress_lines`` per 10 % of
    the ride; (None, None) when not ``enabled``."""
    if not enabled:
        return None, None

    def seconds(done: int, total: int) -> float:
        if total_s is not None:
            return total_s * done / max(1, total)
        assert period_s is not None
        return done * period_s

    if not sys.stderr.isatty():
        return None, progress_lines(lines=RIDE_LINES, say=lambda done, total: (
            f"{seconds(done, total):.1f} of {seconds(total, total):.1f} sim s {verb}"))
    bar = terminal_bar(total=None if total_s is None else round(total_s, 1), unit="sim s",
                       desc=desc, bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                                             "{n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")

    def update(done: int, total: int) -> None:
        bar.total = round(seconds(total, total), 1)
        bar.update(round(seconds(done, total), 1) - bar.n)

    return bar, update


def case_progress(enabled: bool, cases: int, unit: str = "case", desc: str = "riding cases",
                  verb: str = "finished"
                  ) -> tuple[Any, Optional[Callable[[int, int], None]]]:
    """A progress bar over the cases and its update function ``update(done, total)``
    (``progress_lines`` where stderr is no terminal; (None, None) when not ``enabled``)."""
    if not enabled:
        return None, None
    if not sys.stderr.isatty():
        return None, progress_lines(f"{unit}s", verb)
    bar = terminal_bar(total=cases, unit=unit, desc=desc)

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
