"""``regen-hil replay``: recorded sensor frames into the firmware core, its commands compared.

``ReplayNode`` takes the plant node's place: it sends what a recording says the plant sent, one
control period per SENSOR_ADC as in lock-step, and compares each ESC_CMD the firmware answers
with the recorded one. The plant is not simulated: the recording is. The firmware is the same
``nodes.FirmwareNode`` a HIL run uses, in this process (``loops.run_sil``) or on a python-can
bus (``BusFirmware``: ``loops.plant_lockstep`` to a node process, a thread for ``virtual``, or
a firmware already on the bus).

The recordings (bus logs, bench CSVs) are read by ``recordings``; a lock-step run's log replays
bit for bit (the firmware is deterministic, so every command matches: a test checks it on a
real two-process run), a bench CSV of physical values close, not exact (the recording's sensor
noise and ADC timing are not in it).
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import can

from firmware import e2e
from firmware.io import Outputs

from . import codec as C
from . import loops
from .errors import UserError
from .harness import failure_status, shut_down
from .nodes import FirmwareNode, Frame, LinkStats, firmware_refusal, ride_steps
from .interrupts import no_interrupts
from .node_procs import NodeInterrupted, NodesNotStarted
from .outdir import clear
from .recorder import LOG_FILES, BusLog, SignalRecorder, write_json
from .report import duration_note as report_duration_note
from .report import (fault_list, fault_names, format_seconds, interrupted_note,
                     never_heard_lines, plot_after, timeout_lines)
from .recordings import (BENCH_TARGET, LOG_SUFFIXES, Hole, Holes, Recorded, RecordedStatus,
                         Step, bench_unread_columns, count_steps, holes_summary,
                         read_bench_csv, read_bus_log, replay_unread)
from .mismatch import mismatch_notes
from .params import parse_assignment
from .schedule import send_every
from .scenario import (DEFAULT_SCENARIO, Scenario, refuse_under_one_step, ride_record,
                       scenario_ref)

COLUMNS = ["t_s", "motor_current_cmd_a", "recorded_motor_current_cmd_a", "supercap_switch",
           "recorded_supercap_switch", "supercap_current_cmd_a", "recorded_supercap_current_cmd_a",
           "state", "fault_bits", "match", "brake_light", "recorded_brake_light",
           "recorded_state", "recorded_fault_bits"]

#: The current fields of ESC_CMD and their DBC signals. Two currents agree when their raw
#: values at the DBC's scale are equal (``same_current``): a bus log's recorded command is a
#: raw value already, a bench CSV's physical value is quantised as the encoder would send it.
CURRENT_SIGNALS = {"motor_current_cmd_a": "MotorCurrentCmd",
                   "supercap_current_cmd_a": "SupercapCurrentCmd"}

#: The fields compared, each counted on its own (summary.json ``fields``), with the name the
#: one-screen summary gives it. The brake light is compared where the recording has it (a bus
#: log's ESC_CMD), though ``agree`` leaves it out: it drives no current. State and fault bits
#: are the firmware's FW_STATUS, compared where a bus log has one (``STATUS_FIELDS``), each
#: with the replayed status of the same place in the firmware's sequence (``StatusPairs``).
FIELDS = {"motor_current_cmd_a": "motor current", "supercap_switch": "supercap switch",
          "supercap_current_cmd_a": "bank current", "brake_light": "brake light",
          "state": "state", "fault_bits": "fault bits"}
STATUS_FIELDS = ("state", "fault_bits")


def status_place(last: Optional[tuple[int, int, int]], counter: int, period: int,
                 every: int) -> int:
    """Where a FW_STATUS stands in its sender's own sequence of statuses (0, 1, 2, ...): the
    first one seen, in period ``period``, at ``period // every`` (a firmware sends one every
    ``every`` periods from its first step); each later one as many places on as its alive
    counter moved since ``last`` (place, counter, period of the one before), laps of the
    counter told apart by the periods in between. So a status keeps its place whatever the
    recording lost: a SENSOR_ADC (the firmware's steps and statuses shift by a period
    against the recording's) or FW_STATUS frames (the counter jumps)."""
    if last is None:
        return period // every
    place, last_counter, last_period = last
    ahead = (counter - last_counter) % e2e.COUNTER_MODULO
    laps = max(0, round(((period - last_period) / every - ahead) / e2e.COUNTER_MODULO))
    return place + ahead + laps * e2e.COUNTER_MODULO


class StatusPairs:
    """Recorded FW_STATUS paired with the replayed firmware's by their place in each
    firmware's own sequence (``status_place``), not by the period they come in: a capture that
    lost a SENSOR_ADC has the replayed firmware a step behind from there on, so each of its
    statuses comes a period after the recorded one, and compared by period every one would
    differ. Each pair is compared once both are in (``on_pair``)."""

    def __init__(self, every: int,
                 on_pair: Callable[[float, tuple[int, int], tuple[int, int], int], None]) -> None:
        self.every = every
        self.on_pair = on_pair  # (recorded t_s, recorded, replayed, periods apart)
        self._last: dict[str, Optional[tuple[int, int, int]]] = {"recorded": None,
                                                                  "replayed": None}
        self._waiting: dict[int, list[tuple[float, tuple[int, int], int]]] = {}
        self._replayed: dict[int, tuple[tuple[int, int], int]] = {}
        self._pruned = 0  # replayed places below this are dropped (no recorded one is left)

    def _place(self, side: str, counter: int, period: int) -> int:
        place = status_place(self._last[side], counter, period, self.every)
        self._last[side] = (place, counter, period)
        return place

    def recorded(self, t_s: float, status: tuple[int, int], counter: int, period: int) -> None:
        place = self._place("recorded", counter, period)
        while self._pruned < place:
            self._replayed.pop(self._pruned, None)
            self._pruned += 1
        if place in self._replayed:
            mine, at = self._replayed[place]
            self.on_pair(t_s, status, mine, at - period)
        else:
            self._waiting.setdefault(place, []).append((t_s, status, period))

    def replayed(self, status: tuple[int, int], counter: int, period: int) -> None:
        place = self._place("replayed", counter, period)
        for t_s, theirs, at in self._waiting.pop(place, []):
            self.on_pair(t_s, theirs, status, period - at)
        if place >= self._pruned:  # (a recorded one may still come: kept until it does)
            self._replayed[place] = (status, period)

    def unpaired(self, steps: int) -> tuple[int, int]:
        """The recorded statuses left without a replayed one: (those the replayed firmware
        did not send in the replay's time, those whose turn came after its last step, at the
        pace of one every ``every`` periods from its last status)."""
        last = self._last["replayed"]
        place, period = (last[0], last[2]) if last is not None else (-1, -self.every)
        later = sum(len(v) for k, v in self._waiting.items()
                    if period + (k - place) * self.every > steps - 1)
        return sum(len(v) for v in self._waiting.values()) - later, later


def same_current(codec: C.Codec, name: str, a: float, b: float) -> bool:
    """Two values of current field ``name`` (``CURRENT_SIGNALS``) equal to the DBC's
    resolution: the same raw value at its scale (NaN, nothing to compare with: never)."""
    if math.isnan(a) or math.isnan(b):
        return False
    signal = CURRENT_SIGNALS[name]
    return codec.raw_value(C.ESC_CMD, signal, a) == codec.raw_value(C.ESC_CMD, signal, b)


def resolution_digits(codec: C.Codec) -> int:
    """The decimals of the current fields' DBC resolution (0.01 A: 2), for their differences."""
    scale = min(codec.resolution(C.ESC_CMD, s) for s in CURRENT_SIGNALS.values())
    return max(0, math.ceil(-math.log10(scale) - 1e-9))


def differing_fields(codec: C.Codec, cmd: C.EscCmd, recorded: Recorded,
                     recorded_brake_light: Optional[bool] = None) -> list[str]:
    """The command ``FIELDS`` in which the replayed command differs from the recorded one."""
    out = []
    if not same_current(codec, "motor_current_cmd_a", cmd.motor_current_cmd_a,
                        recorded.motor_current_cmd_a):
        out.append("motor_current_cmd_a")
    if cmd.supercap_switch_closed != recorded.supercap_switch:
        out.append("supercap_switch")
    if not same_current(codec, "supercap_current_cmd_a", cmd.supercap_current_cmd_a,
                        recorded.supercap_current_cmd_a):
        out.append("supercap_current_cmd_a")
    if recorded_brake_light is not None and cmd.brake_light != recorded_brake_light:
        out.append("brake_light")
    return out


class ReplayNode:
    """The recording on the bus in the plant's place (the ``PlantNode`` loop contract, so
    ``loops.run_sil`` and ``loops.plant_lockstep`` drive it): each step sends a recorded
    period's plant frames, takes the firmware's ESC_CMD as its trigger, compares it with the
    recorded one and writes a row of ``replay.csv``. Every frame it sends or receives goes into
    ``bus.log``. State and fault bits come from the firmware's FW_STATUS frames (one every 10
    periods, held between), or, with ``outputs`` (the in-process firmware's last ``Outputs``),
    from the controller's every step."""

    trigger = C.ESC_CMD

    def __init__(self, steps: Iterator[Step], steps_total: int, codec: C.Codec, period_s: float,
                 out_dir: Path, status_every: int = 1,
                 outputs: Optional[Callable[[], Optional[Outputs]]] = None,
                 log_file: str = "bus.log") -> None:
        self.codec = codec
        self.period_s = period_s
        self.steps_total = steps_total
        self._steps = steps
        self._step: Optional[Step] = None
        self.step_index = 0
        self._advance()
        self.stats = LinkStats()
        self.recorder = SignalRecorder(out_dir / "replay.csv", COLUMNS)
        self.log = BusLog(out_dir / log_file, period_s, lockstep=False, schedule={}, order=())
        # The replayed session's times are the recording's, from its first frame (a bench
        # CSV's: the step's number times the period), counted from the whole wall-clock second
        # the replay starts at (a date for log2asc and the like; summary.json's
        # bus_log_start_s).
        self.log_start_s = float(int(time.time()))
        self._last_stamp: Optional[float] = None  # of the last frame into bus.log
        self.start_requested = self.stop_requested = False
        self.cmd: Optional[tuple[C.EscCmd, bytes]] = None
        self.state = 0
        self.fault_bits = 0
        self.fault_bits_seen = 0  # in the FW_STATUS received
        self._outputs = outputs
        self.statuses = StatusPairs(status_every, self._compare_status)
        self.status_compared = self.status_differing = 0
        self.status_shifted = 0  # pairs whose replayed status came in another period
        self.status_crc_failed = 0  # recorded FW_STATUS failing their CRC: not compared
        self.commands_crc_failed = 0  # recorded ESC_CMD failing their CRC: not compared
        #: Steps with no recorded command (a bus log's ESC_CMD lost or malformed, a bench CSV
        #: row without one), and the first one's time and place (``Step.where``).
        self.commands_missing = 0
        self.first_missing: Optional[tuple[float, str]] = None
        #: The first and the last step replayed, in the recording's time.
        self.first_t_s: Optional[float] = None
        self.last_t_s: Optional[float] = None
        self.compared = self.matched = self.identical = 0
        self.first_difference_s: Optional[float] = None
        self.max_difference_a = 0.0
        self._digits = resolution_digits(codec)
        #: Per field of ``FIELDS`` compared: {"compared", "differing", "first_difference_s"}.
        self.fields: dict[str, dict[str, Any]] = {}
        self.unanswered = 0  # real time: periods that ended before the firmware's first answer
        self.mode: Optional[str] = None  # the bus replay's mode (its START states it)
        self.refusal: Optional[str] = None  # the firmware's REFUSE of that START, in one line
        self._answers = 0

    def _advance(self) -> None:
        if self.step_index >= self.steps_total:
            self._step = None
            return
        self._step = next(self._steps, None)
        if self._step is None:
            self.steps_total = self.step_index

    @property
    def done(self) -> bool:
        return self._step is None

    @property
    def t_s(self) -> float:
        return self._step.t_s if self._step is not None else self.step_index * self.period_s

    def _write(self, stamp: float, frame_id: int, data: bytes) -> None:
        self._last_stamp = stamp
        self.log.add(can.Message(timestamp=stamp, arbitration_id=frame_id, data=data,
                                 is_extended_id=False))

    def _log(self, frame_id: int, data: bytes) -> None:
        self._answers += 1
        self._write(self.log_start_s + self.t_s + self._answers * 1e-6, frame_id, data)

    def sent(self, frame_id: int, data: bytes) -> None:
        """A frame of the replay's own (its HIL_CTRL START and STOP over a bus) into bus.log,
        the session on the bus: START at the first step's time, before its frames, STOP a
        microsecond after the last frame; counted as sent (``link.sent``), as the firmware
        counts it received."""
        stamp = (self.log_start_s + self.t_s if self._last_stamp is None  # START
                 else self._last_stamp + 1e-6)  # STOP, however far the replay got
        self._write(stamp, frame_id, data)
        self.stats.sent += 1

    def frames(self) -> list[Frame]:
        assert self._step is not None
        self._answers = 0
        for frame_id, data in self._step.inputs:
            self._write(self.log_start_s + self.t_s, frame_id, data)
        self.stats.sent += len(self._step.inputs)
        return self._step.inputs

    def receive(self, frame_id: int, data: bytes) -> bool:
        record = self.codec.decode(frame_id, data)
        if isinstance(record, C.EscCmd):
            self._log(frame_id, data)
            self.stats.seen(frame_id, C.ESC_CMD, record)
            self.cmd = (record, data)
            return True
        if isinstance(record, C.FwStatus):
            self._log(frame_id, data)
            self.stats.seen(frame_id, C.FW_STATUS, record)
            if record.crc_ok:
                self.state, self.fault_bits = record.state, record.fault_bits
                self.fault_bits_seen |= record.fault_bits
                if self.mode != "realtime":
                    self.statuses.replayed((record.state, record.fault_bits), record.counter,
                                           self.step_index)
        elif isinstance(record, C.HilCtrl) and record.crc_ok:
            self.start_requested |= record.command == C.CMD_START
            self.stop_requested |= record.command == C.CMD_STOP
            if record.command == C.CMD_REFUSE and self.refusal is None:
                # a firmware on the bus that runs another period or mode (loops._refused
                # ends the replay with this line instead of waiting out the ESC_CMD timeout)
                self.refusal = firmware_refusal(record, self.period_s, self.mode, "replay")
        return False

    def _field(self, name: str, differs: bool, t_s: float) -> None:
        field = self.fields.setdefault(name, {"compared": 0, "differing": 0,
                                              "first_difference_s": None})
        field["compared"] += 1
        if differs:
            field["differing"] += 1
            if field["first_difference_s"] is None:
                field["first_difference_s"] = t_s

    def _compare_status(self, t_s: float, recorded: tuple[int, int],
                        replayed: tuple[int, int], apart: int) -> None:
        """A recorded FW_STATUS against the replayed one of its place (``StatusPairs``)."""
        self.status_compared += 1
        self.status_differing += recorded != replayed
        self.status_shifted += apart != 0
        for name, theirs, mine in zip(STATUS_FIELDS, recorded, replayed):
            self._field(name, theirs != mine, t_s)

    def step(self) -> None:
        """Compare this period's answer with the recorded command, write its row, move on."""
        assert self._step is not None
        out = self._outputs() if self._outputs is not None else None
        if out is not None:  # this step's, not the last FW_STATUS's
            self.state, self.fault_bits = out.state, out.fault_bits
        rec, status = self._step.recorded, self._step.status
        if status is not None and self.mode != "realtime":
            # (paced by two clocks, a real-time replay's statuses are not compared: the
            # commands are, the latest against the recorded). A period's status is compared
            # whether or not its ESC_CMD was recorded.
            if not status.crc_ok:
                self.status_crc_failed += 1
            else:
                self.statuses.recorded(self.t_s, (status.state, status.fault_bits),
                                       status.counter, self.step_index)
        if rec is None:  # no recorded command: lost, malformed, a row without one
            self.commands_missing += 1
            if self.first_missing is None:
                self.first_missing = (self.t_s, self._step.where)
        if rec is not None and not rec.crc_ok:
            # a recorded ESC_CMD failing its CRC: nothing trustworthy to compare with
            self.commands_crc_failed += 1
            rec = rec._replace(motor_current_cmd_a=math.nan, supercap_current_cmd_a=math.nan,
                               data=None)
        if self.cmd is None:  # real time: no answer yet, nothing to compare
            self.unanswered += 1
            self.recorder.write([self.t_s, math.nan, rec.motor_current_cmd_a if rec else math.nan,
                                 "", self._switch_cell(rec), math.nan,
                                 rec.supercap_current_cmd_a if rec else math.nan, self.state,
                                 self.fault_bits, "", "", self._brake_light(rec),
                                 *self._status_cells(status)])
            self._next_period()
            return
        cmd, data = self.cmd
        match: Any = ""
        brake = self._brake_light(rec)
        if rec is not None and rec.crc_ok:
            differing = differing_fields(self.codec, cmd, rec,
                                         None if brake == "" else bool(brake))
            for name in FIELDS:
                if name in STATUS_FIELDS or (name == "brake_light" and brake == ""):
                    continue
                self._field(name, name in differing, self.t_s)
            # agree: motor current, switch and bank current (the brake light drives no current)
            ok = not [f for f in differing if f != "brake_light"]
            self.compared += 1
            self.matched += ok
            self.identical += rec.data is not None and rec.data == data
            match = int(ok)
            self.max_difference_a = max(  # to the DBC's resolution, not the float's noise
                self.max_difference_a,
                round(abs(cmd.motor_current_cmd_a - rec.motor_current_cmd_a), self._digits),
                round(abs(cmd.supercap_current_cmd_a - rec.supercap_current_cmd_a), self._digits))
            if not ok and self.first_difference_s is None:
                self.first_difference_s = self.t_s
        self.recorder.write([
            self.t_s, cmd.motor_current_cmd_a, rec.motor_current_cmd_a if rec else math.nan,
            int(cmd.supercap_switch_closed), self._switch_cell(rec),
            cmd.supercap_current_cmd_a, rec.supercap_current_cmd_a if rec else math.nan,
            self.state, self.fault_bits, match, int(cmd.brake_light), brake,
            *self._status_cells(status)])
        self._next_period()

    def _next_period(self) -> None:
        self.last_t_s = self.t_s
        self.first_t_s = self.t_s if self.first_t_s is None else self.first_t_s
        self.step_index += 1
        self._advance()

    @staticmethod
    def _switch_cell(rec: Optional[Recorded]) -> Any:
        """replay.csv's recorded_supercap_switch: blank where there is none to trust."""
        return int(rec.supercap_switch) if rec is not None and rec.crc_ok else ""

    @staticmethod
    def _status_cells(status: Optional[RecordedStatus]) -> tuple[Any, Any]:
        """replay.csv's recorded_state, recorded_fault_bits: blank where the period has none
        (or one failing its CRC)."""
        return ((status.state, status.fault_bits) if status is not None and status.crc_ok
                else ("", ""))

    def _brake_light(self, rec: Optional[Recorded]) -> Any:
        """The recorded ESC_CMD's brake light (1, 0), "" where the recording has none."""
        if rec is None or rec.data is None:
            return ""
        record = self.codec.decode(self.codec.ids[C.ESC_CMD], rec.data)
        return int(record.brake_light) if isinstance(record, C.EscCmd) else ""

    def close(self) -> None:
        """The recording's reader (left part-read by --duration or Ctrl-C), replay.csv and the
        bus log closed, each whatever an earlier one raised; the first OSError raised after."""
        reader = getattr(self._steps, "close", None)
        problem = shut_down(*(close for close in (reader, self.recorder.close, self.log.close)
                               if close is not None))
        if problem is not None:
            raise problem


def recorded_scenario(recording: Path, scenario: Optional[str], overrides: tuple[str, ...],
                      flag: str = "--scenario") -> tuple[str, tuple[str, ...], Optional[Path]]:
    """The scenario and overrides to replay ``recording`` into: ``scenario`` if given, else the
    run's own (its folder's summary.json: the scenario, then its overrides before
    ``overrides``), else m365-urban. The third item is that summary.json when it chose.
    ``flag`` is how the caller names the scenario argument in an error. An override the
    replay never reads (``recordings.replay_unread``: a plant parameter) is refused; the run's
    own may set the plant, as its ride did."""
    for assignment in overrides:
        reason = replay_unread(parse_assignment(assignment)[0], recording.suffix.lower() == ".csv")
        if reason is not None:
            raise UserError(f"--set {assignment}: {reason}")
    # A replay steps no plant, so the plant step need not divide another control period (and
    # may not be set): it is put at the period, where the check that it divides passes.
    periods = [value for name, value in map(parse_assignment, overrides)
               if name == "firmware.control_period_s"]
    if periods:
        overrides = (*overrides, f"plant.step_s={periods[-1]}")
    beside = recording.parent / "summary.json"
    if scenario is not None or not beside.is_file():
        return scenario or DEFAULT_SCENARIO, overrides, None
    try:
        recorded = json.loads(beside.read_text(encoding="utf-8-sig"))
        ref = str(recorded.get("scenario_ref") or recorded["scenario"])
        return ref, (*(str(x) for x in recorded.get("overrides", [])), *overrides), beside
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise UserError(f"cannot read the run's scenario ({type(exc).__name__}: {exc}); "
                        f"name it with {flag}", str(beside)) from None


def recorded_vehicle(summary: Path) -> Optional[str]:
    """The vehicle the run of ``summary`` (its summary.json, as :func:`recorded_scenario`
    chose) rode: its ``vehicle_ref`` (the scenario's own, or a --vehicle), None in a summary
    from before it was kept (the scenario's vehicle then)."""
    ref = json.loads(summary.read_text(encoding="utf-8-sig")).get("vehicle_ref")
    if ref is not None and not isinstance(ref, str):
        raise UserError(f"cannot read the run's vehicle (vehicle_ref {ref!r} is no name or "
                        "path); name one with --vehicle", str(summary))
    return ref


def recorded_plant(recording: Path, scenario: Scenario, is_log: bool) -> Any:
    """The plant the recording was made with, for its mismatch notes: a bench CSV's, the one
    its physical values are read through (``scenario``'s, ``recordings.read_bench_csv``); a
    bus log's, its run's (the scenario, overrides and vehicle its folder's summary.json names,
    whatever the replay's --scenario or --vehicle); None where that is not known (no
    summary.json beside it, or one that does not load)."""
    if not is_log:
        return scenario.tree.plant
    beside = recording.parent / "summary.json"
    if not beside.is_file():
        return None
    from .scenario import load_scenario

    try:
        ref, overrides, _ = recorded_scenario(recording, None, ())
        return load_scenario(ref, overrides, vehicle=recorded_vehicle(beside)).tree.plant
    except (UserError, ValueError, OSError):
        return None


def check_duration(duration_s: Optional[float], scenario: Scenario) -> None:
    """A replay's ``--duration`` (None: the whole recording): a positive number of seconds,
    at least one of the firmware's periods (a replay steps it alone); else it replayed one
    command and said "completed"."""
    if duration_s is None:
        return
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) \
            or not (math.isfinite(duration_s) and duration_s > 0):
        raise UserError(f"--duration {duration_s!r}: duration must be a positive number of "
                        "seconds")
    refuse_under_one_step(duration_s, scenario.tree.firmware.control_period_s,
                          "the firmware's control_period_s", "replay")


