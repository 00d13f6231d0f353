"""Recorders: ``signals.csv`` from the plant side and the bus log (candump -L, ASC or BLF) from
the harness.

Both write as they go and flush often, so a crash or Ctrl-C keeps everything recorded so far.
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
import os
import struct
import time
from datetime import datetime
from pathlib import Path
from typing import Any, NoReturn, Optional, Sequence

import can
from can.io.blf import timestamp_to_systemtime

from .errors import UserError

BITRATE_BPS = 500_000


def named(exc: OSError, path: Path) -> OSError:
    """``exc`` as an OSError naming ``path`` (a failed write() names no file)."""
    if exc.filename is not None and Path(exc.filename) == Path(path):
        return exc
    return OSError(exc.errno, exc.strerror or str(exc), str(path))


def temp_path(path: Path) -> Path:
    """The temporary file ``write_json`` writes ``path`` into (a node claims its report by
    creating it: ``node_report``)."""
    return path.with_name(path.name + ".tmp")


def write_json(path: Path, data: Any) -> None:
    """``data`` as indented JSON, atomically: a reader (or a crash) never sees half a file, and
    a write that fails (a full disk) leaves the old file, no temporary, and an OSError naming
    ``path``."""
    tmp = temp_path(path)
    try:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
        tmp.replace(path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise named(exc, path) from None
        raise


def write_png(fig: Any, path: Path, dpi: int) -> None:
    """A matplotlib figure as PNG, atomically (a crash or Ctrl-C mid-draw leaves no half image
    behind, and an older image whole), then closed."""
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)


def record_rate_hz(record_hz: Optional[float], period_s: float,
                   option: str = "--record-hz ") -> float:
    """The signals.csv rate for a loop of ``period_s``: ``record_hz`` checked (``option`` names
    it in the error, as ``--record-hz `` or ``record_hz=``), or by default 100 Hz, or the nearest rate below that divides the loop's."""
    top = 1.0 / period_s
    if record_hz is None:  # 100 Hz, or the nearest rate below it that is top / N
        return top / math.ceil(top / 100.0 - 1e-9)
    if isinstance(record_hz, bool) or not isinstance(record_hz, numbers.Real):  # a fixture's
        raise UserError(f"{option}{record_hz!r}: must be a number of Hz, above 0 and at most "
                        f"the control rate, {top:g} Hz")
    if not 0.0 < record_hz <= top * (1.0 + 1e-6):
        raise UserError(f"{option}{record_hz:g}: must be above 0 and at most the control "
                        f"rate, {top:g} Hz")
    every = top / record_hz
    if abs(every - round(every)) > 1e-4 * every:
        below, above = top / math.ceil(every), top / max(1, math.floor(every))
        raise UserError(f"{option}{record_hz:g}: signals.csv takes every Nth step of the "
                        f"{top:g} Hz loop; use {top:g}/N Hz (e.g. {below:g} or {above:g})")
    return top / round(every)  # exactly top / N (a rate given to 6 digits, say)


def frame_bits(dlc: int, extended: bool = False) -> int:
    """Worst-case bits of a classic frame with ``dlc`` bytes, as can-utils' canbusload counts:
    47 (standard id) or 67 (extended id) bits plus the data, and a stuff bit for every 4 of the
    34 + 8 n (54 + 8 n) bits from start of frame to the CRC, less one."""
    return (80 if extended else 55) + 10 * dlc


def bus_load_pct(bits: float, seconds: float, bitrate_bps: int = BITRATE_BPS) -> float:
    """The share of a bus at ``bitrate_bps`` that ``bits`` (``frame_bits`` summed) take in
    ``seconds``, in %: ``dbc check``'s worst case over one cycle, ``dbc frames --stats``'s
    measured load over a log's span."""
    return 100.0 * bits / seconds / bitrate_bps


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        text = f"{value:.6f}".rstrip("0").rstrip(".")
        return "0" if text in ("-0", "") else text
    return str(value)


