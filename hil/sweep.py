"""``regen-hil sweep``: one scenario ridden in SIL for every combination of parameter values.

``--vary NAME=V1,V2,...`` (repeatable) names a parameter and its values; the sweep rides the
cartesian product of them, each case a closed loop in one process with no bus (the ``sil``
loop, frames still encoded and decoded with the DBC), spread over worker processes (a
``concurrent.futures`` process pool: the cases share nothing, so a pool on one machine is all it
takes). A study preset's scenario (``ev-speed-pi``, ``awd-regen``, ...) rides its study plant
instead, as ``sil`` does (``harness.ride_study``, no file per case). Each case gives one row of
figures (:data:`METRICS`). Rows go to ``sweep.csv`` as the cases
finish, so a sweep stopped by Ctrl-C keeps every finished case; ``summary.json`` and
``sweep.png`` follow at the end. Every case is deterministic (fixed seed), so the rows do not
depend on the number of workers.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import multiprocessing
import os
import time
from traceback import format_exc
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Callable, Generator, Optional, Sequence

from . import codec as C
from . import loops
from .errors import UserError
from .interrupts import no_interrupts, quiet_worker, spawning_workers
from .recorder import write_png
from .harness import make_nodes, plan_sil, ride_study
from .mismatch import by_case, mismatch_notes
from .params import dbc_codec
from .scenario import DATA, Scenario, is_builtin, load_scenario, pinned_ref, scenario_ref
from .vary import Case, Vary, _parsed, describe, make_cases, parse_vary  # noqa: F401 (sweep.*)

#: The figures of one case: (key, unit, meaning).
METRICS = (
    ("distance_m", "m", "distance ridden"),
    ("energy_battery_out_wh", "Wh", "energy out of the battery"),
    ("energy_recovered_wh", "Wh", "energy recovered, counted as the row's "
                                  "energy_recovered_basis says (as its ride's summary counts it)"),
    ("recovered_pct", "%", "recovered over battery out"),
    ("battery_peak_a", "A", "largest |battery current| (sampled every control period; every "
                            "plant step on a study plant)"),
    ("battery_rms_a", "A", "RMS battery current"),
    ("max_battery_voltage_v", "V", "highest battery voltage (scooter layouts)"),
    ("speed_mean_abs_err_mps", "m/s", "mean |speed - profile| (profile rides)"),
    ("final_soc_pct", "%", "battery SOC at the end"),
    ("fault_steps", "", "control periods with a fault bit set (scooter layouts: the CAN "
                         "firmware's)"),
    ("energy_balance_error_pct", "%", "the plant's energy balance error"),
)
KEYS = tuple(m[0] for m in METRICS)
#: Energy out of the battery below which ``recovered_pct`` is blank: 3.6 uJ, where what is
#: left is the integration's rounding (a braking-only ride's 1e-18 Wh gave 1e47 %).
NEGLIGIBLE_WH = 1e-9

#: A case's figures (:data:`KEYS`, each a number or None) and ``energy_recovered_basis``, how
#: its ride counted ``energy_recovered_wh`` (the text its ``sil`` summary gives).
Figures = dict[str, Any]


def _check_ride(sc: Scenario, codec: Callable[[], C.Codec]) -> None:
    """What ``sil`` checks before it rides ``sc`` (``harness.plan_sil``), and the nodes a
    scooter layout's case builds (with ``codec()``)."""
    if not plan_sil(sc, None).study:
        make_nodes(sc, codec(), None, 100.0)


def check_cases(scenario: str, cases: Sequence[Case], varies: Sequence[Vary],
                duration_s: Optional[float], seed: Optional[int],
                vehicle: Optional[str] = None,
                progress: Optional[Callable[[int, int], None]] = None) -> list[Scenario]:
    """Load every case's scenario and build its nodes before anything runs: a bad name, value
    or combination is a one-line error (naming the --vary it came from) with no output.
    Returns the loaded scenarios, one per case: the cases ride these (the workers do not read
    the scenario file again, so every row is of the file as it was checked).
    ``progress(done, total)`` after each case checked (about 5 ms a case)."""
    n_base = len(cases[0].overrides) - len(varies) if cases else 0
    base = cases[0].overrides[:n_base] if cases and varies else ()
    # One codec for every case's checks and nodes: all take the project's DBC, which no case
    # names otherwise (each case built three, 6 ms each).
    codec = dbc_codec()

    def shared(text: str) -> bool:
        """True when the scenario with the base --set alone fails so too: an error of no one
        case (checked only once a case failed: a varied value may be what makes the base
        ride, as brake_slip_control=false makes a profile ride on hev-brake)."""
        try:
            _check_ride(load_scenario(scenario, base, duration_s, seed, vehicle, codec), codec)
        except UserError as exc:
            return str(exc) == text
        return False

    loaded = []
    for case in cases:
        try:
            sc = load_scenario(scenario, case.overrides, duration_s, seed, vehicle, codec)
            _check_ride(sc, codec)
            loaded.append(sc)
        except UserError as exc:
            text = str(exc)
            for assignment in case.overrides[n_base:]:
                if text.startswith(f"--set {assignment}:"):
                    raise UserError("--vary " + text[len("--set "):]) from None
            if text.startswith("--set ") or shared(text):
                raise
            raise UserError(f"{text} (sweep case {describe(varies, case)})") from None
        except (ValueError, OverflowError, ArithmeticError) as exc:
            raise UserError(f"sweep case {describe(varies, case)}: {exc}") from None
        if progress is not None:
            progress(len(loaded), len(cases))
    return loaded


def _finite(value: Any) -> Optional[float]:
    """A figure for the row: None where it does not apply or is not a finite number."""
    if value is None or not math.isfinite(value):
        return None
    return value


