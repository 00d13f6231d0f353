"""``regen-hil dbc check``: lint a DBC file and print its worst-case bus load.

Each problem names the file and the line it is on, as a compiler does (``FILE:LINE: text``),
so an editor jumps to it; problems of the whole file (bus load, a missing message) name the
file alone.
"""

from __future__ import annotations

import contextlib
import logging
import re
from pathlib import Path
from typing import Iterator, NamedTuple, Optional

import cantools

from . import schedule
from .errors import UserError
from .recorder import BITRATE_BPS, bus_load_pct, frame_bits

MAX_LOAD_PCT = 50.0
MAX_CONTROL_PERIOD_MS = 2  # the control loop runs at 500 Hz or faster


class LoadRow(NamedTuple):
    name: str
    frame_id: int
    dlc: int
    cycle_ms: float  # as sent: the DBC's GenMsgCycleTime, or what the control period makes it
    bits: int
    load_pct: float  # 0 for a message sent on event only or one whose cycle is missing
    cycle_missing: bool = False  # a cyclic message without a cycle time: its load is unknown
    extended: bool = False  # a 29-bit id (80 + 10 n bits a frame)


def id_text(frame_id: int, extended: bool) -> str:
    """A frame id as the check writes it: 0x110 for an 11-bit id, 0x00000110 for a 29-bit one
    (so two of one number are told apart)."""
    return f"0x{frame_id:08X}" if extended else f"0x{frame_id:03X}"


class CheckResult(NamedTuple):
    problems: list[str]
    rows: list[LoadRow]
    total_load_pct: float
    bitrate_bps: int = BITRATE_BPS  # the DBC's Baudrate, or 500 kbit/s where it gives none
    bitrate_given: bool = False  # whether the DBC gives a Baudrate
    database: Optional[cantools.database.can.Database] = None  # the strict load, if it loaded
    # The problems that make the file unusable as a CAN database at all (names or ids written
    # twice, what the strict load refuses, frames longer than classic CAN, no messages), as
    # opposed to this project's conventions (cycle times, E2E layout, units, the bus load).
    structural: tuple[str, ...] = ()
    control_period_s: Optional[float] = None  # the load is at this control period's schedule


def raw_ends(signal: cantools.database.can.Signal) -> tuple[int, int]:
    """The lowest and highest raw value a signal's field holds (two's complement if signed)."""
    if signal.is_signed:
        return -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    return 0, (1 << signal.length) - 1


def raw_range(signal: cantools.database.can.Signal) -> tuple[float, float]:
    """The physical values of the field's raw ends, lowest first."""
    ends = [float(r) * float(signal.scale) + float(signal.offset) for r in raw_ends(signal)]
    return min(ends), max(ends)


class _Block(NamedTuple):
    """One ``BO_`` block of the DBC text: its id as the file writes it, name, line and the lines
    of its signals by name (a list: a name can be written twice)."""

    frame_id: int
    name: str
    line: int
    signals: dict[str, list[int]]


class _Lines:
    """Where each message, signal and cycle time is defined in the DBC text (1-based lines, as
    an editor counts them). Ids are the ids as the file writes them: an extended id carries
    bit 31 (:func:`dbc_id`)."""

    _BO = re.compile(r"^BO_\s+(\d+)\s+(\w+)")
    _SG = re.compile(r"^\s+SG_\s+(\w+)")
    _CYCLE = re.compile(r'^BA_\s+"GenMsgCycleTime"\s+BO_\s+(\d+)\s')
    _START = re.compile(r'^BA_\s+"GenSigStartValue"\s+SG_\s+(\d+)\s+(\w+)\s')
    _KEYWORD = re.compile(r"^[A-Z][A-Z_]*\b")  # a top-level DBC section ends a message block
    #: An attribute's assignment and its object: the network, a node, message, signal or
    #: environment variable.
    _BA = re.compile(r'^BA_\s+"(\w+)"\s+(?:(BU_)\s+(\w+)|(BO_)\s+(\d+)|(SG_)\s+(\d+)\s+(\w+)'
                     r'|(EV_)\s+(\w+))?')

    def __init__(self, text: str) -> None:
        self.blocks: list[_Block] = []
        self.cycle: dict[int, int] = {}
        self.start: dict[tuple[int, str], int] = {}  # (id, signal): its GenSigStartValue line
        #: (attribute, object kind, object...): the lines assigning it, in order (cantools
        #: keeps the last; the cycle and start lines above are the last too).
        self.assigned: dict[tuple[str, ...], list[int]] = {}
        current: Optional[_Block] = None
        for number, line in enumerate(text.split("\n"), 1):
            if m := self._BO.match(line):
                current = _Block(int(m.group(1)), m.group(2), number, {})
                self.blocks.append(current)
            elif current is not None and (m := self._SG.match(line)):
                current.signals.setdefault(m.group(1), []).append(number)
            elif m := self._BA.match(line):
                key = tuple(g for g in m.groups() if g is not None)
                self.assigned.setdefault(key, []).append(number)
                if c := self._CYCLE.match(line):
                    self.cycle[int(c.group(1))] = number
                elif c := self._START.match(line):
                    self.start[(int(c.group(1)), c.group(2))] = number
                current = None
            elif self._KEYWORD.match(line):
                current = None

    def message_id_line(self, frame_id: int) -> int:
        """The line of the first ``BO_`` with this id (0 if none)."""
        return next((b.line for b in self.blocks if b.frame_id == frame_id), 0)


