"""``regen-hil reproduce [STUDY ...|all] [--out DIR]``: run the published studies' cases in SIL
(the studies named, in the order given, each once; all of them by default) and print, per study,
case, quantity, published, simulated, relative error, tolerance and ok.

Writes reproduce.json and reproduce.csv into the output folder (default
runs/reproduce-<timestamp>/), and one figure per study, <study>.png, beside them: the curves
behind the rows (recorded by the run itself, ``run(..., traces=...)``; nothing is simulated
twice) with the published figures marked, to compare with the papers' figures. The exit status
is 1 when any figure is out of tolerance, 128 + the signal's number when interrupted.
Tolerances: 3 % relative for every figure REFERENCE.md gives; ``energy_balance_error_pct`` must
be <= 0.1 (absolute, in %); yes/no checks must hold (reference 1, tolerance 0 "exact"); rows
without a published figure, or with an approximate one, are reported, not judged (their
tolerance is null; ``tolerance_kind`` says "relative", "absolute" or "exact" for the others).
A row's note is a numbered footnote under its study's table; a reference value this project
computed is marked "c", an approximate one "~", a yes/no check's "y/n" (``reference`` in the
records: "published", "computed", "approximate" or "check").

A row is *derived* (``Row.derived``) when its published figure was used to fix a model input
(e.g. a mass or gear ratio worked out from that very figure): agreeing with it checks the
derivation's consistency, not the model. Within tolerance its ok column says "derived" instead of
"ok"; out of tolerance it is a FAIL like any other row. The JSON and CSV records carry a
"derived" key, and the summary line counts the derived rows.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import sys
import textwrap
import time
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

from .interrupts import no_interrupts, quiet_worker, spawning_workers
from .progress import progress_lines, terminal_bar
from .studies import PRESETS, STUDIES
from .studies.common import BALANCE_QUANTITY, Row


def study_name(name: str) -> str:
    """A study by its name (``ev_speed_pi``), with a hyphen (``ev-speed-pi``) or by its
    vehicle preset (``awd-regen``)."""
    from .errors import UserError

    by_preset = {preset: study for study, preset in PRESETS.items()}
    found = by_preset.get(name, name.replace("-", "_"))
    if found not in STUDIES:
        from .errors import close_match

        spelt = [*STUDIES, *(s.replace("_", "-") for s in STUDIES), *by_preset]
        near = close_match(name, spelt, cutoff=0.7)
        hint = "" if near is None else f"did you mean {near}? "
        raise UserError(f"unknown study {name!r}: {hint}choose one of {', '.join(STUDIES)}, "
                        f"a study's vehicle preset ({', '.join(by_preset)}) or all")
    return found


def study_names(studies: Sequence[str]) -> list[str]:
    """The studies named (``study_name``; ``all``: every study), in the order given, each
    once."""
    names = [n for s in studies for n in (STUDIES if s == "all" else [study_name(s)])]
    return list(dict.fromkeys(names))


def reproduce(study: Union[str, Sequence[str]] = "all", out_dir: Optional[Path] = None,
              progress: bool = True, echo: bool = True) -> list[Row]:
    """Run the studies (a name, or several: ``study_names``); each one's table is printed and
    reproduce.json/csv rewritten as it finishes, so a stop (Ctrl-C) keeps the studies done."""
    names = study_names([study] if isinstance(study, str) else study)
    if out_dir is None:
        out_dir = Path("runs") / f"reproduce-{time.strftime('%Y%m%d-%H%M%S')}"
    bar = lines = None
    if progress and sys.stderr.isatty():
        bar = terminal_bar(total=len(names), unit="study", desc="reproducing")
    elif progress:  # no terminal (a log file, CI): sweep's plain lines, and each case's
        lines = progress_lines("studies")
    say = bar.write if bar is not None else print

    def case_done(name: str) -> Optional[Callable[[str], None]]:
        if bar is not None:
            return lambda case: bar.set_postfix_str(f"{name}: {case}")
        if lines is not None:
            return lambda case: print(f"regen-hil: {name}: {case} finished", file=sys.stderr,
                                      flush=True)
        return None

    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[Row] = []
    done = written = 0
    try:
        with FigureWriter(out_dir, background=len(names) > 1) as figures:
            for name in names:
                module = importlib.import_module(f"hil.studies.{name}")
                if bar is not None:
                    bar.set_postfix_str(name)
                traces: dict[str, Any] = {}
                study_rows = module.run(None, case_done(name), traces=traces)
                rows += study_rows
                with no_interrupts():  # both files of the same studies, or neither replaced
                    write_tables(out_dir, rows, names[:done + 1], names)
                    written = len(rows)
                done += 1
                figures.submit(name, traces)
                if echo:
                    say(format_tables(study_rows))
                if bar is not None:
                    bar.update(1)
                elif lines is not None:
                    lines(done, len(names))
            if bar is not None:
                bar.close()
            pngs = figures.finish()
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        if echo:
            # the plots drawn, of the studies done (the last ones may be drawing still)
            drawn = [f"{n}.png" for n in names[:done] if (out_dir / f"{n}.png").is_file()]
            undrawn = [f"{n}.png" for n in names[:done] if f"{n}.png" not in drawn]
            kept = (f"; {summary_line(rows[:written])}, kept in {out_dir}/: reproduce.json, "
                    "reproduce.csv" + "".join(f", {png}" for png in drawn)
                    + (f" (not drawn: {', '.join(undrawn)})" if undrawn else "")
                    if (out_dir / "reproduce.json").is_file() else "")
            what = (f"after {done} of {len(names)} studies" if done < len(names) else
                    f"while drawing the plots, all {done} studies done")
            print(f"\ninterrupted {what}{kept}")
        raise
    if echo:
        print(f"\n{summary_line(rows)}; written to {out_dir}/: reproduce.json, reproduce.csv"
              + "".join(f", {p.name}" for p in pngs))
    return rows


def write_tables(out_dir: Path, rows: list[Row], studies_done: list[str],
                 studies: list[str]) -> None:
    """reproduce.json and reproduce.csv of ``rows``, each replaced whole (written beside under
    a temporary name, then renamed), so a stop never leaves half a file. reproduce.json says
    which ``studies`` were asked for, which are done and whether that is all of them
    (``complete``): a reproduce interrupted, or killed, between two studies left a file that
    looked like a finished one."""
    records = [_record(r) for r in rows]
    json_tmp = out_dir / ".reproduce.json.tmp"
    json_tmp.write_text(json.dumps({"complete": studies_done == studies, "studies": studies,
                                    "studies_done": studies_done, "rows": records}, indent=2))
    csv_tmp = out_dir / ".reproduce.csv.tmp"
    with csv_tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)
    json_tmp.replace(out_dir / "reproduce.json")
    csv_tmp.replace(out_dir / "reproduce.csv")


class FigureWriter:
    """Writes <study>.png from a study run's traces (``hil.studies.figures``).

    With ``background`` the figures are drawn in one worker process while the next studies run
    (a figure takes about a second of matplotlib, which then overlaps the simulations instead of
    adding to them); without, or when no worker process can be started, they are drawn in this
    process. ``finish`` returns the PNGs written, in submission order, and raises what drawing
    raised.
    """

    def __init__(self, out_dir: Path, background: bool = True) -> None:
        self.out_dir = out_dir
        self.background = background
        self._pool: Any = None
        self._pending: list[tuple[Path, Any]] = []  # (png, future or bool)

    def __enter__(self) -> "FigureWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def submit(self, study: str, traces: dict[str, Any]) -> None:
        from .studies.figures import write_study_figure

        png = self.out_dir / f"{study}.png"
        title = f"{study} ({PRESETS.get(study, study)}): simulated vs published"
        if self.background:
            try:
                # The worker is spawned at submit; it ignores Ctrl-C and a closing terminal's
                # SIGHUP (this process stops it), as does the resource tracker its pool
                # starts, and it ends with this process, one SIGKILLed included.
                with spawning_workers():
                    if self._pool is None:
                        import multiprocessing
                        import os
                        from concurrent.futures import ProcessPoolExecutor

                        self._pool = ProcessPoolExecutor(
                            max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                            initializer=quiet_worker, initargs=(os.getpid(),))
                    self._pending.append((png, self._pool.submit(write_study_figure, traces,
                                                                 png, title)))
                return
            except (ImportError, OSError, NotImplementedError, RuntimeError):
                self.background = False  # no worker process here: draw inline from now on
        self._pending.append((png, write_study_figure(traces, png, title)))

    def finish(self) -> list[Path]:
        written = []
        for png, result in self._pending:
            if not isinstance(result, bool):
                result = result.result()
            if result:
                written.append(png)
        self._pending = []
        return written


def summary_line(rows: list[Row]) -> str:
    bad = sum(not r.ok for r in rows)
    derived = sum(r.derived for r in rows)
    return (f"{len(rows)} rows, {bad} out of tolerance, {derived} derived from the figure they "
            "are checked against")


def _status(r: Row) -> str:
    if not r.ok:
        return "FAIL"
    return "derived" if r.derived else "ok"


def tolerance_of(r: Row) -> tuple[Optional[float], Optional[str]]:
    """A row's tolerance and its kind: "relative" (a fraction of the published figure),
    "absolute" (in the row's unit: the energy balance's limit, in %), "exact" (a yes/no
    check: 1, it holds, or 0), or (None, None) for a row that is not judged (no published
    figure, or an approximate one)."""
    if r.quantity == BALANCE_QUANTITY:
        return r.tolerance, "absolute"
    if r.reference == "check":
        return r.tolerance, "exact"
    if not r.judged:
        return None, None
    return r.tolerance, "relative"


def _record(r: Row) -> dict[str, Any]:
    tolerance, kind = tolerance_of(r)
    return {"study": r.study, "preset": PRESETS[r.study], "case": r.case, "quantity": r.quantity,
            "published": r.published, "reference": None if r.published is None else r.reference,
            "simulated": r.simulated, "unit": r.unit, "relative_error": r.relative_error,
            "tolerance": tolerance, "tolerance_kind": kind, "ok": r.ok, "derived": r.derived,
            "note": r.note}


def _fmt(x: Optional[float]) -> str:
    if x is None:
        return "-"
    return f"{x:.6g}"


#: How the printed table marks a reference value that is no published figure, and the line
#: under the table that says so.
MARKS = {"computed": ("{} c", "c: computed here (e.g. a cycle's length), not a published figure"),
         "approximate": ("~{}", "~: an approximate published figure, shown, not judged"),
         "check": ("{} y/n", "y/n: a yes/no check of what the study states (1 = holds, 0 = "
                   "does not), not a published figure; it must hold")}


def format_tables(rows: list[Row]) -> str:
    """Per study, a table of its rows, with each row's note as a numbered footnote under it
    (a note shared by several rows numbered once) and what the marks on a reference mean."""
    out = []
    for study in dict.fromkeys(r.study for r in rows):
        out.append(f"\n== {study} ({PRESETS[study]}) ==")
        head = ("case", "quantity", "published", "simulated", "unit", "rel.err", "tol", "note",
                "ok")
        table = [head]
        notes: dict[str, int] = {}
        marks: dict[str, str] = {}
        for r in rows:
            if r.study != study:
                continue
            rel = "-" if r.relative_error is None else f"{100 * r.relative_error:+.2f}%"
            tolerance, kind = tolerance_of(r)
            tol = ("-" if tolerance is None else f"<= {tolerance:g}" if kind == "absolute" else
                   kind if kind == "exact" else f"{100 * tolerance:g}%")
            published = _fmt(r.published)
            if r.published is not None and r.reference in MARKS:
                form, legend = MARKS[r.reference]
                published = form.format(published)
                marks[r.reference] = legend
            note = f"[{notes.setdefault(r.note, len(notes) + 1)}]" if r.note else ""
            table.append((r.case, r.quantity, published, _fmt(r.simulated), r.unit, rel, tol,
                          note, _status(r)))
        widths = [max(len(row[i]) for row in table) for i in range(len(head))]
        out += ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in table]
        out += [f"  [{n}] {note}" for note, n in notes.items()]
        out += [f"  {legend}" for legend in marks.values()]
    return "\n".join(out)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    from . import outdir

    p = subparsers.add_parser(
        "reproduce", help="run the published studies' cases and compare with their figures",
        description=textwrap.fill(
                    "Run each study's published cases in SIL (no bus) from its vehicle preset "
                    "(the studies named, in the order given, each once; all by default), "
                    "print a table per study and write reproduce.json, reproduce.csv and a plot "
                    "per study (<study>.png: its curves, the published figures marked). Exit 1 "
                    "when a figure is out of tolerance (3 % for each figure a study publishes, "
                    "0.1 % for the energy balance).", 80),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  regen-hil reproduce                    # every study, 1 to 2.5 minutes\n"
               "  regen-hil reproduce gokart hev --out runs/two   # two studies, in that order\n"
               "  regen-hil reproduce gokart-regen       # the same study, by its vehicle's name")
    p.add_argument("study", nargs="*", default=["all"], metavar="STUDY",
                   help=f"{', '.join(STUDIES)} (or its vehicle preset's name), one or more, run "
                        "in the order given (each once), or all (default)")
    p.add_argument("--out", type=outdir.folder_arg, default=None, metavar="DIR",
                   help="output folder (default: runs/reproduce-<timestamp>/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(args: argparse.Namespace) -> int:
    from . import outdir
    from .interrupts import interrupted_status

    studies = study_names(args.study)  # an unknown name is refused before any folder is made
    out = outdir.choose_out_dir(args.out, "reproduce")
    try:
        rows = reproduce(studies, out, progress=not args.no_progress)
    except KeyboardInterrupt:  # said on stdout ("interrupted after ..."): one message, as run's
        if not (out / "reproduce.json").is_file():
            outdir.release(failed=True)  # no study done: the folder made for it goes
        return interrupted_status()
    return 0 if all(r.ok for r in rows) else 1