def ride(scenario: str, overrides: tuple[str, ...], duration_s: Optional[float],
         seed: Optional[int]) -> Figures:
    """One case from its scenario name or file and ``--set`` overrides (:func:`ride_scenario`)."""
    return ride_scenario(load_scenario(scenario, overrides, duration_s, seed))


def ride_scenario(sc: Scenario) -> Figures:
    """One case: the closed loop in this process, its figures (:data:`METRICS`; None where a
    figure does not apply: no profile to track, nothing drawn from the battery, no CAN
    firmware on a study plant)."""
    if plan_sil(sc, None).study:  # sil's ride of it, without its files
        rep = ride_study(sc, None, 1.0)
        return _figures(rep, rep["battery_peak_a"], rep["battery_rms_a"], None)
    from .report import RECOVERED_BASIS  # what a scooter ride's summary says it counts

    plant, firmware, _ = make_nodes(sc, C.Codec(), None, 100.0)
    peak = sq = 0.0
    n = 0

    def sample(p: Any) -> None:
        nonlocal peak, sq, n
        i = p.scooter.battery_current_a
        peak = max(peak, abs(i))
        sq += i * i
        n += 1

    loops.run_sil(plant, firmware, on_step=sample)
    return _figures({**plant.report(), "energy_recovered_basis": RECOVERED_BASIS}, peak,
                    math.sqrt(sq / max(1, n)),
                    firmware.report()["fault_steps"])


def _figures(rep: dict[str, Any], peak_a: float, rms_a: float,
             fault_steps: Optional[int]) -> Figures:
    """A case's row from its ride's summary (``rep``, whose ``energy_recovered_basis`` it
    keeps), the battery current's peak and RMS, and its CAN firmware's fault steps (None: a
    study plant's, which has none)."""
    out = rep["energy_battery_out_wh"]
    figures = {
        "distance_m": rep["distance_m"],
        "energy_battery_out_wh": out,
        "energy_recovered_wh": rep["energy_recovered_wh"],
        "recovered_pct": (100.0 * rep["energy_recovered_wh"] / out
                          if out > NEGLIGIBLE_WH else None),
        "battery_peak_a": peak_a,
        "battery_rms_a": rms_a,
        "max_battery_voltage_v": rep.get("max_battery_voltage_v"),
        "speed_mean_abs_err_mps": rep.get("speed_mean_abs_err_mps"),
        "final_soc_pct": rep["final_soc_pct"],
        "fault_steps": fault_steps,
        "energy_balance_error_pct": rep["energy_balance_error_pct"],
    }
    return {**{k: _finite(v) for k, v in figures.items()},
            "energy_recovered_basis": rep.get("energy_recovered_basis")}


class CaseFailed(RuntimeError):
    """A case raised while riding (not bad input: that is caught before any case runs).
    ``traceback`` is the text of a programming error's traceback (None for a UserError, which
    says all in its line, and for a worker that died)."""

    def __init__(self, index: int, error: str, traceback: Optional[str] = None) -> None:
        # All in args: a worker's exception reaches the parent pickled, rebuilt from its args
        # (with the error alone it could not be rebuilt, and the pool called it a dead worker).
        super().__init__(index, error, traceback)
        self.index = index
        self.error = error
        self.traceback = traceback

    def __str__(self) -> str:
        return self.error

    def keep_traceback(self, out_dir: Optional[Path]) -> None:
        """Write the traceback (if any) to ``case-<index>-traceback.txt`` in ``out_dir`` and name
        that file in the error: the one line stays one line, and the bug report has its
        traceback. Without ``out_dir`` the caller prints ``traceback`` itself."""
        if self.traceback is None or out_dir is None:
            return
        path = out_dir / f"case-{self.index}-traceback.txt"
        path.write_text(self.traceback)
        self.error = f"{self.error} (traceback in {path})"


def _ride_case(job: tuple[int, Scenario]) -> tuple[int, Figures]:
    index, sc = job
    try:
        return index, ride_scenario(sc)
    except UserError as exc:  # reported by the parent as one line naming the case
        raise CaseFailed(index, f"{type(exc).__name__}: {exc}") from None
    except Exception as exc:  # a bug: the same line, and its traceback kept
        raise CaseFailed(index, f"{type(exc).__name__}: {exc}",
                         format_exc()) from None


def run_cases(cases: Sequence[Case], scenarios: Sequence[Scenario], jobs: int = 1
              ) -> Generator[tuple[int, Figures], None, None]:
    """(case index, figures) as the cases finish, each case riding its loaded scenario (from
    :func:`check_cases`), over ``jobs`` worker processes (in this process for 1). Raises
    CaseFailed for a case that failed (a worker that died included). Closing the iterator
    early, or an exception, stops the workers at once."""
    work = [(case.number, sc) for case, sc in zip(cases, scenarios, strict=True)]
    if jobs <= 1 or len(work) <= 1:
        for job in work:
            yield _ride_case(job)
        return
    ctx = multiprocessing.get_context("spawn")
    # The workers are spawned (at submit) with Ctrl-C and SIGHUP blocked, and the resource
    # tracker started with SIGHUP blocked for good (``interrupts.spawning_workers``).
    pool: Optional[ProcessPoolExecutor] = None
    try:
        with spawning_workers():
            pool = ProcessPoolExecutor(min(jobs, len(work)), mp_context=ctx,
                                       initializer=quiet_worker, initargs=(os.getpid(),))
            futures = {pool.submit(_ride_case, job): job[0] for job in work}
        for future in as_completed(futures):
            try:
                yield future.result()
            except BrokenProcessPool:
                raise CaseFailed(futures[future], "a worker process died") from None
    finally:
        # Stop now, not after the running cases: the pool's own shutdown would wait for them.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            if proc.is_alive():
                proc.terminate()
        for proc in processes:
            proc.join(timeout=5.0)