def dbc_id(msg: cantools.database.can.Message) -> int:
    """The id as a DBC file writes it: bit 31 set for an extended frame."""
    return msg.frame_id | 0x80000000 if msg.is_extended_frame else msg.frame_id


@contextlib.contextmanager
def _quiet_cantools() -> Iterator[None]:
    """Keep cantools' log lines (``Overwriting message ...``) off stderr while it loads: the
    check reports what they are about itself, with the file and line."""
    logger = logging.getLogger("cantools")
    handler = logging.NullHandler()
    propagate = logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def _load(path: Path, strict: bool):
    with _quiet_cantools():
        return cantools.database.load_file(str(path), strict=strict)


def _duplicates(db: cantools.database.can.Database, blocks: list[Optional[_Block]],
                ) -> list[tuple[int, str]]:
    """(line, text) for each frame id, message name or signal name (within its message) that is
    written a second time. cantools' strict load lets the first two through (the later message
    silently replaces the earlier in its id and name look-ups) and calls the third an overlap."""
    found: list[tuple[int, str]] = []
    by_id: dict[int, int] = {}
    by_name: dict[str, int] = {}

    def line(i: int) -> int:
        block = blocks[i]
        return block.line if block else 0

    for i, msg in enumerate(db.messages):
        where = f"{msg.name} ({id_text(msg.frame_id, msg.is_extended_frame)})"
        if (first := by_id.setdefault(dbc_id(msg), i)) != i:
            other = db.messages[first]
            found.append((line(i), f"{where}: frame id "
                                   f"{id_text(msg.frame_id, msg.is_extended_frame)} already "
                                   f"belongs to {other.name} (line {line(first)})"))
        if (first := by_name.setdefault(msg.name, i)) != i:
            earlier = db.messages[first]
            found.append((line(i), f"{where}: message name {msg.name} is already used by "
                                   f"{id_text(earlier.frame_id, earlier.is_extended_frame)} "
                                   f"(line {line(first)})"))
        block = blocks[i]
        seen: dict[str, int] = {}
        for sig in msg.signals:
            n = seen[sig.name] = seen.get(sig.name, 0) + 1
            if n > 1:
                at = block.signals.get(sig.name, []) if block else []
                found.append((at[n - 1] if len(at) >= n else line(i),
                              f"{where}: signal {sig.name} is defined twice"
                              + (f" (first at line {at[0]})" if at else "")))
    return found


def _dbc_id_text(dbc_frame_id: int) -> str:
    """``id_text`` of an id as a DBC writes it (bit 31 set: a 29-bit id)."""
    return id_text(dbc_frame_id & 0x1FFFFFFF, bool(dbc_frame_id & 0x80000000))


def _assigned_twice(db: cantools.database.can.Database, lines: _Lines
                    ) -> list[tuple[int, str]]:
    """(line, text) for each ``BA_`` that assigns an attribute to an object (the network, a
    node, message or signal) a second time: cantools keeps the later value without a word."""
    names = {dbc_id(m): m.name for m in db.messages}
    found = []
    for key, at in lines.assigned.items():
        name, kind, *obj = key + ("",) if len(key) == 1 else key
        if kind == "BO_":
            what = f"{names.get(int(obj[0]), 'message')} ({_dbc_id_text(int(obj[0]))})"
        elif kind == "SG_":
            what = (f"{names.get(int(obj[0]), 'message')} ({_dbc_id_text(int(obj[0]))}) "
                    f"signal {obj[1]}")
        elif kind:
            what = f"{'node' if kind == 'BU_' else 'environment variable'} {obj[0]}"
        else:
            what = "the network"
        for line in at[1:]:
            found.append((line, f"{what}: attribute {name} assigned again (first at line "
                                f"{at[0]}); cantools keeps the later value"))
    return found


