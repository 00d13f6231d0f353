"""``regen-hil dbc frames``: a bus log's frames decoded with the DBC, one line each, with the
E2E verdict of each (profile 1 CRC in byte 0, alive counter in byte 1) and its timing against
the DBC's ``GenMsgCycleTime``; or, with ``--stats``, a table per message.

The log is read twice: once to check all of it (a bad log refused, a cut-short one noted, before a
line is printed) and find its earliest frame and channels, then to print. Times are from
the earliest frame, which need not be the first line. E2E verdicts and
periods are worked out over every frame of an id on its channel, whatever the filters show,
so a frame has the same verdict with or without ``--message``, ``--start`` or ``--end``.
"""

from __future__ import annotations

import math
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Hashable, Iterator, NamedTuple, Optional

import cantools

from firmware import e2e

from . import codec as C
from . import schedule
from .dbc_check import bitrate_bps
from .errors import UserError, close_match
from .recorder import bus_load_pct, frame_bits
from .recordings import read_log_frames

#: A frame is late when it comes more than this many cycle times after the previous frame of
#: its id: between one period's jitter and a frame missed.
LATE_CYCLES = 1.5


def is_late(gap: float, cycle: Optional[float]) -> bool:
    """A gap (in the cycle's unit) over LATE_CYCLES cycles of a cyclic message (cycle > 0;
    0 or None: an event message, never late)."""
    return cycle is not None and cycle > 0 and gap > LATE_CYCLES * cycle


class Gaps:
    """The one rule for a frame's gap, the listing's (``inspect``) and ``--stats``': the time
    since the previous frame of its key (channel, id, format, kind: data or remote frames),
    whose frames it is given in order. A malformed frame (another length than the DBC's) has
    none and is not the previous one of the next: it is no period of its message, and would
    split the one it falls in (a late frame would hide behind it, and it look late itself)."""

    def __init__(self) -> None:
        self._last: dict[Hashable, float] = {}

    def since(self, key: Hashable, stamp: float, malformed: bool = False) -> Optional[float]:
        if malformed:
            return None
        before = self._last.get(key)
        self._last[key] = stamp
        return None if before is None else stamp - before


#: Bit-field signals whose bits a value table names: (message, signal) -> (value-table signal,
#: the value naming bit 0). FaultBits' bit i is LastFaultCode i + 1 (the DBC's comments).
BIT_NAMES = {(C.FW_STATUS, "FaultBits"): ("LastFaultCode", 1)}

# Error kinds, each a column of the --stats table.
CRC, JUMP, REPEAT, INVALID, MALFORMED = ERRORS = ("crc", "jump", "repeat", "invalid",
                                                  "malformed")
# Frames that are no data frame (``Inspected.kind``; "" for a data frame).
REMOTE, ERROR_FRAME = "remote", "error frame"
#: A candump error frame's class bits (linux/can/error.h), bit 0 first.
ERROR_CLASSES = ("tx timeout", "lost arbitration", "controller problem", "protocol violation",
                 "transceiver status", "no ack", "bus off", "bus error", "restarted",
                 "error counters")


class Selection(NamedTuple):
    """What to show: frames by (id, 29-bit) (None: all), a time window (s from the log's earliest
    frame), one channel (None: all), errors only."""

    ids: Optional[frozenset[tuple[int, bool]]] = None
    start_s: float = 0.0
    end_s: float = math.inf
    channel: Optional[str] = None
    errors_only: bool = False


class Inspected(NamedTuple):
    """One frame with what this DBC and the E2E checks make of it."""

    t_s: float  # from the log's earliest frame
    channel: str
    frame_id: int
    extended: bool
    fd: bool
    data: bytes
    name: Optional[str]  # the DBC message; None for a frame not of this DBC
    error: str  # "" (ok, or not this DBC's), CRC, JUMP, REPEAT, INVALID or MALFORMED
    verdict: str  # "ok", "CRC error ...", "counter jump A -> B (N frames lost)", ...; "" if
    #  not this DBC's or a message without the E2E signals (``Codec.has_e2e``)
    gap_s: Optional[float]  # since the previous frame of its id on its channel (``Gaps``);
    #  None: the first, or a malformed frame
    cycle_s: float  # the DBC's cycle time, 0 for an event message or a foreign frame
    kind: str = ""  # "" a data frame, REMOTE or ERROR_FRAME (its frame_id: the error class)
    dlc: int = 0  # a remote frame's DLC

    @property
    def late(self) -> bool:
        return self.gap_s is not None and is_late(self.gap_s, self.cycle_s)