def ride_cases(cases: Sequence[Case], scenarios: Sequence[Scenario], jobs: int,
               on_row: Callable[[int, Figures], None]) -> tuple[str, Optional[CaseFailed]]:
    """Ride the cases (:func:`run_cases`), calling ``on_row(index, figures)`` as each one
    finishes; returns the status, "completed", "interrupted" (Ctrl-C, or SIGTERM or SIGHUP
    taken as it: the rows finished so far are kept) or "failed", with the case that failed.
    The workers are stopped before it returns, whatever the status."""
    results = run_cases(cases, scenarios, jobs)
    try:
        for index, figures in results:
            on_row(index, figures)
        return "completed", None
    except KeyboardInterrupt:
        return "interrupted", None
    except CaseFailed as exc:
        return "failed", exc
    finally:
        with no_interrupts():
            results.close()  # stops the workers


#: A sweep of this many cases or more shows its check's progress (at about 5 ms a case, the
#: check of 10,000 takes a minute; of a few cases, a blink not worth a bar).
CHECK_PROGRESS_FROM = 100


#: The most cases a sweep rides unless ``--max-cases`` allows more: three --vary lists of 20, 30
#: and 40 values made 24,000 cases, two minutes of checking, then days of rides at a start.
MAX_CASES = 2000


def refuse_too_many(varies: Sequence[Vary], max_cases: int = MAX_CASES) -> None:
    """UserError where the cases of ``varies`` (the product of their value counts) are more
    than ``max_cases``: the count, what makes it, and how to allow it."""
    count = math.prod(len(v.values) for v in varies)
    if count > max_cases:
        made = " x ".join(f"{len(v.values)} {v.name}" for v in varies)
        raise UserError(f"--vary: {count} cases ({made}) are more than --max-cases {max_cases}"
                        f": give --max-cases {count} to ride them all, or fewer values")


def _about(seconds: float) -> str:
    """A length of wall time, roughly: ``0.2 s``, ``40 s``, ``12 min``, ``3 h 20 min``,
    ``2.5 days``."""
    if seconds < 9.95:
        return f"{seconds:.1f} s"
    if seconds < 90:
        return f"{round(seconds)} s"
    if seconds < 5400:
        return f"{round(seconds / 60)} min"
    if seconds < 48 * 3600:
        hours, minutes = divmod(round(seconds / 60), 60)
        return f"{hours} h {minutes} min" if minutes else f"{hours} h"
    return f"{seconds / 86400:.1f} days"


def estimate_note(done: int, todo: int, jobs: int, elapsed_s: float) -> str:
    """What the other cases will take, from the first ``done`` (one per worker), which took
    ``elapsed_s`` of wall time: the sweep is some ``todo / jobs`` such waves."""
    rest = todo - done
    return (f"the first {f'{done} cases' if done > 1 else 'case'} took {_about(elapsed_s)}: the "
            f"other {rest} should take about {_about(elapsed_s * rest / max(1, done))} more "
            f"on {jobs} worker{'s' if jobs > 1 else ''}")


def default_jobs(n_cases: int) -> int:
    return max(1, min(n_cases, os.cpu_count() or 1))


