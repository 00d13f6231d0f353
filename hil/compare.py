"""``regen-hil compare A B``: two run folders side by side.

What changed between two rides (a firmware change, a ``--set``, another seed or mode): each
ride's summary figures and their difference, printed and written to ``compare.json``, and
``compare.png`` with both rides' signals overlaid. A run folder is what ``run`` or ``sil``
writes (``summary.json``, ``signals.csv``); a study ride's works too, with the figures and
signals it has. Both folders are read and checked before anything is written.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional

from .errors import UserError, line_of
from .recorder import write_json, write_png

#: The figures compared: (summary key, unit, meaning).
FIGURES = (
    ("duration_s", "s", "ride time"),
    ("distance_m", "m", "distance"),
    ("max_speed_mps", "m/s", "top speed"),
    ("final_speed_mps", "m/s", "speed at the end"),
    ("energy_battery_out_wh", "Wh", "energy out of the battery"),
    ("energy_battery_in_wh", "Wh", "energy into the battery"),
    ("energy_supercap_in_wh", "Wh", "energy into the ionistor bank"),
    ("energy_supercap_out_wh", "Wh", "energy out of the ionistor bank"),
    ("energy_recovered_wh", "Wh", "energy the motor regenerated onto the bus"),
    ("speed_mean_abs_err_mps", "m/s", "mean |speed - profile|"),
    ("speed_rmse_mps", "m/s", "RMS speed error"),
    ("max_battery_voltage_v", "V", "highest battery voltage"),
    ("max_battery_charge_current_a", "A", "largest battery charge current"),
    ("max_supercap_voltage_v", "V", "highest bank voltage"),
    ("max_motor_current_a", "A", "largest motor current"),
    ("battery_peak_a", "A", "largest |battery current| (study plants: over every plant step)"),
    ("battery_rms_a", "A", "RMS battery current (study plants: over every plant step)"),
    ("final_soc_pct", "%", "battery SOC at the end"),
    ("faults", "", "control periods with a fault bit set"),
    ("frames_lost", "", "frames sent but not heard"),
    ("energy_balance_error_pct", "%", "the plant's energy balance error"),
)
#: Panels of compare.png: (signals.csv column, axis label, scale). Those both rides have.
PANELS = (
    ("speed_mps", "speed (km/h)", 3.6),
    ("motor_current_a", "motor current (A)", 1.0),
    ("battery_current_a", "battery current (A)\n+ = discharging", 1.0),
    ("supercap_voltage_v", "bank voltage (V)", 1.0),
    ("soc_pct", "battery SOC (%)", 1.0),
)


#: The bank's panel, drawn only where a ride has a bank (a go-kart's column is 0 throughout).
BANK_COLUMN = "supercap_voltage_v"
#: The figures of the bank: none (``-``) for a ride whose summary says it had none
#: (``bank_enabled`` false; its summary holds them as 0).
BANK_FIGURES = ("energy_supercap_in_wh", "energy_supercap_out_wh", "max_supercap_voltage_v")
#: What the two rides are that makes their figures differ for that alone: (summary key, what).
RIDE_FIELDS = (("scenario_ref", "scenario"), ("vehicle_ref", "vehicle"),
               ("duration_s", "length"), ("seed", "seed"))


class Ride(NamedTuple):
    folder: Path
    summary: dict[str, Any]
    signals: Optional[Path]  # None when the folder has no signals.csv with a whole row
    columns: tuple[str, ...]
    col: Optional[Callable[[str], list[float]]] = None  # signals.csv's columns, read and checked
    cut: Optional[str] = None  # the line saying signals.csv was cut short (read_table)
    killed: Optional[str] = None  # the note that the command that wrote it was killed


class _Duplicate(Exception):
    pass


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """json.loads' object hook: a key given twice is an error (json keeps the last)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Duplicate(key)
        out[key] = value
    return out


def _duplicate_where(path: Path, text: str, key: str) -> str:
    """``path:line`` of a key's second occurrence, where the text has it exactly twice."""
    lines = [n for n, line in enumerate(text.split("\n"), start=1)
             for _ in re.finditer(r'"%s"\s*:' % re.escape(key), line)]
    return f"{path}:{lines[1]}" if len(lines) == 2 else str(path)


