"""What a recording holds: bus logs and bench CSVs read into control periods.

Each control period is a ``Step``: the plant-side frames the firmware receives before stepping
(the SENSOR_ADC that triggers the step last) and the command recorded in answer, if any. Both
readers check every field and raise ``UserError`` naming the file, line and field.

* ``read_bus_log``: a candump ``-L`` ``.log``, Vector ``.asc`` or ``.blf`` (python-can's
  readers, through ``read_log_frames``, every frame checked). Plant-side frames in the
  recorded order; the recorded command of a period is the first ESC_CMD after its SENSOR_ADC.
* ``read_bench_csv``: ``t_s`` and, per input, raw counts or a physical value
  (``BENCH_INPUTS``), sampled at the control period (the latest row at or before each period)
  and encoded as the plant would send it (physical values through the preset's sensor chain,
  without noise).
"""

from __future__ import annotations

import contextlib
import csv
import math
import re
import stat
import sys
import tempfile
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, NamedTuple, Optional

import can

from firmware import e2e
from plant import sensors as S

from . import codec as C
from .errors import UserError, close_match, utf8_text
from .numbers import decimal_of, written_exact, written_number
from .nodes import COLUMNS as SIGNALS_COLUMNS, Frame
from .scenario import MAX_SPEED_MPS
from .schedule import send_every

LOG_SUFFIXES = (".log", ".asc", ".blf")
#: python-can's other log formats (PCAN .trc, SQLite, MF4): ``can.logconvert`` makes a .log.
OTHER_LOG_SUFFIXES = (".trc", ".db", ".mf4")
#: The first columns of python-can's CSV log (can.CSVWriter), which is no bench CSV.
PYTHON_CAN_CSV = ("timestamp", "arbitration_id", "extended")
#: A BLF header's size: python-can's writer leaves it as the file size until it closes the file.
BLF_HEADER_SIZE = 144
#: The fixed part of a BLF file header, what any reader needs before anything else.
BLF_FILE_HEADER_BYTES = 72
#: The bytes a BLF file starts with.
BLF_SIGNATURE = b"LOGG"

#: Bench CSV inputs: (what, counts column, physical column). Each input needs exactly one of the
#: two (a header with both is refused: which one the bench meant is not the replay's to guess).
BENCH_INPUTS = (
    ("bus current", "bus_current_counts", "bus_current_a"),
    ("battery voltage", "battery_voltage_counts", "battery_voltage_v"),
    ("bank voltage", "supercap_voltage_counts", "supercap_voltage_v"),
    ("bank current", "supercap_current_counts", "supercap_current_a"),
    ("wheel", "hall_period_us", "speed_mps"),
    ("throttle", "throttle_counts", "throttle"),
    ("brake", "brake_counts", "brake"),
)
#: Optional bench CSV columns: recorded commands to compare with, and SPEED_TARGET frames.
BENCH_COMMANDS = ("motor_current_cmd_a", "supercap_switch", "supercap_current_cmd_a")
BENCH_TARGET = "speed_target_mps"
#: The longest step between two bench CSV rows: the replay holds a row until the next, so a
#: longer one is a gap in the log or a clock in other units (milliseconds: 0, 20, 40, ...).
BENCH_MAX_GAP_S = 10.0
#: The longest median step between bench CSV rows, in control periods: 250 (0.5 s at 2 ms).
#: A clock in milliseconds passes the gap check at 100 Hz to 2 kHz (rows 0.5 to 10 units
#: apart) but replays 1000 times too slowly, each row held for hundreds of periods.
BENCH_MAX_MEDIAN_STEPS = 250
#: Plausibility bounds for the physical columns (beyond them a value is a unit or a column
#: mix-up, not a scooter): amperes, volts, metres per second.
BENCH_PHYSICAL_LIMIT = {"bus_current_a": 1000.0, "supercap_current_a": 1000.0,
                        "battery_voltage_v": 1000.0, "supercap_voltage_v": 1000.0,
                        "speed_mps": MAX_SPEED_MPS, "speed_target_mps": MAX_SPEED_MPS,
                        "target_speed_mps": MAX_SPEED_MPS,
                        "motor_current_cmd_a": 1000.0, "supercap_current_cmd_a": 1000.0}
#: (low, high, whole number) for the columns with a hardware range: the ADS1015's single-ended
#: codes, the ESP32's 12-bit ADC, the 16-bit Hall timer, lever travel and the switch state.
BENCH_RANGES = {
    **{c: (0.0, 2047.0, True) for c in ("bus_current_counts", "battery_voltage_counts",
                                       "supercap_voltage_counts", "supercap_current_counts")},
    "throttle_counts": (0.0, 4095.0, True), "brake_counts": (0.0, 4095.0, True),
    "hall_period_us": (0.0, 65535.0, True), "hall_edges": (0.0, math.inf, True),
    "throttle": (0.0, 1.0, False), "brake": (0.0, 1.0, False),
    "supercap_switch": (0.0, 1.0, True),
    **{c: (-limit, limit, False) for c, limit in BENCH_PHYSICAL_LIMIT.items()},
    # a speed target is a speed to reach, never negative (SPEED_TARGET's 0 up: the codec
    # clamped a -5 to 0 without a word)
    **{c: (0.0, BENCH_PHYSICAL_LIMIT[c], False) for c in ("speed_target_mps", "target_speed_mps")},
}


class Recorded(NamedTuple):
    """A period's recorded command (a bus log's ESC_CMD, a bench CSV row's command columns)."""

    motor_current_cmd_a: float
    supercap_switch: bool
    supercap_current_cmd_a: float
    data: Optional[bytes]  # the recorded ESC_CMD's payload (bus logs only)
    #: False where the recorded ESC_CMD fails its CRC: its fields are nothing trustworthy to
    #: compare with.
    crc_ok: bool = True


class RecordedStatus(NamedTuple):
    """A bus log period's recorded FW_STATUS (it comes just before the period's ESC_CMD, and
    is the period's whether or not that ESC_CMD was recorded whole)."""

    state: int
    fault_bits: int
    #: Its alive counter: its place in the firmware's own sequence of statuses.
    counter: int
    #: False where it fails its CRC: nothing to compare, counted as such.
    crc_ok: bool = True


class Step(NamedTuple):
    t_s: float
    inputs: list[Frame]  # what the firmware received before stepping, trigger last
    #: The recorded command in answer; None where the period has none (a bus log's ESC_CMD
    #: lost or malformed, a bench CSV row without one, or no command columns at all).
    recorded: Optional[Recorded]
    #: Where the period is: a bus log's SENSOR_ADC (``file:line``, ``file: frame n``), a bench
    #: CSV's row (``file:line``).
    where: str = ""
    #: The period's recorded FW_STATUS, if it has one (a bus log sends one every few periods).
    status: Optional[RecordedStatus] = None


class LogFrame(NamedTuple):
    """One frame of a bus log, checked: its own time stamp (s, the log's clock), its channel as
    ``log_channel`` names it, the python-can message, and where it is (``file:line`` in a text
    log, ``file: frame n`` in a BLF)."""

    stamp: float
    channel: str
    msg: can.Message
    where: str


class _LineInfo(NamedTuple):
    """What a text log's line check reads from a frame's line: its time stamp in the log's
    clock (an ASC with relative timestamps: summed up to this event) and, for a candump error
    frame (``CAN_ERR_FLAG`` in its id), its interface, error class bits and data (python-can
    drops the data and the interface of one, and reads one of another class than bus error
    as a 29-bit data frame)."""

    stamp: float
    channel: Optional[str] = None
    error_class: Optional[int] = None
    data: bytes = b""