def sweep(scenario: str, varies: Sequence[Vary], out_dir: Path, base: tuple[str, ...] = (),
          duration_s: Optional[float] = None, seed: Optional[int] = None,
          jobs: Optional[int] = None,
          progress: Optional[Callable[[int, int], None]] = None,
          note: Optional[Callable[[str], None]] = None,
          vehicle: Optional[str] = None,
          check_progress: Optional[Callable[[int, int], None]] = None,
          resume: Optional[dict[str, Any]] = None, plot: bool = True) -> dict[str, Any]:
    """Ride every case into ``out_dir`` (summary.json with status "running" and the sweep's
    ``definition`` once the cases are checked, then sweep.csv as they finish, then summary.json
    again and sweep.png, unless ``plot`` is False: ``--no-plot``); returns the summary. Ctrl-C
    keeps the finished rows (status "interrupted"); a case that fails ends the sweep with status
    "failed" and the error in the summary. ``note(text)`` hears, once the cases are checked and before any rides, how their
    profile was fitted to the vehicle (``sweep_notes``), and, once the first case per worker
    has ridden, what the others should take (:func:`estimate_note`; a sweep of more than two
    cases per worker). ``vehicle`` (``--vehicle``) rides in
    place of the scenario's own. ``check_progress(done, total)`` hears the check of a sweep of
    ``CHECK_PROGRESS_FROM`` cases or more, case by case; ``progress(done, total)`` the rides,
    from ``(0, total)`` as they start. The summary's ``wall_s`` counts both, ``check_s`` the
    check alone.

    ``resume``: the summary.json of the sweep in ``out_dir`` (:func:`read_sweep`; the other
    arguments are its ``definition``'s, :func:`resume_args`), which this call finishes: the rows
    in its sweep.csv are kept (checked to be this sweep's first, a last line cut short by a kill
    dropped) and only the other cases ride; the summary's ``resumed`` counts the rows kept."""
    from .recorder import write_json

    wall = time.perf_counter()
    if resume is not None:
        _check_digest(resume, out_dir / "summary.json")
    try:  # before the check reads it: a file changed during the check is not taken as it
        digest = _digest(scenario_path(scenario))
    except OSError:  # (no such file: the check says so)
        digest = None
    cases = make_cases(varies, base)
    scenarios = check_cases(scenario, cases, varies, duration_s, seed, vehicle,
                            check_progress if len(cases) >= CHECK_PROGRESS_FROM else None)
    given = definition(scenarios[0], varies, base, duration_s, seed, vehicle,
                       digest or _digest(scenario_path(scenario)))
    names = [v.name for v in varies]

    def row_of(index: int, figures: Figures) -> dict[str, Any]:
        return {"case": index, **dict(zip(names, _parsed(varies, cases[index]))), **figures,
                "profile_fit": scenarios[index].profile_fit or None}

    carried: dict[int, Figures] = {}
    cut: Optional[int] = None  # where sweep.csv's whole rows end, where a kill cut one short
    header = False  # sweep.csv has its header
    if resume is not None:
        carried, cut, header = read_rows(out_dir / "sweep.csv", varies, cases, scenarios)
    check_s = time.perf_counter() - wall
    notes = sweep_notes(varies, cases, scenarios)
    todo = [case for case in cases if case.number not in carried]
    if resume is not None:
        how = {"running": "killed"}.get(resume["status"], resume["status"])
        notes.append(f"resuming the {how} sweep in {out_dir}: {len(carried)} of {len(cases)} "
                     f"cases finished before, riding the other {len(todo)}")
        if cut is not None:
            notes.append(f"{out_dir / 'sweep.csv'}: dropped its last line, which has no end of "
                         f"line (cut short: line {_lines_in(out_dir / 'sweep.csv', cut) + 1})")
    if note is not None:
        for text in notes:
            note(text)
    jobs = min(jobs or default_jobs(len(todo)), len(todo))
    rows: dict[int, dict[str, Any]] = {i: row_of(i, f) for i, f in carried.items()}

    def summary(status: str, error: Optional[str], ordered: list[dict[str, Any]]
                ) -> dict[str, Any]:
        return summary_of(scenario, scenarios, status, error, duration_s, seed, base,
                          len(cases), jobs, time.perf_counter() - wall, ordered,
                          # the fit every case shares; where they differ, each row's own
                          profile_fit=_common_fit(scenarios),
                          vary={v.name: list(v.parsed or v.values) for v in varies},
                          check_s=round(check_s, 3),
                          notes=notes,  # what it printed, as sil's summary keeps its own
                          resumed=len(carried), definition=given)

    out_dir.mkdir(parents=True, exist_ok=True)
    # The definition is in the folder before any row: a sweep killed outright resumes too.
    write_json(out_dir / "summary.json", summary("running", None, []))
    if cut is not None:
        with open(out_dir / "sweep.csv", "r+b") as f:
            f.truncate(cut)
    for case in todo:  # a failed case's traceback, from the ride it rides again
        (out_dir / f"case-{case.number}-traceback.txt").unlink(missing_ok=True)
    if not plot:  # the stopped sweep's plot, of fewer rows than this one ends with
        (out_dir / "sweep.png").unlink(missing_ok=True)
    if progress is not None:
        progress(len(rows), len(cases))
    riding_from = time.perf_counter()
    with RowFile(out_dir / "sweep.csv", names, append=header) as table:

        def on_row(index: int, figures: Figures) -> None:
            table.write(index, cases[index].values, figures)
            rows[index] = row_of(index, figures)
            ridden = len(rows) - len(carried)
            if note is not None and ridden == jobs and len(todo) > 2 * jobs:
                note(estimate_note(ridden, len(todo), jobs, time.perf_counter() - riding_from))
            if progress is not None:
                progress(len(rows), len(cases))

        status, failed = ride_cases(todo, [scenarios[c.number] for c in todo], jobs, on_row)
    if failed is not None:
        failed.keep_traceback(out_dir)
    error = (None if failed is None else
             f"case {failed.index} ({describe(varies, cases[failed.index])}) failed: {failed}")
    with no_interrupts():
        ordered = [rows[i] for i in sorted(rows)]
        done = summary(status, error, ordered)
        write_json(out_dir / "summary.json", done)
        if ordered and plot:  # a plot a stop signal cut short is said so, as a ride's
            from .report import plot_after

            plot_after(done, out_dir / "summary.json", out_dir / "sweep.png",
                       lambda: write_plot(varies, ordered, out_dir / "sweep.png",
                                          f"sweep of {done['scenario']}"),
                       lambda s: [*notes, f"sweep.png not written: {s['plot_error']}"])
    return done


def definition(sc: Scenario, varies: Sequence[Vary], base: Sequence[str],
               duration_s: Optional[float], seed: Optional[int], vehicle: Optional[str],
               digest: str) -> dict[str, Any]:
    """What ``--resume`` rides again, as given (``None``: not given), kept in summary.json:
    the scenario (what loads it from anywhere) and ``digest``, the sha256 of its file's text,
    each --vary as NAME=V1,V2,..., --set, --duration, --seed, --vehicle (a path made
    absolute)."""
    return {"scenario": scenario_ref(sc), "scenario_sha256": digest,
            "vary": [f"{v.name}={','.join(v.values)}" for v in varies], "set": list(base),
            "duration_s": duration_s, "seed": seed,
            "vehicle": None if vehicle is None else pinned_ref("vehicles", vehicle)}


def scenario_path(ref: str) -> Path:
    """The file a scenario ``ref`` (``--scenario``) is read from: a built-in's in the
    installed package, else the path itself (as ``load_scenario`` reads it)."""
    if is_builtin("scenarios", ref):
        return Path(str(DATA / "scenarios" / f"{ref}.toml"))
    return Path(ref)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _texts(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(x, str) for x in value)


def _optional(kind: Any) -> Callable[[Any], bool]:
    """None, or a ``kind`` (a type or a tuple of them) that is no bool."""
    return lambda value: value is None or isinstance(value, kind) and not isinstance(value, bool)


