"""Battery peak and RMS current of each bank split strategy against the no-bank case.

``split_report(duration_s)`` rides the default scenario (SIL, no bus) once without the bank and
once per ``firmware.split_mode`` with it (the DC/DC strategies with ``plant.bank.coupling=dcdc``) and
returns one row per case; ``main()`` prints them as a table. The rides are a sweep's cases
(``hil.sweep.run_cases``: one worker process each, the same figures); the battery current is
sampled every control period (positive = discharging; the peak is of its magnitude). Stopped
(Ctrl-C, SIGTERM), it keeps the rides that finished, as a sweep does.
"""

from __future__ import annotations

import argparse
from typing import Callable, NamedTuple, Optional

from firmware.config import SPLIT_MODES
from firmware.split import DCDC_MODES

from .scenario import load_scenario, require_can_path
from .sweep import Case, Figures, check_cases, default_jobs, ride_cases

DEFAULT_SCENARIO = "m365-urban"


class SplitRow(NamedTuple):
    case: str  # "no bank" or the split mode
    coupling: str  # plant bank coupling: none | passive | dcdc
    peak_a: float  # largest |battery current|
    rms_a: float
    # reduction against the no-bank case (positive = better); None where it did not finish
    peak_cut_pct: Optional[float]
    rms_cut_pct: Optional[float]
    faults: int  # control periods with a fault bit set


class SplitReport(NamedTuple):
    rows: list[SplitRow]  # the cases that finished, in case order
    status: str  # "completed", or "interrupted" (Ctrl-C, SIGTERM, SIGHUP: the rows so far)


def split_report(duration_s: Optional[float] = 60.0, scenario: str = DEFAULT_SCENARIO,
                 modes: Optional[tuple[str, ...]] = None,
                 jobs: Optional[int] = None,
                 progress: Optional[Callable[[int, int], None]] = None) -> SplitReport:
    """One row for the no-bank case, then one per split mode with the vehicle's bank switched
    on (``duration_s`` None: the scenario's own length); ``progress(done, total)`` after each
    ride. Every case is checked first (UserError: an unknown scenario, a bad duration, a study
    layout that has no scooter bank to split with). Stopped, it keeps the rows that finished
    (``sweep.ride_cases``, as a sweep does); a ride that fails raises its CaseFailed."""
    modes = modes if modes is not None else SPLIT_MODES
    couplings = ["none"] + ["dcdc" if mode in DCDC_MODES else "passive" for mode in modes]
    cases = [Case(0, ("no bank",), ("plant.bank.enabled=false",))] + [
        Case(i, (mode,), ("plant.bank.enabled=true", f"firmware.split_mode={mode}",
                          f"plant.bank.coupling={coupling}"))
        for i, (mode, coupling) in enumerate(zip(modes, couplings[1:]), 1)]
    # the layout first: a study plant would refuse the cases' plant.bank settings as unread
    require_can_path(load_scenario(scenario, (), duration_s),
                     "in split-report (its cases switch the scooter's ionistor bank on and off)")
    scenarios = check_cases(scenario, cases, (), duration_s, None)
    figures: dict[int, Figures] = {}

    def on_row(index: int, result: Figures) -> None:
        figures[index] = result
        if progress is not None:
            progress(len(figures), len(cases))

    status, failed = ride_cases(cases, scenarios, jobs or default_jobs(len(cases)), on_row)
    if failed is not None:
        raise failed
    base = figures.get(0)

    def cut(key: str, f: Figures) -> Optional[float]:
        if base is None:
            return None
        return 100.0 * (1.0 - f[key] / base[key]) if base[key] > 0 else 0.0

    rows = []
    for case, coupling in zip(cases, couplings):
        if case.index not in figures:
            continue
        f = figures[case.index]
        rows.append(SplitRow(case.values[0], coupling, f["battery_peak_a"], f["battery_rms_a"],
                             cut("battery_peak_a", f), cut("battery_rms_a", f),
                             int(f["fault_steps"])))
    return SplitReport(rows, status)


def format_table(rows: list[SplitRow]) -> str:
    lines = [f"{'strategy':<12} {'coupling':<8} {'peak A':>8} {'RMS A':>8} "
             f"{'peak cut':>9} {'RMS cut':>8} {'faults':>6}"]
    def pct(x: Optional[float], width: int) -> str:
        if x is None:  # the no-bank case did not finish: nothing to cut against
            return f"{'-':>{width + 1}}"
        return f"{x if abs(x) >= 0.05 else 0.0:{width}.1f}%"  # no "-0.0 %" for a cut of nothing

    for r in rows:
        lines.append(f"{r.case:<12} {r.coupling:<8} {r.peak_a:8.2f} {r.rms_a:8.2f} "
                     f"{pct(r.peak_cut_pct, 8)} {pct(r.rms_cut_pct, 7)} {r.faults:6d}")
    return "\n".join(lines)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.split_report",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="ride length, s")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    args = parser.parse_args(argv)
    report = split_report(args.duration, args.scenario)
    print(format_table(report.rows))
    return 0 if report.status == "completed" else 1


if __name__ == "__main__":
    raise SystemExit(main())