def read_log_frames(path: Path, special: bool = False,
                    cut: Optional[list[str]] = None) -> Iterator[LogFrame]:
    """Every data frame of a candump ``-L`` ``.log``, Vector ``.asc`` or ``.blf`` in the log's
    order (python-can's readers), each checked: a finite timestamp, never before the previous
    frame of its id on its channel, an id of its format (candump: 3 hex digits, at most 7FF,
    or 8, at most 1FFFFFFF), whole bytes of data and a CAN (FD) length (candump), as many as
    its DLC says (ASC); and the log must be whole: a text log's last line ended, an ASC's
    trigger block closed, a BLF as long as its header says, and at least one frame in it.
    Remote and error frames are skipped, or with ``special`` yielded too (``is_remote_frame``,
    ``is_error_frame``; an error frame's ``arbitration_id`` is its candump error class, 0
    where the log gives none). Raises ``UserError`` naming the file and line (a BLF: the
    frame's number) and the field.

    With ``cut`` (a list), a log cut short (a writer SIGKILLed, a full disk) is read as far as
    it is whole instead, and ``cut`` gets one sentence saying so, where it ends and how many
    frames it holds (``truncation``): a text log's last line without an end of line is left
    out (it may be a frame cut in half), an ASC's unclosed trigger block read to its end, a
    BLF read to where its file ends (python-can reads whole objects only)."""
    reader, lines, blf_cut = _open_log(path, lenient=cut is not None)
    last = math.nan
    #: per id: the time stamp of its last frame and where that is (``line 201``, ``frame 37``)
    last_stamp: dict[tuple[Any, int, bool, bool], tuple[float, str]] = {}
    first: Optional[float] = None
    n = 0

    def where() -> str:
        return f"{path}:{lines.number}" if lines is not None else f"{path}: frame {n}"

    messages = iter(reader)

    def next_message() -> Optional[can.Message]:
        """The reader's next message, None at the end; what it cannot parse is a UserError (and
        only that: a bug of the checks below must not read as an unreadable log)."""
        nonlocal n
        try:
            return next(messages)
        except StopIteration:
            return None
        except UserError:
            raise
        except Exception as exc:  # a line or block python-can cannot parse
            if lines is None:
                n += 1  # the frame after the last one read
            raise UserError(f"not a readable bus log ({type(exc).__name__}: {exc})",
                            where()) from None

    try:
        while (msg := next_message()) is not None:
            n += 1
            info = lines.info if lines is not None else None
            if info is not None:  # the line's own reading: its error class, a summed time
                msg.timestamp = info.stamp
                if info.error_class is not None:
                    msg = can.Message(timestamp=info.stamp, is_error_frame=True,
                                      arbitration_id=info.error_class, channel=info.channel,
                                      data=info.data, is_extended_id=False)
            stamp = msg.timestamp
            if not math.isfinite(stamp):
                raise UserError(f"field timestamp: {stamp!r} is not a finite number of seconds",
                                where())
            first = stamp if first is None else first
            if msg.is_error_frame or msg.is_remote_frame:
                last = stamp
                if special:
                    yield LogFrame(stamp, log_channel(msg, path), msg, where())
                continue
            key = (msg.channel, msg.arbitration_id, msg.is_extended_id, msg.is_fd)
            before, at = last_stamp.get(key, (None, ""))
            if before is not None and stamp < before:
                # Per id: frames of different senders may interleave a few ms out of order in
                # a real-time capture (each stamped by its sender), one sender's never.
                raise UserError(f"field timestamp: {_seconds(stamp - first)} s goes backwards "
                                f"from {at}'s {_seconds(before - first)} s, the previous frame "
                                f"{msg.arbitration_id:03X} (times from the log's first frame)",
                                where())
            last_stamp[key] = (stamp, f"line {lines.number}" if lines is not None
                               else f"frame {n}")
            last = stamp
            yield LogFrame(stamp, log_channel(msg, path), msg, where())
    finally:
        reader.stop()
    reason = blf_cut or (lines.cut if lines is not None else None)
    if n == 0 and reason is not None:  # not an empty log: one cut before its first frame ended
        raise _cut_before_first_frame(path, reason, blf_cut is not None)
    if n == 0:
        raise UserError("no frames", str(path))
    if cut is not None and reason is not None:
        undated = blf_cut is not None and not reader.start_timestamp
        cut.append(truncation(reason, n, last - (first or 0.0), undated))


def _cut_before_first_frame(path: Path, reason: Optional[str], blf: bool) -> UserError:
    """The error of a log cut short before its first frame is whole: why it is taken so
    (``reason``), and for a BLF shorter than its header, that it ends inside it."""
    size = path.stat().st_size
    said = [f"it ends inside its header ({size} of its {BLF_HEADER_SIZE} bytes)"] \
        if blf and size < BLF_HEADER_SIZE else []
    said += [reason] if reason else []
    return UserError(f"cut short (truncated): {', '.join(said)}; no frame in it is whole",
                     str(path))


def truncation(reason: str, frames: int, last_s: float, undated: bool = False) -> str:
    """The one line that says a log was cut short: why it is taken so, what was read of it,
    and for a BLF whose header gives no start time (``undated``: python-can's writer killed
    before it closed the file; regen-hil's writes it at the first frame) what its times are."""
    times = (" (its header gives no start time, so python-can gives its times from 0, the "
             "log's start, not from a date)" if undated else "")
    return (f"truncated: {reason}; read up to there, {frames} frame{'s' * (frames != 1)}, the "
            f"last at {last_s:.6f} s from the first{times}")


def read_bus_log(path: Path, codec: C.Codec, with_inputs: bool = True,
                 channel: Optional[str] = None,
                 period_s: Optional[float] = None,
                 cut: Optional[list[str]] = None) -> Iterator[Step]:
    """A bus log's control periods: the plant-side frames up to each SENSOR_ADC and the first
    recorded ESC_CMD after it (``with_inputs=False``: only the periods, for counting).

    Every frame is checked as ``read_log_frames`` checks it. Only this DBC's frames count
    (``Codec.frame_of``: the id with the DBC's 11/29-bit and classic/FD format; other traffic
    is skipped), and only from one channel: ``channel`` (``log_channel``'s name), or else the
    log's DBC frames must all come on one, and a log of several buses is refused, naming
    them. With ``period_s`` (the replaying firmware's control period) a recorded HIL_CTRL
    START stating another period is refused at its line."""
    inputs: list[Frame] = []
    pending: Optional[tuple[float, list[Frame], str]] = None
    t0: Optional[float] = None
    plant_side = {codec.ids[name] for name in (C.SENSOR_ADC, C.WHEEL_SPEED, C.RIDER_INPUT,
                                               C.SPEED_TARGET, C.HIL_CTRL)}
    adc_id, cmd_id, ctrl_id, status_id = (codec.ids[C.SENSOR_ADC], codec.ids[C.ESC_CMD],
                                          codec.ids[C.HIL_CTRL], codec.ids[C.FW_STATUS])
    status: Optional[RecordedStatus] = None  # the period's recorded FW_STATUS, if any
    length = {codec.ids[name]: m.length for name, m in codec.messages.items()}
    first_on: dict[str, str] = {}  # channel: where its first DBC frame is
    for stamp, on, msg, where in read_log_frames(path, cut=cut):
        frame = codec.frame_of(msg)
        if frame is None:
            continue  # not this DBC's: another node's 29-bit, CAN FD or unknown id
        if channel is not None:
            if on != channel:
                continue
        elif on not in first_on:
            first_on[on] = where
            if len(first_on) > 1:
                a, at = next(iter(first_on.items()))
                raise UserError(
                    f"field channel: frame {msg.arbitration_id:03X} on channel {on}, this "
                    f"DBC's frames before it on channel {a} ({at}): a log of several "
                    f"buses; replay one with --log-channel {a} or --log-channel {on}",
                    where)
        t0 = stamp if t0 is None else t0
        well_formed = len(frame[1]) == length.get(frame[0], -1)
        if msg.arbitration_id == cmd_id:
            if pending is not None and well_formed:  # a malformed one answers nothing
                yield Step(pending[0], pending[1], _recorded_cmd(codec, frame)
                           if with_inputs else None, pending[2], status)
                pending, status = None, None
            continue
        if msg.arbitration_id == status_id:
            if pending is not None and with_inputs:
                status = _recorded_status(codec, frame)
            continue
        if msg.arbitration_id not in plant_side:
            continue
        if msg.arbitration_id == ctrl_id and period_s is not None:
            _check_start_period(codec, frame, period_s, where)
        if msg.arbitration_id == ctrl_id and not _is_clear_faults(codec, frame):
            continue  # the recording's START/STOP: the replay starts and stops on its own
        if with_inputs:
            inputs.append(frame)
        if msg.arbitration_id == adc_id and well_formed:
            # A malformed SENSOR_ADC goes to the firmware as recorded (it ignores it, as
            # on the bus) but triggers no step: the firmware would not answer it.
            if pending is not None:  # the previous step had no recorded answer (its status
                yield Step(pending[0], pending[1], None, pending[2], status)  # is still its)
            pending = (stamp - t0, inputs, where)
            status = None
            inputs = []
    if pending is not None:
        yield Step(pending[0], pending[1], None, pending[2], status)


