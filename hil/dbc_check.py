"""``regen-hil dbc check``: lint a DBC file and print its worst-case bus load.

Each problem names the file and the line it is on, as a compiler does (``FILE:LINE: text``),
so an editor jumps to it; problems of the whole file (bus load, a missing message) name the
file alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import re

import cantools

from .errors import UserError
from .recorder import BITRATE_BPS, frame_bits

MAX_LOAD_PCT = 50.0
MAX_CONTROL_PERIOD_MS = 2  # the control loop runs at 500 Hz or faster


class LoadRow(NamedTuple):
    name: str
    frame_id: int
    dlc: int
    cycle_ms: int
    bits: int
    load_pct: float


class CheckResult(NamedTuple):
    problems: list[str]
    rows: list[LoadRow]
    total_load_pct: float


def _raw_range(signal: cantools.database.can.Signal) -> tuple[float, float]:
    if signal.is_signed:
        raw = (-(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1)
    else:
        raw = (0, (1 << signal.length) - 1)
    ends = [r * signal.scale + signal.offset for r in raw]
    return min(ends), max(ends)


class _Lines:
    """Where each message, signal and cycle time is defined in the DBC text (1-based lines, as
    an editor counts them). Keys are the ids as the file writes them: an extended id carries
    bit 31 (:func:`dbc_id`)."""

    _BO = re.compile(r"^BO_\s+(\d+)\s")
    _SG = re.compile(r"^\s+SG_\s+(\w+)")
    _CYCLE = re.compile(r'^BA_\s+"GenMsgCycleTime"\s+BO_\s+(\d+)\s')
    _KEYWORD = re.compile(r"^[A-Z][A-Z_]*\b")  # a top-level DBC section ends a message block

    def __init__(self, text: str) -> None:
        self.message: dict[int, int] = {}
        self.signal: dict[tuple[int, str], int] = {}
        self.cycle: dict[int, int] = {}
        current = None
        for number, line in enumerate(text.split("\n"), 1):
            if m := self._BO.match(line):
                current = int(m.group(1))
                self.message.setdefault(current, number)
            elif current is not None and (m := self._SG.match(line)):
                self.signal.setdefault((current, m.group(1)), number)
            elif m := self._CYCLE.match(line):
                self.cycle.setdefault(int(m.group(1)), number)
            elif self._KEYWORD.match(line):
                current = None


def dbc_id(msg: cantools.database.can.Message) -> int:
    """The id as a DBC file writes it: bit 31 set for an extended frame."""
    return msg.frame_id | 0x80000000 if msg.is_extended_frame else msg.frame_id


def check(path: Path) -> CheckResult:
    """All problems found in the file (empty when clean), each ``FILE:LINE: text`` or
    ``FILE: text``, and the load table."""
    try:
        db = cantools.database.load_file(str(path), strict=True)
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise UserError("no such file", str(path)) from None
    except Exception as exc:  # cantools raises several types; all mean "bad file"
        raise UserError(f"cantools strict load failed: {str(exc).splitlines()[0]}", str(path)) from None
    lines = _Lines(text)
    problems: list[str] = []

    def problem(line: int, message: str) -> None:
        problems.append(f"{path}:{line}: {message}" if line else f"{path}: {message}")

    nodes = {n.name for n in db.nodes}
    rows: list[LoadRow] = []
    for msg in db.messages:
        where = f"{msg.name} (0x{msg.frame_id:03X})"
        at_msg = lines.message.get(dbc_id(msg), 0)
        if msg.is_extended_frame:
            problem(at_msg, f"{where}: extended id; this bus is 11-bit classic CAN")
        if msg.is_fd or msg.length > 8:
            problem(at_msg, f"{where}: length {msg.length} > 8, not classic CAN")
        if not msg.cycle_time:
            problem(at_msg, f"{where}: no GenMsgCycleTime")
        for sender in msg.senders:
            if sender not in nodes:
                problem(at_msg, f"{where}: sender {sender} is not a node")
        for suffix, start, length in (("CRC", 0, 8), ("Counter", 8, 4)):
            sig = next((s for s in msg.signals if s.name == f"{msg.name}_{suffix}"), None)
            if sig is None or sig.start != start or sig.length != length:
                line = lines.signal.get((dbc_id(msg), f"{msg.name}_{suffix}"), at_msg)
                problem(line, f"{where}: needs {msg.name}_{suffix} at bit {start}, {length} bits "
                              "(E2E profile 1 layout)")
        for sig in msg.signals:
            at = f"{where} signal {sig.name}"
            line = lines.signal.get((dbc_id(msg), sig.name), at_msg)
            if sig.minimum is None or sig.maximum is None:
                problem(line, f"{at}: no [min|max] range")
                continue
            low, high = _raw_range(sig)
            if sig.minimum < low - 1e-9 or sig.maximum > high + 1e-9:
                problem(line, f"{at}: range [{sig.minimum}|{sig.maximum}] does not fit "
                              f"{sig.length} bits (raw covers {low:g}..{high:g})")
            if sig.minimum > sig.maximum:
                problem(line, f"{at}: minimum above maximum")
            if not sig.unit and not sig.choices and not sig.name.endswith(("_CRC", "_Counter")) \
                    and sig.length > 1:
                problem(line, f"{at}: no unit and no value table")
            for receiver in sig.receivers:
                if receiver not in nodes:
                    problem(line, f"{at}: receiver {receiver} is not a node")
        cycle = msg.cycle_time or 0
        bits = frame_bits(msg.length)
        load = 100.0 * bits / (cycle / 1000.0) / BITRATE_BPS if cycle else 0.0
        rows.append(LoadRow(msg.name, msg.frame_id, msg.length, cycle, bits, load))
    total = sum(r.load_pct for r in rows)
    if total > MAX_LOAD_PCT:
        problem(0, f"worst-case bus load {total:.1f} % exceeds {MAX_LOAD_PCT:g} % of "
                   f"{BITRATE_BPS // 1000} kbit/s")
    esc = next((m for m in db.messages if m.name == "ESC_CMD"), None)
    if esc is None:
        problem(0, "no ESC_CMD message")
    elif (esc.cycle_time or 10**6) > MAX_CONTROL_PERIOD_MS:
        problem(lines.cycle.get(dbc_id(esc), lines.message.get(dbc_id(esc), 0)),
                f"ESC_CMD cycle {esc.cycle_time} ms: the control loop must run at "
                f"{1000 // MAX_CONTROL_PERIOD_MS} Hz or faster")
    return CheckResult(problems, rows, total)


def format_result(path: Path, result: CheckResult) -> str:
    lines = [f"{path}: {len(result.rows)} messages, classic CAN at {BITRATE_BPS // 1000} kbit/s",
             f"{'message':<14}{'id':>6}{'dlc':>5}{'cycle ms':>10}{'bits':>6}{'load %':>9}"]
    for r in result.rows:
        lines.append(f"{r.name:<14}{'0x%03X' % r.frame_id:>6}{r.dlc:>5}{r.cycle_ms:>10}"
                     f"{r.bits:>6}{r.load_pct:>9.2f}")
    lines.append(f"{'total (worst case, 55 + 10 n bits per frame)':<50}{result.total_load_pct:>9.2f}")
    if result.problems:
        lines += result.problems
    else:
        lines.append("ok: strict load, no overlaps, ranges fit, cycle times set, "
                     f"load <= {MAX_LOAD_PCT:g} %")
    return "\n".join(lines)
