"""Battery peak and RMS current of each bank split strategy against the no-bank case.

``split_report(duration_s)`` rides the default scenario (SIL, no bus) once without the bank and
once per ``firmware.split_mode`` with it (the DC/DC strategies with ``plant.bank.coupling=dcdc``) and
returns one row per case; ``main()`` prints them as a table. The rides are a sweep's cases
(``hil.sweep.run_cases``: one worker process each, the same figures); the battery current is
sampled every control period (positive = discharging; the peak is of its magnitude).
"""

from __future__ import annotations

import argparse
from typing import Callable, NamedTuple, Optional

from firmware.config import SPLIT_MODES
from firmware.split import DCDC_MODES

from .scenario import load_scenario, require_can_path
from .sweep import Case, check_cases, default_jobs, run_cases

DEFAULT_SCENARIO = "m365-urban"


class SplitRow(NamedTuple):
    case: str  # "no bank" or the split mode
    coupling: str  # plant bank coupling: none | passive | dcdc
    peak_a: float  # largest |battery current|
    rms_a: float
    peak_cut_pct: float  # reduction against the no-bank case (positive = better)
    rms_cut_pct: float
    faults: int  # control periods with a fault bit set


def split_report(duration_s: Optional[float] = 60.0, scenario: str = DEFAULT_SCENARIO,
                 modes: Optional[tuple[str, ...]] = None,
                 jobs: Optional[int] = None,
                 progress: Optional[Callable[[int, int], None]] = None) -> list[SplitRow]:
    """One row for the no-bank case, then one per split mode with the vehicle's bank switched
    on (``duration_s`` None: the scenario's own length); ``progress(done, total)`` after each
    ride. Every case is checked first (UserError: an unknown scenario, a bad duration, a study
    layout that has no scooter bank to split with)."""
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
    figures = {}
    for index, result in run_cases(cases, scenarios, jobs or default_jobs(len(cases))):
        figures[index] = result
        if progress is not None:
            progress(len(figures), len(cases))
    base = figures[0]
    rows = []
    for case, coupling in zip(cases, couplings):
        f = figures[case.index]
        rows.append(SplitRow(
            case.values[0], coupling, f["battery_peak_a"], f["battery_rms_a"],
            100.0 * (1.0 - f["battery_peak_a"] / base["battery_peak_a"])
            if base["battery_peak_a"] > 0 else 0.0,
            100.0 * (1.0 - f["battery_rms_a"] / base["battery_rms_a"])
            if base["battery_rms_a"] > 0 else 0.0,
            int(f["fault_steps"])))
    return rows


def format_table(rows: list[SplitRow]) -> str:
    lines = [f"{'strategy':<12} {'coupling':<8} {'peak A':>8} {'RMS A':>8} "
             f"{'peak cut':>9} {'RMS cut':>8} {'faults':>6}"]
    def pct(x: float) -> float:
        return x if abs(x) >= 0.05 else 0.0  # no "-0.0 %" for a cut that rounds to nothing

    for r in rows:
        lines.append(f"{r.case:<12} {r.coupling:<8} {r.peak_a:8.2f} {r.rms_a:8.2f} "
                     f"{pct(r.peak_cut_pct):8.1f}% {pct(r.rms_cut_pct):7.1f}% {r.faults:6d}")
    return "\n".join(lines)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.split_report",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="ride length, s")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    args = parser.parse_args(argv)
    print(format_table(split_report(args.duration, args.scenario)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
