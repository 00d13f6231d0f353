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
from hil import cli
from hil.cli import main
from hil.bus import open_bus, private_channel
from hil.harness import make_nodes
from hil.scenario import load_scenario


def start_node(role, channel, *args):
    proc = subprocess.Popen([sys.executable, "-m", "hil", "node", role, "--channel", channel,
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("READY"), proc.stderr.read()
    return proc


def ride_beside(firmware, channel, *args, wait_s=10):
    """A 2 s plant node ride (``args`` added) beside the started ``firmware`` node: (the plant's
    finished process, the firmware's stdout); both must end with exit status 0."""
    try:
        plant = subprocess.run(
            [sys.executable, "-m", "hil", "node", "plant", "--channel", channel, "--duration", "2",
             *args], capture_output=True, text=True, timeout=120)
        assert plant.returncode == 0, plant.stderr
        out, err = firmware.communicate(timeout=wait_s)
        assert firmware.returncode == 0, err
    finally:
        if firmware.poll() is None:
            firmware.kill()
    return plant, out


@pytest.mark.parametrize("firmware_args", [["--wait-start"], []],
                         ids=["firmware-waits-for-start", "firmware-as-in-the-readme"])
def test_separately_started_nodes_ride_and_the_plant_stops_the_firmware_at_its_end(
        tmp_path, firmware_args):
    """Two nodes started by hand, as in two shells: the plant, which nobody else starts, ends
    the ride with HIL_CTRL STOP, so the firmware exits with it instead of waiting on (it used
    to run until its 60 s idle timeout and then fail). Each says at the end what it did and
    where it wrote; a report's folder is made as --out's is."""
    channel = private_channel("udp_multicast")
    fw_report = tmp_path / "reports" / "fw.json"
    firmware = start_node("firmware", channel, *firmware_args, "--report", str(fw_report))
    plant, out = ride_beside(firmware, channel, "--report", str(tmp_path / "plant.json"),
                             "--out", str(tmp_path))
    assert plant.stdout.splitlines()[-1] == (
        f"regen-hil node plant: completed, 1000 steps (2 s); wrote {tmp_path}/signals.csv, "
        f"{tmp_path}/plant.json")
    assert out.splitlines()[-1] == ("regen-hil node firmware: completed (HIL_CTRL STOP), "
                                    f"1000 steps (2 s); wrote {fw_report}")
    plant_report = json.loads((tmp_path / "plant.json").read_text())
    fw = json.loads(fw_report.read_text())
    assert plant_report["steps"] == 1000 == fw["steps"] and fw["status"] == "completed"
    assert plant_report["first_period_resends"] == 0 == fw["first_period_repeats"]
    assert fw["link"]["received_by_message"]["SENSOR_ADC"] == 1000
    assert fw["link"]["received_by_message"]["HIL_CTRL"] == 2  # the plant's START and STOP
    assert (tmp_path / "signals.csv").read_text().count("\n") == 202  # header + 100 Hz x 2 s + the end


def _sent_and_heard(report):
    """A node report's frames sent, and heard of its peer's (HIL_CTRL apart)."""
    link = report["link"]
    return link["sent"], sum(n for k, n in link["received_by_message"].items() if k != "HIL_CTRL")


def test_a_plant_no_firmware_answered_does_not_say_one_did(tmp_path):
    """Alone on its channel, stopped while it resent its first period: its end line said
    "first period resent 3 times before a firmware answered (it started after the plant)",
    as after a late firmware; the 10 s timeout's said it beside "nothing from a firmware was
    heard"."""
    plant = start_node("plant", private_channel("udp_multicast"), "--duration", "2")
    try:
        time.sleep(1.5)  # (two or three resends)
        plant.send_signal(signal.SIGINT)
        out, _ = plant.communicate(timeout=30)
    finally:
        if plant.poll() is None:
            plant.kill()
    assert plant.returncode == 130
    line = out.splitlines()[-1]
    assert line.startswith("regen-hil node plant: interrupted (SIGINT), 0 steps (0 s), first "
                           "period resent "), line
    assert line.endswith(" no firmware answered"), line


def test_a_firmware_started_after_a_lockstep_plant_steps_on_its_resent_first_period(tmp_path):
    """The plant first, the firmware a second later (as the README's two shells may be): the
    plant sent its first period once, the firmware never heard it, and the plant failed with
    "no ESC_CMD from the firmware within 10 s at step 0". Now it resends that period after
    each silent wait slice until a firmware answers, and the ride goes on as usual."""
    channel = private_channel("udp_multicast")
    plant = start_node("plant", channel, "--duration", "2", "--out", str(tmp_path),
                       "--report", str(tmp_path / "plant.json"))
    try:
        time.sleep(1.0)  # the plant's first period has gone out, unheard
        firmware = start_node("firmware", channel, "--report", str(tmp_path / "fw.json"))
        try:
            plant_out, plant_err = plant.communicate(timeout=60)
            out, err = firmware.communicate(timeout=30)
        finally:
            if firmware.poll() is None:
                firmware.kill()
    finally:
        if plant.poll() is None:
            plant.kill()
    assert plant.returncode == 0, plant_err
    assert firmware.returncode == 0, err
    p = json.loads((tmp_path / "plant.json").read_text())
    fw = json.loads((tmp_path / "fw.json").read_text())
    resends = p["first_period_resends"]
    assert resends >= 1
    assert plant_out.splitlines()[-1] == (
        f"regen-hil node plant: completed, 1000 steps (2 s), first period resent "
        f"{resends} time{'s' if resends > 1 else ''} before a firmware answered (it started "
        f"after the plant); wrote {tmp_path}/signals.csv, {tmp_path}/plant.json")
    assert p["steps"] == 1000 == fw["steps"]  # one firmware step per period
    assert (tmp_path / "signals.csv").read_text().count("\n") == 202
    for link in (p["link"], fw["link"]):
        assert link["crc_errors"] == 0 and link["counter_jumps"] == 0
    plant_sent, plant_heard = _sent_and_heard(p)
    fw_sent, fw_heard = _sent_and_heard(fw)
    assert plant_heard == fw_sent  # nothing the firmware sent was lost
    # What the firmware did not hear is whole copies of the first period (WHEEL_SPEED,
    # RIDER_INPUT, SENSOR_ADC) sent before it listened; the resends are sent frames. Each
    # went out after a copy of the START (HIL_CTRL: the firmware hears the STOP too), which
    # the firmware took once, before its first step, not as a restart.
    first = 3
    assert plant_sent == 2200 + resends * first
    unheard = plant_sent - fw_heard
    assert unheard % first == 0 and first <= unheard <= resends * first
    starts_heard = fw["link"]["received_by_message"]["HIL_CTRL"] - 1
    assert starts_heard == resends + 1 - unheard // first
    assert fw["restarts"] == 0 and fw["stop_outcome"] == "completed"
    assert fw["first_period_repeats"] == (resends * first - unheard) + (starts_heard - 1)


def test_a_firmware_that_answers_after_a_resend_steps_once_on_the_first_period():
    """A firmware listening from the start whose first answer came after the wait slices (it
    found the plant's first period and its resends waiting) steps once on them, counts
    the copies received, not as E2E errors, and the ride's frames_lost stays 0."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode
    from hil.report import build_summary

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=0.2)
    plant, firmware = PlantNode(scenario, codec), FirmwareNode(scenario, codec)
    channel = private_channel("virtual")
    plant_bus, fw_bus = open_bus("virtual", channel), open_bus("virtual", channel)
    errors = []

    def late_firmware():
        try:
            time.sleep(2.2 * loops.WAIT_SLICE_S)  # its bus queues what comes meanwhile
            loops.firmware_lockstep(fw_bus, firmware)
        except BaseException as exc:
            errors.append(exc)

    thread = threading.Thread(target=late_firmware)
    thread.start()
    try:
        start = loops.send_control(plant_bus, codec, C.CMD_START, 0, mode="lockstep",
                                   period_s=scenario.tree.firmware.control_period_s)
        loops.plant_lockstep(plant_bus, plant, timeout_s=10.0, led_with=start)
    finally:
        firmware.stop_requested = True
        thread.join()
        plant_bus.shutdown()
        fw_bus.shutdown()
    assert errors == []
    resends = plant.first_period_resends
    assert resends >= 1  # (2 unless a slice ran long on a loaded machine)
    assert firmware.step_index == plant.step_index == 100
    # every copy heard (the START, WHEEL_SPEED, RIDER_INPUT, SENSOR_ADC each), none stepped
    # on, the START's none restarting the ride
    assert firmware.first_period_repeats == resends * 4
    assert firmware.restarts == 0 and firmware.start_requested
    assert firmware.stats.e2e_errors == 0 == plant.stats.e2e_errors
    s = build_summary(scenario, mode="lockstep", interface="virtual", channel=channel,
                      plant=plant.report(), firmware=firmware.report(), bus_frames=None,
                      wall_s=1.0, processes={}, status="completed")
    assert s["frames_lost"] == 0 and s["e2e_errors"] == 0 and s["status"] == "completed"
    assert s["frames_sent"] == plant.stats.sent + firmware.stats.sent == 220 + resends * 3 + 110


def test_a_restarted_plants_resent_start_does_not_restart_the_firmware_again():
    """A plant restarted mid-ride (its START starts the firmware afresh) that then resends
    its START and first period, the firmware's answer being late: the copies are the new
    ride's first period again, heard and not stepped on, and no second restart."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=0.2)
    firmware = FirmwareNode(scenario, codec)
    start = codec.hil_ctrl(C.CMD_START, 0, mode="lockstep",
                           period_s=scenario.tree.firmware.control_period_s)

    def ride(plant, periods):
        """The plant's START, then ``periods`` periods; the first period's frames."""
        firmware.receive(*start)
        sent = []
        for period in range(periods):
            if period:
                plant.step()
            frames = plant.frames()
            sent = sent or frames
            for frame_id, data in frames:
                if firmware.receive(frame_id, data):
                    firmware.step()
        return sent

    ride(PlantNode(scenario, codec), 5)
    first = ride(PlantNode(scenario, codec), 1)  # restarted: its alive counters from 0 again
    assert firmware.restarts == 1 and firmware.step_index == 1
    for frame in [start, *first]:  # its resend, heard after the firmware's first step
        assert not firmware.receive(*frame)
    assert firmware.restarts == 1 and firmware.step_index == 1
    assert firmware.first_period_repeats == 1 + len(first)


@pytest.mark.parametrize("args, fragment", [
    (["firmware", "--interface", "virtual"], "--interface virtual: a node alone"),
    (["firmware", "--out", "{tmp}/fw"], "--out is the plant's signals.csv"),
    (["firmware", "--record-hz", "50"], "--record-hz is the plant's"),
    (["plant", "--report", "{tmp}"], "--report {tmp}: is a folder"),
    (["plant", "--report", "{tmp}/file/plant.json"], "--report {tmp}/file/plant.json: cannot"),
    (["plant", "--out", "{tmp}/file"], "--out {tmp}/file: {tmp}/file is a file"),
    (["plant", "--out", "{tmp}/file/ride"], "--out {tmp}/file/ride: {tmp}/file is a file"),
    # the report in the place of --out's folder or its signals.csv: the first rode (10 s with
    # no firmware) to "ride: Is a directory; no row recorded" and no report, the second
    # wrote its report over the ride's signals.csv
    (["plant", "--out", "{tmp}/ride", "--report", "{tmp}/ride"],
     "--report {tmp}/ride: is --out's folder"),
    (["plant", "--out", "{tmp}/ride", "--report", "{tmp}/ride/signals.csv"],
     "--report {tmp}/ride/signals.csv: is --out's signals.csv"),
])
def test_a_node_refuses_what_it_cannot_do_before_opening_the_bus(tmp_path, capsys, args,
                                                                 fragment):
    (tmp_path / "file").write_text("a file where a folder would go")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["node", *args, "--channel", "ff15::1@1"]) == 2  # port 1: never opened
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and fragment.replace("{tmp}", str(tmp_path)) in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize("args, fragment", [
    (["plant", "--out", "{tmp}/ride", "--report", "{tmp}/ride/new.json"],
     "--out {tmp}/ride: {tmp}/ride/signals.csv exists"),
    (["plant", "--out", "{tmp}/new", "--report", "{tmp}/ride/plant.json"],
     "--report {tmp}/ride/plant.json: exists"),
    (["firmware", "--report", "{tmp}/ride/plant.json"], "--report {tmp}/ride/plant.json: exists"),
], ids=["plant-out", "plant-report", "firmware-report"])
def test_a_node_refuses_to_write_over_a_previous_ride(tmp_path, capsys, args, fragment):
    """As `run` refuses a folder with something in it: a node started again from the shell's
    history used to truncate the last ride's signals.csv to its header and replace its report."""
    ride = tmp_path / "ride"
    ride.mkdir()
    (ride / "signals.csv").write_text("t_s\n0\n0.01\n")
    (ride / "plant.json").write_text('{"status": "completed"}\n')
    before = {p.name: p.read_bytes() for p in ride.iterdir()}
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["node", *args, "--channel", "ff15::1@1"]) == 2  # port 1: never opened
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and fragment.replace("{tmp}", str(tmp_path)) in lines[0], lines
    assert {p.name: p.read_bytes() for p in ride.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ride"]


@pytest.mark.parametrize("role", ["firmware", "plant"])
def test_a_node_refuses_a_report_it_could_not_write_before_riding(tmp_path, capsys,
                                                                   monkeypatch, role):
    """A --report in a read-only folder was found only as the ride ended: the node rode (a
    firmware waited a minute for a plant), then lost the ride's report with exit 1."""
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: (  # (root may write anywhere)
        False if os.path.abspath(path) == str(locked) else real_access(path, mode)))
    report = locked / "report.json"
    assert main(["node", role, "--report", str(report), "--duration", "1",
                 "--channel", "ff15::1@1"]) == 2  # port 1: never opened
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f"regen-hil: error: --report {report}: {locked} is not writable"]
    assert list(locked.iterdir()) == []


