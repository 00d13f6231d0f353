"""Scenarios, vehicle presets and speed profiles: TOML and CSV files into in-memory records.

Built-ins ship in ``hil/data/`` and are found by name; anything else is a path. Every error names
the file, the line where it can be found, and the field.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, NamedTuple, Optional

from firmware.config import SPLIT_MODES
from firmware.split import READS as SPLIT_READS
from plant.config import (BATTERY_FIELDS, REPRODUCE_ONLY, SCOOTER_UNUSED, SCOOTER_UNUSED_FIELDS,
                          SLIP_CONTROL_FIELDS, SPEED_LOOP_FIELDS, STUDY_UNUSED,
                          STUDY_UNUSED_FIELDS)
from plant.profile import SpeedProfile
from plant.rider import Phase

from .errors import UserError, close_match, line_of, utf8_text
from .numbers import written_number
from .params import (Tree, default_tree, iter_params, leaves, parse_assignment, set_param,
                     validate)

if TYPE_CHECKING:
    from .codec import Codec

DATA = resources.files("hil.data")
#: The scenario a command rides where none is given.
DEFAULT_SCENARIO = "m365-urban"
# A scenario's name names its output folder: no path separators, not hidden, printable.
SAFE_NAME = re.compile(r"[^./\\\s][^/\\\x00-\x1f]*")


class Profile(NamedTuple):
    name: str
    t_s: tuple[float, ...]
    speed_mps: tuple[float, ...]
    grade_pct: tuple[float, ...]
    #: Each row's place along the road (m); None: where the target speed takes it. A profile
    #: fitted to a slower vehicle (``fit_profile``) keeps the road its file lays out.
    distance_m: Optional[tuple[float, ...]] = None

    @property
    def duration_s(self) -> float:
        return self.t_s[-1]

    def road(self) -> SpeedProfile:
        """The target over time and the grade along the road, as the plant rides them."""
        return SpeedProfile(self.t_s, self.speed_mps, self.grade_pct, self.distance_m)


class Scenario(NamedTuple):
    name: str
    source: str  # where it came from: a path, or "built-in:NAME"
    vehicle: str  # the vehicle's own name (its file's name field)
    seed: int
    tree: Tree
    profile: Optional[Profile]
    phases: tuple[Phase, ...]
    duration_s: float
    overrides: tuple[str, ...]  # the --set arguments, as given, for the record
    target_speed: bool = False  # send the profile as SPEED_TARGET instead of a rider following it
    profile_fit: str = ""  # what was done to a profile faster than the vehicle, for the user
    vehicle_ref: str = "m365-bench"  # what loads the vehicle from anywhere (:func:`pinned_ref`)
    scenario_set: tuple[str, ...] = ()  # the scenario's own [set], NAME=VALUE in file order


def builtin_names(kind: str) -> list[str]:
    """Names of the built-in ``scenarios``, ``vehicles`` or ``profiles``."""
    folder = DATA / kind
    return sorted(p.name.rsplit(".", 1)[0] for p in folder.iterdir() if p.name[0] not in "._")


def is_builtin(kind: str, ref: str) -> bool:
    """True when ``ref`` names one of the built-in ``kind`` (``scenarios``, ...): a bare name
    such as ``m365`` (``regen-hil list`` shows them), never a path."""
    suffix = SUFFIX[kind]
    return "/" not in ref and "\\" not in ref and not ref.endswith(suffix) and \
        (DATA / kind / f"{ref}{suffix}").is_file()


#: What each kind of file is, for the errors that refuse a file of another kind.
SUFFIX = {"scenarios": ".toml", "vehicles": ".toml", "profiles": ".csv"}
_WHAT = {"scenarios": "a scenario is a TOML file (`regen-hil list scenarios`)",
         "vehicles": "a vehicle is a TOML file (name, [firmware] and [plant] tables; see "
                     "`regen-hil list vehicles`)",
         "profiles": "a profile is a CSV file (t_s,speed_mps[,grade_pct or altitude_m])"}
_OTHER = {".csv": "a CSV file (a speed profile goes in a scenario's profile field)",
          ".toml": "a TOML file (a vehicle or a scenario, not a profile)"}


def _read(kind: str, ref: str, suffix: str) -> tuple[str, str]:
    """(text, where) for a built-in name or a path (relative to the working folder: a
    scenario's own references come here through :func:`ref_beside`)."""
    if is_builtin(kind, ref):
        return (DATA / kind / f"{ref}{suffix}").read_text(encoding="utf-8"), f"{ref}{suffix}"
    if not ref.strip():  # Path("") is the working folder: "scenario : a folder" said nothing
        raise UserError(f"{kind[:-1]} {ref!r}: an empty name ({_WHAT[kind]})")
    path = Path(ref)
    if path.is_file():
        other = path.suffix.lower()
        if other in _OTHER and other != suffix:  # a profile named as the vehicle, ...
            raise UserError(f"{ref} is {_OTHER[other]}: {_WHAT[kind]}")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise UserError(f"cannot read: {exc.strerror or exc}", str(path)) from None
        return utf8_text(data, path), str(path)
    if path.exists():
        raise UserError(f"{kind[:-1]} {ref}: a folder, not a file ({_WHAT[kind]})")
    raise NoSuchFile(kind, ref)


class NoSuchFile(UserError):
    """A reference that names no built-in and no file: ``path``, as looked for."""

    def __init__(self, kind: str, path: str) -> None:
        self.kind, self.path = kind, path
        super().__init__(unknown_ref(kind, path, path))


def unknown_ref(kind: str, said: str, path: str) -> str:
    """Why ``said`` (as a scenario or the command line gave it) names nothing: no built-in
    ``kind`` of that name and no file at ``path`` (where it was looked for)."""
    builtins = builtin_names(kind)
    names = ", ".join(builtins)
    file = "no such file" if said == path else f"no file {path}"
    if "/" in said or "\\" in said or Path(said).suffix:
        return (f"unknown {kind[:-1]} {said!r}: {file} (the built-ins, named without a path "
                f"or {SUFFIX[kind]}, are {names})")
    near = close_match(said, builtins, cutoff=0.7)
    hint = "" if near is None else f"did you mean {near}? "
    return (f"unknown {kind[:-1]} {said!r}: no built-in of that name and {file} ({hint}the "
            f"built-ins are {names})")


def _toml(text: str, where: str) -> dict[str, Any]:
    """A scenario's or vehicle's TOML (every TOML this reads); a syntax error is one line
    naming the file, the line and, where that line sets one, the key (``field firmware.brake:
    malformed TOML: Invalid value``): tomllib names the line only."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        line = ""
        field = ""
        if "(at line " in msg:
            number = msg.split("(at line ", 1)[1].split(",", 1)[0].rstrip(")")
            line = ":" + number
            msg = msg.split(" (at line", 1)[0]
            if number.isdigit():
                field = _key_on_line(text, int(number))
        named = f"field {field}: " if field else ""
        raise UserError(f"{named}malformed TOML: {msg}", f"{where}{line}", field=field) from None


#: A TOML key at a line's start, bare or quoted, dotted or not, up to its ``=``.
_KEY = re.compile(r"""^\s*((?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*')"""
                  r"""(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*'))*)\s*=""")
_KEY_PART = re.compile(r"""[A-Za-z0-9_-]+|"([^"\n]*)"|'([^'\n]*)'""")


def _key_on_line(text: str, number: int) -> str:
    """The dotted key line ``number`` (1-based) of ``text`` sets (``key = ...``), under the
    table a header above it opens (``[firmware]``: ``firmware.brake``); "" where that line
    sets none (a header, a value's continuation)."""
    lines = text.split("\n")
    if not 0 < number <= len(lines):
        return ""
    found = _KEY.match(lines[number - 1])
    if found is None:
        return ""
    parts = [m.group(1) if m.group(1) is not None else m.group(2) if m.group(2) is not None
             else m.group(0) for m in _KEY_PART.finditer(found.group(1))]
    key = ".".join(parts)
    for above in reversed(lines[:number - 1]):
        header = _HEADER.match(above)
        if header is not None:
            return f"{header.group(1).strip()}.{key}"
    return key


_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?")


def key_line(text: str, name: str, flat: bool = False) -> int:
    """The line of ``text`` (TOML) that sets the dotted ``name``: a quoted ``"name" = ...`` in
    a flat table (``[set]``), else ``leaf = ...`` inside its ``[section]`` (or a dotted key
    below a parent section); 0 if none is found."""
    if flat:
        return line_of(text, name)
    lines = text.split("\n")
    parts = name.split(".")
    for cut in range(len(parts) - 1, 0, -1):  # [plant.battery] capacity_ah, [plant] battery.x
        section, key = ".".join(parts[:cut]), ".".join(parts[cut:])
        pattern = re.compile(r'^\s*(?:"%s"|%s)\s*=' % (re.escape(key), re.escape(key)))
        inside = False
        for number, line in enumerate(lines, start=1):
            header = _HEADER.match(line)
            if header:
                inside = header.group(1).replace(" ", "") == section
            elif inside and pattern.match(line):
                return number
    return line_of(text, name) or line_of(text, parts[-1])


def _set_lines(text: str, name: str) -> list[int]:
    """Every line of a scenario's ``[set]`` (and its ``[set.a]`` tables) that sets ``name``,
    in any of its spellings: ``"a.b" =``, ``a.b =``, or ``b =`` under ``[set.a]``."""
    found, section = [], None
    for number, line in enumerate(text.split("\n"), start=1):
        header = _HEADER.match(line)
        if header:
            section = header.group(1).replace(" ", "")
            continue
        if section == "set":
            key = name
        elif section is not None and section.startswith("set.") and \
                name.startswith(section[4:] + "."):
            key = name[len(section) - 3:]
        else:
            continue
        if re.match(r'^\s*(?:"%s"|%s)\s*=' % (re.escape(key), re.escape(key)), line):
            found.append(number)
    return found


def _empty_tables(table: dict[str, Any], prefix: str = "") -> Iterator[str]:
    """The dotted names of the tables in ``table`` that hold nothing."""
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            if value:
                yield from _empty_tables(value, name)
            else:
                yield name


def _apply(tree: Tree, table: dict[str, Any], text: str, where: str, flat: bool,
           origin: dict[str, str], assigned: Optional[list[tuple[int, str]]] = None) -> Tree:
    """Apply a TOML table's values (typed, not parsed); errors name the file and line.
    ``origin`` learns where each parameter was set, for the cross-field checks' errors;
    ``assigned``, each (line, ``NAME=VALUE``) as ``--set`` would give it, for the record.
    ``flat``: the scenario's ``[set]``, whose names are quoted dotted keys (``"plant.step_s" =``),
    bare dotted keys (``plant.step_s =``, nested by TOML) or keys in ``[set.plant]`` tables."""
    for section in _empty_tables(table):  # a misspelled [plant.batery] sets nothing: say so
        if not any(p.name.startswith(section + ".") for p in iter_params(tree)):
            header = f"set.{section}" if flat else section
            line = line_of(text, header)
            raise UserError(f"unknown section [{header}] (see `regen-hil params`)",
                            f"{where}:{line}" if line else where)
    seen: set[str] = set()
    for name, value in leaves(table):
        if flat:  # "a.b" = ... or a.b = ... in [set], else b = ... in a [set.a] table
            line = key_line(text, name, True) or key_line(text, f"set.{name}")
        else:
            line = key_line(text, name)
        at = f"{where}:{line}" if line else where
        if name in seen:  # "a.b" and a.b are two keys to TOML: one value was silently dropped
            lines = _set_lines(text, name)
            first = f" (first at line {lines[0]})" if len(lines) > 1 else ""
            at = f"{where}:{lines[-1]}" if lines else at
            raise UserError(f"{name}: set twice{first}: a quoted \"{name}\" key and a bare "
                            "dotted key or a table are the same parameter; give it once", at, name)
        seen.add(name)
        try:
            tree = set_param(tree, name, value, parse_text=False)
        except UserError as exc:
            raise UserError(exc.message, at, exc.field) from None
        origin.pop(name, None)  # set again: now the latest (``_where_set`` blames the latest)
        origin[name] = at
        if assigned is not None:
            assigned.append((line, f"{name}={_as_set_value(value)}"))
    return tree


def _as_set_value(value: Any) -> str:
    """A TOML value as ``--set NAME=VALUE`` takes it: ``true``, ``strong``, ``4.4``, ``1,2``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ",".join(_as_set_value(v) for v in value)
    return str(value)


def ride_record(scenario: Scenario) -> dict[str, list[str]]:
    """The parameters a ride was given beyond its vehicle's, for its summary.json: ``--set``'s
    (``overrides``) and the scenario's own ``[set]`` (``scenario_set``), NAME=VALUE each."""
    return {"overrides": list(scenario.overrides), "scenario_set": list(scenario.scenario_set)}


def load_vehicle(ref: str, origin: Optional[dict[str, str]] = None) -> tuple[str, Tree]:
    """A vehicle preset (built-in name or TOML path) as (name, parameter tree); ``origin``
    learns the file and line of each parameter it sets."""
    text, where = _read("vehicles", ref, ".toml")
    data = _toml(text, where)
    name = data.pop("name", Path(ref).stem)  # a file's own name, else its file name's stem
    if not isinstance(name, str) or not name.strip():
        raise UserError(f"field name must be the vehicle's name (text), got {name!r}",
                        f"{where}:{line_of(text, 'name')}")
    refuse_non_text_description(data, text, where, "vehicle")
    data.pop("description", None)
    unknown = [k for k in data if k not in Tree._fields]
    if unknown and set(unknown) <= SCENARIO_KEYS:
        raise UserError(f"a scenario file, not a vehicle file (it has {unknown[0]!r}; a vehicle "
                        "file has [firmware] and [plant] sections): rides take it as --scenario",
                        f"{where}:{line_of(text, unknown[0])}")
    if unknown:
        raise _unknown_key(data, unknown[0], VEHICLE_KEYS, "a vehicle file has",
                           f"{where}:{line_of(text, unknown[0])}")
    return name, _apply(default_tree(), data, text, where, False,
                             origin if origin is not None else {})


def refuse_non_text_description(data: dict[str, Any], text: str, where: str, kind: str) -> None:
    """A vehicle or scenario file's ``description`` is text, as its ``name`` is (nothing reads
    it but people: ``description = 5`` is a slip, refused at its line)."""
    value = data.get("description")
    if value is not None and not isinstance(value, str):
        raise UserError(f"field description must be the {kind}'s description (text), got "
                        f"{value!r}", f"{where}:{line_of(text, 'description')}")


def load_checked_vehicle(ref: str) -> tuple[str, Tree]:
    """A vehicle preset as :func:`load_vehicle`, refused as every ride refuses it
    (:func:`validate_where`: a value out of range names the file, line and field) when it
    rides as it stands: ``regen-hil params`` and the pytest plugin's fixtures."""
    origin: dict[str, str] = {}
    name, tree = load_vehicle(ref, origin)
    validate_where(tree, origin)
    return name, tree


#: The steepest road grade a scenario may give (45 degrees): the steepest streets are under
#: 40 %; 5000 % rode the scooter backwards into a firmware restart blamed on the throttle.
MAX_GRADE_PCT = 100.0
#: The fastest speed a profile may ask for and a bench CSV may record (``recordings``): 100 m/s
#: (360 km/h); past it a number is a unit mix-up (km/h or mm/s), not a road vehicle's speed.
MAX_SPEED_MPS = 100.0
_STEEP = (f"is steeper than {MAX_GRADE_PCT:g} % (45 degrees, rise over run): a wall, not a road "
          "(the steepest streets are under 40 %)")


def _unclosed_quote(line: str) -> Optional[int]:
    """The 0-based field of a CSV ``line`` whose opening quote is never closed (the csv module
    then runs that field to the line's end, commas and all), None where none is: a quote opens
    a field only at its start, and ``""`` inside a quoted one is a quote."""
    field, opened = 0, 0
    quoted = closed = False
    start = True
    for char in line:
        if quoted:
            if char == '"':
                quoted, closed = False, True
            continue
        if char == '"' and (start or closed):  # opens the field, or is a "" pair's second
            quoted, opened = True, field
        elif char == ",":
            field, start = field + 1, True
        elif not char.isspace():
            start = False
        closed = False
    return opened if quoted else None


def load_profile(ref: str) -> Profile:
    """A speed profile: built-in name or CSV with columns t_s, speed_mps[, grade_pct or
    altitude_m]. An altitude column is turned into the grade of the road the profile covers
    (``grades_from_altitude``)."""
    text, where = _read("profiles", ref, ".csv")
    rows = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise UserError("empty profile", where)
    header_line, header = rows[0]
    columns = [c.strip() for c in next(csv.reader(io.StringIO(header)))]
    if columns[:2] != ["t_s", "speed_mps"] or columns[2:] not in ([], ["grade_pct"],
                                                                   ["altitude_m"]):
        raise UserError("header must be t_s,speed_mps[,grade_pct] or t_s,speed_mps,altitude_m, "
                        f"got {header.strip()!r}", f"{where}:{header_line}")
    t_s: list[float] = []
    speed: list[float] = []
    grade: list[float] = []
    for number, line in rows[1:]:
        cells = [c.strip() for c in next(csv.reader(io.StringIO(line)))]
        open_at = _unclosed_quote(line)
        if open_at is not None:  # csv ran its field to the line's end, commas and all
            column = columns[open_at] if open_at < len(columns) else f"field {open_at + 1}"
            raise UserError(f"field {column}: a quote opened and not closed ("
                            f"{line.strip()!r}): its field runs to the line's end, so the row "
                            f"has {len(cells)} of {len(columns)} fields "
                            f"({', '.join(columns)})", f"{where}:{number}")
        if len(cells) != len(columns):
            what = (f"no field {', '.join(columns[len(cells):])}" if len(cells) < len(columns)
                    else f"{len(cells) - len(columns)} field(s) past the header's last, "
                         f"{columns[-1]}")
            raise UserError(f"expected {len(columns)} fields ({', '.join(columns)}), got "
                            f"{len(cells)}: {what}", f"{where}:{number}")
        values = []
        for column, cell in zip(columns, cells):
            try:
                value = written_number(cell)
            except ValueError:
                raise UserError(f"field {column}: not a number: {cell!r}",
                                f"{where}:{number}") from None
            if not math.isfinite(value):
                raise UserError(f"field {column}: not a finite number: {cell!r}",
                                f"{where}:{number}")
            values.append(value)
        if values[0] < 0:  # a ride starts at 0 s: what came before was silently skipped
            raise UserError(f"field t_s: negative time {cells[0]} (a ride starts at 0 s)",
                            f"{where}:{number}")
        if values[1] < 0:
            raise UserError(f"field speed_mps: negative speed {cells[1]}", f"{where}:{number}")
        if values[1] > MAX_SPEED_MPS:  # 1e308 rode, its note peaking "at inf km/h"
            raise UserError(f"field speed_mps: {cells[1]} m/s is faster than "
                            f"{MAX_SPEED_MPS:g} m/s ({MAX_SPEED_MPS * 3.6:g} "
                            "km/h): km/h or another unit, not m/s?", f"{where}:{number}")
        if t_s and values[0] <= t_s[-1]:
            raise UserError(f"field t_s: time must increase ({cells[0]} after {t_s[-1]:g})",
                            f"{where}:{number}")
        if columns[2:] == ["grade_pct"] and abs(values[2]) > MAX_GRADE_PCT:
            raise UserError(f"field grade_pct: {cells[2]} % {_STEEP}", f"{where}:{number}")
        t_s.append(values[0])
        speed.append(values[1])
        grade.append(values[2] if len(values) > 2 else 0.0)
    if len(t_s) < 2:  # named at its last line: the header, or the one row under it
        raise UserError(f"a profile needs at least two points (rows of {', '.join(columns)}), "
                        f"got {len(t_s)}", f"{where}:{rows[-1][0]}")
    if columns[2:] == ["altitude_m"]:
        segments = grades_from_altitude(t_s, speed, grade, [n for n, _ in rows[1:]], where)
        t_s, speed, grade = _held_grades(t_s, speed, segments)
    name = Path(ref).stem
    return Profile(name, tuple(t_s), tuple(speed), tuple(grade))


def grades_from_altitude(t_s: list[float], speed_mps: list[float], altitude_m: list[float],
                         lines: list[int], where: str) -> list[float]:
    """Grade (%) of each segment between two points of a profile given altitudes: the road
    climbs dz over the distance ds = (v0 + v1) dt / 2 the profile covers there, so its grade is
    dz / sqrt(ds^2 - dz^2). A segment that covers no distance takes the grade of the road the
    rider stands on: the last segment that moved, or before any, the first that will."""
    n = len(t_s)
    ds = [0.5 * (speed_mps[i] + speed_mps[i + 1]) * (t_s[i + 1] - t_s[i]) for i in range(n - 1)]
    dz = [altitude_m[i + 1] - altitude_m[i] for i in range(n - 1)]
    for i in range(n - 1):
        if abs(dz[i]) > 0.0 and abs(dz[i]) >= ds[i]:
            what = "while standing still" if ds[i] <= 0.0 else f"by {dz[i]:g} m over {ds[i]:.3g} m"
            raise UserError(f"field altitude_m: the road climbs {what} (from t_s {t_s[i]:g})",
                            f"{where}:{lines[i + 1]}")
    grades: list[Optional[float]] = []
    for i in range(n - 1):
        grades.append(None if ds[i] <= 0.0 else
                      100.0 * dz[i] / (ds[i] * ds[i] - dz[i] * dz[i]) ** 0.5)
        # (a 45-degree climb worked out from its altitudes is 100 % to within float noise)
        if grades[-1] is not None and abs(grades[-1]) > MAX_GRADE_PCT * (1.0 + 1e-9):
            raise UserError(f"field altitude_m: a grade of {grades[-1]:.4g} % from t_s "
                            f"{t_s[i]:g} {_STEEP}", f"{where}:{lines[i + 1]}")
    moved = [g for g in grades if g is not None]
    held = moved[0] if moved else 0.0
    out = []
    for g in grades:
        held = held if g is None else g
        out.append(held)
    return out


def _held_grades(t_s: list[float], speed_mps: list[float],
                 segment_grades: list[float]) -> tuple[list[float], list[float], list[float]]:
    """Points that hold each segment's grade across it (the plant interpolates grades
    linearly between points, by the distance the profile covers to them): every inner point
    given twice at its time, so at one distance, with the grade before it and after it, so the
    road climbs what the altitudes say over the distance ridden."""
    times, speeds, grades = [t_s[0]], [speed_mps[0]], [segment_grades[0]]
    for i, g in enumerate(segment_grades):
        if i > 0 and g != segment_grades[i - 1]:
            times.append(t_s[i])
            speeds.append(speed_mps[i])
            grades.append(g)
        times.append(t_s[i + 1])
        speeds.append(speed_mps[i + 1])
        grades.append(g)
    return times, speeds, grades


#: Keys that give a phase a time of its own: phases run one after another, each its duration.
_PHASE_TIMES = re.compile(r"(?:start|end|begin|stop|from|to|until|at|t|time)(?:_s)?")


def _phase_field_hint(field: str) -> str:
    """What a phase's unknown ``field`` most likely meant, and the fields a phase has: a
    scenario's own key written below a [[phase]] (TOML puts it in that phase's table), a start
    or end time (phases follow one another), or the phase field it misspells."""
    fields = f"a phase has {', '.join(Phase._fields[:-1])} and {Phase._fields[-1]}"
    if field in SCENARIO_KEYS:
        return (f"{field} is the scenario's: move it above the first [[phase]], as TOML puts a "
                "key written below a [[phase]] header in that phase")
    if _PHASE_TIMES.fullmatch(field.lower()):
        return (f"phases run one after another, each for its duration_s, from the end of the "
                f"one before: {fields}")
    near = close_match(field, Phase._fields, cutoff=0.7)
    return (f"did you mean {near}? " if near else "") + fields


def _phases(data: Any, text: str, where: str) -> tuple[Phase, ...]:
    if not isinstance(data, list) or not data:  # phase = [] was a bad duration, at no line
        raise UserError("phase must be an array of tables ([[phase]])"
                        + ("" if data else ", got an empty one"),
                        f"{where}:{line_of(text, 'phase')}")
    phases = []
    for index, table in enumerate(data):
        at = f"{where}:{_phase_line(text, index) or line_of(text, 'phase')}"
        if not isinstance(table, dict):
            raise UserError(f"[[phase]] {index + 1}: must be a table (duration_s, throttle, "
                            f"brake, grade_pct), got {table!r}", at)
        def at_field(field: str) -> str:
            start = _phase_line(text, index)
            for number, line in enumerate(text.split("\n")[start:], start=start + 1):
                if _HEADER.match(line):
                    break
                if re.match(r"^\s*\"?%s\"?\s*=" % re.escape(field), line):
                    return f"{where}:{number}"
            return at

        unknown = set(table) - set(Phase._fields)
        if unknown:  # the misspelt key's own line, not its [[phase]] header's
            field = sorted(unknown)[0]
            raise UserError(f"[[phase]] {index + 1}: unknown field {field!r} "
                            f"({_phase_field_hint(field)})", at_field(field))
        for field, value in table.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise UserError(f"[[phase]] {index + 1}: field {field} must be a number, got "
                                f"{toml_value(value)}", at_field(field))
            if not math.isfinite(value):
                raise UserError(f"[[phase]] {index + 1}: field {field} must be a finite number, "
                                f"got {toml_value(value)}", at_field(field))
        if "duration_s" not in table:
            raise UserError(f"[[phase]] {index + 1}: field duration_s is required", at)
        phase = Phase(**{k: float(v) for k, v in table.items()})
        for field in ("throttle", "brake"):
            if not 0.0 <= getattr(phase, field) <= 1.0:
                raise UserError(f"[[phase]] {index + 1}: field {field} must be within 0..1, got "
                                f"{toml_value(table[field])}", at_field(field))
        if not 0 < phase.duration_s < math.inf:
            raise UserError(f"[[phase]] {index + 1}: field duration_s must be a positive number "
                            f"of seconds, got {toml_value(table['duration_s'])}",
                            at_field("duration_s"))
        if abs(phase.grade_pct) > MAX_GRADE_PCT:
            raise UserError(f"[[phase]] {index + 1}: field grade_pct {phase.grade_pct:g} % "
                            f"{_STEEP}", at_field("grade_pct"))
        phases.append(phase)
    return tuple(phases)


#: A ride of more plant steps than this is refused (``_refuse_step_count``): the longest real
#: ride, a 1800 s drive cycle at the scooter's 1 ms plant step, is 1.8 million; 1e8 would run
#: for hours (the study plants step some 50 000 times a second, the scooter slower).
MAX_RIDE_STEPS = 100_000_000


def refuse_under_one_step(duration_s: float, step_s: float, step: str,
                          what: str = "ride") -> None:
    """A ``--duration`` shorter than one step (``step_s``, ``step`` naming it) of this ride
    (``what``: or replay) is refused: it rode no step, and said "completed"."""
    if duration_s < step_s:
        raise UserError(f"--duration {duration_s!r}: shorter than one step of this {what} "
                        f"({step_s:g} s, {step})")


def _whole_steps(length_s: float, step_s: float) -> bool:
    """``length_s`` is a whole number (>= 1) of ``step_s``, to float rounding."""
    n = round(length_s / step_s)
    return n >= 1 and abs(n * step_s - length_s) <= 1e-9 * length_s


def _refuse_part_steps(phases: tuple[Phase, ...], text: str, where: str, length_s: float,
                       step_s: float, step: str, given: str) -> None:
    """A ride goes in whole steps (``step``: the scooter's control period, a study plant's
    ``plant.step_s``), and a phase or a ride length that is not a whole number of them ends at
    the step after it: awd-throttle-coast at 0.3 s steps rode 50.1 s for its 50 s. Such a
    length is refused (a phase only where the ride reaches its end), naming it (a phase's
    field at its line; ``given``, the ride's length,
    "--duration" or the file's "duration_s"), and the whole-step lengths either side."""
    def either_side(x: float) -> str:
        below = math.floor(x / step_s + 1e-9) * step_s
        return (f"{below:.6g} or {below + step_s:.6g} s" if below > 0.0
                else f"{step_s:.6g} s")

    end_s = 0.0
    for index, phase in enumerate(phases):
        end_s += phase.duration_s
        if end_s > length_s * (1.0 + 1e-9):
            break  # the ride ends first: this phase's end is never ridden
        if not _whole_steps(phase.duration_s, step_s):
            line = 0
            start = _phase_line(text, index)
            for number, row in enumerate(text.split("\n")[start:], start=start + 1):
                if start and _HEADER.match(row):
                    break
                if re.match(r'^\s*"?duration_s"?\s*=', row):
                    line = number
                    break
            raise UserError(f"[[phase]] {index + 1}: field duration_s {phase.duration_s:g} s is "
                            f"not a whole number of this ride's steps ({step_s:g} s, {step}), "
                            f"so the phase would end late: give {either_side(phase.duration_s)}, "
                            "or a step that divides it", f"{where}:{line}" if line else where)
    if given and not _whole_steps(length_s, step_s):
        message = (f"{length_s:g} s is not a whole number of this ride's steps ({step_s:g} s, "
                   f"{step}), so the ride would end late: give {either_side(length_s)}, or a "
                   "step that divides it")
        if given == "--duration":
            raise UserError(f"--duration {length_s:g}: {message}")
        raise UserError(f"field duration_s: {message}", f"{where}:{line_of(text, 'duration_s')}")


def _refuse_step_count(length_s: float, plant_step_s: float, own_step_s: float,
                       origin: dict[str, str], given: str, at: str) -> None:
    """A ride of more than ``MAX_RIDE_STEPS`` plant steps would run for hours or days without a
    word (plant.step_s = 1e-9 s: 5e10 steps in 50 s). Refused where plant.step_s was set where
    the step is what is out of reach (the vehicle's own step, ``own_step_s``, would ride the
    length), else naming the length: ``given`` ("--duration", "field duration_s" at ``at``,
    FILE:LINE, or "" for the profile's or phases' own length)."""
    count = length_s / plant_step_s
    if count <= MAX_RIDE_STEPS:
        return
    steps = (f"{count:.3g} plant steps, more than the {MAX_RIDE_STEPS:.0e} any real ride needs "
             "(an 1800 s cycle at 1 ms is 1.8e+06)")
    step_set = origin.get("plant.step_s", "")
    if step_set and length_s / own_step_s <= MAX_RIDE_STEPS:
        _refuse_at(step_set, f"plant.step_s {plant_step_s:g} s makes this {length_s:g} s ride "
                   f"{steps}: use a longer step", "plant.step_s")
    at_step = f"at plant.step_s {plant_step_s:g} s"
    if given == "--duration":
        raise UserError(f"--duration {length_s:g}: {at_step} this ride is {steps}: give a "
                        "shorter --duration")
    if given:
        raise UserError(f"{given} {length_s:g} s: {at_step} this ride is {steps}: give a "
                        "shorter one", at)
    raise UserError(f"the scenario's own {length_s:g} s {at_step} is {steps}: give a shorter "
                    "--duration", at)


def toml_value(value: Any) -> str:
    """``value`` as the TOML file wrote it, for an error: ``true``, ``"10"``, ``-5``, ``nan``
    (a string quoted, an array as Python writes it, the rest as ``--set`` takes it)."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return repr(value)
    return _as_set_value(value)


_PHASE_HEADER = re.compile(r"^\s*\[\[\s*phase\s*\]\]")


def _phase_line(text: str, index: int) -> int:
    """The line of the ``index``-th ``[[phase]]`` header (not one in a comment), 0 if there is
    none (an inline ``phase = [...]`` array: the caller falls back to its key's line)."""
    hits = [n for n, line in enumerate(text.splitlines(), start=1) if _PHASE_HEADER.match(line)]
    return hits[index] if index < len(hits) else 0


def ref_beside(ref: str, where: str, kind: str) -> str:
    """What a reference in the file ``where`` (a scenario, the pytest ini) means: a built-in's
    name when it names one, else a path, and a relative path is beside that file, never in the
    working folder, so the file means the same ride wherever it is run from. A built-in
    scenario's references are built-ins (nothing is beside it)."""
    if is_builtin(kind, ref) or Path(ref).is_absolute():
        return ref
    if "/" not in where and (DATA / "scenarios" / where).is_file():
        raise UserError(f"unknown {kind[:-1]} {ref!r}: a built-in scenario names built-ins "
                        f"only ({', '.join(builtin_names(kind))})")
    # "./x": with a "/", so that _read never takes it for a built-in's name
    return f"{os.path.dirname(where) or '.'}/{ref}"


def fit_profile(profile: Profile, top_mps: float, how: str,
                limit: str = "the vehicle's top speed",
                ride_s: Optional[float] = None) -> tuple[Profile, str]:
    """A profile the vehicle can follow: speeds above ``top_mps`` clipped to it (``clip``) or
    the whole profile scaled down so its peak is ``top_mps`` (``scale``); and a sentence saying
    what was done, naming the ``limit`` ("" when nothing had to be), and for a clip how long
    the ride (``ride_s``, default the profile's length) is clipped."""
    peak = max(profile.speed_mps)
    if peak <= top_mps:
        return profile, ""
    # The road stays where the file lays it (a fitted target covers less of it, as a rider who
    # lags): laid out by the fitted speeds, a hill shrank with the vehicle's top speed.
    road = profile.road().distance_m
    if how == "scale":
        factor = top_mps / peak
        note = (f"profile {profile.name} peaks at {peak * 3.6:.1f} km/h, above {limit}, "
                f"{top_mps * 3.6:.1f} km/h: scaled by {factor:.3f}")
        return profile._replace(speed_mps=tuple(v * factor for v in profile.speed_mps),
                                distance_m=road), note
    else:  # a point where a segment crosses top_mps: between rows the ride is linear, so
        # clipping the rows alone rode a sparse profile's peak as a scaled-down ramp
        t_s, speeds, grades = [profile.t_s[0]], [min(profile.speed_mps[0], top_mps)], \
            [profile.grade_pct[0]]
        places = [road[0]]
        for a, b, v, w, g, h, xa, xb in zip(profile.t_s, profile.t_s[1:], profile.speed_mps,
                                            profile.speed_mps[1:], profile.grade_pct,
                                            profile.grade_pct[1:], road, road[1:]):
            if (v > top_mps) != (w > top_mps):
                f = (top_mps - v) / (w - v)
                if a < a + f * (b - a) < b:
                    x = xa + f * (b - a) * (v + 0.5 * f * (w - v))  # the file's target's
                    t_s.append(a + f * (b - a))
                    speeds.append(top_mps)
                    grades.append(g + (h - g) * (x - xa) / (xb - xa))  # linear along the road
                    places.append(x)
            t_s.append(b)
            speeds.append(min(w, top_mps))
            grades.append(h)
            places.append(xb)
        ride = profile.duration_s if ride_s is None else ride_s
        above = _ridden_above(profile, top_mps, ride)
        note = "" if above == 0.0 else (  # the ride ends before the profile is too fast
            f"profile {profile.name} peaks at {peak * 3.6:.1f} km/h, above {limit}, "
            f"{top_mps * 3.6:.1f} km/h: clipped to it for about {above:.0f} s of "
            f"{ride:.0f} s ridden")
        return profile._replace(t_s=tuple(t_s), speed_mps=tuple(speeds),
                                grade_pct=tuple(grades), distance_m=tuple(places)), note


def _ridden_above(profile: Profile, top: float, ride_s: float) -> float:
    """How long the first ``ride_s`` of ``profile`` (its last speed held after its end) are
    above ``top``."""
    above = 0.0
    for a, b, v, w in zip(profile.t_s, profile.t_s[1:], profile.speed_mps, profile.speed_mps[1:]):
        if a >= ride_s:
            break
        if b > ride_s:  # the ride ends inside this segment: up to where it ends
            w = v + (w - v) * (ride_s - a) / (b - a)
            b = ride_s
        above += _time_above(b - a, v, w, top)
    if ride_s > profile.duration_s and profile.speed_mps[-1] > top:
        above += ride_s - profile.duration_s
    return above


def _time_above(dt: float, v0: float, v1: float, top: float) -> float:
    """How long a segment that goes linearly from ``v0`` to ``v1`` in ``dt`` is above ``top``."""
    if v0 > top and v1 > top:
        return dt
    if v0 > top or v1 > top:  # crosses top once: the share of the segment above it
        return dt * (max(v0, v1) - top) / abs(v1 - v0)
    return 0.0


def profile_limit(tree: Tree) -> tuple[float, str]:
    """The fastest a profile may ask of ``tree``'s vehicle, and what sets it: the lower of the
    firmware's speed limit (less its target margin; scooter layouts, the only ones with a
    firmware node) and the vehicle's top speed on flat ground from its own plant models
    (``plant.top_speed``: full-throttle drive force equal to the road load)."""
    from plant.top_speed import flat_top_speed_mps

    top = flat_top_speed_mps(tree)
    physical = "the vehicle's top speed on flat ground (full-throttle drive force = road load)"
    if tree.plant.layout != "scooter":
        return top, physical
    fw = tree.firmware
    limit = fw.speed_limit_mps - fw.target_limit_margin_mps
    if limit <= top:
        return limit, "the firmware's speed limit (firmware.speed_limit_mps less " \
                      "target_limit_margin_mps)"
    return top, physical


def pinned_ref(kind: str, ref: str) -> str:
    """What loads ``ref`` (read as :func:`_read` reads it) again from anywhere: a built-in's
    name, else the file's absolute path."""
    return ref if is_builtin(kind, ref) else str(Path(ref).resolve())


def scenario_ref(scenario: Scenario) -> str:
    """What loads ``scenario`` again from anywhere: a built-in's name, else its file's
    absolute path (kept in a run's summary.json, so a replay of its log finds it; the vehicle
    it rode is ``scenario.vehicle_ref``, kept beside it)."""
    where = scenario.source
    if "/" not in where and (DATA / "scenarios" / where).is_file():
        return where[:-len(".toml")] if where.endswith(".toml") else where
    return str(Path(where).resolve())


def require_can_path(scenario: Scenario, where: str = "over CAN (run, node)",
                     vehicle_option: Optional[str] = None) -> None:
    """Refuse a vehicle whose plant the bus nodes cannot build (a study-only layout);
    ``where`` says what needs them. The error names ``--vehicle`` where the vehicle came from
    it (``vehicle_option``, the option's value), else the scenario that names it."""
    layout = scenario.tree.plant.layout
    if layout != "scooter":
        raise UserError(f"vehicle {scenario.vehicle!r} has plant.layout = {layout!r}: only "
                        f"'scooter' layouts ride {where}; ride its [[phase]] or profile "
                        "scenarios with `regen-hil sil`, its studies with `regen-hil reproduce`",
                        f"--vehicle {vehicle_option}" if vehicle_option else scenario.source)


def _negative_seed(seed: int) -> str:
    return f"Python's random seeds with its absolute value: {seed} would ride seed {-seed}'s noise"


#: A scenario's top-level keys, as README's example gives them (``[[phase]]`` and ``[set]`` are
#: tables), and a vehicle file's.
SCENARIO_ORDER = {"name": "", "description": "", "vehicle": "", "seed": "", "duration_s": "",
                  "profile": "", "target_speed": "", "cycle_fit": "", "phase": "[[phase]]",
                  "set": "[set]"}
SCENARIO_KEYS = set(SCENARIO_ORDER)
VEHICLE_KEYS = {"name": "", "description": "", "firmware": "[firmware]", "plant": "[plant]"}


def _unknown_key(data: dict[str, Any], key: str, known: dict[str, str], has: str, at: str,
                 plain: str = "key") -> UserError:
    """A misspelt top-level key of a scenario or vehicle file (``known``: each key and how a
    table is written, "" for a plain key): a table is a section, anything else a ``plain``
    (key, or a scenario's field), with the known one it most likely misspells and every one
    there is."""
    value = data[key]
    array = isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)
    what = (f"section [[{key}]]" if array else f"section [{key}]" if isinstance(value, dict)
            else f"{plain} {key!r}")
    near = close_match(key, known, cutoff=0.7)
    hint = "" if near is None else f"did you mean {known[near] or near}? "
    keys = [spelt or name for name, spelt in known.items()]
    return UserError(f"unknown {what} ({hint}{has} {', '.join(keys[:-1])} and {keys[-1]})", at)


def _where_set(origin: dict[str, str], field: str, message: str) -> str:
    """Where the value a cross-field check refused was set: of the parameters the message
    names (``field``, dotted names, or the bare names firmware's checks use), the one set last
    (the change that broke the pair); "" if none was set by the user."""
    words = set(re.findall(r"[\w.]+", message))
    named = [at for name, at in origin.items()
             if name == field or name in words or name.rsplit(".", 1)[-1] in words]
    return named[-1] if named else ""


def validate_where(tree: Tree, origin: dict[str, str],
                   codec: Optional[Callable[[], Codec]] = None) -> None:
    """The cross-field checks (:func:`hil.params.validate`, with its ``codec``); an error names
    where the value it refused was set (``origin``: parameter -> FILE:LINE or ``--set ...``)."""
    try:
        validate(tree, codec)
    except UserError as exc:
        at = _where_set(origin, exc.field, exc.message)
        changed = [name for name, where in origin.items() if where == at]
        hint = ""
        if at and exc.field in origin and exc.field not in changed:
            # both sides of the pair were given: "set it too" would be no advice
            hint = f" ({exc.field} is set at {origin[exc.field]})"
        elif at and exc.field not in changed:
            hint = _also_set(tree, exc.field, exc.message)
        _refuse_at(at, exc.message + hint, exc.field)


def _also_set(tree: Tree, field: str, message: str) -> str:
    """What to do where a cross-field rule refuses ``field`` for a change to another parameter
    it names (max_regen_current_a=8 under the default target_max_regen_a 10): set ``field``
    too, to the first value of the rule's other parameters that passes every check, where one
    does; "" where the message already says what to do."""
    if not field or re.search(r"; (?:set|use) ", message):
        return ""
    section = field.rsplit(".", 1)[0]
    for word in dict.fromkeys(re.findall(r"[A-Za-z_][\w.]*", message)):
        name = word if word.split(".")[0] in Tree._fields else f"{section}.{word}"
        value: Any = tree
        for part in name.split("."):
            value = getattr(value, part, None) if hasattr(value, "_fields") else None
        if name == field or value is None or hasattr(value, "_fields"):
            continue
        try:
            validate(set_param(tree, field, value, parse_text=False))
        except UserError:
            continue
        shown = f"{value:g}" if isinstance(value, float) else value
        return f"; set {field} too (e.g. {field}={shown})"
    return f"; set {field} too"


def _refuse_at(at: str, message: str, field: str) -> None:
    """Raise ``message`` at ``at``, where a value was set: FILE:LINE, or a ``--set`` argument,
    which leads the message (a command line has no line number)."""
    if at.startswith("--set "):
        raise UserError(f"{at}: {message}", field=field) from None
    raise UserError(message, at, field) from None


def _refuse_layout_change(tree: Tree, vehicle: str, layout: str,
                          origin: dict[str, str]) -> None:
    """plant.layout belongs to the vehicle: its parts and laws (the scooter's firmware and
    bank, a study car's wheel, tyre and loops) come with it, so a scenario cannot switch it
    (the m365 as a single_wheel car rode a nonsense car to "completed")."""
    if tree.plant.layout == layout:
        return
    wanted = tree.plant.layout
    fits = [name for name in builtin_names("vehicles")
            if load_vehicle(name)[1].plant.layout == wanted]
    _refuse_at(origin["plant.layout"],
               f"plant.layout: the vehicle's own ({vehicle} is a {layout!r} "
               "vehicle; a layout's parts and laws come with its vehicle): choose a "
               f"{wanted!r} vehicle with the scenario's vehicle field "
               f"({', '.join(fits) or 'none is built in'})", "plant.layout")


def _refuse_unread(tree: Tree, names: list[str], origin: dict[str, str],
                   profile_ride: bool) -> None:
    """A parameter set by ``[set]`` or ``--set`` that this ride never reads is an error: an
    ice tyre for the study plants gave a dry-road scooter ride, a go-kart study switch left
    the kart's regeneration on, each recorded as if applied. ``profile_ride``: the scenario
    rides a profile (else [[phase]] levers)."""
    for name in names:
        message = _unread(tree, name.split("."), profile_ride)
        if message is not None:
            _refuse_at(origin[name], f"{name}: {message}", name)


def refused_as_is(tree: Tree, name: str) -> Optional[str]:
    """Why ``--set name=...`` is refused on ``tree`` as it stands (no ride of it, [[phase]] or
    profile, reads the parameter: ``_unread``'s reason for a [[phase]] ride; plant.layout is
    the vehicle's own, ``_refuse_layout_change``); None if a ride may read it."""
    if name == "plant.layout":
        return "the vehicle's own: a scenario picks another layout by its vehicle field"
    parts = name.split(".")
    reason = _unread(tree, parts, False)
    if reason is None or _unread(tree, parts, True) is not None:
        return reason
    if rides_no_profile(tree):  # read on a profile ride, which this vehicle never rides
        return (f"{reason}; and this vehicle rides no profile (plant.study.brake_slip_control "
                "= true: set it false too)")
    return None


def rides_no_profile(tree: Tree) -> bool:
    """A study plant with no loop to follow a profile (the HEV braking study's slip control):
    it rides [[phase]] levers only (``studies.profile_ride.require_profile_ride``)."""
    return tree.plant.layout == "single_wheel" and tree.plant.study.brake_slip_control


#: What each coast-regen law reads (``firmware.controller``'s coast target), and the law a
#: firmware parameter is read under alone (below ``firmware.``): the others ignore it.
REGEN_LAW_READS = {
    "kers": "firmware.kers_level and coast_regen_weak_a, coast_regen_medium_a, "
            "coast_regen_strong_a",
    "constant_fraction": "firmware.coast_fraction, coast_fraction_min_speed_mps and "
                         "coast_fraction_resume_band_mps",
    "target_decel": "firmware.coast_decel_level, coast_decel_low_mps2 and "
                    "coast_decel_high_mps2"}
REGEN_LAW_OF = {
    **{name: "kers" for name in ("kers_level", "coast_regen_weak_a", "coast_regen_medium_a",
                                 "coast_regen_strong_a")},
    **{name: "constant_fraction" for name in ("coast_fraction", "coast_fraction_min_speed_mps",
                                              "coast_fraction_resume_band_mps")},
    **{name: "target_decel" for name in ("coast_decel_level", "coast_decel_low_mps2",
                                         "coast_decel_high_mps2")}}

#: The split strategies that read a firmware parameter (below ``firmware.``) that only some
#: read (``firmware.split.READS``, what the controller passes each): the others ignore it.
SPLIT_MODES_OF = {name: tuple(mode for mode in SPLIT_MODES if name in SPLIT_READS[mode])
                  for own in SPLIT_READS.values() for name in own}


def _split_unread(tree: Tree, name: str) -> Optional[str]:
    """Why the split strategy of ``tree`` never reads ``firmware.<name>``; None if it may."""
    readers = SPLIT_MODES_OF.get(name)
    chosen = tree.firmware.split_mode
    if readers is None or chosen in readers:
        return None
    own = SPLIT_READS[chosen]
    reads = (f"which reads firmware.{', '.join(own[:-1])} and {own[-1]}" if own else
             "which commands nothing and reads none of the strategies' parameters")
    either = " or ".join(filter(None, (", ".join(map(repr, readers[:-1])), repr(readers[-1]))))
    return (f"read only with firmware.split_mode = {either}; this ride's strategy is "
            f"{chosen!r}, {reads} (set firmware.split_mode too)")


def _unread(tree: Tree, parts: list[str], profile_ride: bool) -> Optional[str]:
    """Why a ride of ``tree`` (a profile ride if ``profile_ride``, else a [[phase]] ride) never
    reads the parameter ``parts`` (dotted name split); None if it may (``plant.config.
    SCOOTER_UNUSED(_FIELDS)``, ``STUDY_UNUSED(_FIELDS)``, ``BATTERY_FIELDS``, and the
    conditions below on the final tree and the ride's kind: a scooter's ``plant.rider`` is the
    profile follower's, a single_wheel car's speed loop and slip controller likewise)."""
    layout = tree.plant.layout
    section = parts[1] if len(parts) > 2 else ""
    if layout != "scooter":
        if parts[0] == "firmware":
            return (f"a {layout}-layout ride does not read firmware.* (no scooter firmware: "
                    "its controller is the study's law, set in plant.study)")
        if section in STUDY_UNUSED.get(layout, ()):
            owner = ("the single_wheel layout's: the two_axle car's wheels are rigid"
                     if section in STUDY_UNUSED["two_axle"] and section not in
                     STUDY_UNUSED["single_wheel"] else "the scooter layout's")
            return f"a {layout}-layout ride does not read plant.{section} ({owner})"
        if section == "study" and parts[2] in REPRODUCE_ONLY:
            return ("read only by `regen-hil reproduce`'s own cases, not by a sil ride (its "
                    "[[phase]] levers, or a profile fitted by the scenario's cycle_fit)")
        if parts[1:] == ["vehicle", "drag_area_m2"]:
            return ("a study-layout ride does not read it: its drag is plant.axles."
                    "drag_coefficient x plant.axles.frontal_area_m2")
        whose = STUDY_UNUSED_FIELDS.get(layout, {}).get(".".join(parts[1:]))
        if parts[0] == "plant" and whose is not None:
            return f"a {layout}-layout ride does not read it ({whose})"
        if section == "battery" and parts[2] in BATTERY_FIELDS["ecm"]:
            if layout == "single_wheel" and tree.plant.battery.model != "constant_voltage":
                return (f"a single_wheel-layout ride with plant.battery.model = "
                        f"{tree.plant.battery.model!r} reads a stiff supply at plant.dc_machine."
                        "supply_v (energy_capacity_wh, initial_soc_pct), not the ecm pack")
            source = (", ".join(BATTERY_FIELDS["constant_voltage"]) if layout == "single_wheel"
                      else "constant_ocv_v, energy_capacity_wh")
            return (f"a study-layout ride's battery is the constant-voltage source ({source}), "
                    "not the ecm pack")
        if layout == "single_wheel":
            return _single_wheel_unread(tree, parts, profile_ride)
        if parts[1:3] == ["study", "coast_low_decel_mps2"] and tree.plant.study.coast_mode != "LOW":
            return ("read only with plant.study.coast_mode = 'LOW' (this ride's mode is "
                    f"{tree.plant.study.coast_mode!r}: plant.study.coast_high_decel_mps2)")
        if parts[1:3] == ["study", "coast_high_decel_mps2"] and \
                tree.plant.study.coast_mode != "HIGH":
            return ("read only with plant.study.coast_mode = 'HIGH' (this ride's mode is "
                    f"{tree.plant.study.coast_mode!r}: plant.study.coast_low_decel_mps2)")
        return None
    law = REGEN_LAW_OF.get(".".join(parts[1:])) if parts[0] == "firmware" else None
    if law is not None and tree.firmware.regen_law != law:
        ridden = tree.firmware.regen_law
        return (f"read only with firmware.regen_law = {law!r}; this ride's law is {ridden!r}, "
                f"which reads {REGEN_LAW_READS[ridden]} (set firmware.regen_law too)")
    if parts[0] == "firmware" and len(parts) == 2:
        split_reason = _split_unread(tree, parts[1])
        if split_reason is not None:
            return split_reason
    if parts[0] != "plant" or not section:
        return None
    if section in SCOOTER_UNUSED:
        hint = {"tyre": "; the scooter's front tyre is plant.tyre_slip",
                "axles": "; the scooter's drag is plant.vehicle.drag_area_m2",
                "study": "; the go-kart's study equations read the firmware's law too: "
                         "firmware.coast_fraction switches its regeneration"}.get(section, "")
        return (f"a scooter-layout ride does not read plant.{section} (a part of the "
                f"single_wheel and two_axle layouts{hint})")
    whose = SCOOTER_UNUSED_FIELDS.get(".".join(parts[1:]))
    if whose is not None:
        return f"a scooter-layout ride does not read it ({whose})"
    if section == "rider" and not profile_ride:  # plant.rider.SpeedFollower's, not PhaseRider's
        return ("read only on a profile ride (the rider who follows the profile, on a "
                "target_speed ride too): a [[phase]] ride's levers are open-loop")
    if section == "tyre_slip" and parts[2] != "enabled" and not tree.plant.tyre_slip.enabled:
        return ("has no effect while plant.tyre_slip.enabled is false (set "
                "plant.tyre_slip.enabled=true too)")
    if section == "bank" and parts[2] != "enabled" and not tree.plant.bank.enabled:
        return ("has no effect while plant.bank.enabled is false (no ionistor bank: set "
                "plant.bank.enabled=true too)")
    model = tree.plant.battery.model
    other = [m for m in BATTERY_FIELDS if m != model]
    if section == "battery" and other and parts[2] in BATTERY_FIELDS[other[0]]:
        return (f"the battery is plant.battery.model = {model!r}; this is the "
                f"{other[0]} model's parameter (set plant.battery.model too)")
    return None


def _single_wheel_unread(tree: Tree, parts: list[str], profile_ride: bool) -> Optional[str]:
    """What a single_wheel ride reads only under a condition on the final tree or the
    scenario's kind (``hil.studies.phase_ride``, ``profile_ride``, ``plant.single_wheel``,
    ``plant.top_speed``): the battery model decides between the constant-voltage source and a
    stiff supply at dc_machine.supply_v, the tyre model between a surface's set and Pacejka's
    factors; the speed loop rides only a profile, the slip controller only [[phase]] levers
    with study.brake_slip_control (a profile on a slip-controlled preset is refused as such,
    by ``profile_ride.require_profile_ride``)."""
    p = tree.plant
    name = ".".join(parts[1:])
    cv = p.battery.model == "constant_voltage"
    if name in ("battery.constant_ocv_v", "battery.internal_resistance_ohm",
                "battery.soc_by") and not cv:
        return ("read only with plant.battery.model = 'constant_voltage': with "
                f"{p.battery.model!r} a single_wheel-layout ride's battery is a stiff supply at "
                "plant.dc_machine.supply_v (set plant.battery.model too)")
    if name == "dc_machine.supply_v" and cv:
        return ("read only with a plant.battery.model other than 'constant_voltage' (a stiff "
                "supply at this voltage): this ride's battery is plant.battery.constant_ocv_v "
                "behind internal_resistance_ohm")
    if parts[1] == "tyre" and parts[2].startswith("pacejka_") and p.tyre.model != "pacejka":
        return (f"read only with plant.tyre.model = 'pacejka': the tyre is {p.tyre.model!r}, "
                "its curve plant.tyre.surface's set (set plant.tyre.model too)")
    if name == "tyre.surface" and p.tyre.model == "pacejka":
        return ("read only with plant.tyre.model = 'burckhardt' or 'hev': the 'pacejka' tyre's "
                "curve is plant.tyre.pacejka_b .. pacejka_e as given")
    if parts[1] == "study" and parts[2] in SPEED_LOOP_FIELDS and not profile_ride:
        return ("read only on a profile ride (the EV study's PI speed loop follows the "
                "profile): a [[phase]] ride's levers are open-loop")
    if parts[1] == "study" and parts[2] in SLIP_CONTROL_FIELDS and \
            not p.study.brake_slip_control:
        if profile_ride:
            return ("read only on a [[phase]] ride with plant.study.brake_slip_control = true "
                    "(the slip controller): a profile ride follows its profile with the speed "
                    "loop, plant.study.speed_kp_nm_per_mps and speed_ki_nm_per_m")
        return ("read only with plant.study.brake_slip_control = true (the slip controller on "
                "the brake pedal; set it too)")
    return None


def load_scenario(ref: str, overrides: tuple[str, ...] = (), duration_s: Optional[float] = None,
                  seed: Optional[int] = None, vehicle: Optional[str] = None,
                  codec: Optional[Callable[[], Codec]] = None) -> Scenario:
    """Load a scenario and apply ``--set`` overrides; raises UserError on any bad input.
    ``vehicle`` (``--vehicle``: a built-in's name or a path from the working folder) rides in
    place of the scenario's own vehicle, checked as the scenario's own would be. ``codec``:
    the DBC codec its checks take (:func:`hil.params.dbc_codec`; a sweep's check shares one)."""
    text, where = _read("scenarios", ref, ".toml")
    data = _toml(text, where)
    unknown = sorted(set(data) - SCENARIO_KEYS)
    if unknown and set(unknown) <= set(Tree._fields):
        raise UserError(f"a vehicle file, not a scenario (it has [{unknown[0]}]; a scenario names "
                        "its vehicle and a profile or [[phase]] rows): give it as --vehicle, or "
                        "name it in a scenario's vehicle = ...",
                        f"{where}:{line_of(text, unknown[0])}")
    if unknown:
        raise _unknown_key(data, unknown[0], SCENARIO_ORDER, "a scenario has",
                           f"{where}:{line_of(text, unknown[0])}", "field")
    vehicle_ref = said_vehicle = data.get("vehicle", "m365-bench")
    if not isinstance(vehicle_ref, str):
        raise UserError("field vehicle must be a preset name or a path",
                        f"{where}:{line_of(text, 'vehicle')}")
    # a file in the working folder is "./s.toml" here: "s.toml" alone may name a built-in's
    beside = where if is_builtin("scenarios", ref) or "/" in where else f"./{where}"
    vehicle_ref = (vehicle if vehicle is not None else
                   ref_beside(vehicle_ref, beside, "vehicles"))
    origin: dict[str, str] = {}
    try:
        vehicle_name, tree = load_vehicle(vehicle_ref, origin)
        from_vehicle = dict(origin)
        from_layout = tree.plant.layout
    except UserError as exc:
        if exc.where:
            raise
        if vehicle is not None:
            raise UserError(f"--vehicle {vehicle}: {exc}") from None
        if isinstance(exc, NoSuchFile):  # named as the scenario says it, and where looked for
            exc = UserError(unknown_ref("vehicles", said_vehicle, exc.path))
        raise UserError(f"field vehicle: {exc}", f"{where}:{line_of(text, 'vehicle')}") from None
    table = data.get("set", {})
    if not isinstance(table, dict):
        raise UserError("[set] must be a table", f"{where}:{line_of(text, 'set')}")
    assigned: list[tuple[int, str]] = []
    own_step_s = tree.plant.step_s  # the vehicle's own, before [set] and --set
    tree = _apply(tree, table, text, where, True, origin, assigned)
    for assignment in overrides:
        param, value = parse_assignment(assignment)
        try:
            tree = set_param(tree, param, value)
        except UserError as exc:
            raise UserError(f"--set {assignment}: {exc}") from None
        origin.pop(param, None)
        origin[param] = f"--set {assignment}"
    _refuse_layout_change(tree, vehicle_name, from_layout, origin)
    validate_where(tree, origin, codec)
    _refuse_unread(tree, [n for n in origin if from_vehicle.get(n) != origin[n]], origin,
                   "profile" in data)

    profile = None
    phases: tuple[Phase, ...] = ()
    fitted = ""
    if "profile" in data and "phase" in data:
        raise UserError(f"field profile: give either profile or [[phase]] (line "
                        f"{line_of(text, 'phase')}), not both",
                        f"{where}:{line_of(text, 'profile')}")
    if "profile" in data:
        prof_ref = data["profile"]
        if not isinstance(prof_ref, str):
            raise UserError("field profile must be a name or a CSV path",
                            f"{where}:{line_of(text, 'profile')}")
        said_profile, prof_ref = prof_ref, ref_beside(prof_ref, beside, "profiles")
        try:
            profile = load_profile(prof_ref)
        except UserError as exc:
            if exc.where:
                raise
            if isinstance(exc, NoSuchFile):
                exc = UserError(unknown_ref("profiles", said_profile, exc.path))
            raise UserError(f"field profile: {exc}", f"{where}:{line_of(text, 'profile')}") from None
        natural = profile.duration_s
        fit = data.get("cycle_fit", "clip")
        if fit not in ("clip", "scale"):
            raise UserError("field cycle_fit must be \"clip\" or \"scale\"",
                            f"{where}:{line_of(text, 'cycle_fit')}")
        top, limit = profile_limit(tree)  # the fit follows, once the ride's length is known
    elif "phase" in data:
        if "cycle_fit" in data:  # it fits a profile; on [[phase]] levers it did nothing
            raise UserError("field cycle_fit needs a profile (it fits a profile to the vehicle; "
                            "[[phase]] levers are open-loop)",
                            f"{where}:{line_of(text, 'cycle_fit')}")
        phases = _phases(data["phase"], text, where)
        natural = sum(p.duration_s for p in phases)
    else:
        raise UserError("a scenario needs a profile or [[phase]] tables", where)

    scenario_seed = data.get("seed", 1)
    if not isinstance(scenario_seed, int) or isinstance(scenario_seed, bool):
        raise UserError("field seed must be an integer", f"{where}:{line_of(text, 'seed')}")
    # Python's random takes -4 as 4: a negative seed rode another seed's sensor noise
    if scenario_seed < 0:
        raise UserError(f"field seed must be 0 or more, got {scenario_seed} "
                        f"({_negative_seed(scenario_seed)})",
                        f"{where}:{line_of(text, 'seed')}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise UserError(f"--seed {seed}: must be a whole number, 0 or more")  # a fixture's seed=
    if seed is not None and seed < 0:
        raise UserError(f"--seed {seed}: must be 0 or more ({_negative_seed(seed)})")
    target_speed = data.get("target_speed", False)
    if not isinstance(target_speed, bool) or (target_speed and profile is None):
        raise UserError("field target_speed must be true or false, and needs a profile",
                        f"{where}:{line_of(text, 'target_speed')}")
    if target_speed and tree.plant.layout != "scooter":  # no firmware node to send it to
        raise UserError(f"field target_speed: vehicle {vehicle_name!r} rides on the "
                        f"{tree.plant.layout} study plant, with no scooter firmware to send "
                        "SPEED_TARGET to (the study's own closed loop follows its profile): "
                        "remove target_speed", f"{where}:{line_of(text, 'target_speed')}")
    length = data.get("duration_s", natural)
    if not isinstance(length, (int, float)) or isinstance(length, bool) or \
            not 0 < length < math.inf:  # the file's own, checked even when --duration overrides it
        raise UserError(f"field duration_s must be a positive number of seconds, got "
                        f"{toml_value(length)}",
                        f"{where}:{line_of(text, 'duration_s')}" if "duration_s" in data else where)
    step_s, step = ((tree.firmware.control_period_s, "the firmware's control_period_s")
                    if tree.plant.layout == "scooter" else
                    (tree.plant.step_s, "the study plant's plant.step_s"))
    if duration_s is None and "duration_s" in data and length < step_s:  # as --duration's
        raise UserError(f"field duration_s: {length!r} s is shorter than one step of this ride "
                        f"({step_s:g} s, {step})", f"{where}:{line_of(text, 'duration_s')}")
    if duration_s is not None:
        if not isinstance(duration_s, (int, float)) or not 0 < duration_s < math.inf:
            raise UserError(f"--duration {duration_s!r}: duration must be a positive number "
                            "of seconds")
        length = duration_s
        refuse_under_one_step(duration_s, step_s, step)
    # A scooter ride's length of no whole number of periods rides the whole periods with a
    # note saying so (``hil.report``); a study ride's is refused, as is a phase on either.
    given = "" if tree.plant.layout == "scooter" else (
        "--duration" if duration_s is not None else "duration_s" if "duration_s" in data else "")
    _refuse_part_steps(phases, text, where, float(length), step_s, step, given)
    _refuse_step_count(float(length), tree.plant.step_s, own_step_s, origin,
                       "--duration" if duration_s is not None else
                       "field duration_s" if "duration_s" in data else "",
                       f"{where}:{line_of(text, 'duration_s')}" if "duration_s" in data
                       and duration_s is None else where)
    if profile is not None:
        profile, fitted = fit_profile(profile, top, fit, limit, float(length))
    if length > natural:  # --duration's, or the file's own duration_s (said as --duration's)
        after = ("the rider releases both levers" if phases else
                 "the profile holds its last speed and grade")
        given = "--duration" if duration_s is not None else "duration_s"
        what = "scenario's" if duration_s is not None else "profile's" if profile else "phases'"
        fitted = "; ".join(x for x in (fitted, (
            f"{given} {length:g} s is longer than the {what} {natural:g} s: "
            f"after its end {after}")) if x)
    refuse_non_text_description(data, text, where, "scenario")
    name = data.get("name")
    if name is None:  # the file's name, made safe for a folder name
        name = re.sub(r"[^A-Za-z0-9._-]+", "-", Path(where).stem).strip(".-_") or "scenario"
    elif not isinstance(name, str) or not SAFE_NAME.fullmatch(name):
        raise UserError("field name: a folder name (no '/' or '\\', not starting with '.' or a "
                        f"space; it names the output folder), got {name!r}",
                        f"{where}:{line_of(text, 'name')}")
    return Scenario(
        name=name,
        source=where,
        vehicle=vehicle_name,
        vehicle_ref=pinned_ref("vehicles", vehicle_ref),
        seed=seed if seed is not None else scenario_seed,
        tree=tree,
        profile=profile,
        phases=phases,
        duration_s=float(length),
        overrides=tuple(overrides),
        target_speed=target_speed,
        profile_fit=fitted,
        scenario_set=tuple(a for _, a in sorted(assigned, key=lambda la: la[0])),
    )
