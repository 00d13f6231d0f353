"""What the two sides of a ride agree on, over real buses: HIL_CTRL START states the control
period and the mode (a firmware refuses a START it cannot ride, and tells the plant), STOP how
the plant's ride ended (the firmware ends with it), a START mid-ride (a plant restarted) starts
the firmware afresh, and a lock-step ride whose frames were not only its peer's fails."""

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from hil import codec as C
from hil.bus import open_bus, private_channel
from hil.cli import main
from hil.report import format_summary


def start_node(role, channel, *args):
    proc = subprocess.Popen([sys.executable, "-m", "hil", "node", role, "--channel", channel,
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("READY"), proc.stderr.read()
    return proc


def ride_plant(channel, *args):
    return subprocess.run([sys.executable, "-m", "hil", "node", "plant", "--channel", channel,
                           *args], capture_output=True, text=True, timeout=180)


def finish(proc, timeout=30):
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def late_firmware(channel, *args):
    """A lock-step plant leading a 2 s ride, then a firmware node (``args``) started a second
    after it, as the README's two shells may be: (the plant's finished process, as
    ``ride_plant`` gives it; the firmware's process)."""
    plant = subprocess.Popen([sys.executable, "-m", "hil", "node", "plant", "--channel",
                              channel, "--duration", "2"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        assert plant.stdout.readline().startswith("READY")
        time.sleep(1.0)  # the plant's START and first period have gone out, unheard
        firmware = start_node("firmware", channel, *args)
        out, err = finish(plant, timeout=60)
    finally:
        if plant.poll() is None:
            plant.kill()
    return subprocess.CompletedProcess(plant.args, plant.returncode, out, err), firmware


@pytest.mark.parametrize("firmware_first", [True, False], ids=["firmware-first", "plant-first"])
def test_a_firmware_with_another_control_period_refuses_the_start_and_the_plant_says_so(
        tmp_path, firmware_first):
    """Also a firmware started after the plant: it heard no START and rode the plant's 2 ms
    periods as its own 5 ms ones (each a step), until the plant resent its START with its
    first period for such a firmware to check."""
    channel = private_channel("udp_multicast")
    report = tmp_path / "fw.json"
    args = ("--set", "firmware.control_period_s=0.005",
            "--set", "firmware.rider_cycle_steps=2",  # RIDER_INPUT's 10 ms at 5 ms
            "--report", str(report))
    if firmware_first:
        firmware = start_node("firmware", channel, *args)
        plant = ride_plant(channel, "--duration", "2")
    else:
        plant, firmware = late_firmware(channel, *args)
    out, err = finish(firmware)
    assert firmware.returncode == 1 and plant.returncode == 1
    assert err.splitlines() == [
        "regen-hil: error: HIL_CTRL START asks for a 2000 us control period, this firmware "
        "runs 5000 us: start both sides with the same --set firmware.control_period_s"]
    assert plant.stderr.splitlines() == [
        "regen-hil: error: the firmware refused HIL_CTRL START: it runs a 5000 us control "
        "period, this plant 2000 us (start both sides with the same --set "
        "firmware.control_period_s)"]
    fw = json.loads(report.read_text())
    assert fw["steps"] == 0 and fw["status"].startswith("failed: HIL_CTRL START asks for")
    # after its error, each node's end line, as every node prints (a refusal printed none)
    assert out.splitlines()[-1] == f"regen-hil node firmware: failed, 0 steps (0 s); wrote {report}"
    assert plant.stdout.splitlines()[-1].startswith("regen-hil node plant: failed, 0 steps")


def test_a_realtime_firmware_refuses_a_lockstep_plant(tmp_path):
    """It heard that START and checked it: its end line said "no HIL_CTRL START heard ...: the
    control period and mode were not checked against the plant's" and its report start_heard
    false, as of a firmware that missed the START."""
    channel = private_channel("udp_multicast")
    report = tmp_path / "fw.json"
    firmware = start_node("firmware", channel, "--mode", "realtime", "--report", str(report))
    plant = ride_plant(channel, "--duration", "2")
    out, err = finish(firmware)
    assert "no HIL_CTRL START heard" not in out
    assert "of them before HIL_CTRL START)" in out.splitlines()[-1]
    assert json.loads(report.read_text())["start_heard"] is True
    assert firmware.returncode == 1 and plant.returncode == 1
    assert err.splitlines()[-1] == (
        "regen-hil: error: HIL_CTRL START asks for lockstep mode, this firmware runs "
        "realtime: start both sides with the same --mode")
    assert plant.stderr.splitlines() == [
        "regen-hil: error: the firmware refused HIL_CTRL START: it runs realtime mode, this "
        "plant lockstep (start both sides with the same --mode)"]


def test_the_firmware_node_ends_as_the_plants_ride_did(tmp_path):
    """A plant Ctrl-C'd mid-ride sends STOP stating it; the firmware used to say
    "completed (HIL_CTRL STOP)" and exit 0 whatever the plant's ride had been."""
    channel = private_channel("udp_multicast")
    report = tmp_path / "fw.json"
    firmware = start_node("firmware", channel, "--report", str(report))
    plant = start_node("plant", channel, "--duration", "60", "--progress")
    try:
        for _ in range(3):  # a few hundredths of the ride
            assert plant.stdout.readline().startswith("PROGRESS")
        plant.send_signal(signal.SIGINT)
        plant_out, _ = finish(plant)
    finally:
        if plant.poll() is None:
            plant.kill()
    out, err = finish(firmware)
    # the plant stopped by the signal exits 128 + SIGINT; the firmware, ended by the plant's
    # STOP, exits 1 (nothing signalled it)
    assert plant.returncode == 130 and "interrupted (SIGINT)" in plant_out
    assert firmware.returncode == 1, err
    assert out.splitlines()[-1].startswith(
        "regen-hil node firmware: interrupted (HIL_CTRL STOP: the plant's ride was "
        "interrupted), ")
    assert json.loads(report.read_text())["status"] == "interrupted"


def test_a_stop_stating_a_failed_ride_fails_the_firmware_node():
    channel = private_channel("udp_multicast")
    firmware = start_node("firmware", channel)
    codec = C.Codec()
    bus = open_bus("udp_multicast", channel)
    try:
        bus.send(can.Message(arbitration_id=0x7F0, is_extended_id=False,
                             data=codec.hil_ctrl(C.CMD_STOP, 0, outcome="failed")[1]))
        out, err = finish(firmware)
    finally:
        bus.shutdown()
    assert firmware.returncode == 1, err
    assert out.splitlines()[-1] == ("regen-hil node firmware: failed (HIL_CTRL STOP: the "
                                    "plant's ride failed), 0 steps (0 s)")


def _stop_from_a_third_sender(channel, plant, *start):
    """Once ``plant`` has ridden a little (its PROGRESS lines), a HIL_CTRL STOP stating a
    completed ride from another sender on ``channel`` (``start``: a START first, for a plant
    that waits for one); the plant's (stdout, stderr)."""
    codec = C.Codec()
    bus = open_bus("udp_multicast", channel)
    try:
        for command in start:
            bus.send(can.Message(arbitration_id=0x7F0, is_extended_id=False,
                                 data=codec.hil_ctrl(command, 4)[1]))
        for _ in range(3):
            assert plant.stdout.readline().startswith("PROGRESS")
        bus.send(can.Message(arbitration_id=0x7F0, is_extended_id=False,
                             data=codec.hil_ctrl(C.CMD_STOP, 5, outcome="completed")[1]))
        return finish(plant, timeout=60)
    finally:
        bus.shutdown()


def test_a_stop_the_leading_plant_did_not_send_fails_its_ride(tmp_path):
    """A plant started without --wait-start sends START and STOP itself: a STOP from another
    sender mid-ride ended it early as "completed", exit 0 (a user's injector at 4 s: 844
    steps of a 20 s ride); it is another sender on the channel, and the ride fails."""
    channel = private_channel("udp_multicast")
    report = tmp_path / "plant.json"
    firmware = start_node("firmware", channel)
    plant = start_node("plant", channel, "--duration", "60", "--progress", "--report",
                       str(report))
    try:
        out, err = _stop_from_a_third_sender(channel, plant)
    finally:
        finish(firmware)
    assert plant.returncode == 1, (out, err)
    status = json.loads(report.read_text())["status"]
    assert status.startswith("failed: a HIL_CTRL STOP this plant did not send came at step ")
    assert "another sender on this channel?" in status
    assert err.splitlines() == [f"regen-hil: error: {status[len('failed: '):]}"]
    assert out.splitlines()[-1].startswith("regen-hil node plant: failed, ")


def test_a_plant_that_waits_for_start_ends_completed_on_the_stop_of_whoever_started_it():
    """With --wait-start, START and STOP come from another node (a harness, a tool): its
    STOP is how that node ends the ride early, not another sender."""
    channel = private_channel("udp_multicast")
    plant = start_node("plant", channel, "--wait-start", "--mode", "realtime",
                       "--duration", "60", "--progress")
    out, err = _stop_from_a_third_sender(channel, plant, C.CMD_START)
    assert plant.returncode == 0, err
    assert out.splitlines()[-1].startswith("regen-hil node plant: completed, ")


FOREIGN = {  # a frame of each kind no node here sends, by the reason it is not taken
    "unknown_id": can.Message(arbitration_id=0x555, data=bytes(8), is_extended_id=False),
    "other_format": can.Message(arbitration_id=0x100, data=bytes(6), is_extended_id=True),
    "remote": can.Message(arbitration_id=0x110, is_remote_frame=True, dlc=8,
                          is_extended_id=False),
    "wrong_length": can.Message(arbitration_id=0x110, data=bytes(3), is_extended_id=False),
}


def _ride_beside_foreign_frames(tmp_path, kinds):
    """A 3 s lock-step pair on a private channel, while a third sender puts out one frame of
    each of ``kinds`` (``FOREIGN``): {role: (process, stdout, stderr, report)}."""
    channel = private_channel("udp_multicast")
    reports = {role: tmp_path / f"{role}.json" for role in ("firmware", "plant")}
    firmware = start_node("firmware", channel, "--report", str(reports["firmware"]))
    plant = start_node("plant", channel, "--duration", "3", "--progress", "--report",
                       str(reports["plant"]))
    bus = open_bus("udp_multicast", channel)
    try:
        for _ in range(3):
            assert plant.stdout.readline().startswith("PROGRESS")
        for kind in kinds:
            bus.send(FOREIGN[kind])
        ended = {"plant": (plant, *finish(plant, timeout=60)),
                 "firmware": (firmware, *finish(firmware))}
    finally:
        bus.shutdown()
    return {role: (*ended[role], json.loads(reports[role].read_text())) for role in ended}


def test_frames_of_ids_the_dbc_lacks_are_counted_and_said_but_fail_no_ride(tmp_path):
    """Foreign frames were dropped silently, counted nowhere: each node now counts those it
    did not take by why not, in its report and its end line."""
    ended = _ride_beside_foreign_frames(tmp_path, ["unknown_id", "other_format"])
    for role, (proc, out, err, report) in ended.items():
        assert proc.returncode == 0, (role, out, err)
        assert report["link"]["not_taken"] == {"unknown_id": 1, "other_format": 1}
        assert out.splitlines()[-1].startswith(f"regen-hil node {role}: completed")
        assert ", 2 frames not taken (1 unknown_id, 1 other_format); wrote " in out


def test_a_frame_of_a_dbc_id_that_cannot_be_that_message_fails_a_lockstep_ride(tmp_path):
    """A 3-byte SENSOR_ADC, a remote frame with SENSOR_ADC's id: no node here sends such, so
    in lock-step each is another sender on the channel, as an E2E error is."""
    ended = _ride_beside_foreign_frames(tmp_path, ["remote", "wrong_length"])
    for role, (proc, out, err, report) in ended.items():
        assert proc.returncode == 1, (role, out, err)
        assert report["link"]["not_taken"] == {"remote": 1, "wrong_length": 1}
        assert report["status"] == (
            "failed: 2 malformed frames of the DBC's ids (1 remote, 1 wrong_length) in "
            "lock-step: another sender on this channel? each node pair needs its own PORT "
            "(--channel GROUP@PORT; the group alone does not isolate)")
        assert f"regen-hil: error: {report['status'][len('failed: '):]}" in err.splitlines()


def test_a_restarted_plant_gets_a_firmware_started_afresh(tmp_path):
    """A plant killed mid-ride and started again: its START mid-ride resets the controller as
    at power-up (INIT: the safe-start interlock again) and the report covers the new ride;
    the firmware used to ride on from the old state and merge both rides in one report."""
    channel = private_channel("udp_multicast")
    report = tmp_path / "fw.json"
    firmware = start_node("firmware", channel, "--report", str(report))
    try:
        first = start_node("plant", channel, "--duration", "60", "--progress")
        for _ in range(5):
            assert first.stdout.readline().startswith("PROGRESS")
        first.kill()  # no STOP: as kill -9 does
        first.communicate()
        again = ride_plant(channel, "--duration", "2", "--out", str(tmp_path / "ride"))
        assert again.returncode == 0, again.stderr
        out, err = finish(firmware)
    finally:
        if firmware.poll() is None:
            firmware.kill()
    assert firmware.returncode == 0, err
    notice = [line for line in err.splitlines() if "HIL_CTRL START after" in line]
    assert len(notice) == 1 and "the controller starts afresh as at power-up" in notice[0]
    fw = json.loads(report.read_text())
    assert fw["restarts"] == 1 and fw["steps"] == 1000
    assert fw["link"]["counter_jumps"] == 0
    assert out.splitlines()[-1].startswith("regen-hil node firmware: completed (HIL_CTRL "
                                           "STOP), 1000 steps (2 s)")
    rows = (tmp_path / "ride" / "signals.csv").read_text().splitlines()
    state = rows[0].split(",").index("state")
    assert rows[1].split(",")[state] == "0"  # INIT, as after power-up


def test_two_node_pairs_on_one_channel_fail_naming_the_port():
    """The operator's case: two pairs by hand on the same channel hear each other's frames;
    every node used to print "completed" and exit 0. Each plant fails on its E2E errors;
    where the other pair ended first, its STOP is named before them (``foreign_stop``)."""
    channel = private_channel("udp_multicast")
    firmwares = [start_node("firmware", channel) for _ in range(2)]
    plants = [subprocess.Popen([sys.executable, "-m", "hil", "node", "plant", "--channel",
                                channel, "--duration", "4"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [finish(p, timeout=180) for p in plants]
    finished = [finish(firmware) for firmware in firmwares]
    for plant, (out, err) in zip(plants, results):
        assert plant.returncode == 1, (out, err)
        assert "E2E errors" in err and "alive-counter jumps) in lock-step: another sender on " \
            "this channel? each node pair needs its own PORT" in err, err
        assert out.splitlines()[-1].startswith("regen-hil node plant: failed, ")
    # Each firmware fails on its own E2E errors too, in one line, as the plants do: it used
    # to end "failed (HIL_CTRL STOP: the plant's ride failed)", its jumps only in its report.
    for firmware, (out, err) in zip(firmwares, finished):
        assert firmware.returncode == 1, (out, err)
        errors = [line for line in err.splitlines() if line.startswith("regen-hil: error:")]
        assert len(errors) == 1 and "alive-counter jumps) in lock-step: another sender on " \
            "this channel?" in errors[0], err
        assert out.splitlines()[-1].startswith("regen-hil node firmware: failed, "), out


def _run_beside_a_stray_wheel_speed_sender(tmp_path, extended):
    """A run on a virtual bus while another sender puts out WHEEL_SPEED's id (an 11-bit
    frame, or a 29-bit one of another node's that shares the number): (exit code, summary)."""
    channel = private_channel("virtual")
    codec = C.Codec()
    stray = open_bus("virtual", channel)
    stop = threading.Event()

    def send_stray():
        counter = 0
        while not stop.is_set():
            frame_id, data = codec.wheel_speed(65535, 0, counter)
            stray.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=extended))
            counter = (counter + 5) % 15
            time.sleep(0.01)

    sender = threading.Thread(target=send_stray, daemon=True)
    sender.start()
    try:
        code = main(["run", "--interface", "virtual", "--channel", channel, "--duration", "1",
                     "--no-progress", "--no-plot", "--out", str(tmp_path / "run")])
    finally:
        stop.set()
        sender.join()
        stray.shutdown()
    return code, json.loads((tmp_path / "run" / "summary.json").read_text())


def test_a_lockstep_run_that_heard_another_sender_fails_and_says_why(tmp_path, capsys):
    """Frames that were not the peer's (here a stray WHEEL_SPEED sender on the run's virtual
    bus) in lock-step: the run fails, and the note says so instead of blaming the profile."""
    code, summary = _run_beside_a_stray_wheel_speed_sender(tmp_path, extended=False)
    out = capsys.readouterr().out
    assert code == 1
    assert summary["status"].startswith("failed: ") and "E2E errors in lock-step" in \
        summary["status"]
    assert summary["link_problem"] and summary["e2e_errors"] > 0
    assert f"note      {summary['link_problem']}" in out
    assert "another sender on this channel? each node pair needs its own PORT" in out


def test_another_nodes_29_bit_frame_with_a_dbc_id_number_is_not_that_frame(tmp_path):
    """An extended 0x00000120 is some other node's frame, not WHEEL_SPEED: the nodes took it
    as theirs (a CRC error or a counter jump each, the ride failing)."""
    code, summary = _run_beside_a_stray_wheel_speed_sender(tmp_path, extended=True)
    assert code == 0 and summary["status"] == "completed", summary["status"]
    assert summary["e2e_errors"] == 0 and summary["link_problem"] is None


def test_the_interlock_note_is_no_explanation_for_a_broken_link():
    summary = {"scenario": "s", "vehicle": "v", "status": "failed: x", "mode": "lockstep",
               "interface": "udp_multicast", "channel": "c", "frames_sent": 10,
               "frames_lost": 3, "e2e_errors": 4, "deadline_misses": 0, "faults": 9,
               "interlock_s": 4.0, "safe_start_zero_s": 0.5, "wall_s": 1.0,
               "realtime_factor": 1.0, "link_problem": "3 frames lost and 4 E2E errors"}
    text = format_summary(summary, Path("out"))
    assert "note      3 frames lost and 4 E2E errors" in text
    assert "interlock" not in text
    summary["link_problem"] = None
    assert "interlock" in format_summary(summary, Path("out"))  # it still says so otherwise


def test_node_help_and_the_readme_say_the_port_isolates_a_pair(capsys):
    import pytest

    with pytest.raises(SystemExit):
        main(["node", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "The PORT is what isolates a pair" in text
    assert "give each firmware/plant pair its own, e.g. --channel ff15::1@46001" in text
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    bus_options = " ".join(readme.split("## Bus options")[1].split("\n## ")[0].split())
    assert "never hears it" not in bus_options  # it did, on another group of the same port
    assert "the PORT is what isolates a pair, not the group" in bus_options
    assert "--channel ff15::1@46001" in bus_options