def target_column(recording: Path, scenario: Scenario) -> str:
    """The CSV column holding the speed target to send: the bench CSV's, except for a
    target-speed scenario's own signals.csv, which has the SPEED_TARGET it sent as
    target_speed_mps (in other runs that column is only the rider's profile)."""
    if scenario.target_speed and recording.suffix.lower() == ".csv" and recording.is_file():
        with recording.open(encoding="utf-8-sig", errors="replace") as f:
            if BENCH_TARGET not in f.readline().strip().split(","):
                return "target_speed_mps"
    return BENCH_TARGET


def replay(recording: Path, scenario: Scenario, out_dir: Path,
           progress: Optional[Callable[[int, int], None]] = None,
           duration_s: Optional[float] = None,
           bus: Optional["BusFirmware"] = None,
           target_column: str = BENCH_TARGET,
           log_channel: Optional[str] = None, log_format: str = "candump",
           plot: bool = True) -> dict[str, Any]:
    """Replay ``recording`` (at most its first ``duration_s``) into the firmware of
    ``scenario``'s vehicle and write ``out_dir``. With ``bus`` (a ``BusFirmware``), the
    recording goes onto that bus in lock-step and a firmware node there answers; without, the
    firmware node runs in this process (``loops.run_sil``). ``log_channel``: the bus log's
    channel to replay, for a log of several buses; ``log_format``: the replayed session's log
    (``recorder.LOG_FILES``: bus.log, bus.asc or bus.blf); ``plot`` False draws no replay.png."""
    codec = C.Codec()
    tree = scenario.tree
    period = tree.firmware.control_period_s
    is_log = recording.suffix.lower() in LOG_SUFFIXES
    cut: list[str] = []  # a bus log cut short (its writer killed): read as far as it is whole
    holes: list[Hole] = []  # the recording's holes (recordings.find_holes)
    plant = recorded_plant(recording, scenario, is_log)
    fits = None if plant is None else mismatch_notes(tree, plant)  # None: plant not known
    try:
        total = count_steps(recording, tree, codec, log_channel, cut=cut, holes=holes)
    except KeyboardInterrupt:
        # Ctrl-C while the recording is still being checked (a long log takes seconds): it
        # ends as any interrupted replay does, status "interrupted" and exit 128 + the signal
        # (exit_status), with nothing replayed and so no replay.csv, bus.log or plot, only
        # summary.json saying so.
        summary = _summary("interrupted", recording, scenario, is_log, log_channel, bus, period,
                           None, {}, fits)
        _recording_figures(summary, duration_s, cut, holes_summary(holes, is_log),
                           None if duration_s is None
                           else report_duration_note(duration_s, period, "replay"),
                           bus, is_log, recording, target_column)
        summary["notes"] = [CHECK_INTERRUPTED, *replay_notes(summary, interrupted=False)]
        write_json(out_dir / "summary.json", summary)
        return summary
    duration_note = None
    requested_s = total * period  # the recording's length, or the --duration given
    if duration_s is not None:
        requested_s = duration_s
        # As run and sil say a --duration past their ride's end, or of no whole number of
        # control periods (the nearest is replayed, as they ride it).
        if ride_steps(duration_s, period) > total:
            duration_note = (f"--duration {duration_s:g} s is longer than the recording's "
                             f"{round(total * period, 6):g} s: it replays all of it")
        else:
            duration_note = report_duration_note(duration_s, period, "replay")
        total = min(total, ride_steps(duration_s, period))
    steps = (read_bus_log(recording, codec, channel=log_channel, cut=[]) if is_log
             else read_bench_csv(recording, tree, codec, target_column))
    # In process, replay.csv's state and fault bits are the controller's of every step.
    firmware = FirmwareNode(scenario, codec) if bus is None else None
    node = ReplayNode(steps, total, codec, period, out_dir,
                      send_every(codec, C.FW_STATUS, period),
                      outputs=None if firmware is None else lambda: firmware.last_output,
                      log_file=LOG_FILES[log_format])
    firmware_report: dict[str, Any] = {}
    status = "failed"  # until the replay ends one of the ways below
    not_started: Optional[NodesNotStarted] = None
    try:
        if firmware is not None:
            loops.run_sil(node, firmware, progress)  # type: ignore[arg-type]
            firmware_report = firmware.report()
        else:
            assert bus is not None  # no firmware node in this process: one answers on the bus
            firmware_report = bus.run(node, progress)
        status = "completed"
    except NodesNotStarted as exc:  # nothing replayed: no output, as `run` leaves none
        not_started = exc
    except KeyboardInterrupt:
        status = "interrupted"
    except NodeInterrupted as exc:  # a signal to the firmware node alone, as `run` says it
        status = f"interrupted: {exc}"
    except RuntimeError as exc:  # the link timed out, or the firmware node failed
        status = f"failed: {exc}"
    except OSError as exc:  # a write that failed (a full disk): what was written is whole
        if not exc.filename:
            raise
        status = failure_status(exc)
    finally:
        with no_interrupts():  # a second Ctrl-C must not cut the wrap-up short
            problem = shut_down(node.close)  # as a run's: its files' last flush may fail
            if problem is not None and not status.startswith("failed"):
                status = failure_status(problem)
            if not_started is not None:  # the folder as given (outdir.clear)
                clear(out_dir)
                raise not_started
            if firmware is not None and not firmware_report:
                firmware_report = firmware.report()  # interrupted: what it counted until then
            if bus is not None and not firmware_report:
                firmware_report = bus.firmware_report()
            summary = _summary(status, recording, scenario, is_log, log_channel, bus, period,
                               node, firmware_report, fits)
            # the holes in what was replayed (a --duration or Ctrl-C may stop before one, or,
            # in a bench CSV, inside one: its row before held to the end)
            last = node.last_t_s
            replayed = [h for h in holes if last is not None and h.from_s < last - 1e-9]
            inside = bool(replayed) and last is not None and replayed[-1].until_s > last + 1e-9
            _recording_figures(summary, requested_s, cut,
                               holes_summary(replayed, is_log, ended_inside=inside),
                               duration_note, bus, is_log,
                               recording, target_column)
            summary["notes"] = replay_notes(summary)
            write_json(out_dir / "summary.json", summary)
    if plot:
        plot_after(summary, out_dir / "summary.json", out_dir / "replay.png",
                   lambda: write_plot(out_dir / "replay.csv", out_dir / "replay.png",
                                      f"replay of {recording.name}"), replay_notes)
    return summary


