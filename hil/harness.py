"""The harness: start the nodes, record the bus, stop them, summarise.

``run_hil`` starts the plant and the firmware as two OS processes (``regen-hil node ...``) that
exchange only CAN frames; with the ``virtual`` interface they are two threads of this process.
``run_sil`` is the same loop with no bus. Both write the same output folder.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Optional

import can

from firmware import e2e

from . import codec as C
from . import loops
from .bus import open_bus
from .nodes import COLUMNS, SEND_ORDER, FirmwareNode, PlantNode, send_schedule
from .recorder import LOG_FILES, BusLog, SignalRecorder, write_json
from .scenario import Scenario

READY = "READY"


def make_nodes(scenario: Scenario, codec: C.Codec, out_dir: Optional[Path],
               record_hz: float) -> tuple[PlantNode, FirmwareNode, Optional[SignalRecorder]]:
    recorder = SignalRecorder(out_dir / "signals.csv", COLUMNS) if out_dir is not None else None
    plant = PlantNode(scenario, codec, recorder, record_hz)
    firmware = FirmwareNode(scenario, codec)
    return plant, firmware, recorder


def run_sil(scenario: Scenario, out_dir: Path, record_hz: float = 100.0,
            progress: Optional[loops.ProgressFn] = None) -> dict[str, Any]:
    """Closed loop in one process, no bus; returns the summary (also written to out_dir)."""
    codec = C.Codec()
    plant, firmware, recorder = make_nodes(scenario, codec, out_dir, record_hz)
    wall = time.perf_counter()
    status = "completed"
    try:
        loops.run_sil(plant, firmware, progress)
    except KeyboardInterrupt:
        status = "interrupted"
    finally:
        if recorder is not None:
            recorder.close()
    wall = time.perf_counter() - wall
    return finish(scenario, out_dir, mode="sil", interface="none", channel="none",
                  plant_report=plant.report(), firmware_report=firmware.report(),
                  bus_frames=None, wall_s=wall, processes={"plant": os.getpid(),
                                                           "firmware": os.getpid()},
                  status=status)


def scenario_args(scenario: Scenario, ref: str) -> list[str]:
    args = ["--scenario", ref, "--duration", repr(scenario.duration_s), "--seed", str(scenario.seed)]
    for item in scenario.overrides:
        args += ["--set", item]
    return args


class _Recorder(threading.Thread):
    """Reads the harness's own bus connection into bus.log until told to stop."""

    def __init__(self, bus: can.BusABC, log: BusLog) -> None:
        super().__init__(daemon=True, name="bus-recorder")
        self.bus = bus
        self.log = log
        self.stop_event = threading.Event()
        self.last_frame = time.monotonic()

    def run(self) -> None:
        while not self.stop_event.is_set():
            msg = self.bus.recv(timeout=0.05)
            if msg is not None:
                self.log.add(msg)
                self.last_frame = time.monotonic()

    def drain_and_stop(self, quiet_s: float = 0.3, limit_s: float = 5.0) -> None:
        start = time.monotonic()
        while time.monotonic() - self.last_frame < quiet_s and time.monotonic() - start < limit_s:
            time.sleep(0.05)
        self.stop_event.set()
        self.join(timeout=2.0)


def _spawn(role: str, args: list[str]) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "hil", "node", role, *args]
    # Own session: a Ctrl-C reaches the harness alone, which then stops the nodes in order.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            bufsize=1, start_new_session=True)


def _lines(proc: subprocess.Popen[str], sink: "queue.Queue[tuple[str, str]]", role: str) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        sink.put((role, line.rstrip("\n")))
    sink.put((role, ""))


