"""The harness: start the nodes, record the bus, stop them, summarise.

``run_hil`` starts the plant and the firmware as two OS processes (``regen-hil node ...``) that
exchange only CAN frames; with the ``virtual`` interface they are two threads of this process.
``run_sil`` is the same loop with no bus. Both write the same output folder.

Ctrl-C, SIGTERM or SIGHUP: node processes are asked to stop and write their reports
(``node_procs``); nodes in this process (SIL, ``virtual``) take it as a stop request, as a
node process does (``interrupts.StopRequest``): their loops end between two steps, never
inside one, and the harness writes their reports and the summary of the part ridden. No
second signal cuts a wrap-up short.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional

import can

from firmware import e2e

from . import codec as C
from . import loops
from .bus import RECORDER_RECEIVE_BUFFER_BYTES, open_bus, socket_drops
from .errors import UserError
from .interrupts import StopRequest, no_interrupts, signals_request_stop
from .node_procs import NodeInterrupted, NodeProcesses, NodesNotStarted
from .outdir import clear
from .nodes import COLUMNS, SEND_ORDER, FirmwareNode, PlantNode, send_schedule
from .recorder import LOG_FILES, BusLog, SignalRecorder, record_rate_hz, write_json
from .scenario import Scenario

def make_nodes(scenario: Scenario, codec: C.Codec, out_dir: Optional[Path],
               record_hz: float) -> tuple[PlantNode, FirmwareNode, Optional[SignalRecorder]]:
    recorder = SignalRecorder(out_dir / "signals.csv", COLUMNS) if out_dir is not None else None
    plant = PlantNode(scenario, codec, recorder, record_hz)
    firmware = FirmwareNode(scenario, codec)
    return plant, firmware, recorder


def run_sil(scenario: Scenario, out_dir: Path, record_hz: float = 100.0,
            progress: Optional[loops.ProgressFn] = None,
            bus_log: Optional[str] = None, plot: bool = True) -> dict[str, Any]:
    """Closed loop in one process, no bus; returns the summary (also written to out_dir).
    ``bus_log`` (candump, asc or blf) also logs every frame, stamped as a lock-step run's
    bus.log is (the same frames and times, but the harness's HIL_CTRL START and STOP);
    ``plot`` False draws no run.png."""
    codec = C.Codec()
    stop = StopRequest()
    with signals_request_stop(stop):  # a signal ends the ride between two steps
        plant, firmware, recorder = make_nodes(scenario, codec, out_dir, record_hz)
        stop.tell(plant)
        log: Optional[BusLog] = None
        on_frame: Optional[Callable[[int, bytes], None]] = None
        log_start_s = None
        if bus_log is not None:
            log_start_s = float(int(time.time()))
            period_s = scenario.tree.firmware.control_period_s
            log = BusLog(out_dir / LOG_FILES[bus_log], period_s, True,
                         send_schedule(codec, period_s), [codec.ids[n] for n in SEND_ORDER],
                         start_s=log_start_s)
            on_frame = _log_frames_to(log)
        wall = time.perf_counter()
        try:
            loops.run_sil(plant, firmware, progress, on_frame=on_frame)
        finally:  # both, whatever raised
            problem = shut_down(plant.close_recording,
                                 *(f.close for f in (log,) if f is not None))
        if problem is not None:
            raise problem
        wall = time.perf_counter() - wall
        status = "interrupted" if stop and not plant.done else "completed"
        frames = None if log is None else {"logged": log.frames, "log_file": log.path.name,
                                           "log_start_s": log_start_s}
        return finish(scenario, out_dir, mode="sil", interface="none", channel="none",
                      plant_report=plant.report(), firmware_report=firmware.report(),
                      bus_frames=frames, wall_s=wall, processes={"plant": os.getpid(),
                                                                 "firmware": os.getpid()},
                      status=status, plot=plot)


def _log_frames_to(log: BusLog) -> Callable[[int, bytes], None]:
    def add(frame_id: int, data: bytes) -> None:
        log.add(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
    return add


class SilPlan(NamedTuple):
    """How ``sil`` rides a scenario: on its study plant (an open-loop ``[[phase]]`` ride, or a
    profile followed by the study's closed loop) or on the scooter's CAN path, the checked
    signals.csv rate, the bus log's format (None: no bus log; the CAN path only) and whether
    run.png is drawn."""

    study: bool
    record_hz: float
    bus_log: Optional[str] = None
    plot: bool = True


def plan_sil(scenario: Scenario, record_hz: Optional[float],
             option: str = "--record-hz ", bus_log: Optional[str] = None,
             plot: bool = True) -> SilPlan:
    """Check, before anything is written, that ``sil`` can ride ``scenario`` at ``record_hz``
    (None: the default rate) and, with ``bus_log``, log its frames; ``option`` names the rate
    in an error."""
    from .scenario import require_can_path
    from .studies.phase_ride import LAYOUTS
    from .studies.profile_ride import require_profile_ride

    tree = scenario.tree
    if tree.plant.layout in LAYOUTS:
        if scenario.profile is not None:
            require_profile_ride(scenario)
        if bus_log is not None:
            raise UserError(f"--bus-log: vehicle {scenario.vehicle!r} rides its study plant, "
                            "which exchanges no CAN frames")
        return SilPlan(True, record_rate_hz(record_hz, tree.plant.step_s, option), plot=plot)
    require_can_path(scenario)
    return SilPlan(False, record_rate_hz(record_hz, tree.firmware.control_period_s, option),
                   bus_log, plot)


def ride_sil(scenario: Scenario, plan: SilPlan, out_dir: Path,
             progress: Optional[loops.ProgressFn] = None) -> dict[str, Any]:
    """The ``sil`` ride ``plan`` chose; returns the summary (also written to out_dir)."""
    if plan.study:
        return ride_study(scenario, out_dir, plan.record_hz, progress, plan.plot)
    return run_sil(scenario, out_dir, plan.record_hz, progress, plan.bus_log, plan.plot)


def ride_study(scenario: Scenario, out_dir: Optional[Path], record_hz: float,
               progress: Optional[loops.ProgressFn] = None, plot: bool = True
               ) -> dict[str, Any]:
    """A study-plant ride (``plan_sil`` chose it): the profile ride for a scenario with a
    profile, else the ``[[phase]]`` ride; its summary, its run folder in ``out_dir`` (None:
    no file, as a sweep's case)."""
    if scenario.profile is not None:
        from .studies.profile_ride import ride
    else:
        from .studies.phase_ride import ride

    return ride(scenario, out_dir, record_hz, progress, plot)


def scenario_args(scenario: Scenario, ref: str) -> list[str]:
    args = ["--scenario", ref, "--vehicle", scenario.vehicle_ref,
            "--duration", repr(scenario.duration_s), "--seed", str(scenario.seed)]
    for item in scenario.overrides:
        args += ["--set", item]
    return args


class _Recorder(threading.Thread):
    """Reads the harness's own bus connection into bus.log until told to stop. A write that
    fails (a full disk) or a bus that cannot be read ends the ride at once, as a signal would,
    rather than let it go on unrecorded; ``drain_and_stop`` then raises it (an OSError naming
    the log, or python-can's CanError). ``dropped``, once stopped: the frames its socket
    dropped, its receive buffer full (``bus.socket_drops``; None: unknown)."""

    def __init__(self, bus: can.BusABC, log: BusLog, batch_s: float = 0.0) -> None:
        super().__init__(daemon=True, name="bus-recorder")
        self.bus = bus
        self.log = log
        self.batch_s = batch_s
        self.stop_event = threading.Event()
        self.last_frame = time.monotonic()
        self.error: Optional[Exception] = None
        self.dropped: Optional[int] = None

    def run(self) -> None:
        try:
            if self.batch_s > 0:  # what came meanwhile every batch_s, and once more at the end
                while not self.stop_event.wait(self.batch_s):
                    self._drain()
                self._drain()
            while not self.stop_event.is_set():  # each frame as it comes
                msg = self.bus.recv(timeout=0.05)
                if msg is not None:
                    self.log.add(msg)
                    self.last_frame = time.monotonic()
        except (OSError, can.CanError) as exc:  # (the thread died alone on a CanError)
            self.error = exc
            _stop_the_ride()

    def _drain(self) -> None:
        """Every frame the socket holds, without waiting for more."""
        recv, add = self.bus.recv, self.log.add
        while (msg := recv(timeout=0.0)) is not None:
            add(msg)
            self.last_frame = time.monotonic()

    def drain_and_stop(self, quiet_s: float = 0.3, limit_s: float = 5.0) -> None:
        start = time.monotonic()
        while time.monotonic() - self.last_frame < quiet_s and time.monotonic() - start < limit_s:
            time.sleep(0.05)
        self.stop_event.set()
        self.join(timeout=2.0)
        self.dropped = socket_drops(self.bus)
        if self.error is not None:
            raise self.error


#: How often the recorder takes the frames its socket holds, where it may wait (a frame's time
#: is its arrival's, the kernel's on Linux, or simulated time in lock-step; elsewhere python-
#: can stamps a udp_multicast frame as it reads it, and a real-time log reads each as it
#: comes). Waking once a batch, not once a frame (some 1650 a second in lock-step), costs the
#: recorder a third of the CPU time (tests/benchmarks/bench_recorder.py), and the socket's
#: receive buffer holds seconds of frames.
RECORDER_BATCH_S = 0.02


def _stop_the_ride() -> None:
    """From another thread: stop the main thread's ride as SIGTERM does (as Ctrl-C where
    nothing handles SIGTERM: a caller that is not the CLI)."""
    import _thread
    import signal

    handled = callable(signal.getsignal(signal.SIGTERM))
    _thread.interrupt_main(signal.SIGTERM if handled else signal.SIGINT)


def shut_down(*steps: Callable[[], Any]) -> Optional[Exception]:
    """Run every step whatever an earlier one raised (a log that cannot be closed must not
    leave the buses open); the first OSError (a file that could not be written) or CanError (a
    bus that could not be read) is returned, anything else raised once all have run."""
    problem: Optional[Exception] = None
    other: Optional[BaseException] = None
    for step in steps:
        try:
            step()
        except (OSError, can.CanError) as exc:
            problem = problem or exc
        except BaseException as exc:
            other = other or exc
    if other is not None:
        raise other
    return problem


def failure_status(exc: Exception) -> str:
    """A write error as a status names the file: ``failed: FILE: No space left on device``; a
    bus error says it is one: ``failed: the bus: ...``."""
    if not isinstance(exc, OSError):
        return f"failed: the bus: {exc}"
    where = f"{exc.filename}: " if exc.filename else ""
    return f"failed: {where}{exc.strerror or exc}"


def run_hil(scenario: Scenario, scenario_ref: str, interface: str, channel: str, mode: str,
            out_dir: Path, record_hz: float = 100.0,
            progress: Optional[loops.ProgressFn] = None,
            log_format: str = "candump", plot: bool = True) -> dict[str, Any]:
    """Plant and firmware as two processes (two threads for ``virtual``) over a real bus;
    ``plot`` False draws no run.png."""
    stop = StopRequest()
    # Nodes in this process take a signal as a stop request (their loops check it); node
    # processes are stopped from the KeyboardInterrupt it raises here.
    with (signals_request_stop(stop) if interface == "virtual" else contextlib.nullcontext()):
        return _run_hil(scenario, scenario_ref, interface, channel, mode, out_dir, record_hz,
                        progress, log_format, stop, plot)


def log_channel(interface: str, channel: str) -> str:
    """The interface name a candump log gives its frames: the SocketCAN device itself (can1,
    vcan0), else can0 (a multicast group or virtual bus name is no interface name)."""
    return channel if interface == "socketcan" else "can0"


def _run_hil(scenario: Scenario, scenario_ref: str, interface: str, channel: str, mode: str,
             out_dir: Path, record_hz: float, progress: Optional[loops.ProgressFn],
             log_format: str, stop: StopRequest, plot: bool) -> dict[str, Any]:
    codec = C.Codec()
    period_s = scenario.tree.firmware.control_period_s
    bus = open_bus(interface, channel,  # the recorder's connection
                   receive_buffer_bytes=RECORDER_RECEIVE_BUFFER_BYTES)
    ctrl_bus = open_bus(interface, channel)  # the harness's own sender: the recorder hears it
    # Lock-step frames are stamped in simulated time from the whole wall-clock second the run
    # starts at (whole, so each stamp's fraction is the simulated time's own).
    log_start_s = float(int(time.time())) if mode == "lockstep" else None
    log = BusLog(out_dir / LOG_FILES[log_format], period_s, mode == "lockstep",
                 send_schedule(codec, period_s), [codec.ids[n] for n in SEND_ORDER],
                 channel=log_channel(interface, channel), start_s=log_start_s or 0.0)
    recorder = _Recorder(bus, log, RECORDER_BATCH_S if mode == "lockstep"
                         or sys.platform.startswith("linux") else 0.0)
    recorder.start()
    harness_sent = 0
    ctrl_counter = 0

    def control(command: int, outcome: str = "completed") -> None:
        nonlocal harness_sent, ctrl_counter
        # START states what both nodes must agree on; the harness sends STOP after a ride it
        # has nothing against (completed) and after one it was interrupted in (interrupted).
        fields: dict[str, Any] = ({"mode": mode, "period_s": period_s}
                                  if command == C.CMD_START else {"outcome": outcome})
        loops.send_control(ctrl_bus, codec, command, ctrl_counter, **fields)
        ctrl_counter = e2e.next_counter(ctrl_counter)
        harness_sent += 1

    wall = time.perf_counter()
    status = "completed"
    not_started: Optional[NodesNotStarted] = None
    nodes = NodeProcesses()
    try:
        if interface == "virtual":
            reports, status = _run_threads(scenario, codec, interface, channel, mode,
                                           out_dir, record_hz, control, progress, stop)
        else:
            reports = _run_processes(scenario, scenario_ref, interface, channel, mode,
                                     out_dir, record_hz, control, progress, nodes)
    except NodesNotStarted as exc:
        not_started = exc
    except KeyboardInterrupt:
        status = "interrupted"
        reports = _read_reports(out_dir)
    except NodeInterrupted as exc:
        status = f"interrupted: {exc}"
        reports = _read_reports(out_dir)
    except RuntimeError as exc:  # a node failed: keep what was recorded, say what happened
        status = f"failed: {exc}"
        reports = _read_reports(out_dir)
    finally:
        nodes.drop_killed_claims()  # (a killed node's report.tmp: no stray file in the folder)
        with no_interrupts():  # all of it, whatever raised; a recording cut short fails the run
            problem = shut_down(recorder.drain_and_stop, log.close, bus.shutdown,
                                 ctrl_bus.shutdown)
            if problem is not None and not status.startswith("failed"):
                status = failure_status(problem)
    if not_started is not None:  # nothing ridden: no partial output, the folder as given
        clear(out_dir)
        raise not_started
    with no_interrupts():
        wall = time.perf_counter() - wall
        plant_report = reports.get("plant", {})
        firmware_report = reports.get("firmware", {})
        if status == "completed" and (not plant_report or not firmware_report):
            status = "failed"
        node_exits = nodes.exits()
        if node_exits:
            processes = {role: exit["pid"] for role, exit in node_exits.items()}
        else:
            processes = {"plant": os.getpid(), "firmware": os.getpid()}
        return finish(scenario, out_dir, mode=mode, interface=interface, channel=channel,
                      plant_report=plant_report, firmware_report=firmware_report,
                      bus_frames={"logged": log.frames, "harness_sent": harness_sent,
                                  "log_file": log.path.name, "log_start_s": log_start_s,
                                  "dropped": recorder.dropped},
                      wall_s=wall, processes=processes, status=status,
                      node_exits=node_exits or None, plot=plot)


def _read_reports(out_dir: Path) -> dict[str, Any]:
    reports = {}
    for role in ("plant", "firmware"):
        path = out_dir / f"{role}.json"
        if path.is_file():
            reports[role] = json.loads(path.read_text())
    return reports


def _run_processes(scenario: Scenario, ref: str, interface: str, channel: str, mode: str,
                   out_dir: Path, record_hz: float, control: Callable[..., None],
                   progress: Optional[loops.ProgressFn], nodes: NodeProcesses) -> dict[str, Any]:
    common = ["--interface", interface, "--channel", channel, "--mode", mode, "--wait-start",
              *scenario_args(scenario, ref)]
    started = False
    try:  # a Ctrl-C between the two starts stops the first one too
        firmware = nodes.spawn("firmware", [*common, "--report", str(out_dir / "firmware.json")])
        plant = nodes.spawn("plant", [*common, "--report", str(out_dir / "plant.json"),
                                      "--out", str(out_dir), "--record-hz", repr(record_hz),
                                      "--progress"])
        nodes.await_ready()
        control(C.CMD_START)
        started = True
        while plant.poll() is None or not nodes.lines.empty():
            # Either side may die mid-ride: a firmware gone is named at once, not by the plant
            # 10 s later as a missing ESC_CMD; the plant then stops as on Ctrl-C.
            if plant.poll() is None:
                nodes.check("firmware", out_dir, " before the plant's end")
            try:
                role, line = nodes.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            if line.startswith("PROGRESS") and progress is not None:
                _, done, total = line.split()
                progress(int(done), int(total))
        if plant.returncode != 0:
            raise nodes.ended("plant", out_dir)
        control(C.CMD_STOP)
        try:
            firmware.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            raise RuntimeError("firmware node did not stop after HIL_CTRL STOP") from None
        if firmware.returncode != 0:
            raise nodes.ended("firmware", out_dir)
    except KeyboardInterrupt:
        # The nodes are asked to stop (SIGINT: each says it was interrupted by it), and bus.log
        # gets the STOP stating the ride's outcome, as after a whole ride.
        nodes.stop(then=(lambda: _stop_interrupted(control)) if started else None)
        raise
    except BaseException:
        nodes.stop()
        raise
    return _read_reports(out_dir)


def _stop_interrupted(control: Callable[..., None]) -> None:
    """HIL_CTRL STOP, outcome interrupted, where the bus still takes it (a bus that failed is
    what ended the ride then: the run says that)."""
    try:
        control(C.CMD_STOP, outcome="interrupted")
    except Exception:
        pass


#: Seconds the plant thread gets to end its loop after a stop request (it looks at least
#: every ``loops.WAIT_SLICE_S``) before the harness writes what it has without it.
THREAD_STOP_GRACE_S = 10.0


def _run_threads(scenario: Scenario, codec: C.Codec, interface: str, channel: str, mode: str,
                 out_dir: Path, record_hz: float, control: Callable[..., None],
                 progress: Optional[loops.ProgressFn],
                 stop: StopRequest) -> tuple[dict[str, Any], str]:
    """Both nodes as threads of this process; their reports (written as a node process
    writes its own, also when a node failed or a signal asked to stop) and the run's status.
    RuntimeError, once the reports are written, if a node failed."""
    plant, firmware, recorder = make_nodes(scenario, codec, out_dir, record_hz)
    stop.tell(plant, firmware)
    errors: dict[str, BaseException] = {}
    misses = {"plant": 0, "firmware": 0}
    pacers: dict[str, loops.Pacer] = {}  # a real-time node's, for its report's timing
    plant_bus = open_bus(interface, channel)
    fw_bus = open_bus(interface, channel)

    def fw_main() -> None:
        try:
            if mode == "lockstep":
                loops.firmware_lockstep(fw_bus, firmware)
            else:
                pacers["firmware"] = loops.Pacer(firmware.config.control_period_s,
                                                 catch_up=False)
                misses["firmware"] = loops.firmware_realtime(fw_bus, firmware,
                                                             pacer=pacers["firmware"])
        except BaseException as exc:  # reported by the harness
            errors["firmware"] = exc

    def plant_main() -> None:
        try:
            loops.wait_for_start(plant_bus, plant, timeout_s=30.0)
            if mode == "lockstep":
                loops.plant_lockstep(plant_bus, plant, progress=progress)
            else:
                pacers["plant"] = loops.Pacer(plant.period_s)
                misses["plant"] = loops.plant_realtime(plant_bus, plant, progress=progress,
                                                       pacer=pacers["plant"])
        except BaseException as exc:
            errors["plant"] = exc

    threads = {"firmware": threading.Thread(target=fw_main, daemon=True, name="firmware"),
               "plant": threading.Thread(target=plant_main, daemon=True, name="plant")}
    try:
        for t in threads.values():
            t.start()
        time.sleep(0.05)
        control(C.CMD_START)
        while threads["plant"].is_alive():
            threads["plant"].join(timeout=loops.WAIT_SLICE_S)
            if stop.first_at is not None and threads["plant"].is_alive() \
                    and time.monotonic() - stop.first_at > THREAD_STOP_GRACE_S:
                errors.setdefault("plant", RuntimeError(
                    f"the plant did not stop within {THREAD_STOP_GRACE_S:g} s of a signal"))
                break
        control(C.CMD_STOP, outcome="interrupted" if stop and not plant.done else "completed")
        threads["firmware"].join(timeout=10.0)
    finally:  # (run_hil takes signals as a stop request meanwhile: nothing cuts this short)
        # all of them, whatever raised: a signals.csv that cannot be closed (a full disk) left
        # both buses open ("VirtualBus was not properly shut down")
        problem = shut_down(plant.close_recording, plant_bus.shutdown, fw_bus.shutdown)
    if problem is not None:
        raise problem
    interrupted = bool(stop) and not plant.done
    reports = {}
    for role, node in (("plant", plant), ("firmware", firmware)):
        error = errors.get(role)
        status = (f"failed: {error}" if error is not None
                  else "interrupted" if interrupted else "completed")
        timing = loops.pacer_timing(pacers.get(role)) if mode == "realtime" else {}
        reports[role] = {**node.report(), "deadline_misses": misses[role], **timing,
                         "status": status, "pid": os.getpid()}
        write_json(out_dir / f"{role}.json", reports[role])
    if errors:
        role, error = next(iter(errors.items()))
        raise RuntimeError(f"{role} node failed: {error}")
    return reports, "interrupted" if interrupted else "completed"


def finish(scenario: Scenario, out_dir: Path, *, mode: str, interface: str, channel: str,
           plant_report: dict[str, Any], firmware_report: dict[str, Any],
           bus_frames: Optional[dict[str, Any]], wall_s: float, processes: dict[str, int],
           status: str, node_exits: Optional[dict[str, Any]] = None,
           plot: bool = True) -> dict[str, Any]:
    """Build summary.json (atomically) and run.png (``plot``) from the node reports;
    ``node_exits`` (two-process runs) says how each node process ended."""
    from .report import build_summary, plot_after, summary_notes, write_plot

    recorded = {} if plant_report else recorded_figures(out_dir / "signals.csv")
    summary = build_summary(scenario, mode=mode, interface=interface, channel=channel,
                            plant=plant_report, firmware=firmware_report, bus_frames=bus_frames,
                            wall_s=wall_s, processes=processes, status=status,
                            recorded_s=recorded.pop("t_s", None), recorded=recorded)
    if node_exits is not None:
        summary["node_exits"] = node_exits
    try:
        write_json(out_dir / "summary.json", summary)
    except OSError as exc:  # a full disk: say how the run went too, on the one error line
        raise OSError(exc.errno, f"{exc.strerror}; the run {status}"
                      if status != "completed" else exc.strerror, exc.filename) from None
    if plot and (out_dir / "signals.csv").is_file():
        fw = scenario.tree.firmware
        plot_after(summary, out_dir / "summary.json", out_dir / "run.png", lambda: write_plot(
            out_dir / "signals.csv", out_dir / "run.png", title=f"{scenario.name} ({mode})",
            bank=scenario.tree.plant.bank.enabled, overvoltage_v=fw.battery_overvoltage_v,
            undervoltage_v=(fw.battery_undervoltage_v, fw.battery_undervoltage_recover_v)),
            summary_notes)
    return summary



def recorded_to(out_dir: Path) -> str:
    """What a ride's error line adds on where it stopped (a full disk): ``; recorded up to 12.34 s
    of the ride``, the time of ``out_dir``'s signals.csv's last whole row (what stays readable),
    or ``; no row recorded``; nothing where the folder has no signals.csv."""
    signals = out_dir / "signals.csv"
    if not signals.is_file():
        return ""
    from .report import format_seconds

    t_s = _recorded_duration_s(signals)
    return "; no row recorded" if t_s is None else (
        f"; recorded up to {format_seconds(t_s)} s of the ride")


def _recorded_duration_s(signals_csv: Path) -> Optional[float]:
    """The time of the last whole row of ``signals_csv``; None without one."""
    return recorded_figures(signals_csv).get("t_s")


#: The ride's figures signals.csv holds as the plant's report gives them: its last row's
#: values, and extremes over its rows (which, sampled at the record rate, can miss a peak
#: between two rows by a step or so). The energies, the speed errors and the current maxima are
#: the plant's integrals and maxima over every step, which the rows do not hold: they stay
#: unknown.
FROM_ROWS = {"distance_m": ("distance_m", "last"), "final_speed_mps": ("speed_mps", "last"),
             "final_soc_pct": ("soc_pct", "last"), "max_speed_mps": ("speed_mps", "max"),
             "min_soc_pct": ("soc_pct", "min"), "max_soc_pct": ("soc_pct", "max"),
             "max_battery_voltage_v": ("battery_voltage_v", "max"),
             "max_supercap_voltage_v": ("supercap_voltage_v", "max")}


def recorded_figures(signals_csv: Path) -> dict[str, Any]:
    """For a summary whose plant report is missing (its node died): ``t_s``, the time of
    ``signals_csv``'s last whole row, and the figures its rows hold (``FROM_ROWS``); {}
    without a row."""
    from .report import read_columns

    try:
        col = read_columns(signals_csv) if signals_csv.is_file() else None
        t_s = col("t_s") if col is not None else []
    except (UserError, KeyError, OSError):
        return {}
    if col is None or not len(t_s):
        return {}
    figures: dict[str, Any] = {"t_s": t_s[-1]}
    for key, (column, how) in FROM_ROWS.items():
        try:
            cells = col(column)
        except (UserError, KeyError):
            continue
        values = cells[-1:] if how == "last" else cells
        values = [v for v in values if v == v]  # a blank cell (NaN) holds no figure
        if values:
            figures[key] = float({"last": values[-1], "max": max(values),
                                  "min": min(values)}[how])
    return figures