#: The note of a replay interrupted before its first step, while its recording was checked.
CHECK_INTERRUPTED = "interrupted while checking the recording, before the first step"


def _recording_figures(summary: dict[str, Any], requested_s: Optional[float], cut: list[str],
                       holes: Optional[Holes], duration_note: Optional[str],
                       bus: Optional["BusFirmware"], is_log: bool, recording: Path,
                       target_column: str) -> None:
    """What every replay's summary.json says of its recording beside the replay's figures:
    the length asked (``requested_s``: the recording's or --duration's, None where the check
    was cut short without a --duration), a log cut short, its holes, a --duration past its
    end, how the firmware node ended, a bench CSV's unread columns."""
    summary["duration_requested_s"] = None if requested_s is None else round(requested_s, 6)
    summary["recording_truncated"] = cut[0] if cut else None
    summary["recording_holes"] = holes.note if holes else None
    summary["recording_hole_count"] = holes.hole_count if holes else 0
    summary["longest_recording_hole_s"] = holes.longest_s if holes else None
    summary["longest_recording_hole_from_s"] = holes.longest_from_s if holes else None
    summary["duration_note"] = duration_note
    if bus is not None and bus.node_exits:
        summary["node_exits"] = bus.node_exits
    if not is_log:
        summary["unread_columns"] = bench_unread_columns(recording, target_column)