class LogShape(NamedTuple):
    """What the checking pass finds: the earliest frame's time stamp, the channels in order of
    their first frame, those that carry this DBC's frames, and the control period the first
    HIL_CTRL START states (None: no START states one, as in a ``sil --bus-log`` log)."""

    t0: Optional[float]
    channels: list[str]
    dbc_channels: list[str]
    period_s: Optional[float] = None
    frames_to_end: Optional[int] = None  # frames up to the last one before scan's end_s
    last_s: float = 0.0  # the latest time of those frames, from the earliest
    #: A log cut short (a writer killed, a full disk), read as far as it is whole: the one
    #: line that says so (``recordings.truncation``); None for a whole log.
    truncated: Optional[str] = None
    #: Where the earliest frame is (``FILE:LINE``, a BLF's ``FILE: frame N``) when it is not the
    #: first: times are from it, and a line says so.
    earliest_at: str = ""


def message_ids(codec: C.Codec, names: list[str]) -> Optional[frozenset[tuple[int, bool]]]:
    """The frames ``--message`` picks, as (id, 29-bit): DBC message names (that message's
    format: not a 29-bit frame of another node that has its id), or ids in hex as candump
    writes them, of any frame, this DBC's or not (``_frame_id``). None for no ``--message``."""
    if not names:
        return None
    by_id = {(m.frame_id, bool(m.is_extended_frame)): name for name, m in codec.messages.items()}
    ids = set()
    for text in names:
        if text in codec.ids:
            ids.add((codec.ids[text], bool(codec.messages[text].is_extended_frame)))
        else:
            ids.add(_frame_id(text, by_id, list(codec.ids)))
    return frozenset(ids)


def _frame_id(text: str, by_id: dict[tuple[int, bool], str], names: list[str]
              ) -> tuple[int, bool]:
    """(id, 29-bit) of an id ``--message`` gives in hex: 3 digits an 11-bit id (``110``), 8
    digits a 29-bit one (``00000110``), as candump writes them, or ``0x`` and 1 to 8 digits
    (``0x110``; 29-bit where written with 8 digits or above 0x7FF). UserError for anything
    else, and for bare digits that in decimal are another DBC message's id (``272``, as the
    DBC's ``BO_`` line writes SENSOR_ADC's 0x110): that id's frame or 0x272, which one?"""
    m = re.fullmatch(r"(0[xX])?([0-9A-Fa-f]+)", text)
    if m is None:
        close = close_match(text.upper(), names, cutoff=0.6)
        hint = f"did you mean {close}? " if close else ""
        raise UserError(f"--message {text}: no such message in the DBC ({hint}its messages: "
                        f"{', '.join(names)}; or give an id in hex, e.g. 110)")
    prefixed, digits = m.group(1) is not None, m.group(2)
    value = int(digits, 16)
    extended = len(digits) == 8 or value > 0x7FF
    decimal = (by_id.get((int(digits), len(digits) == 8))
               if not prefixed and digits.isdigit() and int(digits) != value else None)
    as_hex = f"{int(digits):0{8 if len(digits) == 8 else 3}X}" if decimal else ""
    if len(digits) > 8 or not prefixed and len(digits) not in (3, 8):
        also = f"; {digits} in decimal is {decimal}'s id, 0x{as_hex}" if decimal else ""
        raise UserError(f"--message {text}: no message of the DBC, nor an id in hex as "
                        "candump writes one: 3 digits for an 11-bit id (110), 8 for a 29-bit "
                        f"one (00000110), or 0x and 1 to 8 digits (0x110){also}")
    if decimal:
        raise UserError(f"--message {text}: ids are read in hex, as candump writes them, but "
                        f"{digits} in decimal is {decimal}'s id (0x{as_hex}): give {decimal} "
                        f"or {as_hex} for that frame, 0x{digits} for the frame 0x{digits}")
    if value > 0x1FFFFFFF or not prefixed and len(digits) == 3 and value > 0x7FF:
        raise UserError(f"--message {text}: not a CAN id (at most 7FF with 3 digits, "
                        "1FFFFFFF with 8)")
    return value, extended