#: A definition's fields, each with what tells a value a sweep wrote there.
_DEFINITION: dict[str, Callable[[Any], bool]] = {
    "scenario": lambda v: isinstance(v, str), "scenario_sha256": lambda v: isinstance(v, str),
    "vary": _texts, "set": _texts, "duration_s": _optional((int, float)), "seed": _optional(int),
    "vehicle": _optional(str)}


def read_sweep(folder: Path) -> dict[str, Any]:
    """The summary.json of the sweep in ``folder``, for ``--resume``; UserError naming the file
    where ``folder`` holds no sweep's summary with its ``definition``, or a bad one."""
    path = folder / "summary.json"
    if not folder.is_dir():
        raise UserError(f"--resume {folder}: no such folder" if not folder.exists() else
                        f"--resume {folder}: is a file, not a sweep's folder")
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"--resume {folder}: not a sweep's folder (no summary.json)") from None
    except json.JSONDecodeError as exc:
        raise UserError(f"not valid JSON: {exc.msg}", f"{path}:{exc.lineno}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read: {exc}", str(path)) from None
    given = summary.get("definition") if isinstance(summary, dict) else None
    if not isinstance(given, dict) or "cases" not in summary:
        raise UserError("not the summary of a sweep that can be resumed (no definition field: "
                        "a ride's, split-report's, or a sweep's from before --resume)", str(path))
    for key, fits in _DEFINITION.items():
        value = given.get(key)
        if not fits(value):
            raise UserError(f"field definition.{key}: {value!r} is not what a sweep wrote",
                            str(path))
    return summary


def resume_args(summary: dict[str, Any]) -> tuple[str, list[Vary], tuple[str, ...],
                                                   Optional[float], Optional[int],
                                                   Optional[str]]:
    """:func:`sweep`'s arguments from a summary's ``definition`` (:func:`read_sweep`): the
    scenario, the varies, the base --set, duration, seed, vehicle."""
    d = summary["definition"]
    base = tuple(d["set"])
    return (d["scenario"], parse_vary(d["vary"], base), base, d["duration_s"], d["seed"],
            d["vehicle"])


def _check_digest(summary: dict[str, Any], path: Path) -> None:
    """UserError where the scenario file the sweep rode has changed (or gone) since."""
    d = summary["definition"]
    file = scenario_path(d["scenario"])
    try:
        now = _digest(file)
    except OSError as exc:
        raise UserError(f"the sweep's scenario file {file} cannot be read: "
                        f"{exc.strerror or exc}", str(path)) from None
    if now != d["scenario_sha256"]:
        raise UserError(f"the sweep's scenario file {file} has changed since the sweep started "
                        "(its sha256 differs): its rows would not be one scenario's; start a "
                        "new sweep in another --out", str(path))