def replay_notes(summary: dict[str, Any], interrupted: bool = True) -> list[str]:
    """summary.json's ``notes`` of a replay: how far an interrupted one got (not with
    ``interrupted`` False: one interrupted while its recording was checked, which has
    ``CHECK_INTERRUPTED`` instead), a --duration longer than the recording, a firmware that
    does not fit the recording's plant (``mismatch_notes``), a bus log's holes, a replay.png
    that could not be written (every other figure has its own field and printed line)."""
    error = summary.get("plot_error")
    return [note for note in (interrupted_note(summary, "to replay") if interrupted else None,
                              summary.get("duration_note"), *(summary.get("mismatch_notes") or ()),
                              summary.get("recording_holes"),
                              f"replay.png not written: {error}" if error else None) if note]


def _summary(status: str, recording: Path, scenario: Scenario, is_log: bool,
             log_channel: Optional[str], bus: Optional["BusFirmware"], period: float,
             node: Optional[ReplayNode], firmware_report: dict[str, Any],
             fits: Optional[list[str]]) -> dict[str, Any]:
    """summary.json's contents; ``node`` None: nothing was replayed (interrupted before);
    ``fits``: the firmware's mismatch notes against the recording's plant (None: not known)."""
    steps = node.step_index if node else 0
    external = bus is not None and bus.external
    faults_from = ("report" if "fault_bits_seen" in firmware_report and not external
                   else "FW_STATUS")
    bits = (firmware_report["fault_bits_seen"] if faults_from == "report"
            else node.fault_bits_seen if node else 0)
    compared, matched = (node.compared, node.matched) if node else (0, 0)
    unpaired, later = node.statuses.unpaired(steps) if node else (0, 0)

    def us(t_s: Optional[float]) -> Optional[float]:  # times to the microsecond, as replay.csv
        return None if t_s is None else round(t_s, 6)

    fields = {name: {**f, "first_difference_s": us(f["first_difference_s"])}
              for name in FIELDS for f in [node.fields.get(name)] if f} if node else {}
    return {
        "status": status,
        "recording": str(recording),
        "kind": "bus log" if is_log else "bench CSV",
        "log_channel": log_channel,
        "scenario": scenario.name,
        "scenario_ref": scenario_ref(scenario),
        "vehicle": scenario.vehicle,
        "vehicle_ref": scenario.vehicle_ref,
        **ride_record(scenario),
        # where the firmware replayed into does not fit the recording's plant (recorded_plant)
        "mismatch_notes": fits,
        "firmware": "this process" if bus is None else bus.describe(),
        "interface": None if bus is None else bus.interface,
        "channel": None if bus is None else bus.channel,
        "external_firmware": bus is not None and bus.external,
        "steps": steps,
        "duration_s": us(steps * period),
        # The recording's time those steps replayed: from the first step's to the last one's,
        # and its period (a bus log's holes make it longer than duration_s: the firmware
        # steps once per SENSOR_ADC, so it sees no hole).
        "recording_span_s": (us(node.last_t_s - node.first_t_s + period)
                             if node and node.last_t_s is not None
                             and node.first_t_s is not None else None),
        "commands_compared": compared,
        "commands_matching": matched,
        "commands_differing": compared - matched,
        "commands_byte_identical": (node.identical if node else 0) if is_log else None,
        # recorded ESC_CMD failing their CRC, not compared (nothing trustworthy in them)
        "commands_crc_failed": node.commands_crc_failed if node else 0,
        # steps with no recorded command (a bus log's ESC_CMD lost or malformed, a bench CSV
        # row without one), not compared; the first one's time and where it is
        "commands_missing": node.commands_missing if node else 0,
        "first_command_missing_s": us(node.first_missing[0]) if node and node.first_missing
        else None,
        "first_command_missing_where": node.first_missing[1] if node and node.first_missing
        else None,
        "first_difference_s": us(node.first_difference_s if node else None),
        "max_current_difference_a": node.max_difference_a if node else 0.0,
        "fields": fields,
        # The recorded FW_STATUS compared, each with the replayed one of its place in the
        # firmware's sequence (ReplayNode.statuses), and those whose state or fault bits
        # differ; of them, those whose replayed status came in another period (a recording
        # that lost a SENSOR_ADC); the recorded ones without a replayed status: that the
        # firmware did not send in the replay's time (--check fails), or whose turn came after
        # the replay's last step (it made fewer steps than the recording's firmware);
        # those failing their CRC, not compared.
        "status_compared": node.status_compared if node else 0,
        "status_differing": node.status_differing if node else 0,
        "status_shifted": node.status_shifted if node else 0,
        "status_unpaired": unpaired,
        "status_after_end": later,
        "status_crc_failed": node.status_crc_failed if node else 0,
        "steps_unanswered": node.unanswered if node else 0,
        "deadline_misses": bus.deadline_misses if bus is not None else 0,
        # Our own firmware node counts every step's faults (its report); an external firmware
        # says only what its FW_STATUS frames say, one every 10 periods.
        "faults_from": faults_from,
        "fault_bits_seen": bits,
        "fault_steps": firmware_report.get("fault_steps", 0) if faults_from == "report" else None,
        "faults_seen": fault_list(bits),
        # Which recorded input messages timed out in the firmware (None: no report of ours).
        "input_timeouts": (firmware_report.get("input_timeouts", {}) if faults_from == "report"
                           else None),
        # Which input messages the recording never gave the firmware (None: no report of ours).
        "inputs_never_heard": (firmware_report.get("inputs_never_heard", [])
                               if faults_from == "report" else None),
        "link": (node.stats if node else LinkStats()).as_dict(),
        # bus.log's time origin, as a run's: a frame's stamp less this is its step's time from
        # the recording's first frame (ReplayNode.log_start_s)
        "bus_log_start_s": node.log_start_s if node else None,
        # What the firmware found in the recorded frames it took (its own link counters).
        "inputs_e2e": ({k: firmware_report["link"][k]
                        for k in ("received", "crc_errors", "counter_jumps")}
                       if isinstance(firmware_report.get("link"), dict) else None),
        "firmware_report": firmware_report,
    }