def test_two_plant_nodes_started_together_into_one_out_do_not_share_its_signals_csv(
        tmp_path, capsys, monkeypatch):
    """Both looked for a signals.csv before either had made one, rode, and wrote the same file,
    each saying it wrote it: one ride lost. Here the other node makes it just after this one
    looked: this one is refused, the other's file left alone, and the claim it had taken on
    its --report removed."""
    ride = tmp_path / "ride"
    looked = cli._node_refusals

    def other_node_meanwhile(args):
        looked(args)
        ride.mkdir()
        (ride / "signals.csv").write_text("t_s\n0\n")

    monkeypatch.setattr(cli, "_node_refusals", other_node_meanwhile)
    assert main(["node", "plant", "--out", str(ride), "--duration", "1", "--report",
                 str(tmp_path / "plant.json"), "--channel", "ff15::1@47311"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f"regen-hil: error: --out {ride}: {ride / 'signals.csv'} exists (a previous "
                     "ride, or another plant node writing it?); choose another --out or remove it"]
    assert (ride / "signals.csv").read_text() == "t_s\n0\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ride"]


def test_node_help_says_how_each_side_starts_stops_and_times_out(capsys):
    import inspect

    with pytest.raises(SystemExit):
        main(["node", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    idle = inspect.signature(loops.firmware_lockstep).parameters["idle_timeout_s"].default
    answer = inspect.signature(loops.plant_lockstep).parameters["timeout_s"].default
    assert f"after {idle:g} s without a frame from the plant" in text
    assert f"waits up to {answer:g} s for each ESC_CMD" in text
    assert "Either side may start first" in text
    assert (f"until a firmware has answered (it may start up to {answer:g} s after the plant), "
            f"the plant sends its HIL_CTRL START and the first period's frames again after "
            f"each {loops.WAIT_SLICE_S:g} s of silence") in text
    assert "so a late firmware checks that START too" in text
    assert "sends HIL_CTRL START before its first step and STOP after its last" in text
    assert "READY <pid> <role> <interface> <channel>" in text
    assert f"waits up to {cli.NODE_START_TIMEOUT_S:g} s for a HIL_CTRL START frame" in text
    assert "--report FILE write the node's counters and status as JSON to FILE" in text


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


def test_a_plant_node_whose_firmware_never_answers_says_so_in_one_line_and_its_report(
        tmp_path, monkeypatch, capfd):
    """The plant waits up to 10 s for each ESC_CMD (its default, which `node` keeps); here
    up to 1 s, in this process (a 10 s wait in a process of its own was 10.8 s of the file)."""
    import functools
    import inspect

    assert inspect.signature(loops.plant_lockstep).parameters["timeout_s"].default == 10.0
    monkeypatch.setattr(loops, "plant_lockstep",
                        functools.partial(loops.plant_lockstep, timeout_s=1.0))
    report = tmp_path / "plant.json"
    channel = private_channel("udp_multicast")  # nobody else on it
    assert main(["node", "plant", "--channel", channel, "--duration", "2",
                 "--report", str(report), "--out", str(tmp_path)]) == 1
    assert capfd.readouterr().err.splitlines() == [
        "regen-hil: error: no ESC_CMD from the firmware within 1 s at step 0: nothing from a "
        f"firmware was heard on udp_multicast channel {channel} (start `regen-hil node firmware "
        f"--interface udp_multicast --channel {channel} --mode lockstep`)"]
    status = json.loads(report.read_text())["status"]
    assert status == "failed: no ESC_CMD from the firmware within 1 s at step 0"
    assert json.loads(report.read_text())["socket_drops"] == 0  # counted: none dropped


def test_a_node_whose_own_socket_dropped_frames_names_them_on_its_timeout_line(
        tmp_path, monkeypatch, capfd):
    """A lock-step node whose socket dropped the peer's frame (its receive buffer full on a
    busy machine) waits for it in vain: its timeout line says the drops, as its report does."""
    import functools

    from hil import bus as busmod

    monkeypatch.setattr(loops, "plant_lockstep",
                        functools.partial(loops.plant_lockstep, timeout_s=0.5))
    monkeypatch.setattr(busmod, "socket_drops", lambda bus: 7)  # (test_bus counts real ones)
    report = tmp_path / "plant.json"
    assert main(["node", "plant", "--channel", private_channel("udp_multicast"),
                 "--duration", "2", "--report", str(report), "--out", str(tmp_path)]) == 1
    err = capfd.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].endswith(
        "; this node's socket dropped 7 frames, its receive buffer full (this machine too busy "
        "for it to keep up?): the frame waited for may be one"), err
    assert json.loads(report.read_text())["socket_drops"] == 7


def test_a_plant_waiting_for_a_start_nobody_sends_says_who_sends_it(monkeypatch, capfd):
    monkeypatch.setattr(cli, "NODE_START_TIMEOUT_S", 0.3)
    channel = private_channel("udp_multicast")
    assert main(["node", "plant", "--wait-start", "--mode", "realtime", "--channel", channel]) == 1
    lines = capfd.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0] == (f"regen-hil: error: no HIL_CTRL START frame arrived on udp_multicast "
                        f"channel {channel} (HIL_CTRL START comes from `regen-hil run` or "
                        "`replay`, or from a plant node started without --wait-start)")