def log_channel(msg: can.Message, path: Path) -> str:
    """A frame's channel as the log names it: candump's interface (``can0``), an ASC's or
    BLF's channel number (1, 2, ...; python-can counts from 0)."""
    if isinstance(msg.channel, int) and path.suffix.lower() in (".asc", ".blf"):
        return str(msg.channel + 1)
    return "none" if msg.channel is None else str(msg.channel)


def _seconds(t_s: float) -> str:
    """A log time for an error: to the microsecond, or in powers of ten past 1e9 s (a frame
    stamped 1e300 printed 300 digits)."""
    return f"{t_s:.6f}" if abs(t_s) < 1e9 else f"{t_s:.6g}"


#: A candump -L line: (seconds) interface id#data, python-can's R/T after it (a space right
#: before it: python-can's reader tells it so, and failed on a tab with a ValueError); CAN FD's
#: data after ``##`` and a flags digit, a remote frame's as ``R`` and an optional DLC.
CANDUMP_LINE = re.compile(r"\((?P<stamp>[^()\s]*)\)\s+\S+\s+(?P<id>[0-9A-Fa-f]{1,8})#"
                          r"(?P<fd>#[0-9A-Fa-f])?(?P<data>\S*)(?:\s* [RrTt])?")
HEX_BYTES = re.compile(r"(?:[0-9A-Fa-f]{2})*")


class _Lines:
    """A text log's lines for python-can's readers (they take any iterable of lines), counted:
    ``number`` is the line handed out last, so a reader's frame or failure has its line.
    Read as UTF-8 (a byte-order mark dropped; a stray byte in a comment does not matter, one in
    a frame fails that frame's check). Each line is checked by ``check``; a last line with no
    end of line, or an ASC trigger block never closed, is a log cut short. ``info`` is what
    the check read from the line handed out last (a ``_LineInfo`` for a frame's line)."""

    def __init__(self, path: Path, check: Callable[[str, str], Optional[_LineInfo]],
                 lenient: bool = False) -> None:
        self.path = path
        self.check = check
        #: ``lenient``: a log cut short ends where it is whole, ``cut`` saying why (None: whole).
        self.lenient = lenient
        self.cut: Optional[str] = None
        self.file = path.open(encoding="utf-8-sig", errors="replace", newline=None)
        self.number = 0
        self.info: Optional[_LineInfo] = None
        self.block_open = False  # ASC: inside Begin Triggerblock ... End TriggerBlock

    def __iter__(self) -> "_Lines":
        return self

    def __next__(self) -> str:
        line = self.file.readline()
        where = f"{self.path}:{self.number}"
        if not line or self.cut is not None:
            if self.block_open:
                if self.lenient:
                    self.cut = (f"{self.cut}, and it ends" if self.cut else
                                f"it ends at line {self.number}") + " inside its trigger "\
                        "block (no End TriggerBlock)"
                    self.block_open = False
                    raise StopIteration
                raise UserError("the log ends here inside its trigger block (no End "
                                "TriggerBlock): it was cut short (truncated)", where)
            raise StopIteration
        self.number += 1
        self.info = None
        where = f"{self.path}:{self.number}"
        text = line.strip()
        lowered = text.lower()
        if re.match(r"begin\s+triggerblock\b", lowered):
            self.block_open = True
        elif re.match(r"end\s+triggerblock\b", lowered):
            self.block_open = False
        elif text and not line.endswith("\n"):
            if self.lenient:  # perhaps a frame cut in half: never read as one
                self.cut = (f"its last line {self.number} has no end of line, so it is left "
                            "out (it may be a frame cut in half)")
                self.number -= 1
                return next(self)
            raise UserError("the last line has no end of line: the log was cut short here "
                            "(truncated); if the line is whole, end it with a newline", where)
        if text:
            self.info = self.check(text, where)
        return line

    def close(self) -> None:
        self.file.close()


#: can-utils' error frame flag in a candump id (8 hex digits), and the error class bits under it.
CAN_ERR_FLAG = 0x20000000
CAN_ERR_MASK = 0x1FFFFFFF
#: The data lengths a CAN FD frame can have (DLC 0 to 15).
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def _check_candump(text: str, where: str) -> _LineInfo:
    """One candump -L line, each field, with what is wrong with it (python-can's reader takes
    ``nan`` as a time, an odd hex digit as a byte, any number of id digits, and an error
    frame of a class other than bus error as a 29-bit data frame). The id is as can-utils'
    ``parse_canframe`` takes it: 3 hex digits an 11-bit id (at most 7FF), 8 a 29-bit one (at
    most 1FFFFFFF) or, with ``CAN_ERR_FLAG``, an error frame."""
    m = CANDUMP_LINE.fullmatch(text)
    if m is None:
        raise UserError(f"not a readable bus log: expected a candump -L line, (SECONDS) IFACE "
                        f"ID#HEXDATA, got {text[:60]!r}", where)
    try:
        stamp = float(m["stamp"])
    except ValueError:
        stamp = math.nan
    if not math.isfinite(stamp):
        raise UserError(f"field timestamp: {m['stamp']!r} is not a finite number of seconds",
                        where)
    ident = m["id"]
    value = int(ident, 16)
    error_class = None
    if len(ident) not in (3, 8):
        raise UserError(f"field id: {ident!r} has {len(ident)} hex digits: a candump id has 3 "
                        "(an 11-bit id) or 8 (a 29-bit id)", where)
    if len(ident) == 3 and value > 0x7FF:
        raise UserError(f"field id: {ident} is above 7FF, the largest 11-bit id (a 29-bit id "
                        "has 8 hex digits)", where)
    if len(ident) == 8 and value & CAN_ERR_FLAG and value <= CAN_ERR_FLAG | CAN_ERR_MASK:
        error_class = value & CAN_ERR_MASK
    elif len(ident) == 8 and value > CAN_ERR_MASK:
        raise UserError(f"field id: {ident} is above 1FFFFFFF, the largest 29-bit id (an error "
                        f"frame's is {CAN_ERR_FLAG:08X} plus its class bits)", where)
    info = _LineInfo(stamp, text.split()[1], error_class)
    data = m["data"]
    if m["fd"] is None and data[:1] in ("R", "r"):
        if (not data[1:].isdigit() and data[1:] != "") or (data[1:] and int(data[1:]) > 8):
            raise UserError(f"field data: {data!r} is not a remote frame's R and DLC (0 to 8)",
                            where)
        return info
    if not HEX_BYTES.fullmatch(data):
        odd = all(c in "0123456789abcdefABCDEF" for c in data)
        raise UserError(f"field data: {data!r} " + (
            f"has an odd number of hex digits ({len(data)}): not whole bytes" if odd
            else "is not hex bytes"), where)
    most = 64 if m["fd"] else 8
    if len(data) // 2 > most:
        raise UserError(f"field data: {len(data) // 2} bytes, more than a CAN"
                        f"{' FD' if m['fd'] else ''} frame holds ({most})", where)
    if m["fd"] and len(data) // 2 not in FD_LENGTHS:
        raise UserError(f"field data: {len(data) // 2} bytes, not a CAN FD frame's length "
                        f"(0 to 8, {', '.join(map(str, FD_LENGTHS[9:]))})", where)
    return info if error_class is None else info._replace(data=bytes.fromhex(data))


#: ASC lines that are not events: the header, comments, the trigger block's bounds.
ASC_NOT_EVENT = re.compile(r"(?:date\b|base\s|(?:no\s+)?internal\s+events\s+logged|//|"
                           r"begin\s+triggerblock\b|end\s+triggerblock\b)", re.IGNORECASE)