def scan(path: Path, codec: C.Codec, end_s: float = math.inf) -> LogShape:
    """Read and check the whole log (``read_log_frames``): its earliest time stamp (a log need
    not be in time order: two captures put one after the other, frames of two senders
    stamped each by its own), channels, the control period its first HIL_CTRL START states,
    and how many frames there are up to the last one at most ``end_s`` after the earliest
    (the second pass need read no further)."""
    period_s: Optional[float] = None
    channels: dict[str, bool] = {}  # channel: carries this DBC's frames
    stamps = array("d")
    earliest, earliest_at = math.inf, ""  # the earliest frame after the first, and where
    cut: list[str] = []
    for stamp, channel, msg, where in read_log_frames(path, special=True, cut=cut):
        if stamps and stamp < min(stamps[0], earliest):
            earliest, earliest_at = stamp, where
        stamps.append(stamp)
        frame = codec.frame_of(msg)
        channels[channel] = channels.get(channel, False) or frame is not None
        if (period_s is None and frame is not None and frame[0] == codec.ids.get(C.HIL_CTRL)
                and codec.is_projects(C.HIL_CTRL)):
            record = codec.decode(*frame)
            if (isinstance(record, C.HilCtrl) and record.crc_ok
                    and record.command == C.CMD_START and record.period_us):
                period_s = record.period_us / 1e6
    t0 = min(stamps) if stamps else None
    frames_to_end, last_s = 0, 0.0
    if t0 is not None:
        for index, stamp in enumerate(stamps):
            if stamp - t0 <= end_s:
                frames_to_end, last_s = index + 1, max(last_s, stamp - t0)
    return LogShape(t0, list(channels), [c for c, ours in channels.items() if ours], period_s,
                    frames_to_end, last_s, cut[0] if cut else None, earliest_at)


def cycle_s(codec: C.Codec, name: str, period_s: Optional[float]) -> float:
    """The time between two frames of message ``name`` as the nodes send them at the log's
    control period (``schedule.sent_cycle_s``): ESC_CMD, SENSOR_ADC and WHEEL_SPEED go every
    period whatever their ``GenMsgCycleTime``. Without a stated period, the DBC's cycle."""
    if period_s is None:
        return codec.cycle_s[name]
    return schedule.sent_cycle_s(name, codec.cycle_s[name], period_s)


def period_note(codec: C.Codec, shape: LogShape) -> str:
    """Say so when the cycles judged are not the DBC's: the log's HIL_CTRL START states
    another control period."""
    if shape.period_s is None:
        return ""
    off = [n for n in codec.messages if not math.isclose(
        cycle_s(codec, n, shape.period_s), codec.cycle_s[n], rel_tol=1e-6)]
    if not off:
        return ""
    dbc = ", ".join(f"{n} {codec.cycle_s[n] * 1e3:g} ms" for n in off)
    return (f"the log's HIL_CTRL START states a {shape.period_s * 1e3:g} ms control period: "
            f"cycle times (and late frames) are as the nodes send at it, not the DBC's "
            f"GenMsgCycleTime ({dbc})")


def inspect(path: Path, codec: C.Codec, t0: float, period_s: Optional[float] = None,
            frames: Optional[int] = None) -> Iterator[Inspected]:
    """Every frame of the log, a data frame with its E2E verdict, and the time since the
    previous frame of its id (and kind) on its channel (``Gaps``, as ``stats`` measures it:
    none for a malformed frame, which the next one's spans); remote and error frames as they
    are, an error frame without a time since the last. The alive counter is checked with the
    firmware's ``CounterMonitor`` per id, each step of more than 1 a jump (the firmware accepts
    up to ``e2e_max_counter_delta``): only frames of the right length and a good CRC count, a jump
    resynchronises, the first frame of an id is ok. Each error is reported once, at its frame:
    the counter may step over the frames since the last good one that failed their CRC or were
    malformed (they were there, not lost). Cycle times are ``cycle_s`` at ``period_s``. Only
    the first ``frames`` (None: all) are read."""
    monitors: dict[tuple[str, int, bool, bool], e2e.CounterMonitor] = {}
    bad_since_good: dict[tuple[str, int, bool, bool], int] = {}
    gaps = Gaps()
    # (a log cut short as scan read it: scan has said so)
    for index, (stamp, channel, msg, _) in enumerate(read_log_frames(path, special=True,
                                                                     cut=[])):
        if frames is not None and index >= frames:
            return
        if msg.is_error_frame:
            yield Inspected(stamp - t0, channel, msg.arbitration_id, False, False,
                            bytes(msg.data or b""), None, "", "", None, 0.0, ERROR_FRAME)
            continue
        if msg.is_remote_frame:
            gap = gaps.since((channel, msg.arbitration_id, bool(msg.is_extended_id), REMOTE),
                             stamp)
            named = codec.name_of(msg)
            yield Inspected(stamp - t0, channel, msg.arbitration_id, bool(msg.is_extended_id),
                            False, b"", named, "", "", gap, 0.0, REMOTE, msg.dlc)
            continue
        key = (channel, msg.arbitration_id, bool(msg.is_extended_id), bool(msg.is_fd))
        data = bytes(msg.data)
        frame = codec.frame_of(msg)
        name = codec.name_of(msg) if frame is not None else None
        error = verdict = ""
        cycle = 0.0
        if name is not None:
            message = codec.messages[name]
            cycle = cycle_s(codec, name, period_s)
            monitor = monitors.setdefault(key, e2e.CounterMonitor())
            bad = bad_since_good.get(key, 0)
            bad_since_good[key] = bad + 1  # until it proves good
            if len(data) != message.length:
                error = MALFORMED
                verdict = f"malformed: {len(data)} bytes, the DBC's {name} has {message.length}"
            elif not codec.has_e2e(name):
                pass  # another DBC's message without the E2E signals: no verdict
            elif not e2e.check(msg.arbitration_id, data):
                error = CRC
                expected = e2e.profile1_crc(msg.arbitration_id, data[1:])
                verdict = f"CRC error (byte 0 is {data[0]:02X}, the CRC is {expected:02X})"
            else:
                counter = e2e.counter_of(data)
                previous = monitor.last_counter
                monitor.max_delta = 1 + min(bad, e2e.COUNTER_MODULO - 2)
                status = monitor.check(counter)
                bad_since_good[key] = 0
                if status == e2e.STATUS_WRONG_SEQUENCE:
                    error = JUMP
                    verdict = jump_verdict(previous, counter, bad)
                elif status == e2e.STATUS_REPEATED:
                    error = REPEAT
                    verdict = f"repeated counter {counter}"
                elif status == e2e.STATUS_INVALID:
                    error = INVALID
                    verdict = f"invalid counter {counter} (0..{e2e.COUNTER_MODULO - 1})"
                else:
                    verdict = "ok"
        yield Inspected(stamp - t0, channel, msg.arbitration_id, bool(msg.is_extended_id),
                        bool(msg.is_fd), data, name, error, verdict,
                        gaps.since((*key, ""), stamp, error == MALFORMED), cycle)