def test_a_leading_plant_whose_stop_cannot_be_sent_still_writes_its_report(monkeypatch, tmp_path,
                                                                          capfd):
    """The bus failing is often what ended the ride; the report is written all the same."""
    real_open = cli.busmod.open_bus

    def failing_after_start(*args, **kwargs):
        bus = real_open(*args, **kwargs)
        real_send, sent = bus.send, []

        def send(msg, timeout=None):
            sent.append(msg)
            if len(sent) > 1:  # HIL_CTRL START goes out, nothing after it
                raise can.CanOperationError("Failed to transmit: [Errno 105] No buffer space")
            return real_send(msg, timeout)

        bus.send = send
        return bus

    monkeypatch.setattr(cli.busmod, "open_bus", failing_after_start)
    report = tmp_path / "plant.json"
    assert main(["node", "plant", "--channel", private_channel("udp_multicast"),
                 "--duration", "1", "--report", str(report)]) == 1
    written = json.loads(report.read_text())
    assert written["status"].startswith("failed: Failed to transmit")
    assert written["stop_error"].startswith("HIL_CTRL STOP not sent: Failed to transmit")
    err = capfd.readouterr().err
    assert "warning: HIL_CTRL STOP not sent" in err
    assert "regen-hil: error: the udp_multicast bus: Failed to transmit" in err  # no traceback