#: An ASC frame's id, in the header's base (``x`` after it: a 29-bit id).
ASC_ID = {16: re.compile(r"[0-9A-Fa-f]+x?", re.IGNORECASE), 10: re.compile(r"\d+x?", re.IGNORECASE)}
#: An event's time as python-can's reader matches it (digits, a point, digits): a frame line
#: with another (``5``, ``-0.5``, ``1e3``) it skips without a word.
ASC_TIME = re.compile(r"\d+\.\d+", re.ASCII)
#: A frame's direction: python-can reads as a frame any event whose third field starts so.
ASC_DIRECTION = re.compile(r"(?:Rx|Tx)", re.IGNORECASE)
#: The directions Vector writes: received, sent, a transmit request.
ASC_DIRECTIONS = ("rx", "tx", "txrq")


def _asc_frame_like(fields: list[str], base: int) -> bool:
    """Whether an ASC event (its fields after the time) is a classic CAN frame's line, whole or
    not: a CAN channel's number with an id or a direction after it (or nothing), or an id, a
    direction and d|r in their places. Vector's other events are no frame: ``Start of
    measurement``, ``CAN 1 Status:...``, ``1 Statistic: ...``, ``1 ErrorFrame ...``,
    ``1 J1939TP ...``, a ``CANFD`` line (python-can reads those two), other buses' events."""
    if not fields or fields[0].lower() == "canfd":
        return not fields
    channel = fields[0].isdigit()
    ident = len(fields) > 1 and ASC_ID[base].fullmatch(fields[1]) is not None
    direction = len(fields) > 2 and ASC_DIRECTION.match(fields[2]) is not None
    kind = len(fields) > 3 and fields[3].lower() in ("d", "r")
    return (channel and (len(fields) == 1 or ident or direction)) or (ident and direction and kind)


class _AscCheck:
    """One ASC line, each field (python-can's reader skips any line it cannot match, so a
    corrupt frame would vanish): an event starts with a finite time; a line that is a classic
    frame's (``_asc_frame_like``) has a channel number, an id of its format (at most 7FF, with
    ``x`` 1FFFFFFF), Rx or Tx, d or r, and a data frame a DLC of 0 to 8 and exactly that many
    bytes, in the header's base. Other events (CAN FD frames, error frames, statistics, status
    lines) are python-can's to read or skip. Each event's time is returned in the log's clock:
    with ``timestamps relative`` in the header (python-can's reader takes every time as from
    the start) each is the time since the previous event, so they are summed."""

    def __init__(self) -> None:
        self.base = 16
        self.relative = False
        self.clock = 0.0  # a relative log's time of the last event

    def __call__(self, text: str, where: str) -> Optional[_LineInfo]:
        if ASC_NOT_EVENT.match(text):
            header = re.match(r"base\s+(hex|dec)(?:\s+timestamps\s+(\w+))?", text,
                              re.IGNORECASE)
            if header:
                self.base = 10 if header[1].lower() == "dec" else 16
                self.relative = (header[2] or "").lower() == "relative"
            return None
        stamp_text, _, rest = text.partition(" ")
        fields = rest.split()
        frame = _asc_frame_like(fields, self.base)
        try:
            stamp = float(stamp_text)
        except ValueError:
            if not frame or not fields:
                raise UserError(f"not a readable bus log: expected an ASC event line, SECONDS "
                                f"CHANNEL ID Rx|Tx d DLC BYTES..., got {text[:60]!r}",
                                where) from None
            stamp = math.nan
        if not math.isfinite(stamp):
            raise UserError(f"field timestamp: {stamp_text!r} is not a finite number of seconds",
                            where)
        if frame and ASC_TIME.fullmatch(stamp_text) is None:  # python-can skips the line
            raise UserError(f"field timestamp: {stamp_text!r} is not written as an ASC time is, "
                            "SECONDS.FRACTION (0.056210): python-can's reader skips a frame "
                            "line whose time is not, so the frame would be lost", where)
        if self.relative:
            if stamp < 0:
                raise UserError(f"field timestamp: {stamp_text!r} is negative: with relative "
                                "timestamps each is the time since the previous event", where)
            self.clock += stamp
            stamp = self.clock
        info = _LineInfo(stamp)
        if not frame:
            return info
        self._check_frame_head(fields, where)
        if fields[3].lower() == "r":
            return info
        fields = fields[4:]
        if not fields or not fields[0].isdigit() or int(fields[0]) > 8:
            raise UserError(f"field dlc: {fields[0] if fields else ''!r} is not a classic CAN "
                            "frame's DLC (0 to 8)", where)
        dlc = int(fields[0])
        data = fields[1:1 + dlc]
        digits = "0123456789abcdefABCDEF"[:22 if self.base == 16 else 10]
        for item in data:
            if not (all(c in digits for c in item) and 0 <= int(item, self.base) <= 255
                    and (self.base == 10 or len(item) == 2)):
                raise UserError(f"field data: {item!r} is not a byte"
                                f"{' in hex' if self.base == 16 else ''}", where)
        if len(data) < dlc:
            raise UserError(f"field data: {len(data)} bytes, its DLC says {dlc} (the line is "
                            "cut short)", where)
        after = fields[1 + dlc:2 + dlc]
        if after and all(c in digits for c in after[0]) and len(after[0]) <= 3:
            raise UserError(f"field data: more bytes than its DLC ({dlc}) says", where)
        return info

    def _check_frame_head(self, fields: list[str], where: str) -> None:
        """A classic frame line's channel, id, direction and d|r (``fields``: after its time)."""
        names = ("channel", "id", "direction", "type")
        if len(fields) < len(names):
            last = ("time", *names)[len(fields)]
            raise UserError(f"field {names[len(fields)]}: missing, the line ends after its "
                            f"{last} (a frame line is SECONDS CHANNEL ID Rx|Tx d DLC "
                            "BYTES...): cut short?", where)
        channel, ident, direction, kind = fields[:4]
        if not channel.isdigit():
            raise UserError(f"field channel: {channel!r} is not a channel number (1, 2, ...)",
                            where)
        extended = ident[-1:].lower() == "x"
        in_base = "hex" if self.base == 16 else "decimal"
        if ASC_ID[self.base].fullmatch(ident) is None:
            raise UserError(f"field id: {ident!r} is not a CAN id in {in_base} (a 29-bit id "
                            "has x after it)", where)
        value = int(ident[:-1] if extended else ident, self.base)
        if value > (CAN_ERR_MASK if extended else 0x7FF):
            raise UserError(f"field id: {ident} is above {'1FFFFFFF' if extended else '7FF'}, "
                            f"the largest {'29' if extended else '11'}-bit id"
                            + ("" if extended else " (a 29-bit id has x after it)"), where)
        if direction.lower() not in ASC_DIRECTIONS:
            raise UserError(f"field direction: {direction!r} is not Rx or Tx", where)
        if kind.lower() not in ("d", "r"):
            raise UserError(f"field type: {kind!r} is not d (a data frame) or r (a remote "
                            "frame)", where)


def _open_log(path: Path, lenient: bool = False) -> tuple[Any, Optional[_Lines], Optional[str]]:
    """python-can's reader for the log, for a text log its counted lines, and why a BLF is
    taken as cut short (None: it is whole). A BLF must be as long as its header says:
    python-can's reader stops quietly where the file does; refused unless ``lenient``."""
    suffix = path.suffix.lower()
    _refuse_utf16(path)
    _refuse_misnamed(path)
    try:
        if suffix == ".blf":
            size = path.stat().st_size
            if size == 0:  # an empty log, as an empty candump or ASC file
                raise UserError("no frames", str(path))
            if size < BLF_FILE_HEADER_BYTES:  # python-can: "unpack requires a buffer of 72 bytes"
                data = path.read_bytes()
                if not BLF_SIGNATURE.startswith(data[:4]):
                    raise UserError(f"not a readable bus log: {size} bytes, and not a BLF file "
                                    f"(it starts {data[:4]!r}, not {BLF_SIGNATURE!r})", str(path))
                declared = int.from_bytes(data[16:24], "little") if size >= 24 else 0
                raise _cut_before_first_frame(
                    path, f"{size} bytes of the {declared} its header gives"
                    if declared > BLF_HEADER_SIZE else None, True)
            reader = can.BLFReader(str(path))
            size, declared = path.stat().st_size, reader.file_size
            cut = None
            if declared <= BLF_HEADER_SIZE < size:
                cut = "its header was never completed (the writer did not close the file)"
            elif size < declared:
                cut = f"{size} bytes of the {declared} its header gives"
            if cut is not None and not lenient:
                reader.stop()
                raise UserError(f"truncated: {cut}", str(path))
            return reader, None, cut
        lines = _Lines(path, _check_candump if suffix == ".log" else _AscCheck(), lenient)
        try:
            text_reader = can.CanutilsLogReader if suffix == ".log" else can.ASCReader
            return text_reader(lines), lines, None  # type: ignore[arg-type]  # any iterable
        except BaseException:
            lines.close()
            raise
    except UserError:
        raise
    except Exception as exc:  # python-can raises its own types per format
        raise UserError(f"not a readable bus log ({exc})", str(path)) from None