def jump_verdict(previous: int, counter: int, bad: int = 0) -> str:
    """``counter jump 2 -> 4 (1 frame lost)``: the frames the counter stepped over (modulo
    15: 5 -> 1 is 10 lost), less the ``bad`` ones since the last good frame, which came (with
    a CRC error or the wrong length) and are reported at their own frames."""
    delta = (counter - previous) % e2e.COUNTER_MODULO
    lost = delta - 1 - bad
    besides = f", besides {bad} with an error" if bad else ""
    return f"counter jump {previous} -> {counter} ({lost} frame{'s' * (lost != 1)} lost{besides})"


def shown(frame: Inspected, selection: Selection) -> bool:
    """Whether the selection shows the frame: an error frame has no id for ``--message`` to
    pick, and is one ``--errors`` shows."""
    error_frame = frame.kind == ERROR_FRAME
    return ((selection.ids is None
             or not error_frame and (frame.frame_id, frame.extended) in selection.ids)
            and selection.start_s <= frame.t_s <= selection.end_s
            and (selection.channel is None or frame.channel == selection.channel)
            and (not selection.errors_only or frame.error != "" or error_frame))


def begin(path: Path, codec: C.Codec, selection: Selection = Selection()) -> LogShape:
    """The checking pass (``scan``: a log with no frame is refused), and ``--log-channel``
    checked against its channels."""
    shape = scan(path, codec, selection.end_s)
    if selection.channel is not None and selection.channel not in shape.channels:
        have = ", ".join(shape.channels) if shape.channels else "none, it has no data frame"
        raise UserError(f"no frame on channel {selection.channel} (--log-channel); its "
                        f"channels: {have}", str(path))
    return shape


def frame_lines(path: Path, codec: C.Codec, selection: Selection = Selection(),
                shape: Optional[LogShape] = None) -> Iterator[str]:
    """One line per frame shown (``format_frame``), after the whole log has been checked
    (``shape``: by ``begin`` already)."""
    shape = shape or begin(path, codec, selection)
    if shape.t0 is None:
        return
    several = len(shape.channels) > 1 and selection.channel is None
    width = max(len(c) for c in shape.channels) if several else 0
    for frame in inspect(path, codec, shape.t0, shape.period_s, shape.frames_to_end):
        if shown(frame, selection):
            yield format_frame(codec, frame, width if several else None)


def _hex_id(frame: Inspected) -> str:
    return f"{frame.frame_id:08X}" if frame.extended else f"{frame.frame_id:03X}"


def _raw(frame: Inspected) -> str:
    return f"[{len(frame.data)}]" + "".join(f" {b:02X}" for b in frame.data)


def error_classes(bits: int) -> str:
    """A candump error frame's class bits by name (``bus error|no ack``); "" for none."""
    names = [name for i, name in enumerate(ERROR_CLASSES) if bits >> i & 1]
    rest = bits & ~((1 << len(ERROR_CLASSES)) - 1)
    return "|".join(names + ([f"0x{rest:X}"] if rest else []))