def test_the_firmware_reports_no_stop_outcome_until_a_stop_comes():
    """firmware.json said "stop_outcome": "completed" for a ride interrupted before any STOP
    (the START its only HIL_CTRL frame): it is null until a STOP states how the ride ended."""
    from hil.codec import CMD_START, CMD_STOP, Codec
    from hil.nodes import FirmwareNode
    from hil.scenario import load_scenario

    codec = Codec()
    firmware = FirmwareNode(load_scenario("m365-urban", duration_s=1.0), codec)
    assert firmware.report()["stop_outcome"] is None
    firmware.receive(*codec.hil_ctrl(CMD_START, 0, mode="lockstep", period_s=0.002))
    assert firmware.report()["stop_outcome"] is None and not firmware.stop_requested
    firmware.receive(*codec.hil_ctrl(CMD_STOP, 1, outcome="interrupted"))
    assert firmware.report()["stop_outcome"] == "interrupted"


def test_a_firmware_that_steps_late_checks_every_queued_frame_and_reports_no_fault():
    """Real time on a loaded machine: the firmware skips two steps now and then and finds
    three frames of each message queued. It kept only the newest, whose alive counter then
    jumped by 3 (more than the 2 accepted), so a clean link (crc_errors 0, counter_jumps 0)
    ended in E2E_ERROR; each frame now gets its own check, as on a real controller's RX FIFO,
    and the report counts the steps that found frames queued."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=4.0)
    plant = PlantNode(scenario, codec)
    firmware = FirmwareNode(scenario, codec, mode="realtime")
    stalls = 0
    while not plant.done:
        for frame in plant.frames():
            firmware.receive(*frame)
        k = plant.step_index
        if k < 500 or k % 8 not in (2, 3):  # from 1 s on, two periods of eight stalled
            for frame in firmware.step():
                plant.receive(*frame)
        elif k % 8 == 3:
            stalls += 1
        plant.step()
    report = firmware.report()
    assert report["link"]["crc_errors"] == 0 and report["link"]["counter_jumps"] == 0
    assert report["fault_bits_seen"] == 0 and report["fault_steps"] == 0, report
    assert report["queued_frame_steps"] == stalls > 0
    assert plant.max_motor_current_a > 5.0  # it rode through them


def test_a_plant_without_a_fresh_esc_cmd_applies_zero_current_until_the_next_one():
    """An inverter's command timeout: a firmware that stalls for 1 s mid-drive left the real-time
    plant driving on its last command (8.5 A with the throttle closed, the speed rising); now,
    once the command is ``plant.inverter.command_timeout_s`` old, the plant applies zero
    current (motor and bank) until a fresh ESC_CMD comes, and counts those steps."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=8.0)
    plant = PlantNode(scenario, codec)
    firmware = FirmwareNode(scenario, codec, mode="realtime")
    limit = plant.command_timeout_periods
    assert limit == round(scenario.tree.plant.inverter.command_timeout_s / plant.period_s) > 1
    gap = range(2500, 3000)  # 1 s without an ESC_CMD, from 5 s on
    held = []
    while not plant.done:
        for frame in plant.frames():
            firmware.receive(*frame)
        k = plant.step_index
        if k not in gap:
            for frame in firmware.step():
                plant.receive(*frame)
        elif k >= gap.start + limit:
            held.append((plant.cmd.motor_current_cmd_a, plant.cmd.supercap_current_cmd_a))
        plant.step()
        if k >= gap.start + limit + 50 and k in gap:  # the motor's current has died away
            assert abs(plant.scooter.motor_current_a) < 0.05, (k, plant.scooter.motor_current_a)
    assert set(held) == {(0.0, 0.0)}
    report = plant.report()
    assert report["command_timeout_steps"] == len(gap) - limit + 1
    assert report["longest_command_gap_s"] == pytest.approx(len(gap) * plant.period_s)


