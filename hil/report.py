"""What a run tells its user: summary.json, the one-screen summary and run.png."""

from __future__ import annotations

import csv
import io
import math
import signal
from array import array
from pathlib import Path
from typing import Any, Callable, Optional

from firmware import faults

from .errors import UserError, utf8_text
from .mismatch import mismatch_notes
from .recorder import write_json, write_png
from .scenario import Scenario, ride_record, scenario_ref


def build_summary(scenario: Scenario, *, mode: str, interface: str, channel: str,
                  plant: dict[str, Any], firmware: dict[str, Any],
                  bus_frames: Optional[dict[str, Any]], wall_s: float,
                  processes: dict[str, int], status: str,
                  recorded_s: Optional[float] = None,
                  recorded: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """summary.json's figures. A node report that is missing (its node died) leaves the
    counts that need it unknown (None), and the duration ``recorded_s`` and the figures
    ``recorded`` (``harness.recorded_figures``): what signals.csv holds, where the plant's
    report is the missing one (``figures_note`` says so)."""
    plant_link = plant.get("link", {})
    fw_link = firmware.get("link", {})
    plant_sent = plant_link.get("sent", 0)
    fw_sent = fw_link.get("sent", 0)
    fw_by = fw_link.get("received_by_message", {})
    plant_by = plant_link.get("received_by_message", {})
    fw_got = sum(v for k, v in fw_by.items() if k != "HIL_CTRL")
    plant_got = sum(v for k, v in plant_by.items() if k != "HIL_CTRL")
    frames_sent = plant_sent + fw_sent + int((bus_frames or {}).get("harness_sent", 0))
    # Lost: sent but never heard. The harness listens for the whole run, so its log is the
    # reference; in lock-step both nodes also listen for the whole run, so each link counts too.
    # (In real time each node sends before its peer starts and after it ends, by design.)
    # A ride stopped mid-period (interrupted, failed) is the exception: the side that stopped
    # first never heard its peer's last frames (the firmware's reply to the plant's last
    # period, which came after the plant stopped; the plant's frames of a period the firmware
    # never stepped), and those were not lost: the harness's log, which listened to the end,
    # alone says what the bus lost there. A lock-step plant's resent first period
    # (``loops.plant_lockstep``) is sent frames, and the firmware counts each copy it heard
    # received (``LinkStats.repeated``), so it adds nothing here; a run's plant, started by
    # its START once both nodes listen, resends nothing.
    # The harness's log misses frames of its own where its socket dropped them (its receive
    # buffer full: the recorder not scheduled for seconds on a busy machine), however whole the
    # nodes' links were: ``log_dropped`` says so, where the kernel counts it (``socket_drops``).
    lost = link_lost = 0
    if mode != "realtime" and (status == "completed" or bus_frames is None):
        lost = link_lost = max(0, plant_sent - fw_got) + max(0, fw_sent - plant_got)
    if bus_frames is not None:
        lost = max(lost, frames_sent - int(bus_frames["logged"]))
    log_dropped = (bus_frames or {}).get("dropped")
    e2e_errors = (plant_link.get("crc_errors", 0) + plant_link.get("counter_jumps", 0)
                  + fw_link.get("crc_errors", 0) + fw_link.get("counter_jumps", 0))
    link_problem = None
    if plant and firmware:  # without both reports the link's counts are unknown
        link_problem = lockstep_link_problem(
            mode, status, lost, e2e_errors, None if link_lost else log_dropped,
            (bus_frames or {}).get("log_file") or "bus.log")
        if link_problem is not None and status == "completed":
            status = f"failed: {link_problem}"
    duration_s = plant.get("duration_s", 0.0) if plant else recorded_s
    duration_s = None if duration_s is None else round(duration_s, TIME_DIGITS)
    summary: dict[str, Any] = {
        "status": status,
        "scenario": scenario.name,
        "scenario_ref": scenario_ref(scenario),
        "target_speed": scenario.target_speed,
        "vehicle": scenario.vehicle,
        "vehicle_ref": scenario.vehicle_ref,
        "mode": mode,
        "interface": interface,
        "channel": channel,
        "seed": scenario.seed,
        **ride_record(scenario),
        "profile_fit": scenario.profile_fit or None,
        "duration_s": duration_s,
        "duration_requested_s": round(scenario.duration_s, TIME_DIGITS),
        "duration_note": duration_note(scenario.duration_s,
                                       scenario.tree.firmware.control_period_s),
        "mismatch_notes": mismatch_notes(scenario.tree),
        "steps": plant.get("steps", 0),
        **frame_rates(scenario.tree.firmware.control_period_s),
        "bank_enabled": scenario.tree.plant.bank.enabled,
    }
    for key in ("distance_m", "energy_battery_out_wh", "energy_battery_in_wh",
                "energy_supercap_in_wh", "energy_supercap_out_wh", "energy_recovered_wh",
                "energy_balance_error_pct", "energy_flows_wh", "speed_mean_abs_err_mps", "speed_rmse_mps",
                "max_battery_voltage_v", "max_battery_charge_current_a", "max_supercap_voltage_v",
                "max_motor_current_a", "max_speed_mps", "final_speed_mps", "final_soc_pct",
                "min_soc_pct", "max_soc_pct", *BMS_KEYS):
        summary[key] = plant.get(key)
    summary["figures_note"] = None
    if not plant and recorded:
        summary.update(recorded)
        summary["figures_note"] = (
            f"no plant report: {', '.join(recorded)} are from signals.csv's rows up to "
            f"{format_seconds(recorded_s or 0.0)} s; the energies, speed errors and current "
            "maxima need the plant's report")
    # Since regen-hil 0.1.0's recovered-energy fix: what the motor regenerated onto the bus (a
    # summary without this key counted the battery's and the bank's inputs, bank top-ups too).
    summary["energy_recovered_basis"] = RECOVERED_BASIS
    summary.update({
        "frames_sent": frames_sent,
        "frames_received": fw_got + plant_got,
        "frames_logged": (bus_frames or {}).get("logged"),
        "bus_log": (bus_frames or {}).get("log_file"),
        # Lock-step: the log's time origin (simulated time = timestamp - this); real time: none,
        # the log has the receive times.
        "bus_log_start_s": (bus_frames or {}).get("log_start_s"),
        "bus_log_dropped": log_dropped,
        "frames_lost": lost,
        "e2e_errors": e2e_errors,
        "link_problem": link_problem,
        "deadline_misses": plant.get("deadline_misses", 0) + firmware.get("deadline_misses", 0),
        "faults": firmware.get("fault_steps", 0),
        "shutdown_timeout_steps": firmware.get("shutdown_timeout_steps", 0),
        "queued_frame_steps": firmware.get("queued_frame_steps", 0),
        "command_timeout_steps": plant.get("command_timeout_steps", 0),
        "longest_command_gap_s": plant.get("longest_command_gap_s", 0.0),
        "command_timeout_s": scenario.tree.plant.inverter.command_timeout_s,
        "interlock_s": firmware.get("interlock_s", 0.0),
        "rearm_s": firmware.get("rearm_s", 0.0),
        "rearm_faults": fault_list(firmware.get("rearm_fault_bits", 0)),
        "first_rearm_fault_t_s": firmware.get("first_rearm_fault_t_s"),
        "safe_start_zero_s": scenario.tree.firmware.safe_start_zero_s,
        "fault_bits_seen": firmware.get("fault_bits_seen", 0),
        "faults_seen": fault_list(firmware.get("fault_bits_seen", 0)),
        "input_timeouts": firmware.get("input_timeouts", {}),
        "inputs_never_heard": firmware.get("inputs_never_heard", []),
        "wall_s": round(wall_s, 3),
        "realtime_factor": (round(duration_s / wall_s, 3)
                            if wall_s > 0 and duration_s is not None else None),
        "processes": processes,
    })
    if not plant or not firmware:  # no counts of a node that left no report, not 0
        summary.update({key: None for key in UNKNOWN_WITHOUT_A_REPORT})
        if not plant:
            summary.update({key: None for key in ("steps", "command_timeout_steps",
                                                  "longest_command_gap_s")})
        if not firmware:
            summary.update({key: None for key in ("faults", "shutdown_timeout_steps",
                                                  "queued_frame_steps", "interlock_s",
                                                  "rearm_s", "rearm_faults",
                                                  "fault_bits_seen", "faults_seen",
                                                  "input_timeouts", "inputs_never_heard")})
    for key in TIME_KEYS:  # sums of control periods: 7.3580000000000005 is 7.358
        if isinstance(summary.get(key), float):
            summary[key] = round(summary[key], TIME_DIGITS)
    summary["notes"] = summary_notes(summary)
    return summary


#: summary.json's times (s), rounded to ``TIME_DIGITS`` decimals (microseconds): sums of
#: control periods carry the float's last-digit noise.
TIME_KEYS = ("duration_s", "interlock_s", "rearm_s", "bms_discharge_open_s",
             "bms_first_open_t_s")
TIME_DIGITS = 6


def duration_note(duration_s: float, period_s: float, what: str = "ride") -> Optional[str]:
    """Say so where a ride's (``what``: or a replay's) length is no whole number of control
    periods: it rides the nearest (``nodes.ride_steps``)."""
    from .nodes import ride_steps

    steps = ride_steps(duration_s, period_s)
    ridden_s = round(steps * period_s, TIME_DIGITS)
    if abs(ridden_s - duration_s) <= 1e-9 * max(1.0, duration_s):
        return None
    return (f"duration {_plain(duration_s)} s is no whole number of control periods "
            f"({period_s:g} s): the {what} is {steps} period{'' if steps == 1 else 's'}, "
            f"{_plain(ridden_s)} s")


def interrupted_note(summary: dict[str, Any], asked: str = "ride") -> Optional[str]:
    """``interrupted at 13.78 s of the 60 s ride`` for a ride (a replay: ``asked`` "to
    replay") a signal stopped before its ``duration_requested_s`` (--duration, or the
    scenario's own length); None otherwise."""
    done, requested = summary.get("duration_s"), summary.get("duration_requested_s")
    if not str(summary.get("status", "")).startswith("interrupted") or done is None \
            or requested is None or done >= requested:
        return None
    return f"interrupted at {format_seconds(done)} s of the {_plain(requested)} s {asked}"


def summary_notes(summary: dict[str, Any]) -> list[str]:
    """Every note the printed summary shows, in its order (summary.json's ``notes``)."""
    return [note for note in (interrupted_note(summary), summary.get("profile_fit"),
                              summary.get("duration_note"), *(summary.get("mismatch_notes") or ()),
                              summary.get("link_problem"), summary.get("frame_rate_note"),
                              _interlock_note(summary), _realtime_note(summary),
                              command_timeout_note(summary), summary.get("figures_note"),
                              soc_note(summary), bms_note(summary), plot_note(summary)) if note]


def plot_note(summary: dict[str, Any]) -> Optional[str]:
    """``run.png not written: FILE: error`` where the ride's plot failed (``plot_after``)."""
    error = summary.get("plot_error")
    return f"run.png not written: {error}" if error else None


def plot_failure(exc: Exception) -> str:
    """Why a plot was not written: a file error's reason (``No space left on device``), else
    the exception's type and message (a bug's ``ValueError: ...``, not its message alone)."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return f"{type(exc).__name__}: {exc}"


def plot_after(summary: dict[str, Any], summary_json: Path, png: Path, draw: Callable[[], Any],
               notes: Callable[[dict[str, Any]], list[str]]) -> None:
    """Draw a ride's run.png (``draw()``) once its ``summary_json`` is written: the plot is
    drawn from the recordings, which are whole, so one that cannot be written (a full disk)
    costs neither them nor the summary, and the ride's status stands. Its error goes into the
    summary (``plot_error``, and ``notes(summary)`` as ``notes``), which is written again; where
    not even that fits, the one written before stays, and the printout still says it.

    A stop signal (Ctrl-C, SIGTERM, SIGHUP) while it is drawn ends the drawing, not the
    command's wrap-up: the plot is not written (``plot_error``: ``interrupted by SIGINT``),
    the summary is, and the command exits 128 + the signal (``interrupts.exit_status``)."""
    from .interrupts import no_interrupts, stop_raises, taken

    try:
        with stop_raises():
            draw()
    except (Exception, KeyboardInterrupt) as exc:  # a plot must never cost the recorded data
        why = (f"interrupted by {signal.Signals(taken[-1]).name if taken else 'SIGINT'}"
               if isinstance(exc, KeyboardInterrupt) else plot_failure(exc))
        with no_interrupts():
            summary["plot_error"] = f"{png}: {why}"
            summary["notes"] = notes(summary)
            try:
                write_json(summary_json, summary)
            except OSError:
                pass


def frame_rates(period_s: float) -> dict[str, Any]:
    """The control period, how often each frame went (ms) and, where the every-period frames
    left at another rate than the DBC's cycle time, a note saying so."""
    from . import schedule
    from .codec import Codec
    from .nodes import SEND_ORDER

    codec = Codec()
    return {"control_period_s": period_s,
            "frame_cycles_ms": {name: round(schedule.send_every(codec, name, period_s)
                                            * period_s * 1000.0, 6) for name in SEND_ORDER},
            "frame_rate_note": schedule.rate_note(codec, period_s) or None}


def lockstep_link_problem(mode: str, status: str, lost: int, e2e_errors: int,
                          log_dropped: Optional[int] = None,
                          log_file: str = "bus.log") -> Optional[str]:
    """Why a lock-step ride's link was broken, or None. In lock-step no frame is ever lost on a
    healthy bus, so lost frames or E2E errors (CRC failures, alive-counter jumps) mean frames
    that were not the peer's: another sender on the channel, or a failing bus. Frames lost
    alone count only in a ride that completed (one stopped or failed mid-period leaves some
    unanswered); real time misses frames by design (its deadline misses say so).

    ``log_dropped``, given where the nodes' links lost nothing: the frames the harness's own
    socket dropped. Where they account for every frame lost, the bus was whole and it is the
    log, ``log_file``, that is not: the machine was too busy for the recorder to keep up. The
    run fails all the same (its log is incomplete), saying that instead."""
    from .nodes import ANOTHER_SENDER

    if mode != "lockstep" or not (e2e_errors or (lost and status == "completed")):
        return None
    if not e2e_errors and log_dropped is not None and lost <= log_dropped:
        return (f"the harness's {log_file} missed {plural(lost, 'frame')} that its socket "
                f"dropped ({log_file} is incomplete; the nodes heard every frame): this machine "
                "was too busy for the recorder to keep up; fewer parallel jobs, or --interface "
                "virtual, avoid it")
    return (f"{plural(lost, 'frame')} lost and {plural(e2e_errors, 'E2E error')} in lock-step: "
            f"{ANOTHER_SENDER}")


#: The figures that need both node reports.
UNKNOWN_WITHOUT_A_REPORT = ("frames_sent", "frames_received", "frames_lost", "e2e_errors",
                            "deadline_misses")


def format_summary(summary: dict[str, Any], out_dir: Path) -> str:
    """The one-screen summary printed at the end of a run."""

    def num(key: str, fmt: str = ".2f") -> str:
        value = summary.get(key)
        return "-" if value is None else format(value, fmt)

    def seconds(key: str) -> str:
        return format_seconds(summary.get(key))

    def count(key: str, thing: str) -> str:  # "1 fault step", "2 fault steps", "- fault steps"
        value = summary.get(key)
        return plural(value, thing) if isinstance(value, int) else f"- {plural(2, thing)[2:]}"

    fault_steps = (count("faults", "fault step")
                   + fault_names(summary.get("fault_bits_seen"), " ({})"))
    in_process = summary["mode"] == "sil"
    how = ("sil (one process, no bus)" if in_process else
           f"{summary['mode']} over {summary['interface']} ({summary['channel']})")
    if in_process:
        frames = (f"  frames    {num('frames_sent', 'd')} encoded and decoded in process, "
                  f"{num('e2e_errors', 'd')} E2E errors, {fault_steps}")
    else:
        frames = (f"  bus       {num('frames_sent', 'd')} frames sent, {num('frames_lost', 'd')} lost, "
                  f"{num('e2e_errors', 'd')} E2E errors, {count('deadline_misses', 'deadline miss')}, "
                  f"{fault_steps}")
    lines = [
        f"{summary['scenario']} on {summary['vehicle']}: {summary['status']}, {how}",
        *(f"  note      {note}" for note in summary_notes(summary)),
        f"  ride      {seconds('duration_s')} s, {num('distance_m', '.0f')} m, "
        + (f"speed error mean {num('speed_mean_abs_err_mps', '.3f')} m/s, "
           f"rms {num('speed_rmse_mps', '.3f')} m/s"
           if summary.get("speed_mean_abs_err_mps") is not None else  # [[phase]]: no target
           f"top speed {num('max_speed_mps', '.3f')} m/s")
        + f", at the end {num('final_speed_mps', '.3f')} m/s",
        f"  battery   out {num('energy_battery_out_wh', '.3f')} Wh, in {num('energy_battery_in_wh', '.3f')} Wh, "
        f"max {num('max_battery_voltage_v')} V, max charge {num('max_battery_charge_current_a')} A, "
        f"SOC at end {num('final_soc_pct', '.2f')} %",
        *([f"  ionistor  in {num('energy_supercap_in_wh', '.3f')} Wh, "
           f"out {num('energy_supercap_out_wh', '.3f')} Wh, max {num('max_supercap_voltage_v')} V"]
          if summary.get("bank_enabled", True) else []),  # (a vehicle without a bank: none)
        f"  recovered {num('energy_recovered_wh', '.3f')} Wh; energy balance error "
        f"{num('energy_balance_error_pct', '.4f')} %",
        *flows_lines(summary),
        frames,
        *timeout_lines(summary.get("input_timeouts")),
        *never_heard_lines(summary.get("inputs_never_heard")),
        f"  wall      {summary['wall_s']} s for {seconds('duration_s')} s simulated"
        + (f" ({summary['realtime_factor']} x real time)"
           if summary.get("realtime_factor") is not None else ""),
        f"  wrote     {out_dir}/ ({', '.join(written(summary, Path(out_dir))) or 'nothing'})",
    ]
    return "\n".join(lines)


def timeout_lines(timeouts: Optional[dict[str, Any]]) -> list[str]:
    """The summary's line per input message that timed out (``input_timeouts``), e.g.
    ``timeout   WHEEL_SPEED timed out 2 times, first at 7.02 s, longest gap 40 ms``."""
    return [f"  timeout   {name} timed out {plural(t['count'], 'time')}, first at "
            f"{format_seconds(t['first_t_s'])} s, longest gap "
            f"{_plain(t['longest_gap_s'] * 1000.0)} ms"
            for name, t in (timeouts or {}).items()]


def never_heard_lines(names: Optional[list[str]]) -> list[str]:
    """The summary's line saying which input messages the firmware never heard
    (``inputs_never_heard``), e.g. ``inputs    RIDER_INPUT never heard: the firmware never
    armed (it arms once every input has arrived)``; a CAN target's SPEED_TARGET a line of its
    own (the firmware arms without it)."""
    names = names or []
    arming = [name for name in names if name != "SPEED_TARGET"]
    lines = []
    if arming:
        lines.append(f"  inputs    {_and(arming)} never heard: the firmware never armed (it arms "
                     "once every input has arrived)")
    if "SPEED_TARGET" in names:
        lines.append("  inputs    SPEED_TARGET never heard: the firmware's speed loop had no "
                     "target to track (this scenario rides on a CAN target)")
    return lines


def _and(names: list[str]) -> str:
    """``A``, ``A and B``, ``A, B and C``."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def written(summary: dict[str, Any], out_dir: Path) -> list[str]:
    """The files of a run folder that are there, in the order a run writes them."""
    names = ("summary.json", "signals.csv", summary.get("bus_log") or "", "run.png",
             "plant.json", "firmware.json")
    return [name for name in names if name and (out_dir / name).is_file()]


def format_seconds(value: Optional[float]) -> str:
    """A time as the summary shows it: to a tenth of a second, or with the digits that a
    shorter or finer one needs (0.004, 7.358); "-" for None."""
    if value is None:
        return "-"
    if abs(value - round(value, 1)) < 1e-9:
        return f"{value:.1f}"
    return _plain(value)


def _plain(seconds: float) -> str:
    """To the microsecond, with no trailing zeros (0.0031, 1234.5671)."""
    return f"{seconds:.{TIME_DIGITS}f}".rstrip("0").rstrip(".")


def fault_list(bits: Optional[int]) -> Optional[list[str]]:
    """The firmware's names of the fault bits set in ``bits``, lowest bit first (summary.json's
    ``faults_seen``); None where ``bits`` is None (no firmware report)."""
    if bits is None:
        return None
    return [name for i, name in enumerate(faults.NAMES) if bits >> i & 1]


def fault_names(bits: Optional[int], form: str = "{}") -> str:
    """The firmware's names of the fault bits set in ``bits`` (``BATTERY_UNDERVOLTAGE|...``),
    put in ``form``; "" for none."""
    names = fault_list(bits or 0)
    return form.format("|".join(names)) if names else ""


def _realtime_note(summary: dict[str, Any]) -> str:
    """Say so when a real-time run missed deadlines: its figures then depend on the load."""
    misses = summary.get("deadline_misses") or 0
    if summary.get("mode") != "realtime" or misses == 0:
        return ""
    note = (f"{plural(misses, 'deadline miss')}: this machine did not keep real time throughout "
            "(other load?), so this ride's figures depend on it; --mode lockstep does not")
    queued = summary.get("queued_frame_steps") or 0
    if queued:
        note += (f". {plural(queued, 'firmware step')} found two or more frames of one "
                 "message queued (a burst from the plant or a late firmware step; each had "
                 "its E2E check, the newest good one was used)")
    if summary.get("faults"):
        note += (f". Its {plural(summary['faults'], 'fault step')} may be the firmware's input "
                 "timeouts (a few periods) tripping on those stalls: README \"Bus options\" "
                 "says how to widen them for such a machine")
    return note


def command_timeout_note(summary: dict[str, Any]) -> str:
    """Say so when the plant's inverter timed out on ESC_CMD (real time): it applied zero
    current meanwhile, as an inverter does, so the ride coasted there."""
    steps = summary.get("command_timeout_steps") or 0
    if not steps:
        return ""
    return (f"{plural(steps, 'command timeout step')}: the plant went up to "
            f"{format_seconds(summary.get('longest_command_gap_s'))} s without an ESC_CMD and, "
            f"once one was {summary.get('command_timeout_s'):g} s old "
            "(plant.inverter.command_timeout_s), applied zero current (motor and bank) until "
            "the next")


def plural(n: int, thing: str) -> str:
    """``1 deadline miss``, ``2 deadline misses``: ``n`` and ``thing``, plural where n != 1."""
    if n == 1:
        return f"{n} {thing}"
    return f"{n} {thing}es" if thing.endswith(("s", "sh", "ch", "x")) else f"{n} {thing}s"


def _pct_past(value: float, bound: float) -> str:
    """``value`` (%) to two decimals, or as many more as show it past ``bound``: 100.00048 %
    is ``100.0005``, not a ``100.00`` that reads as full."""
    digits = 2
    while digits < 12 and round(value, digits) == bound:
        digits += 1
    return f"{value:.{digits}f}"


def soc_note(summary: dict[str, Any], study: bool = False) -> str:
    """Say so when the pack went past full, the one way a SOC can still leave 0..100 %: the
    scooter layout's packs (ecm and constant-voltage) have a BMS (``plant.bms``) that keeps
    them from going below empty but never blocks regeneration (the stock BMS opens only the
    charger path), so past full is the firmware's regen fold-back's to prevent; the study cars
    keep their battery within 0..100 % themselves (``plant.single_wheel``, ``plant.two_axle``).
    A SOC outside it anywhere else is the plant's fault, and noted as such. A ride beyond
    them reads a pack that is not a real one. ``study``: a study ride (no scooter firmware)."""
    low, high = summary.get("min_soc_pct"), summary.get("max_soc_pct")
    if low is None or high is None or (low >= 0.0 and high <= 100.0):
        return ""
    if low < 0.0:
        where = f"below empty (min {_pct_past(low, 0.0)} %)"
        why = ("the plant's empty cut-off (a study car's own, the scooter layout's BMS) did "
               "not hold")
    elif study:
        where = f"past full (max {_pct_past(high, 100.0)} %)"
        why = "the study car's full-battery guard did not hold"
    else:
        where = f"past full (max {_pct_past(high, 100.0)} %)"
        why = ("this pack's BMS never blocks regeneration (it opens only the charger path) "
               "and the firmware's limit (firmware.battery_regen_cut_start_v/end_v) did not "
               "stop it")
    return (f"the battery's SOC went {where}: {why}, so the pack's figures past that point are "
            "extrapolated, not a real pack's")


#: The BMS figures of a ride on the scooter layout (either pack) (``plant.bms.Bms.report``).
BMS_KEYS = ("bms_discharge_open_s", "bms_first_open_t_s", "bms_openings")


def bms_note(summary: dict[str, Any]) -> str:
    """Say when and for how long the pack's BMS cut it off empty: the firmware's undervoltage
    cut-off should have kept it from having to."""
    if not summary.get("bms_openings"):
        return ""
    n = summary["bms_openings"]
    if summary.get("bms_first_open_t_s") == 0.0:  # open from the first step: nothing to blame
        return (f"the pack started empty: its BMS cut it off {n} time{'' if n == 1 else 's'}, "
                f"from the start, for {summary.get('bms_discharge_open_s') or 0.0:.2f} s in all "
                "(plant.battery.initial_soc_pct 0)")
    return (f"the pack's BMS cut it off empty {n} time{'' if n == 1 else 's'}, first at "
            f"{summary.get('bms_first_open_t_s') or 0.0:.2f} s, for "
            f"{summary.get('bms_discharge_open_s') or 0.0:.2f} s in all; the firmware's limit "
            "(firmware.battery_undervoltage_v) did not keep the pack from it")


def _interlock_note(summary: dict[str, Any]) -> str:
    """Say so when the firmware sat in INIT well past power-up: a scenario that opens the
    throttle at once never clears the safe-start interlock, and the ride goes nowhere; or, once
    armed, a fault (a stall, a throttle fault, a long outage) asked for a re-arm that a throttle
    held open never gave."""
    needed = summary.get("safe_start_zero_s") or 0.0
    if summary.get("link_problem"):  # (a broken link explains it)
        return ""
    return "; ".join(note for note in (_power_up_note(summary, needed),
                                       _rearm_note(summary, needed)) if note)


def _power_up_note(summary: dict[str, Any], needed: float) -> str:
    waited = summary.get("interlock_s") or 0.0
    if waited <= needed + 1.0:
        return ""
    # The counts say whether inputs timed out (the fault steps' CAN_TIMEOUT/E2E_ERROR), not
    # which input: no input is named. Without such a fault the throttle was read, and open.
    faults_seen = summary.get("faults_seen") or []
    link = [name for name in faults_seen if name in ("CAN_TIMEOUT", "E2E_ERROR")]
    if summary.get("faults") and link:
        misses = summary.get("deadline_misses") if summary.get("mode") == "realtime" else 0
        why = (f"its inputs timed out: {summary['faults']} fault steps "
               f"({'|'.join(faults_seen)}){f' with {misses} deadline misses' if misses else ''}"
               ", and an outage past comm_fault_resume_s starts that count over")
    else:
        why = "start the profile or the phases with a standstill"
    return (f"the firmware waited {waited:.1f} s in INIT: its throttle interlock needs the "
            f"throttle read at zero for {needed:g} s after power-up ({why})")


def _rearm_note(summary: dict[str, Any], needed: float) -> str:
    waited = summary.get("rearm_s") or 0.0
    if waited <= needed + 1.0:
        return ""
    names = summary.get("rearm_faults") or []
    cause = "|".join(names) if names else "a fault"
    at = summary.get("first_rearm_fault_t_s")
    when = "" if at is None else f" at {at:.2f} s"
    return (f"the firmware waited {waited:.1f} s in INIT after {cause}{when}: once it clears, "
            f"the firmware drives again only after the throttle is released to zero for "
            f"{needed:g} s (re-arm)")


RECOVERED_BASIS = "motor regeneration onto the DC bus"
FLOW_SHOWN_WH = 5e-4  # flows below this print as 0.000 Wh: left out


def flows_lines(summary: dict[str, Any]) -> list[str]:
    """A printed summary's ``flows`` line, none where no flow is large enough to show (a ride
    where nothing moved)."""
    flows = summary.get("energy_flows_wh") or {}
    if not any(abs(v) >= FLOW_SHOWN_WH for v in flows.values()):
        return []
    return [f"  flows     {format_flows(flows)}"]


def format_flows(flows_wh: dict[str, float]) -> str:
    """The non-zero energy flows, largest first, in Wh."""
    items = sorted(((k, v) for k, v in flows_wh.items() if abs(v) >= FLOW_SHOWN_WH),
                   key=lambda kv: -abs(kv[1]))
    parts = [f"{k.replace('_', ' ')} {v:.3f}" for k, v in items]
    lines, line = [], ""
    for part in parts:  # wrapped under the summary's value column, about 96 wide
        if line and len(line) + len(part) > 82:
            lines.append(line + ",")
            line = ""
        line = f"{line}, {part}" if line else part
    return "\n            ".join(lines + [line + " Wh"])


def read_columns(signals_csv: Path) -> Optional[Callable[[str], list[float]]]:
    """A column getter for a signals.csv (blank cells are NaN), or None when it has no whole
    rows (``read_table``)."""
    return read_table(signals_csv)[1]


Columns = Callable[[str], list[float]]


def read_table(signals_csv: Path, cut: Optional[list[str]] = None
               ) -> tuple[tuple[str, ...], Optional[Columns]]:
    """A run's CSV (signals.csv, replay.csv): its header and a column getter (blank cells are
    NaN; None when it has no whole rows). A last row cut short (a run killed mid-write) is left
    out; with ``cut`` (a list), the one line that says so is appended to it (a last line with
    every field but no end of line, its last cell maybe cut, is kept and said too).
    ``UserError`` naming the file, line and column for text that is not UTF-8 (a UTF-8
    byte-order mark is dropped), a row of the wrong length before the last, a column named
    twice or a cell that is not a number (raised when that column is asked for).

    The cells are parsed in one pass into a packed array of doubles per column, 8 bytes a
    value: rows of cell strings held the whole file as some 60 Python objects a row (a 600 s
    ride's plot took 200 MB; ``tests/benchmarks/bench_memory.py``)."""
    data = signals_csv.read_bytes()
    text = utf8_text(data, signals_csv)
    del data
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = tuple(h.strip() for h in next(reader, []))
    except csv.Error as exc:
        raise UserError(f"cannot read: {exc}", f"{signals_csv}:{reader.line_num}") from None
    width = len(header)
    columns = [array("d") for _ in header]
    bad: dict[int, tuple[int, str]] = {}  # column -> its first cell that is no number
    short: Optional[tuple[int, int]] = None  # a row of the wrong length: (line, fields)
    rows = 0
    chunk: list[list[str]] = []
    lines: list[int] = []
    lines_read = [0]  # the line of the last whole row

    def parse() -> None:  # a few thousand rows at a time, column by column (C speed)
        for j, cells in enumerate(zip(*chunk)):
            try:
                columns[j].extend(array("d", map(float, cells)))
            except ValueError:  # a blank cell (NaN) or one that is no number
                for number, cell in zip(lines, cells):
                    cell = cell.strip()
                    try:
                        columns[j].append(float(cell) if cell else math.nan)
                    except ValueError:
                        columns[j].append(math.nan)
                        bad.setdefault(j, (number, cell))
        chunk.clear()
        lines.clear()

    try:
        for cells in reader:
            if not cells:
                continue
            if short is not None:  # it was not the last row
                raise UserError(f"{short[1]} fields, the header has {width}",
                                f"{signals_csv}:{short[0]}")
            if len(cells) != width:
                short = (reader.line_num, len(cells))
                continue
            rows += 1
            chunk.append(cells)
            lines.append(reader.line_num)
            lines_read[0] = reader.line_num
            if len(chunk) == 4096:
                parse()
    except csv.Error as exc:
        raise UserError(f"cannot read: {exc}", f"{signals_csv}:{reader.line_num}") from None
    parse()
    ended = text.endswith(("\n", "\r"))
    del text, reader
    if cut is not None and short is not None:
        cut.append(f"{signals_csv} is cut short: its last line, {short[0]}, has {short[1]} of "
                   f"{width} fields (left out); read up to line {short[0] - 1}")
    elif cut is not None and rows and not ended:
        cut.append(f"{signals_csv} is cut short: its last line, {lines_read[0]}, has no end of "
                   "line (its last cell may be cut)")
    if not header or not rows:
        return header, None

    def col(name: str) -> list[float]:
        if header.count(name) > 1:
            raise UserError(f"field {name}: the header names it twice", f"{signals_csv}:1")
        if name not in header:
            raise KeyError(name)
        j = header.index(name)
        if j in bad:
            number, cell = bad[j]
            raise UserError(f"field {name}: {cell!r} is not a number", f"{signals_csv}:{number}")
        return columns[j].tolist()

    return header, col


def steady_tracking_errors(target_mps: list[float], speed_mps: list[float], settle_samples: int,
                           moving_above_mps: float = 1.0) -> list[float]:
    """|speed - target| at the samples where the target has held for ``settle_samples`` samples
    and is above ``moving_above_mps`` (a stop is not a speed to track)."""
    n = settle_samples
    return [abs(speed_mps[i] - target_mps[i]) for i in range(n, len(target_mps))
            if target_mps[i] > moving_above_mps
            and max(target_mps[i - n:i + 1]) == min(target_mps[i - n:i + 1])]


#: A time plot's width and where its panels end (a fraction of it): the margin beyond holds
#: each panel's legend (``legend_beside``) and a twin axis's labels.
FIG_WIDTH_IN = 12.5
PANEL_RIGHT = 0.825


def legend_beside(ax: Any, **kwargs: Any) -> None:
    """``ax``'s legend outside it, right of its top corner, so that it hides no trace: inside
    the panel's upper right it covered a ride's last stop."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)


class TimePlot:
    """Panels against time from one CSV of a run folder (``run.png``, ``replay.png``): the
    figure, its axes and a column getter; ``save`` writes the PNG and frees the figure. ``None``
    from ``open`` when the CSV has no rows (a run stopped before its first sample)."""

    def __init__(self, fig: Any, axes: Any, col: Callable[[str], list[float]]) -> None:
        self.fig, self.axes, self.col = fig, axes, col
        self.t = col("t_s")

    @classmethod
    def open(cls, csv_path: Path, panels: int, height_in: float,
             extra: Optional[Callable[[Callable[[str], list[float]]], bool]] = None
             ) -> Optional["TimePlot"]:
        """``extra(col)`` True: one more panel below the ``panels`` (``height_in`` grows by
        a quarter), as the road's grade where a ride has one (``has_grade``)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        col = read_columns(csv_path)
        if col is None:
            return None
        if extra is not None and extra(col):
            panels, height_in = panels + 1, height_in * (panels + 1) / panels
        # Fixed margins, not constrained_layout: the panels are alike, and the layout solver
        # took a third to a half of the drawing time (a 30 s ride's run.png: 1.14 s -> 0.69 s).
        fig, axes = plt.subplots(panels, 1, sharex=True, figsize=(FIG_WIDTH_IN, height_in))
        fig.subplots_adjust(left=0.08, right=PANEL_RIGHT, bottom=0.055, top=0.95, hspace=0.1)
        return cls(fig, axes, col)

    def save(self, png: Path, title: str = "") -> None:
        self.axes[-1].set_xlabel("time (s)")
        if title:
            self.fig.suptitle(title)
        write_png(self.fig, png, dpi=90)


def write_plot(signals_csv: Path, png: Path, title: str = "", *, bank: bool = True,
               overvoltage_v: Optional[float] = None,
               undervoltage_v: Optional[tuple[float, float]] = None) -> None:
    """Speed (and the profile's target, where it has one), currents, voltages and SOC against
    time, one panel each; the ionistor's traces only with ``bank``, and the firmware's
    battery over-voltage threshold ``overvoltage_v`` as a line, and its under-voltage cut-off
    (``undervoltage_v``: trip and recovery voltage) where the battery came below recovery."""
    plot = TimePlot.open(signals_csv, 4, 10, has_grade)
    if plot is None:
        return
    t, col, axes = plot.t, plot.col, plot.axes
    ax = axes[0]
    target = col("target_speed_mps")
    if any(v == v for v in target):  # a [[phase]] ride has no target: all blank (NaN)
        ax.plot(t, [v * 3.6 for v in target], "--", color="grey", lw=1, label="target")
    ax.plot(t, [v * 3.6 for v in col("speed_mps")], lw=1.3, label="speed")
    ax.set_ylabel("speed (km/h)")
    legend_beside(ax)
    ax = axes[1]
    ax.plot(t, col("motor_current_a"), lw=1, label="motor")
    ax.plot(t, col("battery_current_a"), lw=1, label="battery")
    if bank:
        ax.plot(t, col("supercap_current_a"), lw=1, label="ionistor")
    ax.axhline(0, color="black", lw=0.5)
    ax.set_ylabel("current (A)\n+ = discharging")
    legend_beside(ax)
    ax = axes[2]
    ax.plot(t, col("battery_voltage_v"), lw=1, label="battery")
    if bank:
        ax.plot(t, col("supercap_voltage_v"), lw=1, label="ionistor")
    if overvoltage_v is not None:
        ax.axhline(overvoltage_v, color="red", lw=0.6, ls=":",
                   label=f"{overvoltage_v:g} V over-voltage\n(firmware)")
    battery_v = [v for v in col("battery_voltage_v") if v == v]
    if undervoltage_v is not None and battery_v and min(battery_v) < undervoltage_v[1]:
        ax.axhline(undervoltage_v[0], color="purple", lw=0.6, ls=":",
                   label=f"{undervoltage_v[0]:g} V under-voltage\ncut-off (firmware)")
    ax.set_ylabel("voltage (V)")
    legend_beside(ax)
    ax = axes[3]
    soc = col("soc_pct")
    ax.plot(t, soc, lw=1.2)
    ax.set_ylabel("battery SOC (%)")
    _at_least(ax, [v for v in soc if v == v], SOC_MIN_SPAN_PCT)
    if len(axes) > 4:
        plot_grade(axes[4], t, col)
    plot.save(png, title)


def has_grade(col: Callable[[str], list[float]]) -> bool:
    """True where a ride's ``grade_pct`` column is not flat ground throughout (a profile's
    grade_pct or altitude_m column, a [[phase]]'s grade_pct): run.png draws it."""
    try:
        return any(g == g and g != 0.0 for g in col("grade_pct"))
    except KeyError:  # a ride from before the column
        return False


def plot_grade(ax: Any, t: list[float], col: Callable[[str], list[float]]) -> None:
    """The road's grade under the rider, and how high the ride has climbed on it (the grade's
    rise over each sample's distance ridden, sin(atan(grade)) dx: altitude relative to the
    start)."""
    import math

    grade, x = col("grade_pct"), col("distance_m")
    ax.plot(t, grade, lw=1, color="tab:brown")
    ax.axhline(0, color="black", lw=0.5)
    ax.set_ylabel("road grade (%)\n+ = uphill", color="tab:brown")
    climbed, z = [], 0.0
    for i, g in enumerate(grade):
        if i and g == g and x[i] == x[i] and x[i - 1] == x[i - 1]:
            z += math.sin(math.atan(g / 100.0)) * (x[i] - x[i - 1])
        climbed.append(z)
    twin = ax.twinx()
    twin.plot(t, climbed, lw=1, ls="--", color="tab:green")
    twin.set_ylabel("climbed (m)", color="tab:green")
    twin.ticklabel_format(axis="y", useOffset=False)


#: The least SOC range run.png's SOC panel spans: autoscaled, a ride that moved the SOC by
#: 1e-5 % filled the panel's height as a steep fall, under an axis offset ("1e-5+2.9999").
SOC_MIN_SPAN_PCT = 1.0


def _at_least(ax: Any, values: list[float], span: float) -> None:
    """Widen the y axis to ``span`` around ``values`` where they cover less, in plain numbers."""
    ax.ticklabel_format(axis="y", useOffset=False)
    if values and max(values) - min(values) < span:
        middle = 0.5 * (max(values) + min(values))
        ax.set_ylim(middle - 0.5 * span, middle + 0.5 * span)