def format_frame(codec: C.Codec, frame: Inspected, channel_width: Optional[int] = None) -> str:
    """``TIME [CHANNEL] ID NAME(Signal: value unit, ...)  E2E verdict[; late ...]``; a frame of
    the wrong length ``TIME ID NAME [n] bytes  malformed: ...``, one not of this DBC
    ``TIME ID unknown [n] bytes``, a remote frame ``TIME ID NAME remote frame [DLC]``, an
    error frame ``TIME error frame (classes) [n] bytes``. TIME in seconds from the log's first
    frame, ID in hex as candump prints it (8 digits for a 29-bit id)."""
    head = f"{frame.t_s:10.6f}  "
    if channel_width is not None:
        head += f"{frame.channel:<{channel_width}}  "
    if frame.kind == ERROR_FRAME:
        classes = error_classes(frame.frame_id)
        return (head + "error frame" + (f" ({classes})" if classes else "")
                + (" " + _raw(frame) if frame.data else ""))
    head += _hex_id(frame) + "  "
    if frame.kind == REMOTE:
        return head + f"{frame.name or 'unknown'} remote frame [{frame.dlc}]"
    if frame.name is None:
        return head + "unknown " + ("FD " if frame.fd else "") + _raw(frame)
    if frame.error == MALFORMED:
        line = f"{head}{frame.name} {_raw(frame)}  {frame.verdict}"
    else:
        try:
            line = f"{head}{frame.name}({format_signals(codec, frame.name, frame.data)})"
        except cantools.database.DecodeError as e:  # a multiplexer value with no signals
            line = f"{head}{frame.name} {_raw(frame)}  undecodable: {e}"
        line += f"  E2E {frame.verdict}" if frame.verdict else ""
    if frame.late:
        assert frame.gap_s is not None
        line += (f"; late: {frame.gap_s * 1e3:.2f} ms after the previous "
                 f"(cycle {frame.cycle_s * 1e3:g} ms)")
    return line


def _decimals(step: float) -> int:
    """Decimals that show every multiple of ``step`` exactly (0.01: 2, 0.5: 1, 1: 0)."""
    for d in range(10):
        if abs(step * 10 ** d - round(step * 10 ** d)) < 1e-9 * 10 ** d:
            return d
    return 10


def _fixed(steps: int, decimals: int) -> str:
    """A whole number of 10**-decimals steps in decimals (12345, 2: 123.45; -1: 12345)."""
    if decimals <= 0:
        return str(steps)
    whole, fraction = divmod(abs(steps), 10 ** decimals)
    return f"{'-' * (steps < 0)}{whole}.{fraction:0{decimals}d}"


class _SignalFormat(NamedTuple):
    name: str
    choices: dict[int, str]  # the value table, {} for none
    bit_names: Optional[tuple[str, ...]]  # a bit field's names, bit 0 first
    scale: float
    offset: float
    decimals: Optional[int]  # -1: a whole number; None: a float signal, shown as it is
    unit: str
    #: The scale and offset in whole steps of 10**-decimals (0.01 A: 1 and 0), so that a value
    #: is worked out in integers to its last digit (a float holds 53 bits of a 64-bit field);
    #: None where they are no exact decimals (a scale of 1/3) or for a float signal.
    steps: Optional[tuple[int, int]] = None


_FORMATS: dict[tuple[int, str], list[_SignalFormat]] = {}


def _formats(codec: C.Codec, name: str) -> list[_SignalFormat]:
    """How to print each signal of message ``name``, worked out once per codec."""
    key = (id(codec), name)
    if key not in _FORMATS:
        message = codec.messages[name]
        by_name = {s.name: s for s in message.signals}
        formats = []
        for signal in message.signals:
            bit_names = None
            if (name, signal.name) in BIT_NAMES:
                table, first = BIT_NAMES[(name, signal.name)]
                choices: Any = (by_name[table].choices or {}) if table in by_name else {}
                bit_names = tuple(str(choices.get(bit + first, f"bit{bit}"))
                                  for bit in range(signal.length))
            scale, offset = float(signal.scale), float(signal.offset)
            whole = scale == int(scale) and offset == int(offset)
            decimals = (None if signal.is_float else -1 if whole
                        else max(_decimals(scale), _decimals(offset)))
            exact = decimals is not None and decimals < 10
            unit = 10 ** max(decimals or 0, 0)
            formats.append(_SignalFormat(
                signal.name, {int(k): str(v) for k, v in (signal.choices or {}).items()},
                bit_names, scale, offset, decimals, signal.unit or "",
                (round(scale * unit), round(offset * unit)) if exact else None))
        _FORMATS[key] = formats
    return _FORMATS[key]