def test_a_lockstep_and_sil_plant_never_times_out_on_its_command():
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=2.0)
    plant, firmware = PlantNode(scenario, codec), FirmwareNode(scenario, codec)
    loops.run_sil(plant, firmware)
    assert plant.report()["command_timeout_steps"] == 0
    assert plant.report()["longest_command_gap_s"] == 0.0


def test_a_realtime_plant_whose_firmware_is_silent_gives_up_naming_the_step(monkeypatch):
    """As in lock-step: no ESC_CMD at all for ``timeout_s`` fails the ride (it used to ride to
    its end and complete), and meanwhile the plant applied zero current."""
    plant, _, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None, 100.0)
    bus = open_bus("virtual", private_channel("virtual"))
    tick = loops.Pacer.tick

    def late_tick(pacer):  # every period a miss: the count the plant's report must keep
        tick(pacer)
        pacer.deadline_misses += 1

    monkeypatch.setattr(loops.Pacer, "tick", late_tick)
    try:
        with pytest.raises(loops.LinkTimeout, match=r"no ESC_CMD from the firmware within "
                                                    r"0.5 s at step \d+") as gave_up:
            loops.plant_realtime(bus, plant, timeout_s=0.5)
    finally:
        bus.shutdown()
    assert not plant.done and plant.command_timeout_steps > 0
    # its misses up to there go with it (a plant that gave up reported 0)
    assert gave_up.value.deadline_misses >= plant.step_index > 0


def jumping_ticks(monkeypatch, ticks, stop):
    """Pacer.tick as under load: each tick after the first skips n - 1 periods (n: a
    WAIT_SLICE_S of periods), so the period count runs 1, 1 + n, 1 + 2 n, ..., never a
    multiple of n; the deadlines stay at the wall clock (t0 moved back). ``stop()`` after
    ``ticks`` ticks."""
    tick, count = loops.Pacer.tick, [0]

    def jump(pacer):
        tick(pacer)
        count[0] += 1
        if count[0] > 1:
            skipped = round(loops.WAIT_SLICE_S / pacer.period_s) - 1
            pacer.k += skipped
            pacer.t0 -= skipped * pacer.period_s
        if count[0] == ticks:
            stop()

    monkeypatch.setattr(loops.Pacer, "tick", jump)


@pytest.mark.parametrize("side", ["plant", "firmware"])
def test_a_realtime_loop_looks_at_its_other_side_though_its_pacer_skips_periods(monkeypatch,
                                                                                side):
    """A loop looked (the plant's ``watch``, the firmware's ``harness_gone``) when the period
    count was a multiple of a slice's periods: a pacer that skips periods after overruns could
    skip every multiple, and a dead node or harness went unnoticed for as long."""
    plant, firmware, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None,
                                    100.0)
    bus = open_bus("virtual", private_channel("virtual"))
    looked = []
    ticks = 6
    try:
        if side == "plant":
            jumping_ticks(monkeypatch, ticks, lambda: setattr(plant, "stop_requested", True))
            loops.plant_realtime(bus, plant, watch=lambda: looked.append(plant.step_index))
        else:
            jumping_ticks(monkeypatch, ticks, lambda: setattr(firmware, "stop_requested", True))
            monkeypatch.setattr(loops, "harness_gone", lambda: looked.append(1) and False)
            loops.firmware_realtime(bus, firmware)
    finally:
        bus.shutdown()
    assert len(looked) == ticks - 1  # at each tick that passed a slice: all but the first


def test_a_node_too_slow_for_its_period_counts_as_many_misses_as_periods_it_lost(monkeypatch):
    """A node whose every period takes 1.25 control periods: the plant counted each of its
    periods a miss (a user's: 4999 of 5000), the firmware one in four (3086), so the two
    counts of the same slowness differed. Each is now the periods lost, and the pacer says
    how late a period ended at most and how far behind the wall clock it is."""
    clock = [0.0]
    monkeypatch.setattr(loops.time, "perf_counter", lambda: clock[0])
    period = 0.002
    found = {}
    for catch_up in (True, False):
        clock[0] = 0.0
        pacer = loops.Pacer(period, catch_up=catch_up)
        for _ in range(400):  # each period's work: 1.25 periods, started at once
            clock[0] = max(clock[0], pacer.deadline() - period) + 1.25 * period
            pacer.tick()
        found[catch_up] = (pacer.deadline_misses, pacer.ticks, pacer.max_lateness_s,
                           pacer.lag_s())
    plant, firmware = found[True], found[False]
    assert 95 <= plant[0] <= 100 and 75 <= firmware[0] <= 100  # ~ one period lost in four
    assert plant[1] == firmware[1] == 400
    assert plant[3] == pytest.approx(100 * period)  # 400 periods worked in 500 of wall time
    assert plant[3] == pytest.approx(firmware[3])
    assert plant[2] == pytest.approx(plant[3])  # the plant: ever later
    assert firmware[2] <= 1.25 * period  # the firmware: skips, never more than a period late


