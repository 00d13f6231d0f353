"""Rows of a reproduction table (``Row``, ``check``, ``balance_row`` for a ride's energy balance
error, as ``plant.ledger.Ledger`` gives it) and the series a run records for its figure
(``add_trace``). ``Ledger`` is re-exported for the studies' runs."""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Optional, Sequence


# Tolerance for a figure REFERENCE.md gives (relative).
REFERENCE_TOL = 0.03
BALANCE_TOL_PCT = 0.1
BALANCE_QUANTITY = "energy_balance_error_pct"


class Row(NamedTuple):
    study: str
    case: str
    quantity: str
    published: Optional[float]
    simulated: float
    unit: str
    tolerance: float  # relative; for checks 0 (exact); the balance's limit in %
    note: str = ""
    # The published figure was used to fix a model input, so agreeing with it is a consistency
    # check of that derivation, not an independent reproduction.
    derived: bool = False
    # What ``published`` is: "published" (REFERENCE's figure), "computed" (a reference value
    # this project works out, e.g. a drive cycle's length from its samples: no one published
    # it), "approximate" (REFERENCE's rough figure, "about 15 %": shown, not judged) or
    # "check" (a yes/no property the study states, ``check``: 1 = holds, which it must).
    reference: str = "published"

    @property
    def relative_error(self) -> Optional[float]:
        if self.published is None:
            return None
        if self.published == 0.0:
            return abs(self.simulated)
        return (self.simulated - self.published) / abs(self.published)

    @property
    def judged(self) -> bool:
        """Whether the row is held to a tolerance (the balance to this project's limit)."""
        return self.quantity == BALANCE_QUANTITY or (self.published is not None
                                                     and self.reference != "approximate")

    @property
    def ok(self) -> bool:
        if self.quantity == BALANCE_QUANTITY:  # a limit of ours, not a published figure
            return math.isfinite(self.simulated) and self.simulated <= self.tolerance
        if not self.judged:
            return math.isfinite(self.simulated)
        err = self.relative_error
        return err is not None and abs(err) <= self.tolerance + 1e-12


def check(study: str, case: str, quantity: str, holds: bool, note: str = "") -> Row:
    """A yes/no property the study states: its reference 1 (holds), no published figure; the
    simulated value 1 if it holds, else 0 (out of tolerance)."""
    return Row(study, case, quantity, 1.0, 1.0 if holds else 0.0, "bool", 0.0, note,
               reference="check")


BALANCE_NOTE = ("must be <= 0.1 (kinetic, potential, battery, bank, copper, inverter, "
                "friction brake, rolling, aero, tyre slip)")


def balance_row(study: str, case: str, error_pct: float, note: str = BALANCE_NOTE) -> Row:
    """A ride's energy balance error, judged against this project's limit (``tolerance``,
    in %): no study publishes one, so its published figure is None."""
    return Row(study, case, BALANCE_QUANTITY, None, error_pct, "%", BALANCE_TOL_PCT, note)


def ride_sil(scenario: Any, out_dir: Any, record_hz: float) -> dict[str, Any]:
    """``hil.harness.run_sil`` for a study's row: run_sil takes Ctrl-C as the end of the ride
    (its files kept, status "interrupted"); a study stops there instead of judging half a
    ride, so ``reproduce`` stops too. Its run.png would go unseen: none is drawn."""
    from hil.harness import run_sil

    summary = run_sil(scenario, out_dir, record_hz=record_hz, plot=False)
    if summary["status"] == "interrupted":
        raise KeyboardInterrupt
    return summary


def tree_for(preset: str, tree=None):  # type: ignore[no-untyped-def]
    if tree is not None:
        return tree
    from hil.scenario import load_vehicle

    return load_vehicle(preset)[1]


# --- Figures: the series a study run already computes, recorded for hil/studies/figures.py ---
#
# ``traces`` maps a panel title to {"xlabel", "ylabel", "lines": [...], options}; each line is a
# dict with label, x, y, kind and group. Kinds:
#   "line"       simulated (solid);
#   "alt"        the same case simulated another way (dotted);
#   "reference"  what the simulation follows, e.g. a speed reference or a target slip (dashed;
#                a horizontal line at y when x is None);
#   "published"  the paper's figure: a dashed horizontal line at y when x is None, else markers;
#   "bar", "published_bar"  bars, x being category names.
# Lines of one group share a colour, so a published figure is drawn in the colour of the case it
# belongs to; a reference or published line without a group is grey or black.

def add_panel(traces: Optional[dict], panel: str, xlabel: str = "", ylabel: str = "",
              **options: Any) -> dict:
    """The panel titled ``panel``, created (empty, after the existing ones) if new; its axis
    labels filled in where given. ``options``: ``xlim``/``ylim`` (pairs), ``note`` (a line of
    text under the title). Creating panels first fixes their order in the figure (a panel left
    empty is not drawn)."""
    if traces is None:
        return {}
    p = traces.setdefault(panel, {"xlabel": "", "ylabel": "", "lines": []})
    p["xlabel"] = p["xlabel"] or xlabel
    p["ylabel"] = p["ylabel"] or ylabel
    p.update(options)
    return p


def add_trace(traces: Optional[dict], panel: str, label: str, x: Any, y: Any, xlabel: str = "",
              ylabel: str = "", kind: str = "line", group: Optional[str] = None) -> None:
    """Record one labelled series on ``panel`` (a no-op when ``traces`` is None)."""
    if traces is None:
        return
    p = add_panel(traces, panel, xlabel, ylabel)
    p["lines"].append({"label": label, "x": None if x is None else list(x),
                       "y": list(y) if isinstance(y, (list, tuple)) else y, "kind": kind,
                       "group": group})


def add_published(traces: Optional[dict], panel: str, label: str, y: Any, x: Any = None,
                  group: Optional[str] = None) -> None:
    """A published figure: a dashed horizontal line at ``y`` (x None) or markers at (x, y)."""
    if x is not None and not isinstance(x, (list, tuple)):
        x, y = [x], [y]
    add_trace(traces, panel, label, x, y, kind="published", group=group)


def thin(points: Sequence[Sequence[float]], step: float, key: int = 0) -> list:
    """Every point whose ``key`` column has moved on by ``step`` since the last kept one, plus the
    last point: long series thinned for a figure."""
    out: list = []
    nxt = -math.inf
    for p in points:
        if p[key] >= nxt:
            out.append(p)
            nxt = p[key] + step - 1e-9
    if points and out[-1] is not points[-1]:
        out.append(points[-1])
    return out


def columns(points: Sequence[Sequence[float]], *scales: float) -> list[list[float]]:
    """The points' columns, column i multiplied by scales[i] (1 when not given)."""
    n = len(points[0]) if points else len(scales)
    return [[p[i] * (scales[i] if i < len(scales) else 1.0) for p in points] for i in range(n)]