def format_signals(codec: C.Codec, name: str, data: bytes) -> str:
    """The message's signals in DBC order as cantools' decode prints them (``Name: value
    unit``, a value-table name for a value it names), values rounded to their scale's step
    (0.57 A, not 0.5700000000000001 A), bit fields with the names of their set bits after
    the unit (``FaultBits: 1026 bitfield (E2eError|SensorFault)``)."""
    raw: Any = codec.messages[name].decode(data, decode_choices=False, scaling=False)
    parts = []
    for f in _formats(codec, name):
        if f.name not in raw:  # a multiplexed signal of another multiplexer value
            continue
        if f.decimals is None:  # an IEEE float: no count of steps to round
            text = str(raw[f.name] * f.scale + f.offset)
            parts.append(f"{f.name}: {text} {f.unit}" if f.unit else f"{f.name}: {text}")
            continue
        value = int(raw[f.name])
        if value in f.choices:
            parts.append(f"{f.name}: {f.choices[value]}")
        elif f.bit_names is not None:
            bits = [b for i, b in enumerate(f.bit_names) if value >> i & 1]
            parts.append(f"{f.name}: {value}" + (f" {f.unit}" if f.unit else "")
                         + (f" ({'|'.join(bits)})" if bits else ""))
        elif f.steps is not None:
            text = _fixed(value * f.steps[0] + f.steps[1], f.decimals)
            parts.append(f"{f.name}: {text} {f.unit}" if f.unit else f"{f.name}: {text}")
        else:
            text = f"{value * f.scale + f.offset:.{f.decimals}f}"
            parts.append(f"{f.name}: {text} {f.unit}" if f.unit else f"{f.name}: {text}")
    return ", ".join(parts)


@dataclass
class StatsRow:
    channel: str
    name: str  # "unknown" for a frame not of this DBC
    frame_id: int
    extended: bool
    cycle_ms: Optional[float]  # None: not this DBC's (or no data frame); 0: an event message
    count: int = 0
    periods: int = 0  # gaps since the previous frame of the id: how many, their sum, min, max
    period_sum_ms: float = 0.0
    period_min_ms: float = math.inf
    period_max_ms: float = -math.inf
    errors: dict[str, int] = field(default_factory=lambda: dict.fromkeys(ERRORS, 0))
    late: int = 0
    fd: bool = False
    kind: str = ""  # as Inspected's: a row of remote frames (per id) or of error frames, or
    #  MALFORMED: a row of one id's frames of another length than the DBC's
    bits: int = 0  # on the bus, worst case (``frame_bits``); 0 for error frames and CAN FD
    load_pct: Optional[float] = None  # bits over the span (``span_s``); None: not known


class BusLoad(NamedTuple):
    """What the frames shown put on one channel's bus over the span: the measured load, to
    set against the DBC's worst case (``dbc check``'s, at the log's control period)."""

    channel: str
    bits: int
    span_s: float
    load_pct: Optional[float]  # None: a span of 0 (one frame)
    bitrate_bps: int
    bitrate_given: bool  # whether the DBC gives a Baudrate (else 500 kbit/s assumed)
    error_frames: int  # left out: their bits are not known (an error flag cuts a frame short)
    fd_frames: int  # left out: a CAN FD frame's data goes at another bitrate
    window: str = "from the earliest frame to the latest"  # what the span is (``window``)


def window(selection: Selection = Selection()) -> str:
    """The time ``span_s`` measures, in words: ``from the earliest frame to the latest``, or
    ``from --start 5 s to the latest frame up to --end 10 s``."""
    start = ("the earliest frame" if selection.start_s == 0
             else f"--start {selection.start_s:g} s")
    if selection.end_s == math.inf:
        return f"from {start} to the latest" + ("" if selection.start_s == 0 else " frame")
    return f"from {start} to the latest frame up to --end {selection.end_s:g} s"


def dbc_worst_case(codec: C.Codec, rows: list[Any], selection: Selection = Selection()
                   ) -> tuple[Optional[float], str]:
    """The DBC's worst-case load (``dbc check``'s ``rows``, a ``LoadRow`` per message) to set
    the measured one against: the whole bus's, or with ``--message`` that of the DBC messages
    it picks, and their names; None if it picks none of the DBC's."""
    if selection.ids is None:
        return sum(r.load_pct for r in rows), ""
    names = [n for n, m in codec.messages.items()
             if (m.frame_id, bool(m.is_extended_frame)) in selection.ids]
    if not names:
        return None, ""
    return sum(r.load_pct for r in rows if r.name in names), ", ".join(names)


def span_s(shape: LogShape, selection: Selection = Selection()) -> float:
    """The time the measured load is over: from the log's earliest frame (or ``--start``) to
    its latest (or the latest up to ``--end``)."""
    return max(0.0, shape.last_s - selection.start_s)