def _fake_clock(monkeypatch):
    """loops' perf_counter as a list's one value, the test's clock to set."""
    clock = [0.0]
    monkeypatch.setattr(loops.time, "perf_counter", lambda: clock[0])
    return clock


def _stalled_pacer(clock, period, catch_up, on_time_periods, stall_periods):
    """A pacer started at 0 on ``clock``: one period ended on time (``on_time_periods`` in),
    then one ``stall_periods`` past its deadline."""
    clock[0] = 0.0
    pacer = loops.Pacer(period, catch_up=catch_up)
    clock[0] = on_time_periods * period
    pacer.tick()  # on time
    clock[0] = pacer.deadline() + stall_periods * period
    pacer.tick()  # a stall
    return pacer


@pytest.mark.parametrize("stall_periods", [3, 10, 250])
def test_a_stall_counts_as_many_deadline_misses_in_the_firmware_as_in_the_plant(monkeypatch,
                                                                              stall_periods):
    """The firmware skips the periods a stall cost, the plant runs them back to back: each
    counted a missed period as one miss for the plant but a whole stall as one for the
    firmware, and the summary added the two."""
    clock = _fake_clock(monkeypatch)
    period = 0.002
    counts = {}
    for catch_up in (True, False):
        pacer = _stalled_pacer(clock, period, catch_up, 0.5, stall_periods + 0.25)
        while pacer.deadline() <= clock[0]:  # the periods it runs at once (the plant's burst)
            pacer.tick()
        counts[catch_up] = pacer.deadline_misses
    assert counts[True] == counts[False] == stall_periods


def test_a_plant_behind_by_a_stall_counts_no_misses_for_jitter_across_a_period_boundary(
        monkeypatch):
    """A plant left 101 periods behind by one stall (its lag just under a whole number of
    periods), then keeping pace with each period's work 2 % over or under the period: it
    counted 600 misses, one each time the jitter took its lag across the period boundary,
    where it never fell more than 101 periods behind and the firmware counted 101."""
    clock = _fake_clock(monkeypatch)
    period = 0.002
    counts = {}
    for catch_up in (True, False):
        pacer = _stalled_pacer(clock, period, catch_up, 0.3, 100.99)
        for i in range(1000):  # each period's work takes the period, give or take 2 %
            clock[0] = (max(clock[0], pacer.deadline() - period)
                        + (1.02 if i % 2 == 0 else 0.98) * period)
            pacer.tick()
        counts[catch_up] = pacer.deadline_misses
        assert pacer.lag_s() == pytest.approx(101 * period, abs=0.02 * period)
    assert counts[False] == 101
    assert counts[True] == 101


def test_a_realtime_firmware_restarted_by_a_start_counts_its_timing_for_the_new_ride(
        monkeypatch):
    """A START mid-ride (a plant killed and started again) gives the firmware a new ride with
    a report of its own: its steps and faults started afresh, but its deadline misses, how
    late and how far behind were the whole process's, so a 1 s stall in the ride before
    showed as 500 misses and 1 s late in a new ride that had none."""
    _, firmware, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None,
                                100.0)
    firmware.mode = "realtime"
    channel = private_channel("virtual")
    bus, plant_side = open_bus("virtual", channel), open_bus("virtual", channel)
    offset = [0.0]  # the wall clock as this process sees it: a stall moves it on
    real = time.perf_counter
    monkeypatch.setattr(loops.time, "perf_counter", lambda: real() + offset[0])
    tick, ticks = loops.Pacer.tick, [0]

    def ride(pacer):
        tick(pacer)
        ticks[0] += 1
        if ticks[0] == 5:
            offset[0] += 1.0  # the old ride: a 1 s stall, some 500 periods
        elif ticks[0] == 10:  # the plant started again
            loops.send_control(plant_side, C.Codec(), C.CMD_START, 1, mode="realtime",
                               period_s=0.002)
        elif ticks[0] == 30:
            firmware.stop_requested = True

    monkeypatch.setattr(loops.Pacer, "tick", ride)
    pacer = loops.Pacer(0.002, catch_up=False)
    try:
        loops.send_control(plant_side, C.Codec(), C.CMD_START, 0, mode="realtime",
                           period_s=0.002)
        misses = loops.firmware_realtime(bus, firmware, pacer=pacer)
    finally:
        bus.shutdown()
        plant_side.shutdown()
    assert firmware.restarts == 1
    assert 0 < firmware.step_index < 30
    assert misses == pacer.deadline_misses < 100
    assert pacer.max_lateness_s < 0.5 and pacer.lag_s() < 0.5


def test_a_firmware_that_never_heard_a_start_says_nothing_checked_its_period_and_mode(
        tmp_path):
    """A firmware driven by a tool that sends no HIL_CTRL START (or started after a real-time
    plant, which sends its START once): its end line said "1 steps (0.002 s; 1 of them before
    HIL_CTRL START)" in real time and nothing in lock-step, as if a START had come and been
    checked. Now it says none came, so the period and the mode went unchecked; its report's
    start_heard is false."""
    from hil.nodes import PlantNode

    channel = private_channel("udp_multicast")
    report = tmp_path / "fw.json"
    firmware = start_node("firmware", channel, "--report", str(report))
    codec = C.Codec()
    bus = open_bus("udp_multicast", channel)
    try:
        plant = PlantNode(load_scenario("m365-urban", duration_s=1.0), codec)
        for frame_id, data in plant.frames():  # one period's, as a tool may send them
            bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
        esc_cmd = codec.ids[C.ESC_CMD]
        while (msg := bus.recv(timeout=10)) is not None and msg.arbitration_id != esc_cmd:
            pass  # (its answer: it stepped once)
        assert msg is not None
        bus.send(can.Message(arbitration_id=0x7F0, is_extended_id=False,
                             data=codec.hil_ctrl(C.CMD_STOP, 1, outcome="completed")[1]))
        out, err = firmware.communicate(timeout=30)
    finally:
        bus.shutdown()
        if firmware.poll() is None:
            firmware.kill()
    assert firmware.returncode == 0, err
    assert out.splitlines()[-1] == (
        "regen-hil node firmware: completed (HIL_CTRL STOP), 1 step (0.002 s; no HIL_CTRL START "
        "heard (started after a real-time plant?): the control period and mode were not checked "
        f"against the plant's); wrote {report}")
    assert json.loads(report.read_text())["start_heard"] is False


