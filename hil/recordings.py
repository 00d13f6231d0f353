"""What a recording holds: bus logs and bench CSVs read into control periods.

Each control period is a ``Step``: the plant-side frames the firmware receives before stepping
(the SENSOR_ADC that triggers the step last) and the command recorded in answer, if any. Both
readers check every field and raise ``UserError`` naming the file, line and field.

* ``read_bus_log``: a candump ``-L`` ``.log``, Vector ``.asc`` or ``.blf`` (whatever
  ``can.LogReader`` reads). Plant-side frames in the recorded order; the recorded command of a
  period is the first ESC_CMD after its SENSOR_ADC.
* ``read_bench_csv``: ``t_s`` and, per input, raw counts or a physical value
  (``BENCH_INPUTS``), sampled at the control period (the latest row at or before each period)
  and encoded as the plant would send it (physical values through the preset's sensor chain,
  without noise).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterator, NamedTuple, Optional

import can

from firmware import e2e
from plant import sensors as S

from . import codec as C
from .errors import UserError
from .nodes import Frame, send_every

LOG_SUFFIXES = (".log", ".asc", ".blf")

#: Bench CSV inputs: (what, counts column, physical column). Each input needs one of the two;
#: counts win where both are present.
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
#: (low, high, whole number) for the columns with a hardware range: the ADS1015's single-ended
#: codes, the ESP32's 12-bit ADC, the 16-bit Hall timer, lever travel and the switch state.
BENCH_RANGES = {
    **{c: (0.0, 2047.0, True) for c in ("bus_current_counts", "battery_voltage_counts",
                                       "supercap_voltage_counts", "supercap_current_counts")},
    "throttle_counts": (0.0, 4095.0, True), "brake_counts": (0.0, 4095.0, True),
    "hall_period_us": (0.0, 65535.0, True), "hall_edges": (0.0, math.inf, True),
    "throttle": (0.0, 1.0, False), "brake": (0.0, 1.0, False),
    "supercap_switch": (0.0, 1.0, True),
}


class Recorded(NamedTuple):
    motor_current_cmd_a: float
    supercap_switch: bool
    supercap_current_cmd_a: float
    data: Optional[bytes]  # the recorded ESC_CMD's payload (bus logs only)


class Step(NamedTuple):
    t_s: float
    inputs: list[Frame]  # what the firmware received before stepping, trigger last
    recorded: Optional[Recorded]



def read_bus_log(path: Path, codec: C.Codec, with_inputs: bool = True) -> Iterator[Step]:
    """A bus log's control periods: the plant-side frames up to each SENSOR_ADC and the first
    recorded ESC_CMD after it (``with_inputs=False``: only the periods, for counting)."""
    inputs: list[Frame] = []
    pending: Optional[tuple[float, list[Frame]]] = None
    t0: Optional[float] = None
    n = 0
    plant_side = {codec.ids[name] for name in (C.SENSOR_ADC, C.WHEEL_SPEED, C.RIDER_INPUT,
                                               C.SPEED_TARGET, C.HIL_CTRL)}
    adc_id, cmd_id, ctrl_id = (codec.ids[C.SENSOR_ADC], codec.ids[C.ESC_CMD],
                               codec.ids[C.HIL_CTRL])
    length = {codec.ids[name]: m.length for name, m in codec.messages.items()}
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # python-can raises its own types per format
        raise UserError(f"not a readable bus log ({exc})", str(path)) from None
    try:
        for n, msg in enumerate(reader, start=1):
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            frame = (msg.arbitration_id, bytes(msg.data))
            t0 = msg.timestamp if t0 is None else t0
            well_formed = len(frame[1]) == length.get(frame[0], -1)
            if msg.arbitration_id == cmd_id:
                if pending is not None and well_formed:  # a malformed one answers nothing
                    yield Step(pending[0], pending[1], _recorded_cmd(codec, frame)
                               if with_inputs else None)
                    pending = None
                continue
            if msg.arbitration_id not in plant_side:
                continue
            if msg.arbitration_id == ctrl_id and not _is_clear_faults(codec, frame):
                continue  # the recording's START/STOP: the replay starts and stops on its own
            if with_inputs:
                inputs.append(frame)
            if msg.arbitration_id == adc_id and well_formed:
                # A malformed SENSOR_ADC goes to the firmware as recorded (it ignores it, as
                # on the bus) but triggers no step: the firmware would not answer it.
                if pending is not None:  # the previous step had no recorded answer
                    yield Step(pending[0], pending[1], None)
                pending = (msg.timestamp - t0, inputs)
                inputs = []
    except UserError:
        raise
    except Exception as exc:  # a line or block python-can cannot parse
        raise UserError(f"not a readable bus log ({type(exc).__name__}: {exc})",
                        _where(path, n + 1)) from None
    finally:
        reader.stop()
    if pending is not None:
        yield Step(pending[0], pending[1], None)


def _is_clear_faults(codec: C.Codec, frame: Frame) -> bool:
    """A HIL_CTRL to pass on: CLEAR FAULTS, or a malformed one (the firmware's to judge)."""
    record = codec.decode(*frame)
    return record is None or (isinstance(record, C.HilCtrl)
                              and record.command == C.CMD_CLEAR_FAULTS)


def _where(path: Path, frame: int) -> str:
    """``path:line`` of the ``frame``-th frame of a candump log (one per non-blank line), else
    ``path: after frame N-1`` (ASC and BLF count only the frames read before the fault)."""
    if path.suffix.lower() == ".log":
        try:
            with path.open(encoding="utf-8", errors="replace") as f:
                seen = 0
                for number, line in enumerate(f, start=1):
                    seen += bool(line.strip())
                    if seen == frame:
                        return f"{path}:{number}"
        except OSError:
            pass
    return f"{path}: after frame {frame - 1}"


def _recorded_cmd(codec: C.Codec, frame: Frame) -> Recorded:
    rec = codec.decode(*frame)
    assert isinstance(rec, C.EscCmd)  # the caller checked its id and length
    return Recorded(rec.motor_current_cmd_a, rec.supercap_switch_closed,
                    rec.supercap_current_cmd_a, frame[1])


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
    rows = bench_rows(path, target_column)
    table = rows[1:]
    sensing = _Sensing(tree)
    counters = {C.SENSOR_ADC: 0, C.WHEEL_SPEED: 0, C.RIDER_INPUT: 0, C.SPEED_TARGET: 0}
    rider_every = send_every(codec, C.RIDER_INPUT, period)
    target_every = send_every(codec, C.SPEED_TARGET, period)

    def nxt(name: str) -> int:
        value = counters[name]
        counters[name] = e2e.next_counter(value)
        return value

    t0 = table[0][1]["t_s"]  # a log's clock (time since boot) need not start at 0
    t_end = table[-1][1]["t_s"] - t0
    edges = 0.0
    i = 0
    k = 0
    while k * period <= t_end + 1e-9:
        t = k * period
        while i + 1 < len(table) and table[i + 1][1]["t_s"] - t0 <= t + 1e-9:
            i += 1
        _, row = table[i]
        counts = [row[c] if c in row else None for _, c, _p in BENCH_INPUTS]
        for j, (_, c, p) in enumerate(BENCH_INPUTS[:4]):
            if counts[j] is None:
                counts[j] = sensing.adc(j, row[p])
        if counts[4] is None:
            counts[4] = sensing.hall_period_us(row["speed_mps"])
            edges += abs(row["speed_mps"]) * sensing.edges_per_m * period
        throttle = counts[5] if counts[5] is not None else sensing.lever(row["throttle"])
        brake = counts[6] if counts[6] is not None else sensing.lever(row["brake"])
        hall_edges = int(row["hall_edges"]) if "hall_edges" in row else int(edges)
        frames = [codec.wheel_speed(int(counts[4]), hall_edges & 0xFF, nxt(C.WHEEL_SPEED))]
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
        yield Step(t, frames, recorded)
        k += 1


def bench_rows(path: Path, target_column: str = BENCH_TARGET) -> list[Any]:
    """[header, (line, {column: value}), ...], every field checked; raises UserError."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            lines = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read: {exc}", str(path)) from None
    if not lines:
        raise UserError("empty file: expected a header line", str(path))
    header = [h.strip() for h in lines[0]]
    if "t_s" not in header:
        raise UserError("no t_s column in the header", f"{path}:1")
    for what, counts, physical in BENCH_INPUTS:
        if counts not in header and physical not in header:
            raise UserError(f"no {what} column: give {counts} or {physical}", f"{path}:1")
    given = [c for c in BENCH_COMMANDS if c in header]
    if given and len(given) != len(BENCH_COMMANDS):
        missing = [c for c in BENCH_COMMANDS if c not in header]
        raise UserError(f"recorded commands need all of {', '.join(BENCH_COMMANDS)}: "
                        f"{missing[0]} is missing", f"{path}:1")
    wanted = {"t_s", "hall_edges", target_column, *BENCH_COMMANDS,
              *(c for _, c, _p in BENCH_INPUTS), *(p for _, _c, p in BENCH_INPUTS)}
    keep = [(j, h) for j, h in enumerate(header) if h in wanted]
    optional_blank = {target_column, *BENCH_COMMANDS}
    table: list[Any] = [header]
    last_t = -math.inf
    for n, fields in enumerate(lines[1:], start=2):
        if not fields or all(not x.strip() for x in fields):
            continue
        if len(fields) != len(header):
            raise UserError(f"{len(fields)} fields, the header has {len(header)}", f"{path}:{n}")
        row: dict[str, float] = {}
        for j, name in keep:
            text = fields[j].strip()
            if text == "" and name in optional_blank:
                continue  # a blank target or command: none at this row
            try:
                value = float(text)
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
        if row["t_s"] <= last_t:
            raise UserError(f"field t_s: {row['t_s']:g} does not increase", f"{path}:{n}")
        last_t = row["t_s"]
        table.append((n, row))
    if len(table) < 2:
        raise UserError("no data rows", str(path))
    return table


def count_steps(recording: Path, tree: Any, codec: C.Codec) -> int:
    """How many control periods the recording holds; reads (and so checks) all of it."""
    if recording.suffix.lower() in LOG_SUFFIXES:
        steps = sum(1 for _ in read_bus_log(recording, codec, with_inputs=False))
        if steps == 0:
            raise UserError("no SENSOR_ADC frame in it: nothing to replay", str(recording))
        return steps
    table = bench_rows(recording)
    t_end = table[-1][1]["t_s"] - table[1][1]["t_s"]
    return int(math.floor(t_end / tree.firmware.control_period_s + 1e-9)) + 1