def stats(path: Path, codec: C.Codec, selection: Selection = Selection(),
          shape: Optional[LogShape] = None) -> list[StatsRow]:
    """Per channel and id, over the frames shown: count, periods, late frames, errors. A
    message's row is its frames of the DBC's length; its malformed frames (another length)
    are a row of their own per id, as its remote frames are, so they are in neither its count
    nor its periods nor its load; error frames are one row per channel. An event message
    (no ``GenMsgCycleTime``: HIL_CTRL) has no periods: the time between two is no cycle. A
    cyclic DBC message (of ``selection.ids``) that never came gets a row with count 0 on the
    channel with most of the DBC's frames (a silent sender is what to look for first on a
    bench capture); an event message never sent, or one on another channel, gets none.
    ``shape``: the log checked by ``begin`` already."""
    shape = shape or begin(path, codec, selection)
    bitrate, _ = bitrate_bps(codec.db)
    span = span_s(shape, selection)
    rows: dict[tuple[str, int, bool, bool, str], StatsRow] = {}
    gaps = Gaps()  # over the frames shown
    dbc_frames: dict[str, int] = {}  # channel: how many of this DBC's frames it has
    if shape.t0 is not None:
        for frame in inspect(path, codec, shape.t0, shape.period_s, shape.frames_to_end):
            if not shown(frame, selection):
                continue
            kind = MALFORMED if frame.error == MALFORMED else frame.kind
            key = (frame.channel, 0 if kind == ERROR_FRAME else frame.frame_id,
                   frame.extended, frame.fd, kind)
            if key not in rows:
                name = {REMOTE: "remote", ERROR_FRAME: "error frames", MALFORMED: "malformed"}\
                    .get(kind, frame.name or "unknown")
                rows[key] = StatsRow(frame.channel, name, frame.frame_id, frame.extended,
                                     None if frame.name is None or kind
                                     else frame.cycle_s * 1e3, fd=frame.fd, kind=kind)
            row = rows[key]
            row.count += 1
            if frame.name is not None and not kind:
                dbc_frames[frame.channel] = dbc_frames.get(frame.channel, 0) + 1
            if kind != ERROR_FRAME and not frame.fd:
                row.bits += frame_bits(0 if kind == REMOTE else len(frame.data),
                                       frame.extended)  # a remote frame has no data field
            gap = gaps.since(key, frame.t_s, kind == MALFORMED)
            if gap is not None and kind != ERROR_FRAME and row.cycle_ms != 0:
                gap_ms = gap * 1e3
                row.periods += 1
                row.period_sum_ms += gap_ms
                row.period_min_ms = min(row.period_min_ms, gap_ms)
                row.period_max_ms = max(row.period_max_ms, gap_ms)
                row.late += is_late(gap_ms, row.cycle_ms)
            if frame.error:
                row.errors[frame.error] += 1
    home = (max(dbc_frames, key=lambda c: dbc_frames[c]) if dbc_frames
            else (shape.dbc_channels or shape.channels[:1] or [""])[0])  # "": an empty log
    if selection.channel in (None, home):
        for name, message in codec.messages.items():
            key = (home, message.frame_id, bool(message.is_extended_frame),
                   bool(message.is_fd), "")
            cycle_ms = cycle_s(codec, name, shape.period_s) * 1e3
            if key not in rows and cycle_ms > 0 and (
                    selection.ids is None
                    or (message.frame_id, bool(message.is_extended_frame)) in selection.ids):
                rows[key] = StatsRow(home, name, message.frame_id,
                                     bool(message.is_extended_frame), cycle_ms,
                                     fd=bool(message.is_fd))
    for row in rows.values():
        if span > 0 and row.kind != ERROR_FRAME and not row.fd:
            row.load_pct = bus_load_pct(row.bits, span, bitrate)
    order = {c: i for i, c in enumerate(shape.channels)}
    return sorted(rows.values(), key=lambda r: (order.get(r.channel, 0), r.kind != ERROR_FRAME,
                                                r.name == "unknown", r.kind == REMOTE,
                                                r.kind == MALFORMED, r.extended, r.frame_id))


def bus_loads(codec: C.Codec, shape: LogShape, rows: list[StatsRow],
              selection: Selection = Selection()) -> list[BusLoad]:
    """The measured load of each channel's rows (``stats``), at the DBC's Baudrate."""
    bitrate, given = bitrate_bps(codec.db)
    span = span_s(shape, selection)
    loads = []
    for channel in dict.fromkeys(r.channel for r in rows):
        mine = [r for r in rows if r.channel == channel]
        bits = sum(r.bits for r in mine)
        loads.append(BusLoad(channel, bits, span,
                             bus_load_pct(bits, span, bitrate) if span > 0 else None, bitrate,
                             given, sum(r.count for r in mine if r.kind == ERROR_FRAME),
                             sum(r.count for r in mine if r.fd), window(selection)))
    return loads