def format_summary(summary: dict[str, Any], out_dir: Path) -> str:
    lines = [f"replay of {summary['recording']} ({summary['kind']}) into the {summary['vehicle']} "
             f"firmware: {summary['status']}",
             f"  firmware  {summary['firmware']}",
             *([f"  note      the recording is {summary['recording_truncated']}"]
               if summary.get("recording_truncated") else []),
             f"  steps     {summary['steps']} ({format_seconds(summary['duration_s'])} s{_span(summary)}), "
             f"fault bits seen "
             f"0x{summary['fault_bits_seen']:03x}"
             + fault_names(summary["fault_bits_seen"], " ({})") + _fault_steps(summary),
             *timeout_lines(summary.get("input_timeouts")),
             *never_heard_lines(summary.get("inputs_never_heard"))]
    inputs = summary.get("inputs_e2e")
    line = (f"  E2E       errors: firmware's frames {summary['link']['crc_errors']} CRC / "
            f"{summary['link']['counter_jumps']} counter; ")
    if inputs:
        line += (f"recorded inputs {inputs['crc_errors']} CRC / {inputs['counter_jumps']} "
                 f"counter of {inputs['received']}")
    else:
        line += "recorded inputs not known (no firmware report)"
    if inputs or summary["steps"]:  # nothing to say of a replay that never took a step
        lines.append(line)
    if inputs and inputs["crc_errors"] * 2 > inputs["received"] > 0:
        lines.append("  hint      most recorded inputs fail their CRC, so the firmware ignored "
                     "them: a log of another DBC or layout?")
    if summary["commands_compared"]:
        line = (f"  commands  {summary['commands_matching']} of {summary['commands_compared']} "
                f"recorded ESC_CMD agree")
        if summary["commands_byte_identical"] is not None:
            line += f" ({summary['commands_byte_identical']} byte for byte)"
        if summary["first_difference_s"] is not None:
            line += (f"; first difference at {_at(summary['first_difference_s'])}, largest "
                     f"{summary['max_current_difference_a']:.2f} A")
        if summary.get("commands_crc_failed"):
            line += f"; {summary['commands_crc_failed']} failing their CRC, not compared"
        if summary.get("commands_missing"):
            line += "; " + missing_commands(summary)
        lines.append(line)
        status = [f"{summary[key]} {text}" for key, text in (
            ("status_shifted", "a period or more apart (paired by alive counter)"),
            ("status_unpaired", "recorded with no replayed one"),
            ("status_after_end", "recorded after the replayed firmware's last step"),
            ("status_crc_failed", "recorded failing their CRC, not compared"))
            if summary.get(key)]
        if summary.get("status_compared") or status:
            compared = summary.get("status_compared", 0)
            lines.append(f"  status    {compared - summary['status_differing']} of {compared} "
                         f"recorded FW_STATUS agree (state, fault bits)"
                         + "".join(f"; {item}" for item in status))
        differing = [f"{FIELDS.get(name, name)} {f['differing']} (from "
                     f"{_at(f['first_difference_s'])})"
                     for name, f in summary.get("fields", {}).items() if f["differing"]]
        if differing:
            lines.append(f"  differ    {', '.join(differing)}")
    elif CHECK_INTERRUPTED in summary.get("notes", []):
        lines.append("  commands  none compared: nothing was replayed")
    elif "refused HIL_CTRL START" in summary["status"]:
        lines.append("  commands  none compared: the firmware refused the replay's HIL_CTRL START")
    elif summary["status"].startswith("failed") and summary["steps"] <= 1:
        lines.append("  commands  none compared: the firmware never answered")
    else:
        lines.append("  commands  none recorded to compare with")
    if summary["status"].startswith("failed: no ESC_CMD") and summary.get("external_firmware"):
        interface, channel = summary["interface"], summary["channel"]
        lines.append(f"  hint      nothing answered on {interface} {channel}: start a firmware "
                     f"first, e.g. regen-hil node firmware --interface {interface} --channel "
                     f"{channel} --wait-start")
    if summary.get("unread_columns"):
        lines.append(f"  columns   not read: {', '.join(summary['unread_columns'])}")
    if summary["steps_unanswered"] or summary["deadline_misses"]:
        lines.append(f"  realtime  {summary['steps_unanswered']} periods before the first answer, "
                     f"{summary['deadline_misses']} deadline misses")
    lines += [f"  note      {note}" for note in summary.get("notes", [])]
    written = [n for n in ("summary.json", "replay.csv", *LOG_FILES.values(), "replay.png",
                           "firmware.json") if (out_dir / n).is_file()]
    lines.append(f"  wrote     {out_dir}/ ({', '.join(written) or 'nothing'})")
    return "\n".join(lines)