def _line_named(blocks: list[_Block], text: str) -> int:
    """The line of the first signal, else message, that ``text`` names (0 if none): where a
    cantools error such as 'The signal X does not fit in message Y.' points."""
    words = set(re.findall(r"\w+", text))
    for block in blocks:
        if block.name in words:
            for name, at in block.signals.items():
                if name in words and at:
                    return at[0]
            return block.line
    return 0


def _signal_line(block: Optional[_Block], name: str, default: int) -> int:
    at = block.signals.get(name) if block else None
    return at[0] if at else default


def signal_line(text: str, message: str, signal: str) -> int:
    """The line of ``signal``'s ``SG_`` in the first ``BO_`` block named ``message`` of the DBC
    ``text``, else that block's line, else 0."""
    block = next((b for b in _Lines(text).blocks if b.name == message), None)
    return _signal_line(block, signal, block.line if block else 0)


def usable_database(path: Path, consequence: str = "") -> cantools.database.can.Database:
    """The DBC's strict load, if it is a usable CAN database (``check``'s structural problems:
    the project's conventions, cycle times, E2E layout, are not asked); else UserError with the
    first problem (``FILE:LINE: text``), how many more ``regen-hil dbc check`` lists, and
    ``consequence`` ("; no C files written")."""
    result = check(path)
    if result.structural or result.database is None:
        problems = list(result.structural) or result.problems
        more = len(problems) - 1
        raise UserError(problems[0] + (
            f" (and {more} more: regen-hil dbc check {path})" if more else "") + consequence)
    return result.database