def check_recording_path(path: Path, bench_csv: bool = False) -> None:
    """Refuse what is no recording before reading it (a folder, a missing file, another
    format), in one line naming it: a bus log, or with ``bench_csv`` a bench CSV too; another
    python-can format gets the ``can.logconvert`` command that makes it a candump log."""
    kinds = "a bus log (.log, .asc, .blf)" + (" or a bench CSV (.csv)" if bench_csv else "")
    what = "recording" if bench_csv else "bus log"
    if path.is_dir():
        raise UserError(f"is a folder, not a {what}: give {kinds}", str(path))
    if not path.is_file():
        raise UserError(f"no such {what}", str(path))
    suffix = path.suffix.lower()
    if suffix not in (*LOG_SUFFIXES, *((".csv",) if bench_csv else ())):
        convert = (f"; convert it to a candump log with python -m can.logconvert {path} "
                   f"{path.with_suffix('.log')}" if suffix in OTHER_LOG_SUFFIXES else "")
        raise UserError(f"expected {kinds}{convert}", str(path))


def is_stream(path: Path) -> bool:
    """Whether ``path`` is standard input (``-``) or a pipe, FIFO or terminal to read a log
    from as it comes (``/dev/stdin``, a shell's ``<(...)``), not a file to read twice. The
    standard input's names (``/dev/stdin``, ``/dev/fd/N``) are one whatever it is: a file
    redirected with ``<`` has no name to tell its format by, only its first bytes."""
    if str(path) in ("-", "/dev/stdin") or str(path).startswith("/dev/fd/"):
        return True
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return stat.S_ISFIFO(mode) or stat.S_ISCHR(mode) or stat.S_ISSOCK(mode)


def stream_name(path: Path) -> str:
    """How messages name a log: ``<stdin>`` for ``-``, else its path."""
    return "<stdin>" if str(path) == "-" else str(path)


@contextlib.contextmanager
def spooled_log(path: Path) -> Iterator[Path]:
    """A bus log read from a stream (``is_stream``: ``-`` for standard input) into a temporary
    file, named for its format as its first bytes show it (a BLF's signature, an ASC header,
    else candump text), so the log can be checked whole and then read again as a file is.
    Read to the stream's end, or to a Ctrl-C (a live ``candump -L can0 | ...``: what came
    before it is the log, a last line cut in half left out as a log cut short is). Errors
    name the stream (``<stdin>:3: ...``), not the temporary file."""
    label = stream_name(path)
    with tempfile.TemporaryDirectory(prefix="regen-hil-") as folder:
        spool = Path(folder) / "stdin.log"
        try:
            with (open(sys.stdin.fileno(), "rb", closefd=False) if str(path) == "-"
                  else path.open("rb")) as stream, spool.open("wb") as out:
                try:
                    while chunk := stream.read1(1 << 16):
                        out.write(chunk)
                except KeyboardInterrupt:
                    pass  # the end of a live capture
        except OSError as exc:
            raise UserError(f"cannot read: {exc.strerror or exc}", label) from None
        with spool.open("rb") as f:
            kind = _format_of(f.read(4096)) or ".log"
        named = spool.rename(spool.with_suffix(kind))
        try:
            yield named
        except UserError as exc:
            raise UserError(str(exc).replace(str(named), label)) from None


#: What the first line of an ASC log starts with (its header, or a comment).
ASC_FIRST_LINE = re.compile(r"(?:date\s|base\s+(?:hex|dec)\b|begin\s+triggerblock\b)",
                            re.IGNORECASE)


def _format_of(start: bytes) -> Optional[str]:
    """The suffix of the bus log format a file's first bytes are (a BLF's signature, an ASC
    header's first line, a candump frame's line), None if they show none."""
    first = next((line.strip() for line in start.decode("utf-8", "replace").splitlines()
                  if line.strip()), "")
    if start.startswith(BLF_SIGNATURE):
        return ".blf"
    if ASC_FIRST_LINE.match(first):
        return ".asc"
    if CANDUMP_LINE.fullmatch(first):
        return ".log"
    return None


def _refuse_misnamed(path: Path) -> None:
    """A bus log of one format named as another (a BLF copied to ``.log``, a candump log saved
    as ``.asc``), said so with the name it needs, not as its first line or block unreadable."""
    suffix = path.suffix.lower()
    try:
        with path.open("rb") as f:
            start = f.read(4096)
    except OSError as exc:
        raise UserError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    kind = _format_of(start)
    if kind is not None and kind != suffix:
        names = {".blf": "a BLF file (it starts with LOGG)", ".asc": "a Vector ASC log (its "
                 "first line is an ASC header's)", ".log": "a candump -L log (its first line "
                 "is a candump frame's)"}
        raise UserError(f"not a readable bus log: {names[kind]} named {suffix}: rename it "
                        f"{path.with_suffix(kind).name}", str(path))


def _refuse_utf16(path: Path) -> None:
    """UTF-16 text (a spreadsheet's "Unicode text") named as such, not as a bad first field."""
    try:
        with path.open("rb") as f:
            start = f.read(2)
    except OSError as exc:
        raise UserError(f"cannot read: {exc.strerror or exc}", str(path)) from None
    if start in (b"\xff\xfe", b"\xfe\xff"):
        raise UserError("UTF-16 text (it starts with a UTF-16 byte-order mark): save it as "
                        "UTF-8", str(path))


#: How far a bus log's SENSOR_ADC spacing (the median) may be from the control period: a
#: real-time capture's jitter, not another period.
PERIOD_TOLERANCE = 0.1


def _period_hint(period_us: float, period_s: float) -> str:
    return (f"this firmware runs {period_s * 1e6:.0f} us, and it steps once per recorded "
            f"SENSOR_ADC, so its clock (filters, ramps, timeouts) would run at "
            f"{period_s * 1e6 / period_us:.3g} x the recording's; replay with "
            f"--set firmware.control_period_s={period_us / 1e6:g} (and the rider_cycle_steps "
            "that period needs)")


def _check_start_period(codec: C.Codec, frame: Frame, period_s: float, where: str) -> None:
    """A recorded HIL_CTRL START states the control period the recording was made at."""
    record = codec.decode(*frame)
    if (isinstance(record, C.HilCtrl) and record.crc_ok and record.command == C.CMD_START
            and record.period_us and record.period_us != round(period_s * 1e6)):
        raise UserError(f"field ControlPeriod: the recording's HIL_CTRL START states a "
                        f"{record.period_us} us control period; "
                        + _period_hint(record.period_us, period_s), where)


#: A recording's steps further apart than this many of its usual steps are a hole in it (a
#: capture or logger that stopped a while; ``find_holes``): a bus log's SENSOR_ADC frames
#: come a control period apart, a bench CSV's rows its median row step apart. The summary
#: notes each kind's holes (``holes_summary``).
LOG_HOLE_PERIODS = 50
#: The SENSOR_ADC spacings averaged per stretch for the period check: enough to smooth the
#: frames' varying offsets within their periods (a real-time capture's jitter, a driver that
#: stamps frames in bursts), few enough that one hole spoils one stretch, not the estimate.
SPACING_STRETCH = 50


class Hole(NamedTuple):
    """One hole in a recording (``find_holes``): its length, where it starts (s from the
    recording's start; the SENSOR_ADC or row before it, ``file:line``) and ends (s)."""
    gap_s: float
    from_s: float
    where: str
    until_s: float


class Holes(NamedTuple):
    """A recording's holes (``holes_summary``): how many, the longest and where it starts (s
    from the recording's start; its file and line), and the note that says so."""
    hole_count: int
    longest_s: float
    longest_from_s: float
    longest_where: str
    note: str