def _span(summary: dict[str, Any]) -> str:
    """The ``steps`` line's word on the recording's time those steps replayed, where holes
    in it make that longer than the steps (a bus log's: the firmware sees no hole)."""
    span, steps_s = summary.get("recording_span_s"), summary["duration_s"]
    if not summary.get("recording_hole_count") or span is None or span == steps_s:
        return ""
    n = summary["recording_hole_count"]
    return (f"; {format_seconds(span)} s of the recording, with "
            f"{'its hole' if n == 1 else f'its {n} holes'}")


def missing_commands(summary: dict[str, Any]) -> str:
    """The steps with no recorded command, for the ``commands`` line: how many, and the
    first's time and place (``1 step with no recorded command (lost or malformed), the first
    at 1.0000 s (lost.log:1648), not compared``)."""
    n = summary["commands_missing"]
    why = ("an ESC_CMD lost or malformed" if summary["kind"] == "bus log"
           else "a row with a command cell empty")
    return (f"{n} step{'s' * (n != 1)} with no recorded command ({why}), the first at "
            f"{_at(summary['first_command_missing_s'])} "
            f"({summary['first_command_missing_where']}), not compared")


def _at(t_s: float) -> str:
    """A time in the printout to 0.1 ms: a difference in the first period (at 0.00042 s)
    must not read as one from the start, 0.000 s."""
    return f"{t_s:.4f} s"