def check(path: Path, control_period_s: Optional[float] = None,
          database: Optional[cantools.database.can.Database] = None) -> CheckResult:
    """All problems found in the file (empty when clean), each ``FILE:LINE: text`` or
    ``FILE: text``, and the load table: at the DBC's cycle times, or with ``control_period_s``
    as the nodes send at that period (``hil.schedule``: ESC_CMD, SENSOR_ADC and WHEEL_SPEED
    every period, the others every whole number of periods, which must make their cycle).

    Raises UserError when the file is missing or does not parse at all; what cantools' strict
    load refuses in a file that parses (a signal that does not fit its frame) is a problem of
    the list, at the line of what it names. ``database``: the file's strict load, where the
    caller has it already (``dbc frames --stats``: its codec's), not loaded again."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
        # The strict load first: where it loads, it is the database (parsing took 0.19 s, and
        # it was parsed twice); where it refuses the file, the lenient load is the one read.
        try:
            strict_db, strict_error = database or _load(path, strict=True), None
        except Exception as exc:  # what it refuses is a problem below; no parse: raised again
            strict_db, strict_error = None, exc
        db = strict_db if strict_db is not None else _load(path, strict=False)
    except FileNotFoundError:
        raise UserError("no such file", str(path)) from None
    except IsADirectoryError:
        raise UserError("is a folder, not a DBC file", str(path)) from None
    except OSError as exc:
        raise UserError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    except Exception as exc:  # cantools raises several types; all mean "bad file"
        reason = " ".join(str(exc).split())  # one line, whatever cantools' layout
        place = re.search(r"at line (\d+), column (\d+)", reason)
        where = f"{path}:{place.group(1)}" if place else str(path)
        raise UserError(f"cantools cannot parse it: {reason}", where) from None
    if not isinstance(db, cantools.database.can.Database):
        raise UserError("not a CAN database (give a .dbc file)", str(path))
    lines = _Lines(text)
    # The block of the file each message came from: the n-th message with an id and name is the
    # n-th BO_ block with them.
    taken: set[int] = set()
    blocks: list[Optional[_Block]] = []
    for msg in db.messages:
        index = next((j for j, b in enumerate(lines.blocks) if j not in taken
                      and (b.frame_id, b.name) == (dbc_id(msg), msg.name)), None)
        if index is not None:
            taken.add(index)
        blocks.append(lines.blocks[index] if index is not None else None)
    problems: list[str] = []

    structural: list[str] = []

    def problem(line: int, message: str, fatal: bool = False) -> None:
        problems.append(f"{path}:{line}: {message}" if line else f"{path}: {message}")
        if fatal:
            structural.append(problems[-1])

    duplicates = _duplicates(db, blocks)
    for line, message in duplicates:
        problem(line, message, fatal=True)
    if strict_error is not None and not duplicates:  # else the duplicate is what it
        reason = str(strict_error).splitlines()[0]  # tripped on: reported above
        problem(_line_named(lines.blocks, reason), f"cantools strict load: {reason}",
                fatal=True)

    for line, message in _assigned_twice(db, lines):
        problem(line, message)
    # A DBC that gives signals their start values (README: this one gives every signal one)
    # must give each: a receiver's C code starts one without it at the definition's default.
    starts = any(key[:2] == ("GenSigStartValue", "SG_") for key in lines.assigned)
    nodes = {n.name for n in db.nodes}
    bitrate, given = bitrate_bps(db)
    rows: list[LoadRow] = []
    for msg, block in zip(db.messages, blocks):
        where = f"{msg.name} ({id_text(msg.frame_id, msg.is_extended_frame)})"
        at_msg = block.line if block else 0
        if msg.is_extended_frame:
            problem(at_msg, f"{where}: extended id; this bus is 11-bit classic CAN")
        if msg.is_fd or msg.length > 8:
            problem(at_msg, f"{where}: length {msg.length} > 8, not classic CAN", fatal=True)
        if not msg.cycle_time and msg.send_type != "Event":
            problem(at_msg, f"{where}: no GenMsgCycleTime (or GenMsgSendType Event, for a "
                            "message sent on event only)")
        for sender in msg.senders:
            if sender not in nodes:
                problem(at_msg, f"{where}: sender {sender} is not a node")

        for suffix, start, length in (("CRC", 0, 8), ("Counter", 8, 4)):
            sig = next((s for s in msg.signals if s.name == f"{msg.name}_{suffix}"), None)
            if sig is None or sig.start != start or sig.length != length:
                problem(_signal_line(block, f"{msg.name}_{suffix}", at_msg),
                        f"{where}: needs {msg.name}_{suffix} at bit {start}, {length} bits "
                        "(E2E profile 1 layout)")
        for sig in msg.signals:
            at = f"{where} signal {sig.name}"
            line = _signal_line(block, sig.name, at_msg)
            if sig.minimum is None or sig.maximum is None:
                problem(line, f"{at}: no [min|max] range")
                continue
            if sig.scale == 0:  # cantools' encoder divides by it: C generator and codec raised
                problem(line, f"{at}: scale 0: every raw value is its offset {sig.offset:g}, "
                              "and no value can be encoded", fatal=True)
                continue
            low, high = raw_range(sig)
            if sig.minimum < low - 1e-9 or sig.maximum > high + 1e-9:
                problem(line, f"{at}: range [{sig.minimum}|{sig.maximum}] does not fit "
                              f"{sig.length} bits (raw covers {low:g}..{high:g})")
            if sig.minimum > sig.maximum:
                problem(line, f"{at}: minimum above maximum")
            once = sum(s.name == sig.name for s in msg.signals) == 1  # else reported above
            initial = (None if sig.raw_initial is None or not once
                       else sig.raw_initial * sig.scale + sig.offset)  # physical
            if initial is not None and not sig.minimum - 1e-9 <= initial <= sig.maximum + 1e-9:
                problem(lines.start.get((dbc_id(msg), sig.name), line),
                        f"{at}: GenSigStartValue {sig.raw_initial:g} (raw) is {initial:g}, "
                        f"outside [{sig.minimum:g}|{sig.maximum:g}]")
            if starts and once and (dbc_id(msg), sig.name) not in lines.start:
                problem(line, f"{at}: no GenSigStartValue (the DBC gives its other signals one)")
            if not sig.unit and not sig.choices and not sig.name.endswith(("_CRC", "_Counter")) \
                    and sig.length > 1:
                problem(line, f"{at}: no unit and no value table")
            for receiver in sig.receivers:
                if receiver not in nodes:
                    problem(line, f"{at}: receiver {receiver} is not a node")
        cycle: float = msg.cycle_time or 0
        if control_period_s is not None:
            if cycle and msg.name not in schedule.EVERY_PERIOD and not schedule.divides(
                    control_period_s, cycle / 1000.0):
                problem(lines.cycle.get(dbc_id(msg), at_msg),
                        f"{where}: cycle {cycle:g} ms is no whole number of "
                        f"{control_period_s * 1000:g} ms control periods")
            cycle = round(schedule.sent_cycle_s(msg.name, cycle / 1000.0,
                                                control_period_s) * 1000.0, 6)
        bits = frame_bits(msg.length, msg.is_extended_frame)
        load = bus_load_pct(bits, cycle / 1000.0, bitrate) if cycle else 0.0
        rows.append(LoadRow(msg.name, msg.frame_id, msg.length, cycle, bits, load,
                            not cycle and msg.send_type != "Event", msg.is_extended_frame))
    total = sum(r.load_pct for r in rows)
    if total > MAX_LOAD_PCT:
        problem(0, f"worst-case bus load {total:.1f} % exceeds {MAX_LOAD_PCT:g} % of "
                   f"{bitrate / 1000:g} kbit/s")
    if not db.messages:
        problem(0, "no messages", fatal=True)
    esc = next((m for m in db.messages if m.name == "ESC_CMD"), None)
    if esc is None:
        problem(0, "no ESC_CMD message")
    elif (esc.cycle_time or 10**6) > MAX_CONTROL_PERIOD_MS:
        problem(lines.cycle.get(dbc_id(esc), lines.message_id_line(dbc_id(esc))),
                f"ESC_CMD cycle {esc.cycle_time} ms: the control loop must run at "
                f"{1000 // MAX_CONTROL_PERIOD_MS} Hz or faster")
    return CheckResult(problems, rows, total, bitrate, given, strict_db, tuple(structural),
                       control_period_s)


def bitrate_bps(db: cantools.database.can.Database) -> tuple[int, bool]:
    """The bus bitrate the DBC gives (its ``Baudrate`` attribute, or that attribute's default),
    else this bus's 500 kbit/s; and whether the DBC gives it."""
    value = 0
    if db.dbc is not None:
        attribute = db.dbc.attributes.get("Baudrate")
        definition = db.dbc.attribute_definitions.get("Baudrate")
        raw = (attribute.value if attribute is not None else
               definition.default_value if definition is not None else None)
        try:
            value = int(raw) if raw is not None else 0
        except (TypeError, ValueError):
            value = 0
    return (value, True) if value > 0 else (BITRATE_BPS, False)


def format_result(path: Path, result: CheckResult) -> str:
    rate = (f"{result.bitrate_bps / 1000:g} kbit/s" + ("" if result.bitrate_given else
            " (the DBC gives no Baudrate; this bus's rate assumed)"))
    at = result.control_period_s
    width = 12 if any(r.extended for r in result.rows) else 6  # the id column: 0x00000110
    lines = [f"{path}: {len(result.rows)} messages, classic CAN at {rate}"
             + ("" if at is None else f", as sent at a {at * 1000:g} ms control period ("
                f"{', '.join(schedule.EVERY_PERIOD)} every period)"),
             f"{'message':<14}{'id':>{width}}{'dlc':>5}{'cycle ms':>10}{'bits':>6}{'load %':>9}"]
    for r in result.rows:
        cycle = ("missing" if r.cycle_missing else format(r.cycle_ms, 'g') if r.cycle_ms
                 else "event")
        load = "-" if r.cycle_missing else f"{r.load_pct:.2f}"
        lines.append(f"{r.name:<14}{id_text(r.frame_id, r.extended):>{width}}{r.dlc:>5}"
                     f"{cycle:>10}{r.bits:>6}{load:>9}")
    missing = [r.name for r in result.rows if r.cycle_missing]
    bits = ("55 + 10 n bits per frame" if width == 6 else
            "55 + 10 n bits per 11-bit frame, 80 + 10 n per 29-bit")
    lines.append(f"{f'total (worst case, {bits})':<{44 + width}}{result.total_load_pct:>9.2f}"
                 + (f"  without {', '.join(missing)} (no cycle time: load unknown)"
                    if missing else ""))
    if result.problems:
        lines += result.problems
    else:
        lines.append("ok: strict load, no overlaps, ranges and start values fit, cycle times set, "
                     f"load <= {MAX_LOAD_PCT:g} %")
    return "\n".join(lines)