def test_realtime_nodes_end_lines_give_their_deadline_misses_and_timeouts_or_faults(tmp_path):
    """In real time each node's one end line also says what the summary would count: its
    deadline misses, and the plant's command timeout steps or the firmware's fault steps,
    the same figures as its report."""
    channel = private_channel("udp_multicast")
    fw_report, plant_report = tmp_path / "fw.json", tmp_path / "plant.json"
    firmware = start_node("firmware", channel, "--mode", "realtime", "--report", str(fw_report))
    plant, out = ride_beside(firmware, channel, "--mode", "realtime", "--report",
                             str(plant_report), "--out", str(tmp_path), wait_s=30)
    p, f = json.loads(plant_report.read_text()), json.loads(fw_report.read_text())

    def counted(n, thing):
        return f"{n} {thing}" + ("" if n == 1 else "es" if thing.endswith("miss") else "s")

    def timing(report):  # its E2E errors where it counted any, how late its latest period
        # ended, how far behind it ended
        link = report["link"]
        errors = link["crc_errors"] + link["counter_jumps"]
        e2e = (f"{counted(errors, 'E2E error')} ({counted(link['crc_errors'], 'CRC failure')}, "
               f"{counted(link['counter_jumps'], 'alive-counter jump')}), " if errors else "")
        return (f"{e2e}at most {report['max_lateness_s']:.3f} s late, "
                f"{report['end_lag_s']:.3f} s behind at the end")

    assert len(plant.stdout.splitlines()) == 2  # READY and the end line
    assert plant.stdout.splitlines()[-1] == (
        f"regen-hil node plant: completed, 1000 steps (2 s), "
        f"{counted(p['deadline_misses'], 'deadline miss')}, "
        f"{counted(p['command_timeout_steps'], 'command timeout step')}, {timing(p)}; wrote "
        f"{tmp_path}/signals.csv, {plant_report}")
    # The firmware runs from power-up, as an ECU: its steps before the plant's START apart.
    early = f["steps_before_start"]
    assert early > 0
    assert out.splitlines()[-1] == (
        f"regen-hil node firmware: completed (HIL_CTRL STOP), {f['steps']} steps "
        f"({f['steps'] * 0.002:g} s; {early} of them before HIL_CTRL START), "
        f"{counted(f['deadline_misses'], 'deadline miss')}, "
        f"{counted(f['fault_steps'], 'fault step')}, {timing(f)}; wrote {fw_report}")


def test_a_realtime_nodes_end_line_names_the_e2e_errors_it_counted():
    """Two real-time firmwares on one plant: the plant counted 1435 alive-counter jumps in its
    report and its end line said nothing of them (a real-time ride does not fail on them)."""
    from types import SimpleNamespace

    from hil.cli import _realtime_counts
    from hil.nodes import LinkStats

    stats = LinkStats()
    node = SimpleNamespace(command_timeout_steps=0, stats=stats)
    timing = {"max_lateness_s": 0.001, "end_lag_s": 0.0}
    assert "E2E" not in _realtime_counts("plant", node, 0, timing)
    stats.crc_errors, stats.counter_jumps = 1, 1435
    assert _realtime_counts("plant", node, 2, timing) == (
        ", 2 deadline misses, 0 command timeout steps, 1436 E2E errors (1 CRC failure, 1435 "
        "alive-counter jumps), at most 0.001 s late, 0.000 s behind at the end")