def format_load(load: BusLoad, dbc_pct: Optional[float], several: bool = False,
                dbc_of: str = "") -> str:
    """``bus load: 38.95 % of 500 kbit/s, ...``: the measured load, the bits and the window
    (``load.window``) it is worked out over, and the DBC's worst case (``dbc_pct``, of the
    messages ``dbc_of`` names where --message picks some: ``dbc_worst_case``) to set it
    against; None: the frames shown are none of the DBC's messages."""
    rate = f"{load.bitrate_bps / 1000:g} kbit/s" + (
        "" if load.bitrate_given else " (the DBC gives no Baudrate; this bus's rate assumed)")
    figure = "-" if load.load_pct is None else f"{load.load_pct:.2f} %"
    out = ([f"{load.error_frames} error frames"] * bool(load.error_frames)
           + [f"{load.fd_frames} CAN FD frames"] * bool(load.fd_frames))
    left = f"; leaves out {' and '.join(out)}, whose bits it cannot count" if out else ""
    worst = ("no message of the DBC shown to compare with" if dbc_pct is None else
             f"the DBC's worst case{f' for {dbc_of}' if dbc_of else ''}: {dbc_pct:.2f} %")
    return (f"bus load{f' on {load.channel}' if several else ''}: {figure} of {rate}, "
            f"{load.bits} bits (55 + 10 n a frame, as dbc check counts) in the "
            f"{load.span_s:.3f} s {load.window}{left}; {worst}")


def late_note(shape: LogShape, rows: list[StatsRow]) -> str:
    """Say so when every frame of a message came late in a log that states no control period:
    more likely a log at another period (``sil --bus-log`` writes no HIL_CTRL START) than a
    bus that lost every other frame."""
    if shape.period_s is not None:
        return ""
    late = [r for r in rows if r.cycle_ms and r.periods >= 2 and r.late == r.periods]
    if not late:
        return ""
    means = ", ".join(f"{r.name} (mean period {r.period_sum_ms / r.periods:.2f} ms, cycle "
                      f"{r.cycle_ms:g} ms)" for r in late)
    return (f"every frame of {means} came late: a log at another control period? It has no "
            "HIL_CTRL START to state one (sil --bus-log and an in-process replay write none), so "
            "its frames are judged against the DBC's GenMsgCycleTime")


STATS_COLUMNS = ("count", "load %", "cycle ms", "mean ms", "min ms", "max ms", "late", "CRC errors",
                 "jumps", "repeats", "malformed")


def _stats_id(row: StatsRow) -> str:
    if row.kind == ERROR_FRAME:
        return "-"
    return (f"0x{row.frame_id:08X}" if row.extended else f"0x{row.frame_id:03X}") + (
        " FD" if row.fd else "")


def format_stats(rows: list[StatsRow]) -> str:
    """The --stats table: a row per message (and channel, where there are several), periods
    against the DBC's cycle time, late frames and E2E errors; first a row of the error frames
    where there are any, a row per id of remote frames, a CAN FD frame's id marked ``FD``;
    each row's measured load (``StatsRow.load_pct``); then the totals."""
    several = len({r.channel for r in rows}) > 1
    left = (["channel"] if several else []) + ["message", "id"]
    table = []
    for r in rows:
        cycle = "-" if r.cycle_ms is None else "event" if r.cycle_ms == 0 else f"{r.cycle_ms:g}"
        periods = ([f"{r.period_sum_ms / r.periods:.2f}", f"{r.period_min_ms:.2f}",
                    f"{r.period_max_ms:.2f}"] if r.periods else ["-"] * 3)
        load = "-" if r.load_pct is None else f"{r.load_pct:.2f}"
        table.append(([r.channel] if several else [])
                     + [r.name, _stats_id(r), str(r.count), load, cycle, *periods, str(r.late)]
                     + [str(r.errors[k]) for k in (CRC, JUMP, REPEAT, MALFORMED)])
    total = {k: sum(r.errors[k] for r in rows) for k in ERRORS}
    loads = [r.load_pct for r in rows if r.load_pct is not None]
    load = "" if several or not loads else f"{sum(loads):.2f}"
    table.append((["total"] if several else []) + ["" if several else "total", "",
                 str(sum(r.count for r in rows)), load, "", "", "", "",
                 str(sum(r.late for r in rows))]
                 + [str(total[k]) for k in (CRC, JUMP, REPEAT, MALFORMED)])
    titles = left + list(STATS_COLUMNS)
    widths = [max(len(t), *(len(row[i]) for row in table)) for i, t in enumerate(titles)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i < len(left) - 1 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    lines = [line(titles)] + [line(row) for row in table]
    if total[INVALID]:
        lines.append(f"and {total[INVALID]} frames with an invalid alive counter (15), in no "
                     "column")
    return "\n".join(lines)
