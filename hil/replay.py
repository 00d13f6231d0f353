"""``regen-hil replay``: recorded sensor frames into the firmware core, its commands compared.

The firmware node (``nodes.FirmwareNode``, the same one a HIL run uses) is fed what a recording
says the plant sent, one control period per SENSOR_ADC as in lock-step, and each ESC_CMD it
answers with is compared with the recorded one. The plant is not simulated: the recording is.

Two kinds of recording:

* a bus log (candump ``-L`` ``.log``, Vector ``.asc`` or ``.blf``: whatever ``can.LogReader``
  reads), such as a run's ``bus.log`` or a capture of the bench. Its plant-side frames go to the
  firmware in the recorded order; the recorded command for a step is the first ESC_CMD after
  the SENSOR_ADC that triggered it. A lock-step run's log replays bit for bit: the firmware is
  deterministic, so every command matches (a test checks it on a real two-process run).
* a bench CSV (``t_s`` and, per input, raw counts or a physical value: ``BENCH_INPUTS``), such
  as an ESP32 log of the bench or a run's ``signals.csv``. It is sampled at the control period
  (the latest row at or before each period), encoded as the plant would send it (physical values
  through the preset's sensor chain, without noise) and fed the same way. Recorded commands,
  where the CSV has them, are compared; a replay from physical values is close, not exact (the
  recording's sensor noise and ADC timing are not in it).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Callable, Iterator, NamedTuple, Optional

import can

from firmware import e2e
from plant import sensors as S

from . import codec as C
from .errors import UserError
from .nodes import FirmwareNode, Frame, send_every
from .recorder import BusLog, SignalRecorder
from .scenario import Scenario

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

COLUMNS = ["t_s", "motor_current_cmd_a", "recorded_motor_current_cmd_a", "supercap_switch",
           "recorded_supercap_switch", "supercap_current_cmd_a", "recorded_supercap_current_cmd_a",
           "state", "fault_bits", "match"]

# Two commands agree when each field is equal to the DBC's resolution.
CURRENT_TOL_A = 0.051


class Recorded(NamedTuple):
    motor_current_cmd_a: float
    supercap_switch: bool
    supercap_current_cmd_a: float
    data: Optional[bytes]  # the recorded ESC_CMD's payload (bus logs only)


class Step(NamedTuple):
    t_s: float
    inputs: list[Frame]  # what the firmware received before stepping, trigger last
    recorded: Optional[Recorded]


# ---------------------------------------------------------------------------------------------
# Reading recordings


def read_bus_log(path: Path, codec: C.Codec) -> Iterator[Step]:
    """A bus log's control periods: the plant-side frames up to each SENSOR_ADC and the first
    recorded ESC_CMD after it."""
    inputs: list[Frame] = []
    pending: Optional[tuple[float, list[Frame]]] = None
    t0: Optional[float] = None
    n = 0
    plant_side = {codec.ids[n] for n in (C.SENSOR_ADC, C.WHEEL_SPEED, C.RIDER_INPUT,
                                         C.SPEED_TARGET, C.HIL_CTRL)}
    adc_id, cmd_id = codec.ids[C.SENSOR_ADC], codec.ids[C.ESC_CMD]
    try:
        reader = can.LogReader(str(path))
        for n, msg in enumerate(reader, start=1):
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            frame = (msg.arbitration_id, bytes(msg.data))
            t0 = msg.timestamp if t0 is None else t0
            if msg.arbitration_id == cmd_id:
                if pending is not None:
                    yield Step(pending[0], pending[1], _recorded_cmd(codec, frame, path, n))
                    pending = None
                continue
            if msg.arbitration_id not in plant_side:
                continue
            inputs.append(frame)
            if msg.arbitration_id == adc_id:
                if pending is not None:  # the previous step had no recorded answer
                    yield Step(pending[0], pending[1], None)
                pending = (msg.timestamp - t0, inputs)
                inputs = []
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise UserError(f"not a readable bus log ({exc})", _where(path, n + 1)) from None
    if pending is not None:
        yield Step(pending[0], pending[1], None)


def _where(path: Path, frame: int) -> str:
    """``path:line`` of the ``frame``-th frame of a candump log (one per non-blank line), else
    ``path: frame N``."""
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
    return f"{path}: frame {frame}"


def _recorded_cmd(codec: C.Codec, frame: Frame, path: Path, n: int) -> Recorded:
    try:
        rec = codec.decode(*frame)
    except Exception as exc:  # cantools: short or malformed payload
        raise UserError(f"ESC_CMD does not decode with the DBC ({exc})", _where(path, n)) \
            from None
    assert isinstance(rec, C.EscCmd)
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


def read_bench_csv(path: Path, tree: Any, codec: C.Codec) -> Iterator[Step]:
    """A bench CSV's control periods (module notes), frames numbered as the plant numbers them."""
    period = tree.firmware.control_period_s
    rows = bench_rows(path)
    table = rows[1:]
    sensing = _Sensing(tree)
    counters = {C.SENSOR_ADC: 0, C.WHEEL_SPEED: 0, C.RIDER_INPUT: 0, C.SPEED_TARGET: 0}
    rider_every = send_every(codec, C.RIDER_INPUT, period)
    target_every = send_every(codec, C.SPEED_TARGET, period)

    def nxt(name: str) -> int:
        value = counters[name]
        counters[name] = e2e.next_counter(value)
        return value

    t_end = table[-1][1]["t_s"]
    edges = 0.0
    i = 0
    k = 0
    while k * period <= t_end + 1e-9:
        t = k * period
        while i + 1 < len(table) and table[i + 1][1]["t_s"] <= t + 1e-9:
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
        if BENCH_TARGET in row and k % target_every == 0:
            frames.append(codec.speed_target(row[BENCH_TARGET], True, nxt(C.SPEED_TARGET)))
        frames.append(codec.sensor_adc(tuple(int(c) for c in counts[:4]),  # type: ignore[arg-type]
                                       nxt(C.SENSOR_ADC)))
        recorded = None
        if all(c in row for c in BENCH_COMMANDS):
            recorded = Recorded(row["motor_current_cmd_a"], bool(row["supercap_switch"]),
                                row["supercap_current_cmd_a"], None)
        yield Step(t, frames, recorded)
        k += 1