def read_ride(folder: Path) -> Ride:
    """A run folder's summary and signals header; UserError naming what is wrong."""
    if folder.exists() and not folder.is_dir():
        raise UserError(f"is a file, not a run folder: give the folder run or sil wrote "
                        f"({folder.parent}?)", str(folder))
    if not folder.is_dir():
        raise UserError(f"no such run folder: {folder}")
    from .outdir import marker_says

    path = folder / "summary.json"
    # Its writer's marker first, whatever else is there: one still writing may have written
    # summary.json already. A command killed after it wrote summary.json (while it drew
    # run.png) left it whole: it is read, with a note saying so.
    busy, killed = marker_says(folder)  # (one reading: a command may end meanwhile)
    if busy is not None:
        raise UserError(f"{busy}: compare it once that command has ended", str(folder))
    if not path.is_file():
        raise UserError(f"no summary.json in it: {killed or 'not a run folder'}", str(folder))
    try:
        text = path.read_text(encoding="utf-8-sig")  # a UTF-8 byte-order mark is dropped
        summary = json.loads(text, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise UserError(f"not valid JSON: {exc.msg}", f"{path}:{exc.lineno}") from None
    except _Duplicate as exc:
        key = str(exc.args[0])
        raise UserError(f"field {key}: the key is given twice", _duplicate_where(path, text, key)
                        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read: {exc}", str(path)) from None
    if not isinstance(summary, dict):
        raise UserError("expected a JSON object (a run's summary)", f"{path}:1")
    if "mode" not in summary or "cases" in summary or "recording" in summary:
        kind = ("a sweep's" if "vary" in summary else "a split-report's" if "cases" in summary
                else "a replay's" if "recording" in summary else "no mode field")
        raise UserError(f"not the summary of a ride ({kind}): give a folder run or sil wrote",
                        str(path))
    if summary.get("bank_enabled") is False:  # no bank: its figures are none, not 0
        for key in BANK_FIGURES:
            summary[key] = None
    for key, _unit, _meaning in FIGURES:
        value = summary.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise UserError(f"field {key}: {value!r} is not a number",
                            f"{path}:{line_of(text, key) or 1}")
        if isinstance(value, float) and not math.isfinite(value):
            summary[key] = None  # NaN or Infinity: no figure (compare.json must be JSON)
    _check_timeouts(summary.get("input_timeouts"), path, text)
    _check_never_heard(summary.get("inputs_never_heard"), path, text)
    signals: Optional[Path] = None  # None: no signals.csv, or one with no whole row
    columns: tuple[str, ...] = ()
    col = None
    cut: list[str] = []
    if (folder / "signals.csv").is_file():
        from .report import read_table

        csv_path = folder / "signals.csv"
        try:
            columns, col = read_table(csv_path, cut)
        except OSError as exc:
            raise UserError(f"cannot read: {exc}", str(csv_path)) from None
        if columns and "t_s" not in columns:
            raise UserError("no t_s column in the header", f"{csv_path}:1")
        if col is not None:  # a run stopped before its header or first row: no plot
            signals = csv_path
        if col is not None:
            for name in ("t_s", *(p[0] for p in PANELS if p[0] in columns)):
                col(name)  # every cell plotted is a number, checked before anything is written
    return Ride(folder, summary, signals, columns, col,
                _cut_note(summary, col, cut, folder / "signals.csv"),
                None if killed is None else f"{folder}: {killed}")


def _check_timeouts(timeouts: Any, path: Path, text: str) -> None:
    """``input_timeouts`` is absent (a summary from before it), null (no firmware report) or
    ``{MESSAGE: {"count": N, ...}}``; UserError naming its line otherwise."""
    if timeouts is None:
        return
    where = f"{path}:{line_of(text, 'input_timeouts') or 1}"
    if not isinstance(timeouts, dict):
        raise UserError(f"field input_timeouts: {timeouts!r} is not an object of messages",
                        where)
    for name, record in timeouts.items():
        count = record.get("count") if isinstance(record, dict) else None
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise UserError(f"field input_timeouts.{name}: {record!r} has no whole count",
                            where)


def _check_never_heard(names: Any, path: Path, text: str) -> None:
    """``inputs_never_heard`` is absent (a summary from before it), null (no firmware report)
    or a list of message names; UserError naming its line otherwise."""
    if names is None:
        return
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise UserError(f"field inputs_never_heard: {names!r} is not a list of message names",
                        f"{path}:{line_of(text, 'inputs_never_heard') or 1}")


def never_heard_rows(a: Ride, b: Ride) -> list[dict[str, Any]]:
    """A row per input message either ride's firmware never heard: 1 where it never did, 0
    where that ride's summary has ``inputs_never_heard`` without it, none where it has no such
    key (or null)."""
    na, nb = a.summary.get("inputs_never_heard"), b.summary.get("inputs_never_heard")
    rows = []
    for name in dict.fromkeys([*(na or []), *(nb or [])]):
        va = None if na is None else int(name in na)
        vb = None if nb is None else int(name in nb)
        change = vb - va if va is not None and vb is not None else None
        rows.append({"key": f"inputs_never_heard.{name}", "unit": "",
                     "meaning": f"{name} never heard (1: never)", "a": va, "b": vb,
                     "change": change,
                     "change_pct": 100.0 * change / va if change is not None and va else None})
    return rows


def timeout_rows(a: Ride, b: Ride) -> list[dict[str, Any]]:
    """A row per input message that timed out in either ride: how often in each (0 where a
    ride's summary has ``input_timeouts`` without it, none where it has no such key)."""
    ta, tb = a.summary.get("input_timeouts"), b.summary.get("input_timeouts")
    rows = []
    for name in dict.fromkeys([*(ta or {}), *(tb or {})]):
        va = None if ta is None else ta.get(name, {"count": 0})["count"]
        vb = None if tb is None else tb.get(name, {"count": 0})["count"]
        change = vb - va if va is not None and vb is not None else None
        rows.append({"key": f"input_timeouts.{name}", "unit": "",
                     "meaning": f"times {name} timed out", "a": va, "b": vb, "change": change,
                     "change_pct": (100.0 * change / va if change is not None and va
                                    else None)})
    return rows


def _cut_note(summary: dict[str, Any], col: Optional[Callable[[str], list[float]]],
              cut: list[str], csv_path: Path) -> Optional[str]:
    """The line saying a ride's signals.csv was cut short, with where its curves end against
    the ride's length (None: it is whole)."""
    ride_s = summary.get("duration_s")
    of = f" of the ride's {ride_s:g} s" if isinstance(ride_s, (int, float)) else ""
    if not cut:
        # whole rows, but fewer than the ride had (cut at a line's end, head -n): its last row
        # is more than two rows' spacing short of the ride's end
        times = col("t_s") if col is not None else []
        if len(times) >= 2 and isinstance(ride_s, (int, float)) \
                and ride_s - times[-1] > 2 * (times[-1] - times[-2]) + 1e-9:
            return (f"{csv_path} ends early: its curves stop at {times[-1]:.1f} s{of} (rows "
                    "missing at its end: cut short?)")
        return None
    if col is None:
        return f"{cut[0]}: no curves"
    return f"{cut[0]}: its curves stop at {col('t_s')[-1]:.1f} s{of}"


def _describe(ride: Ride) -> str:
    s = ride.summary
    sets = " ".join(f"--set {o}" for o in s.get("overrides") or [])
    # A scenario file (its path) is named with it: two files may share a name, not a [set].
    name, ref = s.get("scenario", "?"), s.get("scenario_ref")
    scenario = f"{name} ({ref})" if ref and ref != name else str(name)
    parts = [f"{scenario} on {s.get('vehicle', '?')}", str(s.get("mode", "?")),
             f"seed {s.get('seed', '?')}", str(s.get("status", "?"))]
    return ", ".join(parts) + (f", {sets}" if sets else "")


def compare_rows(a: Ride, b: Ride) -> list[dict[str, Any]]:
    """One row per figure either ride has: both values, B - A and its percentage of |A|."""
    rows = []
    for key, unit, meaning in FIGURES:
        va, vb = a.summary.get(key), b.summary.get(key)
        if va is None and vb is None:
            continue
        change = vb - va if va is not None and vb is not None else None
        pct = (100.0 * change / abs(va) if change is not None and va is not None
               and va not in (0, 0.0) and math.isfinite(change) else None)
        rows.append({"key": key, "unit": unit, "meaning": meaning, "a": va, "b": vb,
                     "change": change, "change_pct": pct})
    # Which input messages timed out, after the fault steps they were, then those the
    # firmware never heard (its faults not counted).
    at = next((i + 1 for i, row in enumerate(rows) if row["key"] == "faults"), len(rows))
    rows[at:at] = timeout_rows(a, b) + never_heard_rows(a, b)
    return rows


def _has_bank(ride: "Ride") -> bool:
    """True where ``ride``'s bank voltage is anything but 0 or blank: a vehicle with no bank
    (or one switched off) records 0 throughout."""
    if ride.col is None:
        return False
    return any(v == v and v != 0.0 for v in ride.col(BANK_COLUMN))


def differences(a: Ride, b: Ride) -> list[str]:
    """A line per way the two rides differ beyond what is compared (:data:`RIDE_FIELDS`):
    another scenario, vehicle, length or seed moves every figure on its own."""
    out = []
    for key, what in RIDE_FIELDS:
        va, vb = a.summary.get(key), b.summary.get(key)
        if key.endswith("_ref"):  # a run from before the _ref fields: the name
            va = va if va is not None else a.summary.get(key[:-4])
            vb = vb if vb is not None else b.summary.get(key[:-4])
        if va is not None and vb is not None and va != vb:
            unit = " s" if key == "duration_s" else ""
            out.append(f"the rides differ in {what}: A {va:{'g' if unit else ''}}{unit}, "
                       f"B {vb:{'g' if unit else ''}}{unit} (every figure moves with it, not "
                       "only with what was changed)")
    return out


def _basis(basis: Any) -> str:
    return str(basis) if basis else "battery and bank inputs (a run from before the bus basis)"


def compare(a: Ride, b: Ride, out_dir: Path) -> dict[str, Any]:
    """Compare two rides (``read_ride``); writes ``compare.json`` and ``compare.png`` into
    ``out_dir``."""
    result: dict[str, Any] = {"a": {"folder": str(a.folder), "ride": _describe(a)},
                              "b": {"folder": str(b.folder), "ride": _describe(b)},
                              "rows": compare_rows(a, b)}
    notes = differences(a, b)
    if a.folder.resolve() == b.folder.resolve():
        notes.insert(0, f"A and B are the same folder ({a.folder}): every figure is the same "
                        "ride's")
    bases = [r.summary.get("energy_recovered_basis") for r in (a, b)]
    if bases[0] != bases[1]:
        notes.append(f"energy_recovered_wh is counted differently: A as {_basis(bases[0])}, "
                     f"B as {_basis(bases[1])} (compare energy_battery_in_wh instead)")
    notes += dict.fromkeys(note for ride in (a, b) for note in (ride.killed, ride.cut) if note)
    out_dir.mkdir(parents=True, exist_ok=True)
    panels = [p for p in PANELS if p[0] in a.columns and p[0] in b.columns
              and (p[0] != BANK_COLUMN or _has_bank(a) or _has_bank(b))]
    result["plot"] = None
    for label, ride in (("A", a), ("B", b)):
        if ride.signals is None:
            csv_path = ride.folder / "signals.csv"
            why = ("is missing" if not csv_path.is_file() else "has no header"
                   if not ride.columns else "has no rows")
            notes.append(f"compare.png not written: {label}'s {csv_path} {why}")
    result["notes"] = notes  # [] where there are none: a reader need not test for the key
    if a.signals is not None and b.signals is not None and panels:
        try:
            write_plot(a, b, panels, out_dir / "compare.png")
            result["plot"] = "compare.png"
        except Exception as exc:  # a plot must never cost the table
            from .report import plot_failure

            result["plot_error"] = plot_failure(exc)
    write_json(out_dir / "compare.json", result)
    return result


def write_plot(a: Ride, b: Ride, panels: list[tuple[str, str, float]], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .report import legend_beside, read_columns

    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(11, 2.2 * len(panels) + 1),
                             constrained_layout=True, squeeze=False)
    for ride, label, style in ((a, "A", "-"), (b, "B", "--")):
        assert ride.signals is not None
        col = ride.col or read_columns(ride.signals)
        if col is None:
            continue
        t = col("t_s")
        for ax, (name, _ylabel, scale) in zip(axes[:, 0], panels):
            ax.plot(t, [v * scale for v in col(name)], style, lw=1.1,
                    label=f"{label}: {ride.folder.name}")
    for ax, (_name, ylabel, _scale) in zip(axes[:, 0], panels):
        ax.set_ylabel(ylabel)
        legend_beside(ax, fontsize="small")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"A: {_describe(a)}\nB: {_describe(b)}", fontsize="medium")
    write_png(fig, png, dpi=90)


def _fmt(value: Optional[float]) -> str:
    if value is None:
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:.4g}"


def format_table(result: dict[str, Any], out_dir: Path) -> str:
    lines = [f"A  {result['a']['folder']}: {result['a']['ride']}",
             f"B  {result['b']['folder']}: {result['b']['ride']}", ""]
    header = ("figure", "unit", "A", "B", "B - A", "change")
    table = [header]
    for row in result["rows"]:
        pct = row["change_pct"]
        table.append((row["key"], row["unit"], _fmt(row["a"]), _fmt(row["b"]),
                      _fmt(row["change"]), "-" if pct is None else f"{pct:+.1f} %"))
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    for r in table:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(r, widths))).rstrip())
    wrote = "compare.json" + (", compare.png" if result.get("plot") else "")
    lines += [""] + [f"note: {n}" for n in result.get("notes", [])]
    if result.get("plot_error"):
        lines.append(f"compare.png not written: {result['plot_error']}")
    lines.append(f"wrote {out_dir}/ ({wrote})")
    return "\n".join(lines)