def test_the_firmwares_report_gives_its_interlock_time_to_the_microsecond():
    """287 periods of 2 ms in INIT: 0.574 s, not 0.5740000000000001."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode

    firmware = FirmwareNode(load_scenario("m365-urban"), Codec())
    firmware.init_steps = 287
    assert repr(firmware.report()["interlock_s"]) == "0.574"


def _firmware_after_an_outage(end):
    """A firmware that rode 200 periods with the plant, then 300 with nothing from it (the
    plant killed), then ``end(firmware)``: its report."""
    plant, firmware, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None,
                                    100.0)
    for _ in range(200):
        for frame in plant.frames():
            firmware.receive(*frame)
        for frame in firmware.step():
            plant.receive(*frame)
        plant.step()
    for _ in range(300):
        firmware.step()
    end(firmware)
    return firmware.report()


def test_a_firmware_whose_plant_went_silent_counts_the_outage_as_faults_not_shutdown():
    """A real-time firmware whose plant was SIGKILLed, then Ctrl-C'd itself: its report filed
    the whole outage as shutdown (shutdown_timeout_steps 35821, 71.6 s with no plant), since
    the signal sets the flag a STOP sets. Only a STOP that reached it ends a ride that way."""
    def signalled(firmware):  # as cli.cmd_node's request_stop
        firmware.stop_requested = True

    outage = _firmware_after_an_outage(signalled)
    assert outage["shutdown_timeout_steps"] == 0 and outage["stop_outcome"] is None
    assert outage["fault_steps"] >= 298  # (inputs time out after two missed periods)
    assert outage["input_timeouts"]["SENSOR_ADC"]["longest_gap_s"] >= 0.6
    codec = C.Codec()
    stopped = _firmware_after_an_outage(
        lambda firmware: firmware.receive(*codec.hil_ctrl(C.CMD_STOP, 1, outcome="completed")))
    assert stopped["shutdown_timeout_steps"] == outage["fault_steps"]
    assert stopped["fault_steps"] == 0 and stopped["input_timeouts"] == {}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_firmware_gives_up_after_its_plant_went_silent_in_either_mode(mode):
    """A real-time firmware whose plant was killed ran on for ever (a user's, 71.6 s until
    Ctrl-C); it now gives up as a lock-step one does, naming the step it last heard the
    plant at."""
    plant, firmware, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None,
                                    100.0)
    for frame in plant.frames():
        firmware.receive(*frame)
    firmware.step()
    bus = open_bus("virtual", private_channel("virtual"))
    run = loops.firmware_lockstep if mode == "lockstep" else loops.firmware_realtime
    try:
        with pytest.raises(loops.LinkTimeout, match=r"^no frame from the plant for 0.3 s "
                                                    r"after step 0 \(0 s\)$"):
            run(bus, firmware, idle_timeout_s=0.3)
    finally:
        bus.shutdown()


@pytest.mark.parametrize("role", ["plant", "firmware"])
def test_a_node_whose_other_side_went_silent_mid_ride_says_where_and_how_to_start_it(
        monkeypatch, capfd, role):
    """The give-up lines mid-ride (`no ESC_CMD from the firmware within 10 s at step 1581`,
    `no frame from the plant for 60 s`) named neither the channel nor the command that starts
    the other side, as the line for a side never heard does."""
    import functools

    limit = {"timeout_s": 1.0} if role == "plant" else {"idle_timeout_s": 1.0}
    loop = "plant_lockstep" if role == "plant" else "firmware_lockstep"
    monkeypatch.setattr(loops, loop, functools.partial(getattr(loops, loop), **limit))
    channel = private_channel("udp_multicast")
    plant, firmware, _ = make_nodes(load_scenario("m365-urban", (), 5.0, 1), C.Codec(), None,
                                    100.0)
    peer_bus = open_bus("udp_multicast", channel)
    done = threading.Event()

    ids = C.Codec().ids
    wanted = ids[C.ESC_CMD] if role == "firmware" else ids[C.SENSOR_ADC]

    def peer():  # five periods of the other side, then silence
        answered = 0
        while answered < 5 and not done.is_set():
            if role == "firmware":  # a period, until the node (listening by then) answers it
                send(plant.frames())
            msg = peer_bus.recv(timeout=0.2)
            while msg is not None and msg.arbitration_id != wanted:
                msg = peer_bus.recv(timeout=0.2)
            if msg is not None:
                answered += 1
                if role == "plant":
                    send(firmware.step())

    def send(frames):
        for frame_id, data in frames:
            peer_bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    helper = threading.Thread(target=peer)
    helper.start()
    try:
        assert main(["node", role, "--channel", channel, "--duration", "5"]) == 1
    finally:
        done.set()
        helper.join()
        peer_bus.shutdown()
    other = "firmware" if role == "plant" else "plant"
    gave_up = ("no ESC_CMD from the firmware within 1 s at step 5" if role == "plant" else
               "no frame from the plant for 1 s after step 4 (0.008 s)")
    errors = [line for line in capfd.readouterr().err.splitlines() if "error" in line]
    assert errors == [
        f"regen-hil: error: {gave_up}: the {other} heard on udp_multicast channel {channel} "
        f"went silent (stopped or killed?); start it with `regen-hil node {other} --interface "
        f"udp_multicast --channel {channel} --mode lockstep`"]


def test_a_sil_ride_has_no_firmware_steps_before_start():
    """One process has no HIL_CTRL: the ride starts at once, so none of its steps is before
    a START (only a real-time firmware node, from power-up, has such)."""
    plant, firmware, _ = make_nodes(load_scenario("m365-urban", (), 0.1, 1), C.Codec(), None,
                                    100.0)
    loops.run_sil(plant, firmware)
    assert firmware.report()["steps"] == 50 and firmware.report()["steps_before_start"] == 0


def test_a_foreign_stop_after_a_broken_link_names_both():
    """Two pairs on one channel: the pair that ends first stops the other plant, which had
    already counted the other firmware's frames as E2E errors. Its failure said only "a STOP
    this plant did not send" (and the suite's check for the E2E errors failed whenever the
    other pair ended first); it now names both, the STOP first."""
    from hil.codec import Codec
    from hil.nodes import FirmwareNode, PlantNode, foreign_stop

    codec = Codec()
    scenario = load_scenario("m365-urban", duration_s=1.0)
    plant = PlantNode(scenario, codec)
    ours, theirs = FirmwareNode(scenario, codec), FirmwareNode(scenario, codec)
    for k in range(20):
        for frame in plant.frames():
            ours.receive(*frame)
            theirs.receive(*frame)
        for frame in ours.step() + (theirs.step() if k >= 10 else []):  # the other pair's
            plant.receive(*frame)
        plant.step()
    assert foreign_stop(plant, plant.stats.lockstep_problem()) is None  # no STOP heard yet
    plant.receive(*codec.hil_ctrl(C.CMD_STOP, 3, outcome="completed"))
    alone = foreign_stop(plant)
    assert alone == ("a HIL_CTRL STOP this plant did not send came at step 20 (0.04 s): "
                     "another sender on this channel? each node pair needs its own PORT "
                     "(--channel GROUP@PORT; the group alone does not isolate)")
    both = foreign_stop(plant, plant.stats.lockstep_problem())
    assert both.startswith("a HIL_CTRL STOP this plant did not send came at step 20 (0.04 s), "
                           "after ")
    assert "E2E errors (" in both and both.endswith(
        "alive-counter jumps) in lock-step: another sender on this channel? each node pair "
        "needs its own PORT (--channel GROUP@PORT; the group alone does not isolate)")