def bench_rows(path: Path) -> list[Any]:
    """[header, (line, {column: value}), ...], every field checked; raises UserError."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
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
    wanted = {"t_s", "hall_edges", BENCH_TARGET, *BENCH_COMMANDS,
              *(c for _, c, _p in BENCH_INPUTS), *(p for _, _c, p in BENCH_INPUTS)}
    keep = [(j, h) for j, h in enumerate(header) if h in wanted]
    optional_blank = {BENCH_TARGET, *BENCH_COMMANDS}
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
            row[name] = value
        if row["t_s"] <= last_t:
            raise UserError(f"field t_s: {row['t_s']:g} does not increase", f"{path}:{n}")
        last_t = row["t_s"]
        table.append((n, row))
    if len(table) < 2:
        raise UserError("no data rows", str(path))
    return table


# ---------------------------------------------------------------------------------------------
# Replaying


def agree(cmd: C.EscCmd, recorded: Recorded) -> bool:
    return (abs(cmd.motor_current_cmd_a - recorded.motor_current_cmd_a) <= CURRENT_TOL_A
            and cmd.supercap_switch_closed == recorded.supercap_switch
            and abs(cmd.supercap_current_cmd_a - recorded.supercap_current_cmd_a) <= CURRENT_TOL_A)


def replay(recording: Path, scenario: Scenario, out_dir: Path,
           progress: Optional[Callable[[int], None]] = None,
           duration_s: Optional[float] = None) -> dict[str, Any]:
    """Replay ``recording`` (at most its first ``duration_s``) into the firmware of
    ``scenario``'s vehicle; write ``out_dir``."""
    codec = C.Codec()
    is_log = recording.suffix.lower() in LOG_SUFFIXES
    steps = (read_bus_log(recording, codec) if is_log
             else read_bench_csv(recording, scenario.tree, codec))
    firmware = FirmwareNode(scenario, codec)
    period = scenario.tree.firmware.control_period_s
    n_steps = compared = matched = identical = 0
    first_mismatch: Optional[float] = None
    max_diff = 0.0
    status = "interrupted"
    recorder = SignalRecorder(out_dir / "replay.csv", COLUMNS)
    log = BusLog(out_dir / "bus.log", period, lockstep=False, schedule={}, order=())
    cmd_id = codec.ids[C.ESC_CMD]
    max_steps = None if duration_s is None else max(1, round(duration_s / period))
    try:
        for step in steps:
            if max_steps is not None and n_steps >= max_steps:
                break
            for frame_id, data in step.inputs:
                firmware.receive(frame_id, data)
                log.add(can.Message(timestamp=step.t_s, arbitration_id=frame_id, data=data,
                                    is_extended_id=False))
            out_frames = firmware.step()
            for j, (frame_id, data) in enumerate(out_frames, start=1):
                log.add(can.Message(timestamp=step.t_s + j * 1e-6, arbitration_id=frame_id,
                                    data=data, is_extended_id=False))
            cmd = codec.decode(*next(f for f in out_frames if f[0] == cmd_id))
            assert isinstance(cmd, C.EscCmd)
            out = firmware.last_output
            assert out is not None
            rec = step.recorded
            match: Any = ""
            if rec is not None:
                compared += 1
                ok = agree(cmd, rec)
                matched += ok
                match = int(ok)
                if rec.data is not None and rec.data == out_frames[-1][1]:
                    identical += 1
                diff = max(abs(cmd.motor_current_cmd_a - rec.motor_current_cmd_a),
                           abs(cmd.supercap_current_cmd_a - rec.supercap_current_cmd_a))
                max_diff = max(max_diff, diff)
                if not ok and first_mismatch is None:
                    first_mismatch = step.t_s
            recorder.write([
                step.t_s, cmd.motor_current_cmd_a,
                rec.motor_current_cmd_a if rec else math.nan, int(cmd.supercap_switch_closed),
                int(rec.supercap_switch) if rec else "", cmd.supercap_current_cmd_a,
                rec.supercap_current_cmd_a if rec else math.nan, out.state, out.fault_bits, match])
            n_steps += 1
            if progress is not None and n_steps % 500 == 0:
                progress(n_steps * period)
        status = "completed"
        if n_steps == 0:
            raise UserError("no SENSOR_ADC frame in it: nothing to replay", str(recording))
    except KeyboardInterrupt:
        status = "interrupted"
    finally:
        recorder.close()
        log.close()
        summary = {
            "status": status,
            "recording": str(recording),
            "kind": "bus log" if is_log else "bench CSV",
            "vehicle": scenario.vehicle,
            "overrides": list(scenario.overrides),
            "steps": n_steps,
            "duration_s": n_steps * period,
            "commands_compared": compared,
            "commands_matching": matched,
            "commands_differing": compared - matched,
            "commands_byte_identical": identical if is_log else None,
            "first_difference_s": first_mismatch,
            "max_current_difference_a": max_diff,
            "fault_bits_seen": firmware.fault_bits_seen,
            "fault_steps": firmware.fault_steps,
            "link": firmware.stats.as_dict(),
        }
        tmp = out_dir / "summary.json.tmp"
        tmp.write_text(json.dumps(summary, indent=2) + "\n")
        tmp.replace(out_dir / "summary.json")
    try:
        write_plot(out_dir / "replay.csv", out_dir / "replay.png", f"replay of {recording.name}")
    except Exception as exc:  # a plot must never cost the recorded data
        summary["plot_error"] = str(exc)
    return summary