def find_holes(points: list[tuple[float, str]], usual_s: float) -> list[Hole]:
    """The one rule for a recording's holes: two of its steps (``points``: a bus log's
    SENSOR_ADC frames, a bench CSV's rows, as (s from its start, where)) more than
    ``LOG_HOLE_PERIODS`` times ``usual_s``, its usual step, apart."""
    return [Hole(b[0] - a[0], a[0], a[1], b[0]) for a, b in zip(points, points[1:])
            if b[0] - a[0] > LOG_HOLE_PERIODS * usual_s]


def holes_summary(holes: list[Hole], bus_log: bool,
                  ended_inside: bool = False) -> Optional[Holes]:
    """What the summary says of a recording's ``holes`` (``find_holes``), None for none: a
    bus log's steps are its SENSOR_ADC frames, so the firmware sees no hole; a bench CSV's
    periods go on through one, its row before held (``ended_inside``: a replay that ended
    inside the last of them, as a bench CSV's can)."""
    if not holes:
        return None
    longest = max(holes, key=lambda h: h.gap_s)
    first = holes[0]
    many = (f"{len(holes)} holes, the first at {first.from_s:.6f} s ({first.where}), the "
            "longest " if len(holes) > 1 else "a hole: ")
    if bus_log:
        note = (f"the recording's SENSOR_ADC frames have {many}{longest.gap_s:.6f} s between "
                f"two, from {longest.from_s:.6f} s after the log's first frame "
                f"({longest.where}); the firmware steps once per SENSOR_ADC, so in the replay "
                "the frames either side of a hole are one control period apart")
    else:
        note = (f"the recording's rows have {many}{longest.gap_s:.6f} s between two, from "
                f"{longest.from_s:.6f} s after its first row ({longest.where}); the replay "
                "holds the row before a hole through it, as it holds every row until the next")
        if ended_inside:
            last = holes[-1]
            note += (f"; the replay ended inside {'it' if len(holes) == 1 else 'the last'}, the "
                     f"row before it held from {last.from_s:.6f} s to the end")
    return Holes(len(holes), round(longest.gap_s, 6), round(longest.from_s, 6), longest.where,
                 note)