def run_hil(scenario: Scenario, scenario_ref: str, interface: str, channel: str, mode: str,
            out_dir: Path, record_hz: float = 100.0,
            progress: Optional[loops.ProgressFn] = None,
            log_format: str = "candump") -> dict[str, Any]:
    """Plant and firmware as two processes (two threads for ``virtual``) over a real bus."""
    codec = C.Codec()
    period_s = scenario.tree.firmware.control_period_s
    bus = open_bus(interface, channel)  # the recorder's connection
    ctrl_bus = open_bus(interface, channel)  # the harness's own sender: the recorder hears it
    log = BusLog(out_dir / LOG_FILES[log_format], period_s, mode == "lockstep",
                 send_schedule(codec, period_s), [codec.ids[n] for n in SEND_ORDER])
    recorder = _Recorder(bus, log)
    recorder.start()
    harness_sent = 0
    ctrl_counter = 0

    def control(command: int) -> None:
        nonlocal harness_sent, ctrl_counter
        frame_id, data = codec.hil_ctrl(command, ctrl_counter)
        ctrl_counter = e2e.next_counter(ctrl_counter)
        ctrl_bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
        harness_sent += 1

    wall = time.perf_counter()
    status = "completed"
    try:
        if interface == "virtual":
            reports, processes = _run_threads(scenario, codec, interface, channel, mode, out_dir,
                                              record_hz, control, progress)
        else:
            reports, processes = _run_processes(scenario, scenario_ref, interface, channel, mode,
                                                out_dir, record_hz, control, progress)
    except KeyboardInterrupt:
        status = "interrupted"
        reports, processes = _read_reports(out_dir), {}
    except RuntimeError as exc:  # a node failed: keep what was recorded, say what happened
        status = f"failed: {exc}"
        reports, processes = _read_reports(out_dir), {}
    finally:
        recorder.drain_and_stop()
        log.close()
        bus.shutdown()
        ctrl_bus.shutdown()
    wall = time.perf_counter() - wall
    plant_report = reports.get("plant", {})
    firmware_report = reports.get("firmware", {})
    if status == "completed" and (not plant_report or not firmware_report):
        status = "failed"
    return finish(scenario, out_dir, mode=mode, interface=interface, channel=channel,
                  plant_report=plant_report, firmware_report=firmware_report,
                  bus_frames={"logged": log.frames, "harness_sent": harness_sent,
                              "log_file": log.path.name},
                  wall_s=wall, processes=processes, status=status)


def _read_reports(out_dir: Path) -> dict[str, Any]:
    reports = {}
    for role in ("plant", "firmware"):
        path = out_dir / f"{role}.json"
        if path.is_file():
            reports[role] = json.loads(path.read_text())
    return reports


def _run_processes(scenario: Scenario, ref: str, interface: str, channel: str, mode: str,
                   out_dir: Path, record_hz: float, control: Callable[[int], None],
                   progress: Optional[loops.ProgressFn]) -> tuple[dict[str, Any], dict[str, int]]:
    common = ["--interface", interface, "--channel", channel, "--mode", mode, "--wait-start",
              *scenario_args(scenario, ref)]
    firmware = _spawn("firmware", [*common, "--report", str(out_dir / "firmware.json")])
    plant = _spawn("plant", [*common, "--report", str(out_dir / "plant.json"),
                             "--out", str(out_dir), "--record-hz", repr(record_hz),
                             "--progress"])
    procs = {"plant": plant, "firmware": firmware}
    try:
        lines = await_ready(procs)
        control(C.CMD_START)
        while plant.poll() is None or not lines.empty():
            try:
                role, line = lines.get(timeout=0.2)
            except queue.Empty:
                continue
            if line.startswith("PROGRESS") and progress is not None:
                _, done, total = line.split()
                progress(int(done), int(total))
        if plant.returncode != 0:
            raise RuntimeError(f"plant node failed: {_stderr(plant)}")
        control(C.CMD_STOP)
        try:
            firmware.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            firmware.kill()
            raise RuntimeError("firmware node did not stop after HIL_CTRL STOP") from None
        if firmware.returncode != 0:
            raise RuntimeError(f"firmware node failed: {_stderr(firmware)}")
    except BaseException:
        _stop_nodes(procs)
        raise
    return _read_reports(out_dir), {role: proc.pid for role, proc in procs.items()}