def _fault_steps(summary: dict[str, Any]) -> str:
    """The ``steps`` line's end: our firmware node's fault steps, or what an external
    firmware's fault bits come from."""
    if summary.get("faults_from") == "report":
        return f" in {summary['fault_steps']} fault steps"
    if summary.get("external_firmware"):
        return (" in its FW_STATUS (an external firmware's only report, every 10 periods: a fault "
                "between two need not show)")
    return ""


def write_plot(replay_csv: Path, png: Path, title: str) -> None:
    """Replayed against recorded commands, and the firmware's state, against time."""
    from firmware.states import NAMES

    from .report import TimePlot, legend_beside

    plot = TimePlot.open(replay_csv, 4, 10)
    if plot is None:
        return
    codec = C.Codec()
    t, col, axes = plot.t, plot.col, plot.axes
    for ax, name, label in (
            (axes[0], "motor_current_cmd_a", "motor current command (A)"),
            (axes[1], "supercap_current_cmd_a", "bank current command (A)"),
            (axes[2], "supercap_switch", "supercap switch (closed 1)")):
        replayed, recorded = col(name), col(f"recorded_{name}")
        draw = ax.step if name == "supercap_switch" else ax.plot
        kwargs = {"where": "post"} if name == "supercap_switch" else {}
        draw(t, recorded, lw=2.2, color="0.7", label="recorded", **kwargs)
        draw(t, replayed, lw=1.0, label="replayed", **kwargs)
        differ = [not (math.isnan(a) or math.isnan(b))  # NaN: not compared
                  and (a != b if name == "supercap_switch"
                       else not same_current(codec, name, a, b))
                  for a, b in zip(replayed, recorded)]
        if any(differ):  # each panel shaded where its own field differs
            ax.fill_between(t, 0, 1, where=differ, transform=ax.get_xaxis_transform(),
                            color="tab:red", alpha=0.12, lw=0, label="differs")
        ax.set_ylabel(label)
        legend_beside(ax)
    axes[3].step(t, col("state"), where="post", lw=1)
    axes[3].set_yticks(range(len(NAMES)), NAMES)
    axes[3].set_ylabel("firmware state")
    plot.save(png, title)