def format_summary(summary: dict[str, Any], out_dir: Path) -> str:
    lines = [f"replay of {summary['recording']} ({summary['kind']}) into the {summary['vehicle']} "
             f"firmware: {summary['status']}",
             f"  steps     {summary['steps']} ({summary['duration_s']:.1f} s), fault steps "
             f"{summary['fault_steps']}, E2E errors {summary['link']['crc_errors']} CRC / "
             f"{summary['link']['counter_jumps']} counter"]
    if summary["commands_compared"]:
        line = (f"  commands  {summary['commands_matching']} of {summary['commands_compared']} "
                f"recorded ESC_CMD agree")
        if summary["commands_byte_identical"] is not None:
            line += f" ({summary['commands_byte_identical']} byte for byte)"
        if summary["first_difference_s"] is not None:
            line += (f"; first difference at {summary['first_difference_s']:.3f} s, largest "
                     f"{summary['max_current_difference_a']:.2f} A")
        lines.append(line)
    else:
        lines.append("  commands  none recorded to compare with")
    lines.append(f"  wrote     {out_dir}/ (summary.json, replay.csv, bus.log, replay.png)")
    return "\n".join(lines)


def write_plot(replay_csv: Path, png: Path, title: str) -> None:
    """Replayed against recorded commands, and the firmware's state, against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .report import read_columns

    col = read_columns(replay_csv)
    if col is None:
        return
    from firmware.states import NAMES

    t = col("t_s")
    differ = [m == 0.0 for m in col("match")]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(11, 8), constrained_layout=True)
    for ax, name, label in ((axes[0], "motor_current_cmd_a", "motor current command (A)"),
                            (axes[1], "supercap_current_cmd_a", "bank current command (A)")):
        ax.plot(t, col(f"recorded_{name}"), lw=2.2, color="0.7", label="recorded")
        ax.plot(t, col(name), lw=1.0, label="replayed")
        if any(differ):
            ax.fill_between(t, 0, 1, where=differ, transform=ax.get_xaxis_transform(),
                            color="tab:red", alpha=0.12, lw=0, label="commands differ")
        ax.set_ylabel(label)
        ax.legend(loc="upper right")
    axes[2].step(t, col("state"), where="post", lw=1)
    axes[2].set_yticks(range(len(NAMES)), NAMES)
    axes[2].set_ylabel("firmware state")
    axes[2].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.savefig(png, dpi=90)
    plt.close(fig)