def await_ready(procs: dict[str, subprocess.Popen[str]],
                limit_s: float = 60.0) -> "queue.Queue[tuple[str, str]]":
    """Wait until every node process has printed its READY line; RuntimeError if one exits
    first or ``limit_s`` passes. Returns the queue their further output lines go to, as
    (role, line), with ("role", "") when a node's output ends."""
    lines: "queue.Queue[tuple[str, str]]" = queue.Queue()
    for role, proc in procs.items():
        threading.Thread(target=_lines, args=(proc, lines, role), daemon=True).start()
    ready: set[str] = set()
    deadline = time.monotonic() + limit_s
    while ready != set(procs):
        try:
            role, line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
        except queue.Empty:
            raise RuntimeError(f"the nodes did not become ready within {limit_s:g} s") from None
        if line.startswith(READY):
            ready.add(role)
        elif line == "" and procs[role].poll() is not None:
            raise RuntimeError(f"{role} node exited early: {_stderr(procs[role])}")
        elif time.monotonic() > deadline:
            raise RuntimeError(f"the nodes did not become ready within {limit_s:g} s")
    return lines


def _stop_nodes(procs: dict[str, subprocess.Popen[str]]) -> None:
    """Ask each running node to stop as on Ctrl-C (it then writes its files), then insist."""
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs.values():
        for action in (None, proc.terminate, proc.kill):
            if action is not None:
                action()
            try:
                proc.wait(timeout=5.0)
                break
            except subprocess.TimeoutExpired:
                continue


def _stderr(proc: subprocess.Popen[str]) -> str:
    assert proc.stderr is not None
    text = proc.stderr.read().strip()
    return text.splitlines()[-1] if text else f"exit status {proc.returncode}"


def _run_threads(scenario: Scenario, codec: C.Codec, interface: str, channel: str, mode: str,
                 out_dir: Path, record_hz: float, control: Callable[[int], None],
                 progress: Optional[loops.ProgressFn]) -> tuple[dict[str, Any], dict[str, int]]:
    plant, firmware, recorder = make_nodes(scenario, codec, out_dir, record_hz)
    errors: list[BaseException] = []
    misses = {"plant": 0, "firmware": 0}
    plant_bus = open_bus(interface, channel)
    fw_bus = open_bus(interface, channel)

    def fw_main() -> None:
        try:
            if mode == "lockstep":
                loops.firmware_lockstep(fw_bus, firmware)
            else:
                misses["firmware"] = loops.firmware_realtime(fw_bus, firmware)
        except BaseException as exc:  # reported by the harness
            errors.append(exc)

    def plant_main() -> None:
        try:
            loops.wait_for_start(plant_bus, plant, timeout_s=30.0)
            if mode == "lockstep":
                loops.plant_lockstep(plant_bus, plant, progress=progress)
            else:
                misses["plant"] = loops.plant_realtime(plant_bus, plant, progress=progress)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=fw_main, daemon=True),
               threading.Thread(target=plant_main, daemon=True)]
    for t in threads:
        t.start()
    time.sleep(0.05)
    control(C.CMD_START)
    threads[1].join()
    control(C.CMD_STOP)
    threads[0].join(timeout=10.0)
    if recorder is not None:
        recorder.close()
    plant_bus.shutdown()
    fw_bus.shutdown()
    if errors:
        raise RuntimeError(f"node failed: {errors[0]}")
    reports = {"plant": {**plant.report(), "deadline_misses": misses["plant"]},
               "firmware": {**firmware.report(), "deadline_misses": misses["firmware"]}}
    for role, report in reports.items():
        (out_dir / f"{role}.json").write_text(json.dumps(report, indent=2))
    return reports, {"plant": os.getpid(), "firmware": os.getpid()}


def finish(scenario: Scenario, out_dir: Path, *, mode: str, interface: str, channel: str,
           plant_report: dict[str, Any], firmware_report: dict[str, Any],
           bus_frames: Optional[dict[str, Any]], wall_s: float, processes: dict[str, int],
           status: str) -> dict[str, Any]:
    """Build summary.json (atomically) and run.png from the node reports."""
    from .report import build_summary, write_plot

    summary = build_summary(scenario, mode=mode, interface=interface, channel=channel,
                            plant=plant_report, firmware=firmware_report, bus_frames=bus_frames,
                            wall_s=wall_s, processes=processes, status=status)
    write_json(out_dir / "summary.json", summary)
    if (out_dir / "signals.csv").is_file():
        try:
            write_plot(out_dir / "signals.csv", out_dir / "run.png", title=f"{scenario.name} ({mode})")
        except Exception as exc:  # a plot must never cost the recorded data
            summary["plot_error"] = str(exc)
    return summary

