"""Battery peak and RMS current of each bank split strategy against the no-bank case.

``split_report(duration_s)`` rides the default scenario (SIL, no bus) once without the bank and
once per ``firmware.split_mode`` with it (the DC/DC strategies with ``plant.bank.coupling=dcdc``) and
returns one row per case; ``main()`` prints them as a table. The rides are a sweep's cases
(``hil.sweep.run_cases``: one worker process each, the same figures); the battery current is
sampled every control period (positive = discharging; the peak is of its magnitude). Stopped
(Ctrl-C, SIGTERM), it keeps the rides that finished, as a sweep does. ``--set`` (a bank parameter's
to the bank cases alone, a strategy's own to its case), ``--vehicle``, ``--seed`` and ``--jobs`` mean what they mean to a sweep; ``--out`` writes a sweep's files
(split.csv a row per ride as it finishes, then summary.json).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path
from typing import Callable, NamedTuple, Optional, Sequence

from firmware.config import SPLIT_MODES, FirmwareConfig
from firmware.split import DCDC_MODES

from .errors import UserError
from .mismatch import by_case, mismatch_notes
from .interrupts import exit_status, no_interrupts
from .scenario import DEFAULT_SCENARIO, SPLIT_MODES_OF, load_scenario, require_can_path
from .sweep import (Case, Figures, RowFile, check_cases, default_jobs, ride_cases,
                    summary_of)


class SplitRow(NamedTuple):
    case: str  # "no bank" or the split mode
    coupling: str  # plant bank coupling: none | passive | dcdc
    peak_a: float  # largest |battery current|
    rms_a: float
    # reduction against the no-bank case (positive = better); None where that did not finish
    # or its figure is below the current sensor's resolution (``current_resolution_a``)
    peak_cut_pct: Optional[float]
    rms_cut_pct: Optional[float]
    faults: int  # control periods with a fault bit set


class SplitReport(NamedTuple):
    rows: list[SplitRow]  # the cases that finished, in case order
    status: str  # "completed", or "interrupted" (Ctrl-C, SIGTERM, SIGHUP: the rows so far)
    # where a case's firmware does not fit its plant: a line per note, naming its cases
    # (``mismatch.by_case``, as summary.json's ``mismatch_notes``)
    notes: tuple[str, ...] = ()


#: The parameters split-report's cases set: a --set of one is refused (the cases would
#: override it, or it would undo what a case compares).
CASE_PARAMS = ("plant.bank.enabled", "firmware.split_mode", "plant.bank.coupling")
#: summary.json's unit and meaning of the cuts each row adds to a sweep's figures.
CUT_METRICS = {
    f"{what}_cut_pct": {"unit": "%", "meaning": f"cut in battery_{what}_a against the no-bank "
                        "ride (positive: lower); null where that is below one count of the "
                        "battery current sensor or did not finish"}
    for what in ("peak", "rms")}
#: The bank's parameters: a --set of one applies to the cases with the bank; the no-bank case
#: rides without it (its unread-parameter check would refuse it there).
BANK_PREFIX = "plant.bank."


def split_report(duration_s: Optional[float] = 60.0, scenario: str = DEFAULT_SCENARIO,
                 modes: Optional[tuple[str, ...]] = None,
                 jobs: Optional[int] = None,
                 progress: Optional[Callable[[int, int], None]] = None,
                 overrides: Sequence[str] = (), seed: Optional[int] = None,
                 vehicle: Optional[str] = None,
                 out_dir: Optional[Path] = None) -> SplitReport:
    """One row for the no-bank case, then one per split mode with the vehicle's bank switched
    on (``duration_s`` None: the scenario's own length); ``progress(done, total)`` after each
    ride. ``overrides`` (``--set``), ``seed`` and ``vehicle`` apply to every case, as in a
    sweep, but for a bank parameter's (``BANK_PREFIX``), which the no-bank case does not
    ride, and a strategy's own parameter's (``firmware.lowpass_tau_s``), which only the cases
    of the strategies that read it ride (``_read_by``). Every case is checked first
    (UserError: an unknown scenario, a bad duration or
    --set, a study layout that has no scooter bank to split with). With ``out_dir``, split.csv
    gets a row as each ride finishes and summary.json follows (a sweep's writers). Stopped, it
    keeps the rows that finished (``sweep.ride_cases``, as a sweep does); a ride that fails
    raises its CaseFailed (after summary.json, status "failed", with ``out_dir``)."""
    modes = modes if modes is not None else SPLIT_MODES
    base = tuple(overrides)
    for item in base:
        name = item.partition("=")[0].strip()
        if name in CASE_PARAMS:
            raise UserError(f"--set {item}: split-report sets {name} in its cases (no bank, then "
                            "each strategy); leave it out")
    couplings = ["none"] + ["dcdc" if mode in DCDC_MODES else "passive" for mode in modes]
    # no bank, no strategy to split with (a bankless scooter refuses any but passive); the
    # bank's own --set (another bank size) is the bank cases', not read without the
    # bank, nor a strategy's own (another filter constant) but where that strategy rides
    no_bank = _read_by("passive", tuple(
        item for item in base if not item.partition("=")[0].strip().startswith(BANK_PREFIX)),
        modes)
    cases = [Case(0, ("no bank",), no_bank + ("plant.bank.enabled=false",
                                              "firmware.split_mode=passive"))] + [
        Case(i, (mode,), _read_by(mode, base, modes) + (
            "plant.bank.enabled=true", f"firmware.split_mode={mode}",
            f"plant.bank.coupling={coupling}"))
        for i, (mode, coupling) in enumerate(zip(modes, couplings[1:]), 1)]
    # the layout first: a study plant would refuse the cases' plant.bank settings as unread
    require_can_path(load_scenario(scenario, no_bank, duration_s, seed, vehicle),
                     "in split-report (its cases switch the scooter's ionistor bank on and off)",
                     vehicle)
    wall = time.perf_counter()
    scenarios = check_cases(scenario, cases, (), duration_s, seed, vehicle)
    jobs = min(jobs or default_jobs(len(cases)), len(cases))
    figures: dict[int, Figures] = {}
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    with (RowFile(out_dir / "split.csv", ("strategy", "coupling")) if out_dir is not None
          else contextlib.nullcontext()) as table:

        def on_row(index: int, result: Figures) -> None:
            figures[index] = result
            if table is not None:
                table.write(index, (cases[index].values[0], couplings[index]), result)
            if progress is not None:
                progress(len(figures), len(cases))

        status, failed = ride_cases(cases, scenarios, jobs, on_row)
    if failed is not None:
        failed.keep_traceback(out_dir)
    base_figures = figures.get(0)
    smallest_a = current_resolution_a(scenarios[0].tree.firmware)

    def cut(key: str, f: Figures) -> Optional[float]:
        """None where the no-bank figure did not finish, or is below what the firmware's
        current sensor resolves (a standing ride's 0 A: no cut to speak of, not 0 %)."""
        if base_figures is None:
            return None
        base = _figure(base_figures, key)
        return 100.0 * (1.0 - _figure(f, key) / base) if base >= smallest_a else None

    rows = []
    for case, coupling in zip(cases, couplings):
        if case.number not in figures:
            continue
        f = figures[case.number]
        rows.append(SplitRow(case.values[0], coupling, _figure(f, "battery_peak_a"),
                             _figure(f, "battery_rms_a"), cut("battery_peak_a", f),
                             cut("battery_rms_a", f), int(_figure(f, "fault_steps"))))
    if out_dir is not None:
        from .recorder import write_json

        error = None if failed is None else (
            f"case {failed.index} ({cases[failed.index].values[0]}) failed: {failed}")
        with no_interrupts():
            ordered = [{"case": i, "strategy": cases[i].values[0], "coupling": couplings[i],
                        **figures[i], "peak_cut_pct": cut("battery_peak_a", figures[i]),
                        "rms_cut_pct": cut("battery_rms_a", figures[i])} for i in sorted(figures)]
            summary = summary_of(
                scenario, scenarios, "failed" if failed else status, error, duration_s, seed,
                base, len(cases), jobs, time.perf_counter() - wall, ordered)
            summary["metrics"].update(CUT_METRICS)  # the rows' two figures beyond a sweep's
            write_json(out_dir / "summary.json", summary)
    if failed is not None:
        raise failed
    return SplitReport(rows, status, tuple(
        by_case([(i, mismatch_notes(sc.tree)) for i, sc in enumerate(scenarios)])))


def _read_by(mode: str, overrides: tuple[str, ...], modes: Sequence[str]) -> tuple[str, ...]:
    """The ``overrides`` a ``mode`` case rides: a strategy's own parameter's (``firmware.
    lowpass_tau_s``: ``scenario.SPLIT_MODES_OF``) only where the strategy reads it, the others
    everywhere; one that none of ``modes`` reads stays in every case, whose check refuses it
    as unread."""
    def rides(item: str) -> bool:
        name = item.partition("=")[0].strip()
        readers = SPLIT_MODES_OF.get(name[len("firmware."):]) if name.startswith(
            "firmware.") else None
        return readers is None or mode in readers or not set(readers) & set(modes)

    return tuple(item for item in overrides if rides(item))


def current_resolution_a(fw: FirmwareConfig) -> float:
    """One ADS1015 count of the battery-side ACS712, in amperes (3 mV / 66 mV/A = 0.045 A on
    the stock front end): a no-bank current below it is no base to cut a percentage from."""
    return (fw.ads1015_full_scale_mv / fw.ads1015_full_scale_counts /
            fw.bus_current_sensitivity_mv_per_a)


def _figure(figures: Figures, key: str) -> float:
    """A figure every split-report case has (a scooter ride's battery current and fault
    steps: a sweep leaves a figure blank only on a study plant, or where it is not finite)."""
    value = figures[key]
    if value is None:
        raise RuntimeError(f"split-report: the ride's {key} is not a finite number")
    return value


def format_table(rows: list[SplitRow], notes: Sequence[str] = ()) -> str:
    """The rows, then a ``note:`` line per mismatch note (``SplitReport.notes``)."""
    lines = [f"{'strategy':<12} {'coupling':<8} {'peak A':>8} {'RMS A':>8} "
             f"{'peak cut':>9} {'RMS cut':>8} {'faults':>6}"]
    def pct(x: Optional[float], width: int) -> str:
        if x is None:  # no no-bank figure to cut against (not finished, or below a count)
            return f"{'-':>{width + 1}}"
        return f"{x if abs(x) >= 0.05 else 0.0:{width}.1f}%"  # no "-0.0 %" for a cut of nothing

    for r in rows:
        lines.append(f"{r.case:<12} {r.coupling:<8} {r.peak_a:8.2f} {r.rms_a:8.2f} "
                     f"{pct(r.peak_cut_pct, 8)} {pct(r.rms_cut_pct, 7)} {r.faults:6d}")
    lines += [f"note: {note}" for note in notes]
    return "\n".join(lines)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.split_report",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="ride length, s")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    args = parser.parse_args(argv)
    report = split_report(args.duration, args.scenario)
    print(format_table(report.rows, report.notes))
    return exit_status(report.status)


if __name__ == "__main__":
    raise SystemExit(main())