def read_rows(path: Path, varies: Sequence[Vary], cases: Sequence[Case],
              scenarios: Sequence[Scenario]) -> tuple[dict[int, Figures], Optional[int], bool]:
    """The rows of a sweep's ``path`` (sweep.csv) to keep, checked to be of ``cases`` (the
    header, each case number, its varied values as given, every figure a number): (their
    figures by case, the size to truncate the file to where a kill cut its last line short
    (else None), whether it has its header). UserError naming the line and field of the
    first row that is not the sweep's; nothing is written."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:  # killed before its header
        return {}, None, False
    end = data.rfind(b"\n") + 1  # every whole row ends in a newline
    cut = end if end < len(data) else None
    reader = csv.reader(io.TextIOWrapper(io.BytesIO(data[:end]), newline=""))
    want = ["case", *(v.name for v in varies), *KEYS]
    n = len(varies)
    figures: dict[int, Figures] = {}
    first: dict[int, int] = {}
    try:
        head = next(reader, None)
        if head is None:
            return {}, cut, False
        if head != want:
            raise UserError(f"not this sweep's header: expected {','.join(want)}", f"{path}:1")
        for row in reader:
            where = f"{path}:{reader.line_num}"
            if len(row) != len(want):
                raise UserError(f"{len(row)} fields, expected {len(want)}", where)
            if not row[0].isdigit() or int(row[0]) >= len(cases):
                raise UserError(f"field case: {row[0]!r} is not one of this sweep's cases "
                                f"(0 to {len(cases) - 1})", where, "case")
            index = int(row[0])
            if index in first:
                raise UserError(f"field case: case {index} again (first on line "
                                f"{first[index]})", where, "case")
            for v, got, meant in zip(varies, row[1:1 + n], cases[index].values):
                if got != meant:
                    raise UserError(f"field {v.name}: {got!r} is not case {index}'s value "
                                    f"({meant})", where, v.name)
            first[index] = reader.line_num
            figures[index] = {**{k: _cell(x, k, where) for k, x in zip(KEYS, row[1 + n:])},
                              "energy_recovered_basis": recovered_basis(scenarios[index])}
    except (csv.Error, UnicodeDecodeError) as exc:
        raise UserError(f"not a sweep's CSV: {exc}", f"{path}:{reader.line_num}") from None
    return figures, cut, True


def _cell(text: str, key: str, where: str) -> Any:
    """A figure as :class:`RowFile` wrote it: blank None, else its repr (an int, a float)."""
    if text == "":
        return None
    try:
        value = int(text) if text.lstrip("-").isdigit() else float(text)
    except ValueError:
        value = None
    if value is None or not math.isfinite(value):
        raise UserError(f"field {key}: {text!r} is not a number", where, key)
    return value


def _lines_in(path: Path, size: int) -> int:
    with open(path, "rb") as f:
        return f.read(size).count(b"\n")


def recovered_basis(sc: Scenario) -> str:
    """How a case of ``sc`` counts ``energy_recovered_wh`` (:func:`ride_scenario`'s
    ``energy_recovered_basis``), without riding it."""
    if plan_sil(sc, None).study:
        from .studies.phase_ride import RECOVERED_BASIS as STUDY_BASIS

        return STUDY_BASIS
    from .report import RECOVERED_BASIS

    return RECOVERED_BASIS


class RowFile:
    """A CSV of a row per case as each finishes, flushed at once (a stopped run keeps its
    finished cases): ``case``, the case's ``names`` (its varied values, or split-report's
    strategy and coupling), then every figure (:data:`KEYS`; blank where it is None)."""

    def __init__(self, path: Path, names: Sequence[str], append: bool = False) -> None:
        """``append``: the rows go after those ``path`` already has (a resumed sweep's)."""
        self._file = open(path, "a" if append else "w", newline="")
        self._writer = csv.writer(self._file)
        if not append:
            self._writer.writerow(["case", *names, *KEYS])
            self._file.flush()

    def write(self, index: int, values: Sequence[Any], figures: Figures) -> None:
        self._writer.writerow([index, *values, *("" if figures[k] is None else repr(figures[k])
                                                 for k in KEYS)])
        self._file.flush()

    def __enter__(self) -> "RowFile":
        return self

    def __exit__(self, *exc: Any) -> None:
        self._file.close()


def summary_of(scenario: str, scenarios: Sequence[Scenario], status: str, error: Optional[str],
               duration_s: Optional[float], seed: Optional[int], base: Sequence[str],
               cases: int, jobs: int, wall_s: float, rows: list[dict[str, Any]],
               **extra: Any) -> dict[str, Any]:
    """summary.json of a run of cases (a sweep's, split-report's): what they rode (the
    scenario by name and ``scenario_ref``, as a run's summary names it; the length ridden and
    asked, :func:`ride_lengths`; the scenario's own duration and seed where none was given), how far they got, every figure's
    unit and meaning, how the rows count ``energy_recovered_wh`` (``energy_recovered_basis``,
    as a ride's summary says it: their rides' where all share it, else None and each row's
    own), the cases' mismatch notes (``mismatch_notes``: where a case's firmware does not fit
    its plant, one line per distinct note naming its cases, :func:`mismatch.by_case`; each
    row has its case's own), the rows in case order; ``extra`` keys before the counts."""
    bases = {r.get("energy_recovered_basis") for r in rows}
    fits = [mismatch_notes(sc.tree) for sc in scenarios]  # scenarios[i] is case i's
    return {"scenario": scenarios[0].name if scenarios else scenario,
            "scenario_ref": scenario_ref(scenarios[0]) if scenarios else scenario,
            "status": status, "error": error,
            "vehicle": scenarios[0].vehicle if scenarios else None,
            "vehicle_ref": scenarios[0].vehicle_ref if scenarios else None,
            # what the cases rode, as sil's summary says it (None: a varied period or plant
            # step rode them for different lengths), and what was asked
            **ride_lengths(scenarios, duration_s),
            "seed": scenarios[0].seed if scenarios else seed,
            "set": list(base),
            "scenario_set": list(scenarios[0].scenario_set) if scenarios else [], **extra,
            "mismatch_notes": by_case(list(enumerate(fits))),
            "cases": cases, "finished": len(rows), "jobs": jobs,
            "wall_s": round(wall_s, 3),
            "metrics": {k: {"unit": u, "meaning": m} for k, u, m in METRICS},
            "energy_recovered_basis": bases.pop() if len(bases) == 1 else None,
            "rows": [{**r, "mismatch_notes": fits[r["case"]]} for r in rows]}


def ridden_s(sc: Scenario) -> float:
    """The length a ride of ``sc`` takes, as its sil summary's ``duration_s`` says it: whole
    control periods on a scooter layout (``nodes.ride_steps``), whole plant steps on a study
    plant (``studies.phase_ride``, which steps its laws once per plant step)."""
    from .nodes import ride_steps
    from .report import TIME_DIGITS

    if sc.tree.plant.layout == "scooter":
        period_s = sc.tree.firmware.control_period_s
        return round(ride_steps(sc.duration_s, period_s) * period_s, TIME_DIGITS)
    step_s = sc.tree.plant.step_s
    return round(int(round(sc.duration_s / step_s)) * step_s, TIME_DIGITS)


def ride_lengths(scenarios: Sequence[Scenario], duration_s: Optional[float]
                 ) -> dict[str, Optional[float]]:
    """``duration_s``, the length every case rode (None where they differ), and
    ``duration_requested_s``, the length asked (``--duration``, else the scenario's), as a sil
    summary has them."""
    if not scenarios:
        return {"duration_s": duration_s, "duration_requested_s": duration_s}
    from .report import TIME_DIGITS

    lengths = {ridden_s(sc) for sc in scenarios}
    return {"duration_s": lengths.pop() if len(lengths) == 1 else None,
            "duration_requested_s": round(scenarios[0].duration_s, TIME_DIGITS)}


def _common_fit(scenarios: Sequence[Scenario]) -> Optional[str]:
    fits = {sc.profile_fit for sc in scenarios}
    return (fits.pop() or None) if len(fits) == 1 else None


def case_notes(sc: Scenario) -> list[str]:
    """What a ride of ``sc`` notes before it rides, as run and sil note it: how its profile
    was fitted to the vehicle, and a length that is no whole number of control periods (a
    scooter ride's; the study plants step their laws once per plant step)."""
    from .report import duration_note

    notes = [sc.profile_fit] if sc.profile_fit else []
    if sc.tree.plant.layout == "scooter":
        note = duration_note(sc.duration_s, sc.tree.firmware.control_period_s)
        if note:
            notes.append(note)
    return notes


def sweep_notes(varies: Sequence[Vary], cases: Sequence[Case],
              scenarios: Sequence[Scenario]) -> list[str]:
    """The cases' notes (``case_notes``: the profile's fit, which a varied parameter may move,
    and a length no whole number of periods, which a varied period may make): a note alone
    where every case has it, else one line per note naming its cases."""
    by_note: dict[str, list[str]] = {}
    for case, sc in zip(cases, scenarios):
        for note in case_notes(sc):
            by_note.setdefault(note, []).append(f"{case.number} ({describe(varies, case)})")
    return [note if len(names) == len(cases) else
            f"case{'s' if len(names) > 1 else ''} {', '.join(names)}: {note}"
            for note, names in by_note.items()]


PLOTTED = ("energy_recovered_wh", "recovered_pct", "battery_peak_a", "battery_rms_a")


def _number(text: str) -> Optional[float]:
    try:
        return float(text)
    except ValueError:
        return None


def _key(value: Any) -> Any:
    """A varied value as a dict key (a tuple parameter's list as a tuple)."""
    return tuple(value) if isinstance(value, list) else value


def _shown(value: Any) -> str:
    """A varied value as the table and the plot's legend show it: 60, not 60.0."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if isinstance(value, (list, tuple)):  # a table's, as --vary takes it
        return f"({', '.join(map(_shown, value))})"
    return str(value).lower() if isinstance(value, bool) else str(value)


#: Figures that differ by less than this share of their size are the same ride's figure up to
#: floating-point rounding: drawn flat, not magnified by the axis into a step.
FLAT_RELATIVE = 1e-6
#: A spread below this fraction of the panel's largest value is said on the panel: the
#: autoscaled axis draws 0.08 % between KERS levels as steeply as 80 %.
SMALL_RELATIVE = 0.01


def _hold_flat(ax: Any, values: list[float]) -> None:
    """A panel whose values agree within ``FLAT_RELATIVE`` gets a +-1 % axis and says so
    (matplotlib's autoscale drew a 2e-9 A spread of battery_peak_a as a full-height drop);
    one within ``SMALL_RELATIVE`` keeps its magnified axis and says how small the spread is."""
    if len(values) < 2:
        return
    top, low = max(values), min(values)
    size = max(abs(top), abs(low))
    if top - low > FLAT_RELATIVE * size:
        if top - low < SMALL_RELATIVE * size:
            ax.text(0.5, 0.9, f"magnified: the cases differ by {100 * (top - low) / size:.2g} %"
                    " at most", transform=ax.transAxes, ha="center", fontsize=8, color="0.4")
        return
    centre = 0.5 * (top + low)
    half = 0.01 * size if size > 0.0 else 1.0
    ax.set_ylim(centre - half, centre + half)
    ax.text(0.5, 0.9, "the same in every case", transform=ax.transAxes, ha="center",
            fontsize=8, color="0.4")


#: Lines per panel up to which sweep.png labels them in a legend: a 2000-case sweep's 100
#: lines took a 12 s legend that squeezed the panels to nothing.
LEGEND_UP_TO = 12
#: Characters per line of sweep.png's title: wrapped there, it fits the 11-inch figure (the
#: note of too many lines, one per panel, ran into the next panel and off the figure's edge).
TITLE_WIDTH = 110


def _line_colours(rest: Sequence[Vary], groups: Sequence[tuple[Any, ...]]
                  ) -> Optional[tuple[list[Any], Any, str, Optional[tuple[list[float],
                                                                          list[str]]]]]:
    """Where the lines outnumber matplotlib's colour cycle (which repeated its 10 colours), a
    colour per line from viridis, and the colorbar that reads it: (colours, mappable, label,
    ticks or None). One other varied parameter, numbers: the colour is its value. Else the
    line's place in case order (the first of the others varying slowest, so its values are
    bands of colour, its ticks); None where the cycle suffices."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    if len(groups) <= len(matplotlib.rcParams["axes.prop_cycle"]):
        return None
    cmap = matplotlib.colormaps["viridis"]
    numbers = [_number(str(g[0])) if not isinstance(g[0], (bool, list, tuple)) else None
               for g in groups]
    if len(rest) == 1 and all(x is not None for x in numbers):
        values = [float(x) for x in numbers if x is not None]
        norm = Normalize(min(values), max(values))
        return [cmap(norm(x)) for x in values], ScalarMappable(norm, cmap), rest[0].name, None
    norm = Normalize(0, len(groups) - 1)
    firsts: dict[Any, list[int]] = {}
    for i, g in enumerate(groups):
        firsts.setdefault(g[0], []).append(i)
    every = max(1, math.ceil(len(firsts) / LEGEND_UP_TO))  # at most 12 ticks, in order
    shown = list(firsts.items())[::every]
    ticks = ([0.5 * (at[0] + at[-1]) for _, at in shown], [_shown(v) for v, _ in shown])
    label = rest[0].name if len(rest) == 1 else (
        f"{rest[0].name} (then {', '.join(v.name for v in rest[1:])} rising within each)")
    return ([cmap(norm(i)) for i in range(len(groups))], ScalarMappable(norm, cmap), label,
            ticks)


def write_plot(varies: Sequence[Vary], rows: Sequence[dict[str, Any]], png: Path,
               title: str = "") -> None:
    """The plotted figures against the first varied parameter, a line per combination of the
    others (categorical values at even spacing, labelled): in a legend up to
    ``LEGEND_UP_TO`` lines, else said in the title; coloured from a colour map with a
    colorbar where they outnumber the colour cycle (:func:`_line_colours`)."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first, rest = varies[0], varies[1:]
    values = list(first.parsed or first.values)  # as the rows hold them
    numbers = [_number(x) for x in first.values]
    # a boolean given as 1,0 is true and false, as the table shows it, not a number axis
    numeric = None not in numbers and not any(isinstance(v, bool) for v in values)
    # x positions: the values themselves if they are numbers, else 0, 1, 2... (labelled)
    xs = ([n for n in numbers if n is not None] if numeric
          else [float(i) for i in range(len(values))])
    pos = dict(zip(map(_key, values), xs))
    labels = dict(zip(map(_key, values), map(_shown, first.parsed or first.values)))
    units = {k: u for k, u, _ in METRICS}
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(_key(row[v.name]) for v in rest), []).append(row)
    legend = bool(rest) and len(groups) <= LEGEND_UP_TO
    coloured = _line_colours(rest, list(groups)) if rest else None
    for ax, key in zip(axes.flat, PLOTTED):
        for i, (group, members) in enumerate(groups.items()):
            members = sorted(members, key=lambda r: pos[_key(r[first.name])])
            label = ", ".join(f"{v.name}={_shown(x)}" for v, x in zip(rest, group)) or None
            members = [r for r in members if r[key] is not None]
            ax.plot([pos[_key(r[first.name])] for r in members], [r[key] for r in members],
                    "o-", label=label, **({"color": coloured[0][i]} if coloured else {}))
        present = [r[key] for r in rows if r[key] is not None]
        if not present:  # nothing drawn: the parameter's axis all the same, and why it is empty
            ax.update_datalim([(x, 0.0) for x in xs], updatey=False)
            ax.autoscale_view(scaley=False)
            ax.text(0.5, 0.5, "no value in any case (blank in sweep.csv)", transform=ax.transAxes,
                    ha="center", fontsize=8, color="0.4")
        _hold_flat(ax, present)
        ax.set_xlabel(first.name)
        ax.set_ylabel(f"{key} ({units[key]})" if units[key] else key)
        if not numeric:
            ax.set_xticks(list(pos.values()), [labels[k] for k in pos])
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(alpha=0.3)
        if legend:
            ax.legend(fontsize=7)
    heading = [title] if title else []
    if rest and not legend:  # one note for the four panels, in the title
        heading.append(f"{len(groups)} lines per panel, one per {', '.join(v.name for v in rest)}"
                       " (too many to label: sweep.csv has them)")
    if coloured and not legend:
        _, mappable, label, ticks = coloured
        bar = fig.colorbar(mappable, ax=axes, shrink=0.9, aspect=40)
        bar.set_label("\n".join(textwrap.wrap(label, 60)), fontsize=8)
        if ticks is not None:
            bar.set_ticks(ticks[0], labels=ticks[1])
        bar.ax.tick_params(labelsize=7)
    if heading:
        fig.suptitle("\n".join(textwrap.fill(h, TITLE_WIDTH) for h in heading), fontsize=10)
    write_png(fig, png, dpi=90)


#: The table's columns (sweep.csv has every figure, :data:`METRICS`): key, heading with unit.
#: Short headings, so that a row with a varied name fits a 120-column terminal.
TABLE = (("distance_m", "dist m"), ("energy_battery_out_wh", "out Wh"),
         ("energy_recovered_wh", "regen Wh"), ("recovered_pct", "regen %"),
         ("battery_peak_a", "peak A"), ("battery_rms_a", "RMS A"),
         ("speed_mean_abs_err_mps", "v err m/s"), ("final_soc_pct", "SOC %"),
         ("fault_steps", "faults"))
TABLE_WIDTH = 9  # "-1.23e-05", a figure's .4g at its widest but for a minus exponent past 99


def format_table(summary: dict[str, Any], out_dir: Path, plot: bool = True) -> str:
    """The rows as a table and what the sweep wrote (``plot`` False: no sweep.png)."""
    names = list(summary["vary"])
    widths = [max([len(n)] + [len(_shown(r[n])) for r in summary["rows"]]) for n in names]
    cols = [(k, max(TABLE_WIDTH, len(h))) for k, h in TABLE]
    head = "  ".join(n.ljust(w) for n, w in zip(names, widths))
    lines = [f"{head}  " + " ".join(f"{h:>{w}}" for (_, h), (_, w) in zip(TABLE, cols))]
    for r in summary["rows"]:
        cells = "  ".join(_shown(r[n]).ljust(w) for n, w in zip(names, widths))
        lines.append(f"{cells}  " + " ".join(
            f"{'-':>{w}}" if r[k] is None else f"{r[k]:>{w}d}" if isinstance(r[k], int)
            else f"{r[k]:>{w}.4g}" for k, w in cols))
    lines += [f"note: {note}" for note in summary.get("mismatch_notes") or ()]
    plotted = summary["rows"] and plot and not summary.get("plot_error")
    if summary.get("plot_error"):
        lines.append(f"note: sweep.png not written: {summary['plot_error']}")
    if summary.get("error"):
        lines.append(f"error: {summary['error']}")
    status = summary["status"]
    lines.append(f"{summary['finished']} of {summary['cases']} cases finished"
                 f"{'' if status == 'completed' else ' (sweep ' + status + ')'} in "
                 f"{summary['wall_s']:.1f} s "
                 + (f"on {summary['jobs']} worker(s)" if summary["jobs"] else
                    "(every case's row kept from before, none ridden)")
                 + f"; wrote {out_dir}/ "
                 "(sweep.csv, summary.json" + (", sweep.png)" if plotted else ")")
                 + ("" if status == "completed" else
                    f"; `regen-hil sweep --resume {out_dir}/` finishes it"))
    return "\n".join(lines)