class BusFirmware:
    """The replay over a real python-can bus: this process plays the recording in lock-step
    (``loops.plant_lockstep``: a period's frames out, wait for the ESC_CMD) or paced to the wall
    clock (``loops.plant_realtime``: the frames every period, the latest command taken, as a
    controller running on its own clock needs), and a firmware node answers, started here as
    its own process (``regen-hil node firmware``) or, with ``external``, already on the bus
    (another tool or a real controller)."""

    def __init__(self, scenario: Scenario, scenario_ref: str, interface: str, channel: str,
                 out_dir: Path, external: bool = False, mode: str = "lockstep") -> None:
        self.scenario, self.ref = scenario, scenario_ref
        self.interface, self.channel = interface, channel
        self.out_dir, self.external, self.mode = out_dir, external, mode
        self.deadline_misses = 0
        self.thread: Optional[_FirmwareThread] = None
        #: How the firmware node process ended (``NodeProcesses.exits``), once it has.
        self.node_exits: dict[str, Any] = {}

    def describe(self) -> str:
        who = ("on the bus already" if self.external else
               "a node thread (virtual is in-process)" if self.interface == "virtual" else
               "a node process started by replay")
        return f"{who}, over {self.interface} channel {self.channel}, {self.mode}"

    def run(self, node: ReplayNode, progress: Optional[Callable[[int, int], None]]) -> dict:
        import subprocess

        from .bus import open_bus
        from .harness import scenario_args
        from .node_procs import NodeProcesses

        codec = node.codec
        bus = open_bus(self.interface, self.channel)
        bus.set_filters(codec.can_filters())  # not another node's 29-bit frame of the same id
        nodes = NodeProcesses()
        proc = None
        report = self.out_dir / "firmware.json"
        thread: Optional[_FirmwareThread] = None

        def control(command: int, counter: int, **fields: Any) -> None:
            # the replayed session's: bus.log and link.sent have it
            node.sent(*loops.send_control(bus, codec, command, counter, **fields))

        try:
            if self.interface == "virtual" and not self.external:
                firmware_bus = open_bus(self.interface, self.channel)
                firmware_bus.set_filters(codec.can_filters())
                thread = _FirmwareThread(self.scenario, codec, firmware_bus, self.mode)
                thread.start()
            elif not self.external:
                proc = nodes.spawn("firmware", ["--interface", self.interface, "--channel",
                                                self.channel, "--mode", self.mode, "--wait-start",
                                                "--report", str(report),
                                                *scenario_args(self.scenario, self.ref)])
                nodes.await_ready()
            node.mode = self.mode
            control(C.CMD_START, 0, mode=self.mode,
                    period_s=self.scenario.tree.firmware.control_period_s)
            outcome = "failed"
            # a firmware node process that dies is named at once, as `run` names it
            watch = (None if proc is None else
                     lambda: nodes.check("firmware", self.out_dir, " before the replay's end"))
            try:
                if self.mode == "lockstep":
                    loops.plant_lockstep(bus, node, progress=progress,  # type: ignore[arg-type]
                                         watch=watch)
                else:
                    self.deadline_misses = loops.plant_realtime(
                        bus, node, progress=progress, watch=watch)  # type: ignore[arg-type]
                outcome = "interrupted" if node.stop_requested and not node.done else "completed"
            except KeyboardInterrupt:
                outcome = "interrupted"
                raise
            finally:  # an external firmware must stop too, however the replay ended
                control(C.CMD_STOP, 1, outcome=outcome)
            if proc is not None:
                try:
                    proc.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    raise RuntimeError("firmware node did not stop after HIL_CTRL STOP") from None
                if proc.returncode != 0:  # failed, or interrupted by a signal to it alone
                    raise nodes.ended("firmware", self.out_dir)
        except BaseException:
            nodes.stop()
            raise
        finally:
            nodes.drop_killed_claims()
            self.thread = thread
            self.node_exits = nodes.exits()
            try:
                if thread is not None:
                    thread.finish(report)
            finally:
                bus.shutdown()
        return self.firmware_report()

    def firmware_report(self) -> dict[str, Any]:
        """The firmware node's counters, once it has stopped (also after an interruption)."""
        if self.thread is not None:
            return self.thread.firmware.report()
        report = self.out_dir / "firmware.json"
        return json.loads(report.read_text()) if report.is_file() else {}


class _FirmwareThread(threading.Thread):
    """The firmware node as a thread on the in-process ``virtual`` bus, as ``run`` does."""

    def __init__(self, scenario: Scenario, codec: C.Codec, bus: can.BusABC, mode: str) -> None:
        super().__init__(daemon=True, name="replay-firmware")
        self.firmware = FirmwareNode(scenario, codec)
        self.bus = bus
        self.mode = mode
        self.error: Optional[BaseException] = None
        self.pacer: Optional[loops.Pacer] = None  # real time: for the report's timing

    def run(self) -> None:
        try:
            loops.wait_for_start(self.bus, self.firmware, timeout_s=30.0)
            if self.mode == "lockstep":
                loops.firmware_lockstep(self.bus, self.firmware)
            else:
                self.pacer = loops.Pacer(self.firmware.config.control_period_s,
                                         catch_up=False)
                self.deadline_misses = loops.firmware_realtime(self.bus, self.firmware,
                                                               pacer=self.pacer)
        except BaseException as exc:  # reported by finish()
            self.error = exc

    deadline_misses = 0

    def finish(self, report: Path) -> None:
        """Stop the thread and write its ``report`` (firmware.json, as a node process writes
        its --report: also when it failed); a failure inside it becomes the replay's."""
        self.join(timeout=2.0)  # the replay's STOP ends its loop (it is sent however it ended)
        self.firmware.stop_requested = True
        self.join(timeout=10.0)
        self.bus.shutdown()
        outcome = self.firmware.stop_outcome  # the STOP's, as a node process reports it
        status = (f"failed: {self.error}" if self.error is not None
                  else "interrupted" if outcome in (None, "interrupted")
                  else "completed" if outcome in ("completed", "unstated")
                  else "failed: the replay failed (HIL_CTRL STOP)")
        timing = loops.pacer_timing(self.pacer) if self.mode == "realtime" else {}
        write_json(report, {**self.firmware.report(), "deadline_misses": self.deadline_misses,
                            **timing, "status": status, "pid": os.getpid()})
        if self.error is not None and not isinstance(self.error, KeyboardInterrupt):
            raise RuntimeError(f"firmware node failed: {self.error}") from self.error