class _WholeUpToLastFlush:
    """For a recorder whose file a write failed on (a full disk): the file is cut back to what
    its last successful flush left, whole lines only, and closed; ``error`` is the OSError
    naming it, raised again by any later write (``close`` does nothing more)."""

    path: Path
    error: Optional[OSError] = None
    _good: Optional[int] = 0  # the file's size after its last flush (None: never cut back, a BLF)

    def _flushed(self, file: Any) -> None:
        file.flush()
        self._good = file.tell()

    def _fail(self, exc: OSError, close: Any) -> NoReturn:
        self.error = named(exc, self.path)
        with contextlib.suppress(Exception):  # what its buffer holds cannot be written either
            close()
        if self._good is not None:
            with contextlib.suppress(OSError):
                os.truncate(self.path, self._good)
        raise self.error


class SignalRecorder(_WholeUpToLastFlush):
    """Rows of plant signals at a fixed rate into a CSV file; formatting is deterministic. A
    write that fails leaves the rows up to the last flush, whole, and raises an OSError naming
    the file."""

    def __init__(self, path: Path, columns: Sequence[str], flush_every: int = 100) -> None:
        self.path = Path(path)
        self.file = self.path.open("w", encoding="utf-8", newline="\n")
        self.rows = 0
        self.flush_every = flush_every
        try:
            self.file.write(",".join(columns) + "\n")
            self._flushed(self.file)
        except OSError as exc:
            self._fail(exc, self.file.close)

    def write(self, row: Sequence[Any]) -> None:
        if self.error is not None:
            raise self.error
        try:
            self.file.write(",".join(_fmt(v) for v in row) + "\n")
            self.rows += 1
            if self.rows % self.flush_every == 0:
                self._flushed(self.file)
        except OSError as exc:
            self._fail(exc, self.file.close)

    def close(self) -> None:
        if not self.file.closed:
            try:
                self.file.close()
            except OSError as exc:
                self._fail(exc, self.file.close)


#: Log formats a run can write, by file name; python-can writes each, and reads each back.
LOG_FILES = {"candump": "bus.log", "asc": "bus.asc", "blf": "bus.blf"}


class AscWriter(can.ASCWriter):
    """python-can's Vector ASC writer with its ``date`` header at the first frame, as its
    ``Begin Triggerblock`` is: python-can dates the header when it opens the file (after a
    lock-step log's first stamp, the second the run started) while every event's time is from
    the first frame, so a reader that adds them to the header's date (can-utils' asc2log)
    got other times. Both dates have three digits of milliseconds, as Vector writes them
    (python-can wrote 5 ms as ``.5``)."""

    def __init__(self, path: str) -> None:
        super().__init__(path)
        self.file.seek(0)  # its header, dated now: written again at the first frame
        self.file.truncate()

    def _format_header_datetime(self, dt: datetime) -> str:
        return (dt.strftime("%a %b %d %H:%M:%S") + f".{dt.microsecond // 1000:03d}"
                + dt.strftime(" %Y"))

    def _header(self, stamp: float) -> None:
        self.file.write(f"date {self._format_header_datetime(datetime.fromtimestamp(stamp))}\n"
                        "base hex  timestamps absolute\ninternal events logged\n")

    def log_event(self, message: str, timestamp: Optional[float] = None) -> None:
        if not self.header_written:
            self._header(timestamp or 0.0)
        super().log_event(message, timestamp)

    def stop(self) -> None:
        if not self.header_written and not self.file.closed:  # no frame: dated now
            self._header(time.time())
        super().stop()


#: Frames a bus log writes between two flushes of its file.
FLUSH_FRAMES = 500
#: The size of a BLF CAN_MESSAGE object (a classic frame): 32 bytes of object header, 16 of
#: frame.
BLF_CAN_MESSAGE_BYTES = 48
#: Where a BLF file header's start time (a Windows SYSTEMTIME, eight 16-bit fields) begins.
BLF_START_TIME_OFFSET = 40