def check_spacing(path: Path, steps: list[tuple[float, str]], period_s: float) -> list[Hole]:
    """A bus log's SENSOR_ADC frames (``steps``: their times and where each is) must come about
    one control period apart. Two more than ``BENCH_MAX_GAP_S`` apart (the bench CSV's limit)
    are refused at the second's line: a hole in the log, or a clock in other units. The period
    is the median over stretches of ``SPACING_STRETCH`` spacings of their mean (a median, so a
    hole does not read as another period; of means, as the frames sit at varying offsets within
    their periods), holes left out, within ``PERIOD_TOLERANCE``. Returns the log's holes
    (``find_holes``, at the control period), which replay as one period each."""
    if len(steps) < 2:
        return []
    gaps = [(b[0] - a[0], a, b) for a, b in zip(steps, steps[1:])]
    for gap, (t_a, where_a), (t_b, where_b) in gaps:
        if gap > BENCH_MAX_GAP_S:
            raise UserError(f"field timestamp: this SENSOR_ADC is {gap:g} s after the one before "
                            f"({where_a}, at {t_a:.6f} s from the log's first frame); frames "
                            f"more than {BENCH_MAX_GAP_S:g} s apart are a hole in the log (or a "
                            "clock not in seconds): replay the parts either side on their own",
                            where_b)
    spacings = [gap for gap, _a, _b in gaps if gap <= LOG_HOLE_PERIODS * period_s] \
        or [gap for gap, _a, _b in gaps]
    means = sorted(math.fsum(spacings[k:k + SPACING_STRETCH]) / len(spacings[k:k + SPACING_STRETCH])
                   for k in range(0, len(spacings), SPACING_STRETCH))
    spacing = means[(len(means) - 1) // 2]
    if abs(spacing - period_s) > PERIOD_TOLERANCE * period_s:
        spacing_us = 10 * round(spacing * 1e5)  # (to 10 us: the frames' offsets within a period)
        raise UserError(f"field timestamp: its SENSOR_ADC frames are {spacing_us} us apart (the "
                        f"median of their spacing over stretches of {SPACING_STRETCH} frames); "
                        + _period_hint(spacing_us, period_s), str(path))
    return find_holes(steps, period_s)


def _is_clear_faults(codec: C.Codec, frame: Frame) -> bool:
    """A HIL_CTRL to pass on: CLEAR FAULTS, or a malformed one (the firmware's to judge)."""
    record = codec.decode(*frame)
    return record is None or (isinstance(record, C.HilCtrl)
                              and record.command == C.CMD_CLEAR_FAULTS)


def _recorded_cmd(codec: C.Codec, frame: Frame) -> Recorded:
    """A recorded ESC_CMD; one failing its CRC is marked (``crc_ok``), not compared."""
    rec = codec.decode(*frame)
    assert isinstance(rec, C.EscCmd)  # the caller checked its id and length
    return Recorded(rec.motor_current_cmd_a, rec.supercap_switch_closed,
                    rec.supercap_current_cmd_a, frame[1], rec.crc_ok)


def _recorded_status(codec: C.Codec, frame: Frame) -> Optional[RecordedStatus]:
    """A recorded FW_STATUS; None if it is malformed (one failing its CRC is marked)."""
    rec = codec.decode(*frame)
    if not isinstance(rec, C.FwStatus):
        return None
    return RecordedStatus(rec.state, rec.fault_bits, rec.counter, rec.crc_ok)


#: The plant parameters a replay reads (``_Sensing``: a bench CSV's physical values turned into
#: the counts the bench's sensors would send); a bus log's replay reads none.
BENCH_PLANT_PARAMS = ("plant.sensors.", "plant.drivetrain.gear_ratio", "plant.motor.pole_pairs",
                      "plant.vehicle.wheel_radius_m")


def replay_unread(name: str, bench_csv: bool) -> Optional[str]:
    """Why a replay never reads parameter ``name`` (it runs the firmware alone on the recorded
    inputs); None if it may."""
    if not name.startswith("plant."):
        return None
    if bench_csv and name.startswith(BENCH_PLANT_PARAMS):
        return None
    if bench_csv:
        return ("a replay runs the firmware alone on the recorded inputs; of the plant, a bench "
                "CSV's physical values read only the sensor chain (plant.sensors.*, "
                "plant.drivetrain.gear_ratio, plant.motor.pole_pairs, plant.vehicle."
                "wheel_radius_m)")
    return ("a replay runs the firmware alone on the recorded frames: a bus log's replay reads "
            "no plant.* parameter")


class _Sensing:
    """Physical bench values to the counts the plant's sensors would send (no noise)."""

    def __init__(self, tree: Any) -> None:
        p = tree.plant
        self.sc = sc = p.sensors
        self.front_ends = (S.acs712_front_end(sc),
                           S.divider_front_end(sc.battery_divider_top_ohm,
                                               sc.battery_divider_bottom_ohm),
                           S.divider_front_end(sc.bank_divider_top_ohm, sc.bank_divider_bottom_ohm),
                           S.acs712_front_end(sc))
        gear = p.drivetrain.gear_ratio
        # Hall edges per metre travelled: the sensors turn with the motor shaft.
        self.edges_per_m = (p.motor.pole_pairs * sc.hall_edges_per_electrical_rev * gear
                            / (2.0 * math.pi * p.vehicle.wheel_radius_m))

    def adc(self, channel: int, value: float) -> int:
        gain, offset = self.front_ends[channel]
        return S.ads1015_counts(gain * value + offset, self.sc)

    def hall_period_us(self, speed_mps: float) -> int:
        rate = abs(speed_mps) * self.edges_per_m
        if rate <= 0.0 or 1e6 / rate >= S.HALL_PERIOD_MAX_US:
            return S.HALL_PERIOD_MAX_US
        return int(round(1e6 / rate))

    def lever(self, fraction: float) -> int:
        return S.handlebar_counts(fraction, self.sc)


def read_bench_csv(path: Path, tree: Any, codec: C.Codec,
                   target_column: str = BENCH_TARGET) -> Iterator[Step]:
    """A bench CSV's control periods (module notes), frames numbered as the plant numbers them."""
    period = tree.firmware.control_period_s
    rows = bench_rows(path, target_column, period)
    sensing = _Sensing(tree)
    counters = {C.SENSOR_ADC: 0, C.WHEEL_SPEED: 0, C.RIDER_INPUT: 0, C.SPEED_TARGET: 0}
    rider_every = send_every(codec, C.RIDER_INPUT, period)
    target_every = send_every(codec, C.SPEED_TARGET, period)

    def nxt(name: str) -> int:
        value = counters[name]
        counters[name] = e2e.next_counter(value)
        return value

    edges = 0.0
    current = (i for i, held in bench_schedule(rows, period) for _ in range(held))
    for k, i in enumerate(current):
        t = k * period
        line, row, _t = rows[i]
        # each input's counts as given, else from its physical value (BENCH_INPUTS' order)
        counts = [row[c] if c in row
                  else sensing.adc(j, row[p]) if j < 4
                  else sensing.hall_period_us(row[p]) if p == "speed_mps"
                  else sensing.lever(row[p])
                  for j, (_, c, p) in enumerate(BENCH_INPUTS)]
        if "hall_period_us" not in row:
            edges += abs(row["speed_mps"]) * sensing.edges_per_m * period
        throttle, brake = counts[5:7]
        hall_edges = int(row["hall_edges"]) if "hall_edges" in row else int(edges)
        # a negative speed_mps rolls back: the Hall edges' direction (a period has no sign)
        reverse = "hall_period_us" not in row and row["speed_mps"] < 0.0
        frames = [codec.wheel_speed(int(counts[4]), hall_edges & 0xFF, nxt(C.WHEEL_SPEED),
                                    reverse=reverse)]
        if k % rider_every == 0:
            frames.append(codec.rider_input(int(throttle), int(brake), False, 0,
                                            nxt(C.RIDER_INPUT)))
        if target_column in row and k % target_every == 0:
            frames.append(codec.speed_target(row[target_column], True, nxt(C.SPEED_TARGET)))
        frames.append(codec.sensor_adc(tuple(int(c) for c in counts[:4]),  # type: ignore[arg-type]
                                       nxt(C.SENSOR_ADC)))
        recorded = None
        if all(c in row for c in BENCH_COMMANDS):
            recorded = Recorded(row["motor_current_cmd_a"], bool(row["supercap_switch"]),
                                row["supercap_current_cmd_a"], None)
        yield Step(t, frames, recorded, f"{path}:{line}")


def bench_schedule(table: list[Any], period_s: float) -> list[tuple[int, int]]:
    """The one rule for which row of a bench CSV (``bench_rows``' table) each control period
    replays, and so how many periods it holds: period k, k periods after the first row (a
    log's clock need not start at 0), replays the latest row at or before it, up to the last
    row's time. Times are the rows' exact decimals less the first row's, the period as written
    (``decimal_of``): no float rounding, whatever the clock's offset (Unix time, uptime).
    Returns (index into ``table``, periods it is held), in order; the holds add up to the
    number of periods (a row superseded within one period is held for none)."""
    period = decimal_of(period_s)
    first: Fraction = table[1][2]
    total = math.floor((table[-1][2] - first) / period) + 1
    starts = [math.ceil((t - first) / period) for _n, _row, t in table[1:]] + [total]
    return [(i, min(end, total) - start) for i, (start, end) in
            enumerate(zip(starts, starts[1:]), start=1) if min(end, total) > start]


def bench_read_columns(target_column: str = BENCH_TARGET) -> set[str]:
    """Every bench CSV column the replay reads (any other column is left alone)."""
    return {"t_s", "hall_edges", target_column, *BENCH_COMMANDS,
            *(c for _, c, _p in BENCH_INPUTS), *(p for _, _c, p in BENCH_INPUTS)}


def bench_unread_columns(path: Path, target_column: str = BENCH_TARGET) -> list[str]:
    """The header's columns the replay does not read that look like a misspelling of one it
    would and that the header lacks (``hall_edge``, ``Speed_Target_mps``), each with the name
    it reads: other columns are welcome and ignored, but a misspelt optional one (edge count,
    speed target, recorded commands) was left out without a word. A run's own signals.csv
    columns are not misspellings. ``bench_rows`` has checked the file."""
    with path.open(newline="", encoding="utf-8-sig") as f:
        header = [h.strip() for h in next(csv.reader(f), [])]
    absent = sorted(bench_read_columns(target_column) - set(header))
    found = []
    for column in header:
        if column in bench_read_columns(target_column) or column in SIGNALS_COLUMNS:
            continue
        close = column_meant(column, absent)
        if close:
            found.append(f"{column} (did you mean {close}?)")
    return found


#: A unit written after a column's name, ``t_s [s]``, ``speed_mps (m/s)``: names carry their units.
UNIT_AFTER_NAME = re.compile(r"\s*(?:\[[^\]]*\]|\([^)]*\))$")


def column_meant(column: str, names: Iterable[str]) -> Optional[str]:
    """The one of ``names`` (columns the replay reads) that header ``column`` looks like a
    misspelling of, None if none: the one hint for a bench CSV's column names. Letters' case
    and a unit after the name (``T_S``, ``t_s [s]``) aside, difflib-close (``hall_edge``)."""
    return close_match(UNIT_AFTER_NAME.sub("", column), names, cutoff=0.85, fold_case=True)


def _missing_column_hint(header: list[str], names: tuple[str, ...]) -> str:
    """What the header has instead of a required column (one of ``names``), as the error's
    end: ``; columns are lower-case: found 'T_S'``; empty if nothing in it looks like one."""
    for column in header:
        name = column_meant(column, names)
        if name is None:
            continue
        bare = UNIT_AFTER_NAME.sub("", column)
        if bare != column and bare.lower() == name:
            return f"; {column!r}: units go in the name, as {name}"
        if column.lower() == name:
            return f"; columns are lower-case: found {column!r}, give {name}"
        return f"; found {column!r}: did you mean {name}?"
    return ""


#: What a spreadsheet may split its columns by instead of ',' (its locale's list separator).
OTHER_DELIMITERS = {";": "';'", "\t": "tabs", "|": "'|'"}


def _header_not_read(content: str) -> str:
    """Why a bench CSV's first line reads as no header (``no t_s column``), if the file says:
    comment lines before the header, or columns split by another delimiter than ','; else
    empty."""
    first = content.splitlines()[0]
    if first.lstrip().startswith("#"):
        comments = 0
        for line in content.splitlines():
            if not line.lstrip().startswith("#"):
                break
            comments += 1
        which = "line 1 starts" if comments == 1 else f"lines 1 to {comments} start"
        return (f": {which} with '#': no comment lines before the header (delete them: the "
                "header is the first line)")
    split = max(OTHER_DELIMITERS, key=first.count)
    if first.count(split) > first.count(","):
        return (f": the header is split by {OTHER_DELIMITERS[split]}, not ',' (a bench CSV is "
                "comma-separated, with '.' for decimal points: export it so)")
    return ""


def _text_lines(content: str) -> Iterator[str]:
    """``content``'s lines, each with its end of line (``\\n``, ``\\r\\n`` or ``\\r``), one
    at a time, as ``io.StringIO(content, newline="")`` gives them without copying the text."""
    return (m.group() for m in re.finditer(r"[^\r\n]*(?:\r\n?|\n)|[^\r\n]+\Z", content))


def bench_rows(path: Path, target_column: str = BENCH_TARGET,
               period_s: Optional[float] = None) -> list[Any]:
    """[header, (line, {column: value}, t_s exactly as written), ...], every field checked
    (``t_s`` compared as written: ``written_exact``); raises UserError. With
    ``period_s`` (the control period) the rows' median step must be at most
    ``BENCH_MAX_MEDIAN_STEPS`` periods: t_s in seconds, not milliseconds."""
    _refuse_utf16(path)
    try:
        content = utf8_text(path.read_bytes(), path)
        # Counted in a first pass, then read row by row: a list of every row's cell strings
        # held the whole file again, as did a StringIO's copy (4 bytes a character).
        records = sum(1 for _ in csv.reader(_text_lines(content)))
    except (OSError, csv.Error) as exc:
        raise UserError(f"cannot read: {exc}", str(path)) from None
    if not records:
        raise UserError("empty file: expected a header line", str(path))
    if content[-1] not in "\r\n" and content.splitlines()[-1].strip():  # a logger stopped mid-row
        raise UserError("the last line has no end of line: the file was cut short here "
                        "(truncated); if the line is whole, end it with a newline",
                        f"{path}:{records}")
    lines = csv.reader(_text_lines(content))  # read whole once above: no csv.Error
    header = [h.strip() for h in next(lines)]
    if header[:3] == list(PYTHON_CAN_CSV):
        raise UserError("a python-can CSV bus log, not a bench CSV: convert it to a candump "
                        f"log with python -m can.logconvert {path} {path.with_suffix('.log')}",
                        f"{path}:1")
    if "t_s" not in header:
        raise UserError("no t_s column in the header" + (_header_not_read(content) or
                        _missing_column_hint(header, ("t_s",))), f"{path}:1")
    for what, counts, physical in BENCH_INPUTS:
        if counts not in header and physical not in header:
            raise UserError(f"no {what} column: give {counts} or {physical}"
                            + _missing_column_hint(header, (counts, physical)), f"{path}:1")
        if counts in header and physical in header:
            raise UserError(f"the {what} twice: columns {counts} and {physical} (raw counts and "
                            f"physical value); keep one of them", f"{path}:1")
    given = [c for c in BENCH_COMMANDS if c in header]
    if given and len(given) != len(BENCH_COMMANDS):
        missing = [c for c in BENCH_COMMANDS if c not in header]
        raise UserError(f"recorded commands need all of {', '.join(BENCH_COMMANDS)}: "
                        f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} "
                        "missing", f"{path}:1")
    wanted = bench_read_columns(target_column)
    keep = [(j, h) for j, h in enumerate(header) if h in wanted]
    seen: dict[str, int] = {}
    for j, name in keep:
        if name in seen:
            raise UserError(f"field {name}: the header names it twice (columns {seen[name] + 1} "
                            f"and {j + 1})", f"{path}:1")
        seen[name] = j
    optional_blank = {target_column, *BENCH_COMMANDS}
    table: list[Any] = [header]
    last_t: Optional[Fraction] = None
    for n, fields in enumerate(lines, start=2):
        if not fields or all(not x.strip() for x in fields):
            continue
        for j, cell in enumerate(fields):
            if "\n" in cell or "\r" in cell:  # csv ran a quoted field on past its line's end
                name = header[j] if j < len(header) else f"column {j + 1}"
                # Unclosed, csv reads the field to the end of the file: its tail, as written.
                if n == records and j == len(fields) - 1 \
                        and content.endswith(cell.replace('"', '""')):
                    raise UserError(f"field {name}: a quote opened and not closed "
                                    f"({cell.splitlines()[0]!r}...): its field runs on into "
                                    "the lines after", f"{path}:{n}")
                closes = n + len(re.findall(r"\r\n|\r|\n", cell))
                raise UserError(f"field {name}: a quoted field spans lines {n} to {closes} "
                                f"(it opens here with {cell.splitlines()[0]!r} and its quote "
                                f"closes on line {closes}): a field may not span lines",
                                f"{path}:{n}")
        if len(fields) != len(header):
            raise UserError(f"{len(fields)} fields, the header has {len(header)}", f"{path}:{n}")
        row: dict[str, float] = {}
        exact = Fraction(0)
        for j, name in keep:
            text = fields[j].strip()
            if text == "" and name in optional_blank:
                continue  # a blank target or command: none at this row
            try:
                value = written_number(text)
            except ValueError:
                raise UserError(f"field {name}: {text!r} is not a number", f"{path}:{n}") from None
            if not math.isfinite(value):
                raise UserError(f"field {name}: {text!r} is not finite", f"{path}:{n}")
            low, high, whole = BENCH_RANGES.get(name, (-math.inf, math.inf, False))
            if not low <= value <= high or (whole and value != int(value)):
                kind = "a whole number" if whole else "a number"
                raise UserError(f"field {name}: {text!r} is not {kind} within {low:g}..{high:g}",
                                f"{path}:{n}")
            row[name] = value
            if name == "t_s":
                exact = written_exact(text)
        if last_t is not None and exact <= last_t:
            raise UserError(f"field t_s: {row['t_s']:g} does not increase", f"{path}:{n}")
        if last_t is not None and exact - last_t > BENCH_MAX_GAP_S:
            raise UserError(f"field t_s: {row['t_s']:g} is {float(exact - last_t):g} s after "
                            f"the row before; rows more than {BENCH_MAX_GAP_S:g} s apart are a "
                            "gap in the log, or t_s is not in seconds", f"{path}:{n}")
        last_t = exact
        table.append((n, row, exact))
    if len(table) < 2:
        raise UserError("no data rows", str(path))
    if period_s is not None and len(table) > 2:
        exact_median, (line_a, row_a, _a), (line_b, row_b, _b) = _median_step(table)
        median = float(exact_median)
        if median > BENCH_MAX_MEDIAN_STEPS * period_s:
            # The unit is the column's, not a row's: the header line, with a step as found.
            raise UserError(f"field t_s: its rows are {median:g} apart (the median step, e.g. "
                            f"{row_a['t_s']:g} to {row_b['t_s']:g} on lines {line_a} and "
                            f"{line_b}): as seconds, one row per {median / period_s:.0f} "
                            f"control periods of {period_s * 1e3:g} ms; t_s looks like "
                            "milliseconds (or microseconds): give t_s in seconds", f"{path}:1")
    return table


