"""Each side alone on a bus, driven by the other side and by plain python-can, as a user would."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import can
import pytest

from hil import codec as C
from hil import loops
from hil.bus import open_bus, private_channel
from hil.harness import make_nodes
from hil.scenario import load_scenario


def start_node(role, channel, *args):
    proc = subprocess.Popen([sys.executable, "-m", "hil", "node", role, "--channel", channel,
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("READY"), proc.stderr.read()
    return proc


def test_separately_started_nodes_ride_and_stop_on_a_python_can_frame(tmp_path):
    channel = private_channel("udp_multicast")
    firmware = start_node("firmware", channel, "--report", str(tmp_path / "fw.json"))
    try:
        plant = subprocess.run(
            [sys.executable, "-m", "hil", "node", "plant", "--channel", channel, "--duration", "2",
             "--report", str(tmp_path / "plant.json"), "--out", str(tmp_path)],
            capture_output=True, text=True, timeout=120)
        assert plant.returncode == 0, plant.stderr
        bus = open_bus("udp_multicast", channel)
        try:
            frame_id, data = C.Codec().hil_ctrl(C.CMD_STOP, 0)
            bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
        finally:
            bus.shutdown()
        assert firmware.wait(timeout=10) == 0
    finally:
        if firmware.poll() is None:
            firmware.kill()
    plant_report = json.loads((tmp_path / "plant.json").read_text())
    fw_report = json.loads((tmp_path / "fw.json").read_text())
    assert plant_report["steps"] == 1000 == fw_report["steps"]
    assert fw_report["link"]["received_by_message"]["SENSOR_ADC"] == 1000
    assert (tmp_path / "signals.csv").read_text().count("\n") == 201  # header + 100 Hz x 2 s


def test_a_lockstep_plant_whose_firmware_is_silent_times_out_naming_the_step():
    plant, _, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None, 100.0)
    bus = open_bus("virtual", private_channel("virtual"))
    try:
        start = time.monotonic()
        with pytest.raises(loops.LinkTimeout, match="no ESC_CMD from the firmware within 1.2 s "
                                                    "at step 0"):
            loops.plant_lockstep(bus, plant, timeout_s=1.2)
        assert time.monotonic() - start >= 1.2  # it waited out its time, in slices
    finally:
        bus.shutdown()


def test_a_ctrl_c_the_kernel_hands_to_another_thread_stops_a_waiting_lockstep_plant():
    """As in a replay (progress bar and firmware threads): the signal lands on a thread that
    is not the one blocked on the bus, so only the waiting loop's slices let it be seen."""
    plant, _, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None, 100.0)
    bus = open_bus("virtual", private_channel("virtual"))
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # only the helper can take it

    def press_ctrl_c():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    helper = threading.Thread(target=press_ctrl_c)
    try:
        start = time.monotonic()
        helper.start()
        with pytest.raises(KeyboardInterrupt):
            loops.plant_lockstep(bus, plant, timeout_s=30.0)
        # One 30 s wait would only see it after 30 s; slices see it within one of them.
        assert time.monotonic() - start < 15.0
    finally:
        helper.join()
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        signal.signal(signal.SIGINT, previous)
        bus.shutdown()


def test_a_plant_node_whose_firmware_never_answers_says_so_in_its_report(tmp_path):
    report = tmp_path / "plant.json"
    channel = private_channel("udp_multicast")  # nobody else on it
    plant = subprocess.run(
        [sys.executable, "-m", "hil", "node", "plant", "--channel", channel, "--duration", "2",
         "--report", str(report), "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120)
    assert plant.returncode == 1
    assert "LinkTimeout: no ESC_CMD from the firmware within 10 s at step 0" in plant.stderr
    status = json.loads(report.read_text())["status"]
    assert status == "failed: no ESC_CMD from the firmware within 10 s at step 0"