class BlfWriter(can.BLFWriter):
    """python-can's BLF writer with the file header's start time written at the first frame
    and a log container written every ``FLUSH_FRAMES`` frames, so a writer killed outright
    (SIGKILL) leaves every frame up to its last flush, read back with its absolute time.
    python-can writes the header only when it closes the file (until then its start time is
    0, and a reader adds each frame's offset from the start to that) and keeps the frames in
    memory until it has 128 KiB of them (2730 frames, over a second of a ride). The start time
    is the one python-can writes at the close (its own conversion); the header's file size,
    object count and stop time are still written only then, so a file left open is still
    told from a closed one."""

    def __init__(self, path: str) -> None:
        super().__init__(path, max_container_size=FLUSH_FRAMES * BLF_CAN_MESSAGE_BYTES)
        self._dated = False

    def on_message_received(self, msg: can.Message) -> None:
        super().on_message_received(msg)
        if not self._dated and self.start_timestamp is not None:
            self._dated = True
            end = self.file.tell()
            self.file.seek(BLF_START_TIME_OFFSET)
            self.file.write(struct.pack("<8H", *timestamp_to_systemtime(self.start_timestamp)))
            self.file.seek(end)


class BusLog(_WholeUpToLastFlush):
    """Every frame on the bus into a log file: candump -L (``.log``), Vector ASC or BLF.

    In lock-step mode the timestamps are simulated time from ``start_s`` (the harness passes the
    wall-clock second the run started: tools that take a log's times as dates, such as can-utils'
    log2asc, an ASC header or a BLF's start time, then see a real one). Each frame is placed in the control
    period it belongs to, worked out from its own alive counter (byte 1, low nibble, 0..14) and
    its send schedule (``schedule``: frame id -> periods between sends, every sender starting at
    period 0), and spaced within the period by the send order (``order``) and each frame's
    transmission time at 500 kbit/s, so the log reads like a real-time capture. Arrival order is
    not trusted: multicast loopback delivers frames from different processes to the recorder's
    socket out of order under load (a firmware command ahead of the sensor frame it answers), so
    frames wait ``hold_periods`` periods in a small buffer and are written sorted. Frames off the
    schedule (the harness's HIL_CTRL) go at the latest period seen. In real-time mode the
    receive timestamps (wall clock) are kept, in arrival order.

    A write that fails (a full disk) raises an OSError naming the file, then and on every later
    ``add``; a text log is cut back to its last whole flush (a BLF is left as it is).
    """

    def __init__(self, path: Path, period_s: float, lockstep: bool,
                 schedule: dict[int, int], order: Sequence[int], channel: str = "can0",
                 hold_periods: int = 6, start_s: float = 0.0) -> None:
        self.path = Path(path)
        if self.path.suffix == ".log":
            self.writer: can.io.generic.FileIOMessageWriter[Any] = can.CanutilsLogWriter(
                str(self.path), channel=channel)
        elif self.path.suffix == ".asc":
            self.writer = AscWriter(str(self.path))
        else:  # .blf
            self.writer = BlfWriter(str(self.path))
        self.period_s = period_s
        self.start_s = start_s
        self.lockstep = lockstep
        self.schedule = dict(schedule)
        self.rank = {frame_id: i for i, frame_id in enumerate(order)}
        self.hold_periods = hold_periods
        self.frames = 0
        self._unranked = len(self.rank)  # a scheduled id out of ``order``
        self._off_rank = len(self.rank) + 1  # a frame off the schedule, in a period under way
        self._sends: dict[int, tuple[int, int]] = {}  # id -> (send index, its counter)
        # The reorder buffer: period -> its frames waiting, (rank, arrival, msg) each.
        self._held: dict[int, list[tuple[int, int, can.Message]]] = {}
        self._latest = -1  # the latest period a scheduled frame has been seen in
        self._written_period = -1  # periods up to this one are in the file
        self._last_stamp = 0.0
        self._written = 0
        self._offset_period = -1
        self._offset_s = 0.0
        text = self.path.suffix in (".log", ".asc") and hasattr(self.writer, "file")
        self._good = self._position() if text else None

    def _position(self) -> Optional[int]:
        try:
            self._flushed(self.writer.file)
        except OSError as exc:
            self._fail(exc, self.writer.stop)
        return self._good

    def add(self, msg: can.Message) -> None:
        """Log ``msg``, which is the log's from here on: it is written as it is, re-stamped
        (its timestamp, channel and direction set), not copied, once it is a classic data
        frame (the one kind the log writes; anything else is written as one)."""
        if self.error is not None:
            raise self.error
        self.frames += 1
        if not self.lockstep:
            self._write(msg, msg.timestamp)
            return
        every = self.schedule.get(msg.arbitration_id)
        if every is None:  # off the schedule: before the first period, else with the latest one
            period, rank = (0, -1) if self._latest < 0 else (self._latest, self._off_rank)
        else:
            period = every * self._send_index(msg)
            rank = self.rank.get(msg.arbitration_id, self._unranked)
        key = period if period > self._written_period else self._written_period
        held = self._held.get(key)
        if held is None:
            self._held[key] = [(rank, self.frames, msg)]
        else:
            held.append((rank, self.frames, msg))
        if period > self._latest:
            self._latest = period
            self._flush(period - self.hold_periods)

    def _send_index(self, msg: can.Message) -> int:
        """Which send of its id this frame is, from its alive counter (mod 15) and the last."""
        counter = msg.data[1] & 0x0F if len(msg.data) > 1 else 0
        last = self._sends.get(msg.arbitration_id)
        if last is None:
            index = counter  # the first send has counter 0; one seen later is counter sends in
        else:
            ahead = (counter - last[1]) % 15
            index = last[0] + ahead if ahead <= 7 else last[0] - (last[1] - counter) % 15
        if last is None or index > last[0]:
            self._sends[msg.arbitration_id] = (index, counter)
        return max(index, 0)

    def _flush(self, up_to_period: int) -> None:
        ready = sorted(period for period in self._held if period <= up_to_period)
        if not ready:
            return
        for period in ready:  # each period's frames by rank, then arrival
            frames = self._held.pop(period)
            frames.sort()  # (arrival is unique: no two tuples compare their messages)
            if period != self._offset_period:
                self._offset_period, self._offset_s = period, 0.0
            at_s = self.start_s + period * self.period_s
            for _rank, _arrival, msg in frames:
                stamp = max(at_s + self._offset_s, self._last_stamp)
                self._offset_s += frame_bits(msg.dlc, msg.is_extended_id) / BITRATE_BPS
                self._write(msg, stamp)
        self._written_period = max(self._written_period, up_to_period)

    def _write(self, msg: can.Message, stamp: float) -> None:
        self._last_stamp = stamp
        if (msg.is_remote_frame or msg.is_error_frame or msg.is_fd or msg.bitrate_switch
                or msg.error_state_indicator):
            msg = can.Message(arbitration_id=msg.arbitration_id, data=msg.data, dlc=msg.dlc,
                              is_extended_id=msg.is_extended_id)  # logged as a data frame
        msg.timestamp, msg.is_rx, msg.channel = stamp, True, None
        try:
            self.writer.on_message_received(msg)
            self._written += 1
            if self._written % FLUSH_FRAMES == 0 and hasattr(self.writer, "file"):
                if self._good is None:
                    self.writer.file.flush()
                else:
                    self._flushed(self.writer.file)
        except OSError as exc:
            self._fail(exc, self.writer.stop)

    def close(self) -> None:
        """Write what the reorder buffer still holds, then close the file (nothing more after
        a write failed: it is closed already)."""
        if self.error is not None:
            return
        try:
            self._flush(max([self._latest, *self._held]))
            self.writer.stop()
        except OSError as exc:
            self._fail(exc, self.writer.stop)