def _channels_hint(path: Path, codec: C.Codec) -> str:
    """The channels a bus log has this DBC's frames on, as the error's end (the several-buses
    error names them so): ``; this DBC's frames are on channels can0, can1: replay one with
    --log-channel can0 or --log-channel can1``."""
    channels: list[str] = []
    for _stamp, on, msg, _where in read_log_frames(path, cut=[]):
        if codec.frame_of(msg) is not None and on not in channels:
            channels.append(on)
    if not channels:
        return "; it has no frame of this DBC on any channel"
    options = " or ".join(f"--log-channel {c}" for c in channels)
    return (f"; this DBC's frames are on channel{'s' * (len(channels) > 1)} "
            f"{', '.join(channels)}: replay {'one' if len(channels) > 1 else 'it'} with {options}")


def _median_step(table: list[Any]) -> tuple[Fraction, Any, Any]:
    """A bench CSV's (``bench_rows``' table, two rows at least) median step between rows, as
    written, with the two rows it is between."""
    steps = sorted(((b[2] - a[2], a, b) for a, b in zip(table[1:], table[2:])),
                   key=lambda step: step[0])
    return steps[(len(steps) - 1) // 2]


def bench_median_step(table: list[Any]) -> float:
    """A bench CSV's usual row step (s): the median, 0 for a single row."""
    return float(_median_step(table)[0]) if len(table) > 2 else 0.0


def count_steps(recording: Path, tree: Any, codec: C.Codec,
                channel: Optional[str] = None, cut: Optional[list[str]] = None,
                holes: Optional[list[Hole]] = None) -> int:
    """How many control periods the recording holds; reads (and so checks) all of it. With
    ``cut``, a bus log cut short is read as far as it is whole (``read_log_frames``); with
    ``holes`` (a list), it gets the recording's holes (``find_holes``: a bus log's
    ``check_spacing``, a bench CSV's at its median row step), if any."""
    period_s = tree.firmware.control_period_s
    if recording.suffix.lower() in LOG_SUFFIXES:
        stamps = [(step.t_s, step.where) for step in read_bus_log(
            recording, codec, with_inputs=False, channel=channel, period_s=period_s, cut=cut)]
        found = check_spacing(recording, stamps, period_s)
        if not stamps:
            on = f" on channel {channel} (--log-channel)" if channel is not None else ""
            raise UserError(f"no SENSOR_ADC frame{on} in it: nothing to replay"
                            + (_channels_hint(recording, codec) if channel is not None else ""),
                            str(recording))
    else:
        rows = bench_rows(recording, period_s=period_s)
        first = rows[1][2]
        rows_at = [(float(t - first), f"{recording}:{line}") for line, _row, t in rows[1:]]
        found = find_holes(rows_at, bench_median_step(rows))
    if holes is not None:
        holes.extend(found)
    if recording.suffix.lower() in LOG_SUFFIXES:
        return len(stamps)
    return sum(held for _i, held in bench_schedule(rows, period_s))
