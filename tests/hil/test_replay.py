"""`regen-hil replay` of bench CSVs: physical values through the sensor chain, raw counts,
and bad input (the bus-log replay of a real two-process run is in test_run.py)."""

import csv
import json
import os
import time

import pytest

from hil.cli import main
from hil.recordings import BENCH_INPUTS

COUNTS_HEADER = "t_s," + ",".join(c for _, c, _p in BENCH_INPUTS)


@pytest.fixture(scope="module")
def sil_ride(tmp_path_factory):
    """The default ride's first 20 s: standstill, the drive to 4.4 m/s, the throttle worked
    in DRIVE to the end (no brake, no cruise: the steady-speed rule engages it later)."""
    out = tmp_path_factory.mktemp("ride") / "run"
    assert main(["sil", "--duration", "20", "--out", str(out), "--no-progress", "--no-plot"]) == 0
    return out


def summary(out):
    return json.loads((out / "summary.json").read_text())


def test_a_runs_signals_csv_replays_close_to_its_commands_away_from_the_levers_steps(
        sil_ride, tmp_path):
    """signals.csv is a bench CSV in physical units at 100 Hz, each row held until the next
    (five control periods). The replayed firmware follows the recorded inputs: each replayed
    command lies between the recorded commands of its row and the next (the replayed current
    ramps from period to period where the recorded one is a sample every 10 ms), within
    0.05 A: the ride's firmware read noisy counts, the replay the rows' noise-free ones, and
    that moves a current by a few of the DBC's 0.01 A steps. Except for one RIDER_INPUT cycle
    (firmware.rider_cycle_steps periods) from a row whose throttle or brake differs from the
    row before: a row carries the lever from its instant, and the replay's RIDER_INPUT
    reaches the firmware up to one cycle before the ride's did, so where the rider steps the
    throttle (15.88 s and 18.99 s of this ride) the replayed command runs a cycle ahead, out
    of the band by tenths of an ampere; that is where the largest difference is. The ride has
    no cruise in these 20 s, so this says nothing of cruise (whose PI on the measured speed
    the replay cannot close through the plant)."""
    from firmware import states
    from firmware.config import FirmwareConfig

    noise_a = 0.05
    cycle = FirmwareConfig().rider_cycle_steps
    out = tmp_path / "replay"
    assert main(["replay", str(sil_ride / "signals.csv"), "--out", str(out),
                 "--no-progress"]) == 0
    s = summary(out)
    assert s["kind"] == "bench CSV" and s["commands_compared"] == s["steps"] > 9900
    assert s["fault_bits_seen"] == 0 and s["faults_seen"] == [] and s["unread_columns"] == []
    with (sil_ride / "signals.csv").open() as f:
        recorded = list(csv.DictReader(f))
    with (out / "replay.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert states.CRUISE not in {int(r["state"]) for r in recorded + rows}
    period_s = summary(sil_ride)["control_period_s"]
    starts = [round(float(r["t_s"]) / period_s) for r in recorded]  # each row's first step
    lever_steps = {starts[j] for j in range(1, len(recorded))
                   if (recorded[j]["throttle"], recorded[j]["brake"])
                   != (recorded[j - 1]["throttle"], recorded[j - 1]["brake"])}
    checked, outside, largest = 0, [], (0.0, False)
    j = 0
    for k, row in enumerate(rows):
        while j + 1 < len(starts) and starts[j + 1] <= k:
            j += 1
        later = rows[min(len(rows) - 1, starts[min(j + 1, len(starts) - 1)])]  # the next row's
        at_a_lever_step = starts[j] in lever_steps and k - starts[j] < cycle
        checked += not at_a_lever_step
        for name in ("motor_current_cmd_a", "supercap_current_cmd_a"):
            replayed = float(row[name])
            band = (float(row[f"recorded_{name}"]), float(later[f"recorded_{name}"]))
            inside = min(band) - noise_a <= replayed <= max(band) + noise_a
            if not at_a_lever_step:
                assert inside, (row["t_s"], name, replayed, band)
            elif not inside:
                outside.append(row["t_s"])
            largest = max(largest, (abs(replayed - band[0]), at_a_lever_step))
    assert checked > len(rows) // 2  # most steps are checked: the throttle is often held
    assert outside  # and the steps left out are those that leave the band
    assert s["max_current_difference_a"] == pytest.approx(largest[0]) and largest[1]
    for name in ("replay.csv", "bus.log", "replay.png"):
        assert (out / name).stat().st_size > 0


def test_a_replay_png_that_cannot_be_written_is_said_in_the_summary_and_the_printout(
        sil_ride, tmp_path, monkeypatch, capsys):
    """A disk that fills up with replay.png, the last file written: the error was kept only in
    the returned summary (summary.json and the printout said nothing; the wrote line just left
    replay.png out). The replay and its recordings are whole, so it stays completed (exit 0)
    and summary.json's notes and the printout say which file failed and why."""
    import errno

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "x.tmp"))

    monkeypatch.setattr("hil.replay.write_plot", full)
    out = tmp_path / "replay"
    assert main(["replay", str(sil_ride / "signals.csv"), "--duration", "2", "--out", str(out),
                 "--no-progress"]) == 0  # (2 s of the 20 s: the plot is tried all the same)
    note = f"replay.png not written: {out / 'replay.png'}: No space left on device"
    s = summary(out)
    assert s["status"] == "completed" and s["notes"] == [note]
    printed = capsys.readouterr().out.splitlines()
    assert f"  note      {note}" in printed and "replay.png" not in printed[-1]


def test_raw_counts_go_to_the_firmware_as_they_are(tmp_path):
    """A bench log in ADC counts at 6.144 V full scale: 0 A on both ACS712s (2.5 V: 833),
    40 V on both dividers (battery 256/2456: 1390; bank 200/2400: 1111), a stopped wheel and
    released levers: the firmware arms (INIT -> IDLE) and commands no current."""
    csv_path = tmp_path / "bench.csv"
    rows = [COUNTS_HEADER] + [f"{t / 10:.1f},833,1390,1111,833,65535,662,662" for t in range(11)]
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["commands_compared"] == 0 and s["fault_bits_seen"] == 0 and s["steps"] == 501
    lines = (out / "replay.csv").read_text().splitlines()
    last = dict(zip(lines[0].split(","), lines[-1].split(",")))
    assert last["state"] == "1" and float(last["motor_current_cmd_a"]) == 0.0


@pytest.mark.parametrize("name, text, fragment", [
    ("bench.csv", COUNTS_HEADER + "\n0,825,542,542,825,65535,662,662\n"
                                  "0.1,825,5x2,542,825,65535,662,662\n",
     "bench.csv:3: field battery_voltage_counts: '5x2' is not a number"),
    ("bench.csv", "t_s,speed_mps\n0,1\n", "bench.csv:1: no bus current column"),
    ("bench.csv", COUNTS_HEADER + "\n0.2,825,542,542,825,65535,662,662\n"
                                  "0.1,825,542,542,825,65535,662,662\n",
     "bench.csv:3: field t_s: 0.1 does not increase"),
    ("bench.csv", COUNTS_HEADER + "\n0,825,542\n", "bench.csv:2: 3 fields, the header has 8"),
    ("bus.log", "(0.000000) can0 110#0011223344\n\nthis is not a candump line\n",
     "bus.log:3: not a readable bus log"),
    ("bus.log", "(0.000000) can0 120#00112233\n", "bus.log: no SENSOR_ADC frame in it"),
    ("bus.log", "(0.000000) can0 100##\n", "bus.log:1: field data: '#' is not hex bytes"),
    ("bus.blf", "not a binary logging file at all", "bus.blf"),
    ("bench.csv", COUNTS_HEADER + "\n0,833,99999,1111,833,65535,662,662\n",
     "bench.csv:2: field battery_voltage_counts: '99999' is not a whole number within 0..2047"),
    ("bench.csv", "t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a,"
                  "speed_mps,throttle,brake\n0,0,40,40,0,0,7,0\n",
     "bench.csv:2: field throttle: '7' is not a number within 0..1"),
    ("bench.csv", COUNTS_HEADER + ",motor_current_cmd_a\n0,833,1390,1111,833,65535,662,662,0\n",
     "bench.csv:1: recorded commands need all of"),
])
def test_a_bad_recording_exits_2_naming_line_and_field_and_writes_nothing(tmp_path, capsys, name,
                                                                          text, fragment):
    recording = tmp_path / name
    recording.write_text(text)
    out = tmp_path / "replay"
    assert main(["replay", str(recording), "--out", str(out), "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.fixture(scope="module")
def virtual_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("virtual") / "run"
    assert main(["run", "--interface", "virtual", "--duration", "5", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    return out


def test_a_bus_log_replays_over_udp_multicast_to_a_firmware_process(virtual_run, tmp_path,
                                                                     capsys):
    """Over a real bus the recording is played in lock-step to a firmware node in its own
    process; its answers are the recorded ones, byte for byte."""
    out = tmp_path / "replay"
    assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                 "--check", "--out", str(out), "--no-progress"]) == 0
    assert "bus.log, replay.png, firmware.json)" in capsys.readouterr().out
    s = summary(out)
    assert s["firmware"].startswith("a node process") and s["status"] == "completed"
    assert s["steps"] == s["commands_byte_identical"] == 2500
    # every recorded FW_STATUS (one per 10 periods: 100 Hz) matched, state and fault bits
    assert s["status_compared"] == 250 and s["status_differing"] == 0
    fw = s["firmware_report"]
    assert fw["pid"] != os.getpid() and fw["link"]["crc_errors"] == 0 and fw["steps"] == 2500
    assert s["link"]["sent"] == fw["link"]["received"]  # the replay's START and STOP in both
    assert (out / "firmware.json").is_file()


def test_a_firmware_node_that_cannot_be_started_leaves_no_output(virtual_run, tmp_path,
                                                                 monkeypatch, capsys,
                                                                 udp_multicast_channel):
    """A firmware node's python that cannot be run (permission denied) left a failed
    summary.json, an empty replay.csv and bus.log in --out: as for `run`, a failed start is now
    one error line, exit 1, and no output (a new folder is not left, an empty one stays empty)."""
    from hil import node_procs

    python = tmp_path / "python"
    python.write_text("not an executable\n")
    python.chmod(0o644)
    monkeypatch.setattr(node_procs.sys, "executable", str(python))
    new, empty = tmp_path / "new" / "replay", tmp_path / "empty"
    empty.mkdir()
    for out in (new, empty):
        assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                     "--channel", udp_multicast_channel, "--out", str(out),
                     "--no-progress", "--no-plot"]) == 1
        captured = capsys.readouterr()
        assert captured.err.splitlines()[-1] == (
            f"regen-hil: error: {python}: cannot start a node process: Permission denied"), \
            captured.err
        assert captured.out == ""
    assert not (tmp_path / "new").exists()
    assert list(empty.iterdir()) == []


def test_a_bus_log_replays_to_a_firmware_already_on_the_bus(virtual_run, tmp_path,
                                                           udp_multicast_channel, capsys):
    """--external-firmware: a firmware node started on its own (as another tool or a real
    controller would be) answers the replay byte for byte, and the replay's STOP ends it."""
    import subprocess
    import sys

    channel = udp_multicast_channel
    node = subprocess.Popen([sys.executable, "-m", "hil", "node", "firmware", "--interface",
                             "udp_multicast", "--channel", channel, "--wait-start"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert node.stdout.readline().startswith("READY ")
        out = tmp_path / "replay"
        assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                     "--channel", channel, "--external-firmware", "--check", "--out", str(out),
                     "--no-progress", "--no-plot"]) == 0
        s = summary(out)
        assert s["firmware"].startswith("on the bus already") and s["status"] == "completed"
        assert s["steps"] == s["commands_byte_identical"] == 2500
        # its fault bits are only what its FW_STATUS say: the printout says so
        assert s["faults_from"] == "FW_STATUS" and s["fault_steps"] is None
        assert ("fault bits seen 0x000 in its FW_STATUS (an external firmware's only report"
                in capsys.readouterr().out)
        assert node.wait(timeout=30) == 0  # HIL_CTRL STOP ended the node
    finally:
        if node.poll() is None:
            node.kill()
        node.communicate(timeout=10)


def test_a_recorded_fw_status_the_firmware_no_longer_sends_fails_the_check(virtual_run,
                                                                          tmp_path, capsys):
    """State and fault bits are compared too: one recorded FW_STATUS altered to say DRIVE with
    an over-voltage fault (its CRC made good again) is the one difference --check finds,
    though every command agrees, and replay.csv shows it against the replayed status."""
    from firmware import e2e, faults, states
    from hil import codec as C

    codec = C.Codec()
    status_id = codec.ids[C.FW_STATUS]
    lines = (virtual_run / "bus.log").read_text().splitlines()
    hits = [i for i, line in enumerate(lines) if f" {status_id:03X}#" in line]
    i = hits[100]
    head, rest = lines[i].rsplit("#", 1)
    data, direction = rest.split()  # python-can's candump: "... 200#B4000000009A4E R"
    payload = bytearray(bytes.fromhex(data))
    msg = codec.messages[C.FW_STATUS]
    values = msg.decode(bytes(payload), decode_choices=False)
    was = values["State"]
    assert values["FaultBits"] == 0
    values.update(State=states.DRIVE, FaultBits=faults.BATTERY_OVERVOLTAGE)
    payload = bytearray(msg.encode(values))
    e2e.protect(status_id, payload, e2e.counter_of(payload))
    lines[i] = f"{head}#{payload.hex().upper()} {direction}"
    log = tmp_path / "edited.log"
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--scenario", "m365-urban", "--check", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 1
    s = summary(out)
    assert s["status"] == "completed" and s["commands_differing"] == 0
    assert s["status_compared"] == 250 and s["status_differing"] == 1
    assert s["fields"]["fault_bits"]["differing"] == 1
    state_differs = s["fields"]["state"]["differing"]
    assert state_differs == (0 if was == states.DRIVE else 1)
    text = capsys.readouterr().out
    assert "status    249 of 250 recorded FW_STATUS agree (state, fault bits)" in text
    with (out / "replay.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["recorded_fault_bits"] not in ("", "0")]
    assert len(rows) == 1 and int(rows[0]["recorded_fault_bits"]) == faults.BATTERY_OVERVOLTAGE
    assert int(rows[0]["fault_bits"]) == 0 and rows[0]["match"] == "1"


def test_a_firmware_on_the_bus_that_refuses_the_replays_start_ends_it_at_once(
        virtual_run, tmp_path, udp_multicast_channel, capsys):
    """A firmware already on the bus that runs real time refuses a lock-step replay's START:
    the replay fails with the firmware's reason in one line (before, it waited 10 s for an
    ESC_CMD that could not come and failed as a firmware that never answered)."""
    import subprocess
    import sys
    channel = udp_multicast_channel
    node = subprocess.Popen([sys.executable, "-m", "hil", "node", "firmware", "--interface",
                             "udp_multicast", "--channel", channel, "--mode", "realtime",
                             "--wait-start"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert node.stdout.readline().startswith("READY ")
        out = tmp_path / "replay"
        assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                     "--channel", channel, "--external-firmware", "--out", str(out),
                     "--no-progress", "--no-plot"]) == 1
        s = summary(out)
        assert s["status"] == ("failed: the firmware refused HIL_CTRL START: it runs realtime "
                               "mode, this replay lockstep (start both sides with the same "
                               "--mode)")
        assert s["steps"] == 0 and s["commands_compared"] == 0
        assert "none compared: the firmware refused the replay's HIL_CTRL START" in (
            capsys.readouterr().out)
        assert node.wait(timeout=30) == 1  # the node said no, and ended
    finally:
        if node.poll() is None:
            node.kill()
        node.communicate(timeout=10)


def test_a_firmware_that_never_answers_is_said_so_with_how_to_start_one(tmp_path):
    from hil.replay import format_summary

    (tmp_path / "summary.json").write_text("{}")
    text = format_summary({
        "recording": "bus.log", "kind": "bus log", "vehicle": "m365-bench",
        "status": "failed: no ESC_CMD from the firmware within 10 s at step 0",
        "firmware": "on the bus already, over udp_multicast channel 239.255.1.2@40000, lockstep",
        "interface": "udp_multicast", "channel": "239.255.1.2@40000", "external_firmware": True,
        "steps": 0, "duration_s": 0.0, "fault_bits_seen": 0,
        "link": {"crc_errors": 0, "counter_jumps": 0}, "commands_compared": 0,
        "steps_unanswered": 0, "deadline_misses": 0}, tmp_path)
    assert "none compared: the firmware never answered" in text
    assert ("regen-hil node firmware --interface udp_multicast --channel 239.255.1.2@40000 "
            "--wait-start") in text
    assert text.rstrip().endswith("(summary.json)")  # only what was written


# The firmware's receive supervision widened for the real-time replay below: its 4 ms input
# timeouts and counter checks trip on a shared machine's scheduling stalls (hundreds of missed
# 2 ms deadlines in 5 s), and a fault while the throttle is open leaves it in INIT (the safe-start
# interlock) for the rest of the drive, commanding 0 A: measured with the defaults, 2 % of the
# recording's non-zero commands were reproduced. What is checked here is the replay, not the
# firmware's supervision (test_controller_safety pins that).
REALTIME_TOLERANT = ["--set", "firmware.adc_timeout_steps=100",
                     "--set", "firmware.wheel_timeout_steps=100",
                     "--set", "firmware.rider_timeout_margin_s=0.2",
                     "--set", "firmware.e2e_max_counter_delta=14",
                     "--set", "firmware.comm_fault_resume_s=200"]


def test_a_realtime_replay_paces_the_recording_and_compares_the_latest_command(virtual_run,
                                                                              tmp_path):
    """The whole 5 s recording on the wall clock. Its first 3.1 s are a standstill (0 A
    recorded, which any replay matches, however broken); from 3.1 s the rider drives, 0 to
    25 A. On those commanded periods the replayed command must be within 1 A of the recorded
    one on at least 60 % of them.

    Measured, 29 runs on this 2-core machine loaded by other suites (load 1.8..4.5): a correct
    replay 78..100 % (less where a stall of the firmware node lets it lag 0.1..0.2 s for a
    while; agreement within 0.051 A, as replay then compared, only 47..99 %, and equal raw
    values at the DBC's 0.01 A can only be fewer: the firmware's clock floats
    against the replay's by a few periods, and one period of the throttle ramp is 0.06 A).
    Broken replays (scratch breaks of hil/replay.py and hil/loops.py): the first answer kept
    instead of the latest, 1 %; each period paired with the recorded command 50 periods
    (0.1 s) away, 37 % (up to 48 % re-pairing the rows of loaded runs), 100 away, 27 %; not
    paced (done in 3.3 s), 29 %. The test before passed all of these: it replayed only the
    first 3 s, the standstill, and asked half of the periods to match. Not told apart: a
    pairing off by up to a few tens of periods (25: 60..86 %), real time's own float; the
    lock-step replays above, byte for byte, catch any offset."""
    out = tmp_path / "replay"
    started = time.monotonic()
    assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                 "--mode", "realtime", *REALTIME_TOLERANT, "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    wall_s = time.monotonic() - started
    s = summary(out)
    assert s["status"] == "completed" and s["steps"] == 2500 and "realtime" in s["firmware"]
    assert wall_s >= 5.0  # paced: 2500 periods of 2 ms on the wall clock, however loaded
    assert s["commands_compared"] == s["steps"] - s["steps_unanswered"]
    with (out / "replay.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["match"] != ""]  # the compared periods
    assert s["commands_matching"] == sum(r["match"] == "1" for r in rows)
    # A firmware node starved of CPU for long works through a backlog of old frames: its
    # answers are then to inputs up to seconds old, and it is still answering once the replay
    # has ended (the STOP waits behind that backlog). That is no real time to judge a replay
    # by. Seen with the machine overloaded (a CPU hog beside the other helpers' suites): 182 to
    # 2338 frames, and then under 10 % of the commands within 1 A; otherwise 0..34.
    # The replay's own side falls behind the same way: on this machine under the suite's two
    # workers plus this test, 10 replays missed 61..304 of their 2500 deadlines and matched
    # 100 %, or 1773..2283 (running the missed periods back to back) and matched 1..28 %, the
    # firmware then 200..2250 frames behind; one such run in a full suite had fewer than 100
    # frames unheard and failed at 24 %. Either way the wall clock was not kept.
    unheard = s["firmware_report"]["link"]["sent"] - s["link"]["received"]
    # A stall of the replay just after START runs its missed periods back to back, before
    # the firmware could answer them: they count as unanswered.
    if (unheard > 100 or s["deadline_misses"] > 0.2 * s["steps"]
            or s["steps_unanswered"] > 100):
        # Reported as an expected failure, not a skip: the ride and its bookkeeping above were
        # checked, only the commands' agreement cannot be judged.
        pytest.xfail(f"the replay missed {s['deadline_misses']} of {s['steps']} deadlines, "
                    f"{s['steps_unanswered']} periods went unanswered and the firmware node ran "
                    f"behind the wall clock ({unheard} of its frames came after the replay "
                    "ended): too loaded a machine to compare commands")
    assert s["commands_compared"] > 2400
    commanded = [(float(r["motor_current_cmd_a"]), float(r["recorded_motor_current_cmd_a"]))
                 for r in rows if abs(float(r["recorded_motor_current_cmd_a"])) > 0.5]
    assert len(commanded) > 900  # the drive, not only the standstill
    close = sum(abs(replayed - recorded) <= 1.0 for replayed, recorded in commanded)
    assert close >= 0.6 * len(commanded), f"{close} of {len(commanded)} within 1 A"


def test_bus_options_need_an_interface(tmp_path, capsys):
    """Refused before anything else is said: in a run folder it first printed "replaying into
    the firmware of scenario ..." as if it would."""
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(COUNTS_HEADER + "\n0,833,1390,1111,833,65535,662,662\n")
    (tmp_path / "summary.json").write_text('{"scenario": "m365-urban"}')
    assert main(["replay", str(csv_path), "--mode", "realtime", "--out",
                 str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "regen-hil: error: --external-firmware, --mode and --channel need --interface (the bus "
        "to replay on)"]
    assert not (tmp_path / "r").exists()


def test_a_misspelt_optional_column_is_named_as_not_read(tmp_path, capsys):
    """Extra columns are welcome, but a misspelt optional one (here the edge count and the
    speed target) was dropped without a word; an unrelated column is still not mentioned."""
    csv_path = tmp_path / "bench.csv"
    rows = [COUNTS_HEADER + ",hall_edge,Speed_Target_mps,esp32_temp_c"] + \
        [f"{t / 10:.1f},833,1390,1111,833,65535,662,662,0,0,30" for t in range(11)]
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    assert summary(out)["unread_columns"] == ["hall_edge (did you mean hall_edges?)",
                                              "Speed_Target_mps (did you mean speed_target_mps?)"]
    assert "  columns   not read: hall_edge (did you mean hall_edges?), Speed_Target_mps " \
        "(did you mean speed_target_mps?)\n" in capsys.readouterr().out


def test_a_bench_clock_that_does_not_start_at_zero_is_read_from_its_first_row(tmp_path):
    """An ESP32 logs time since boot: the replay starts at the first row, not at t = 0."""
    csv_path = tmp_path / "bench.csv"
    rows = [COUNTS_HEADER] + [f"{1000 + t / 10:.1f},833,1390,1111,833,65535,662,662"
                              for t in range(11)]
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    assert summary(out)["steps"] == 501


def test_a_bench_clock_far_from_zero_replays_as_one_from_zero(tmp_path):
    """Time since boot (3 days) or Unix time: the rows are as far apart as the file says, so
    the replay is the same whatever the clock's offset (a float subtraction of 1.8e9 s was
    off by 2e-7 s: a period dropped, rows replayed a period late)."""
    header = "t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a," \
             "speed_mps,throttle,brake"
    replayed = []
    for offset in (0.0, 259200.0, 1798126224.123):
        rows = [header]
        for i in range(500):
            t = i * 0.002
            throttle, speed = (0, 0) if t < 0.2 else (min(0.5, t - 0.2), 2 * (t - 0.2))
            rows.append(f"{t + offset:.4f},1.0,39.0,39.0,0,{speed:.3f},{throttle:.3f},0")
        csv_path = tmp_path / f"bench-{offset:.0f}.csv"
        csv_path.write_text("\n".join(rows) + "\n")
        out = tmp_path / f"replay-{offset:.0f}"
        assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
        assert summary(out)["steps"] == 500
        replayed.append((out / "replay.csv").read_text())
    assert replayed[1] == replayed[0] and replayed[2] == replayed[0]


def test_a_target_speed_runs_signals_csv_replays_with_its_speed_target(tmp_path):
    """signals.csv's target_speed_mps is the profile; for a target-speed scenario (named by
    the run's summary.json) it went out as SPEED_TARGET frames, and the replay sends it too.
    Without it the firmware's speed loop has nothing to track and the commands differ widely."""
    ride = tmp_path / "ride"
    # 6 s: the speed loop's first climb, from 3 s; the figures are 12 s's (1.11 A with the
    # target, 29.0 A without, from 3.02 s)
    assert main(["sil", "--scenario", "m365-target-speed", "--duration", "6", "--out",
                 str(ride), "--no-progress", "--no-plot"]) == 0
    out, plain = tmp_path / "replay", tmp_path / "plain"
    assert main(["replay", str(ride / "signals.csv"), "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    assert main(["replay", str(ride / "signals.csv"), "--scenario", "m365-urban", "--out",
                 str(plain), "--no-progress", "--no-plot"]) == 0
    with_target, without = summary(out), summary(plain)
    assert with_target["max_current_difference_a"] < 3.0  # close: the ride's noise is not in it
    assert without["max_current_difference_a"] > 10.0


def test_a_run_from_a_scenario_file_replays_into_that_scenarios_firmware(tmp_path):
    """The summary keeps where the scenario came from, not just its name (which a file may
    share with a built-in)."""
    scenario = tmp_path / "mine.toml"
    scenario.write_text('name = "m365-urban"\nprofile = "m365-urban"\n'
                        '[set]\n"firmware.max_drive_current_a" = 20.0\n')
    ride = tmp_path / "ride"
    assert main(["run", "--interface", "virtual", "--scenario", str(scenario), "--duration", "6",
                 "--out", str(ride), "--no-progress", "--no-plot"]) == 0
    out = tmp_path / "replay"
    assert main(["replay", str(ride / "bus.log"), "--check", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    assert summary(out)["scenario_ref"] == str(scenario.resolve())


def test_malformed_frames_in_a_log_go_to_the_firmware_but_trigger_and_answer_nothing(
        virtual_run, tmp_path):
    """A short SENSOR_ADC or ESC_CMD in a capture: the firmware ignores it as on the bus; it
    is no step and no recorded answer, and the rest replays as recorded."""
    lines = (virtual_run / "bus.log").read_text().splitlines()
    bad = [ln.split("#")[0] + "#00" if ("110#" in ln or "100#" in ln) and i in (200, 201, 202)
           else ln for i, ln in enumerate(lines)]
    assert bad != lines
    log = tmp_path / "bus.log"
    log.write_text("\n".join(bad) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--scenario", "m365-urban", "--out", str(out),
                 "--no-progress", "--no-plot"]) in (0, 1)
    s = summary(out)
    assert s["status"] == "completed" and 2490 <= s["steps"] < 2500


@pytest.mark.parametrize("args, fragment", [
    (["--duration", "nan"], "--duration nan: duration must be a positive number"),
    # It replayed one step and exited 0, where sil refuses it.
    (["--duration", "0.001"], "--duration 0.001: shorter than one step of this replay (0.002 s, "
                              "the firmware's control_period_s)"),
    (["--channel", "vcan0"], "need --interface"),
    (["--interface", "virtual", "--external-firmware"], "nothing outside this process"),
])
def test_bad_replay_options_exit_2_and_write_nothing(tmp_path, capsys, args, fragment):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(COUNTS_HEADER + "\n0,833,1390,1111,833,65535,662,662\n")
    out = tmp_path / "r"
    assert main(["replay", str(csv_path), *args, "--out", str(out), "--no-progress",
                 "--no-plot"]) == 2
    assert fragment in capsys.readouterr().err
    assert not out.exists()


def test_a_folder_given_as_the_recording_is_named_as_a_folder(tmp_path, capsys):
    """A run folder (or bus.log/ made a folder) in the recording's place was "no such
    recording", as if it did not exist."""
    folder = tmp_path / "bus.log"
    folder.mkdir()
    out = tmp_path / "r"
    assert main(["replay", str(folder), "--out", str(out), "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"regen-hil: error: {folder}: is a folder, not a recording: give a bus log "
                   "(.log, .asc, .blf) or a bench CSV (.csv)")
    assert not out.exists()
    assert main(["replay", str(tmp_path / "nope.log"), "--out", str(out), "--no-progress",
                 "--no-plot"]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_check_with_nothing_recorded_to_compare_fails(tmp_path, capsys):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(COUNTS_HEADER + "\n0,833,1390,1111,833,65535,662,662\n")
    assert main(["replay", str(csv_path), "--check", "--out", str(tmp_path / "r"),
                 "--no-progress", "--no-plot"]) == 1
    assert "no commands to compare" in capsys.readouterr().err


@pytest.fixture(scope="module")
def sil_bus_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("ride") / "run"
    assert main(["sil", "--duration", "2", "--bus-log", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    return out / "bus.log"


def test_the_comparison_names_the_field_that_differs(sil_bus_log, tmp_path, capsys):
    """The switched split mode changes only SupercapSwitch: the summary says so, per field,
    where it used to read "largest 0.00 A" alone, and replay.png draws the switch."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--set", "firmware.split_mode=switched",
                 "--out", str(out), "--no-progress", "--no-plot"]) == 0
    printed = capsys.readouterr().out
    s = summary(out)
    fields = s["fields"]
    assert set(fields) == {"motor_current_cmd_a", "supercap_switch", "supercap_current_cmd_a",
                           "brake_light", "state", "fault_bits"}
    commands = [f for name, f in fields.items() if name not in ("state", "fault_bits")]
    assert all(f["compared"] == s["commands_compared"] == s["steps"] for f in commands)
    # FW_STATUS goes out every 10th period: those are compared, and agree
    assert fields["state"]["compared"] == s["status_compared"] == s["steps"] // 10
    switch = fields["supercap_switch"]
    assert switch["differing"] == s["commands_differing"] > 0
    assert switch["first_difference_s"] == s["first_difference_s"]
    # times to the microsecond, as replay.csv has them (not 0.0004200935363769531)
    assert s["first_difference_s"] == round(s["first_difference_s"], 6) > 0
    assert all(fields[n]["differing"] == 0 and fields[n]["first_difference_s"] is None
               for n in ("motor_current_cmd_a", "supercap_current_cmd_a", "brake_light",
                         "state", "fault_bits"))
    # printed to 0.1 ms: a difference in the first period read "from 0.000 s", the start
    assert switch["first_difference_s"] == 0.00042
    assert f"  differ    supercap switch {switch['differing']} (from 0.0004 s)" in printed
    assert "motor current" not in printed.split("  differ")[1]
    with (out / "replay.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sum(r["supercap_switch"] != r["recorded_supercap_switch"] for r in rows) \
        == switch["differing"]


def test_recorded_inputs_failing_e2e_are_shown(sil_bus_log, tmp_path, capsys):
    """The firmware's CRC errors on the recorded inputs are in the one-screen summary (they
    were only in firmware_report.link), with a hint when most inputs fail."""
    lines = sil_bus_log.read_text().splitlines()
    for i, line in enumerate(lines):  # flip the CRC byte of every plant-side input
        head, sep, data = line.partition("#")
        if sep and head.split()[-1] in ("110", "120", "130"):
            lines[i] = f"{head}#{int(data[:2], 16) ^ 0xFF:02X}{data[2:]}"
    bad = tmp_path / "bad.log"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(bad), "--scenario", "m365-urban", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    printed = capsys.readouterr().out
    inputs = summary(out)["inputs_e2e"]
    assert inputs["received"] > 0 and inputs["crc_errors"] == inputs["received"]
    assert (f"recorded inputs {inputs['crc_errors']} CRC / {inputs['counter_jumps']} counter "
            f"of {inputs['received']}") in printed
    assert "most recorded inputs fail their CRC" in printed


def test_ctrl_c_while_the_recording_is_checked_ends_as_an_interrupted_replay(tmp_path):
    """A long log takes seconds to check before the first step; Ctrl-C then used to escape
    replay() (exit 130, no summary.json, an empty output folder)."""
    import signal
    import subprocess
    import sys

    lines = []
    for k in range(100_000):  # 200 s of periods: checking it takes several seconds
        lines += [f"({k * 0.002:.6f}) can0 120#0D00FFFF00", f"({k * 0.002 + 0.0002:.6f}) can0 "
                  "110#5F004133564F1434"]
    log = tmp_path / "long.log"
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "replay"
    proc = subprocess.Popen([sys.executable, "-m", "hil", "replay", str(log), "--scenario",
                             "m365-urban", "--out", str(out), "--no-progress", "--no-plot"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while not out.is_dir():  # made just before the check starts
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    printed, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    s = summary(out)
    assert s["status"] == "interrupted" and s["steps"] == 0
    assert "interrupted while checking the recording" in printed
    assert sorted(os.listdir(out)) == ["summary.json"]  # nothing half-written beside it


def test_each_command_field_is_compared_to_the_dbc_resolution(tmp_path, monkeypatch, capsys):
    """A bench CSV's recorded commands against a firmware that, armed at a standstill, commands
    0 A and 0 A with the bank switch closed: 0.004 A off agrees (quantised to the DBC's 0.01 A,
    as the encoder would send it, it is 0 A), 0.01 A off does not (one raw step; it agreed while
    the tolerance was 0.051 A); a bank current 1 A off differs on its own, and is the largest
    difference."""
    monkeypatch.setattr("hil.replay.write_plot", lambda *args, **kwargs: None)
    header = COUNTS_HEADER + ",motor_current_cmd_a,supercap_switch,supercap_current_cmd_a"
    recorded = ["0.004,1,0"] * 3 + ["0.01,1,0"] * 3 + ["0,1,1.0"] * 4
    rows = [header] + [f"{k * 0.002:.3f},833,1390,1111,833,65535,662,662,{cmd}"
                       for k, cmd in enumerate(recorded)]
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    printed = capsys.readouterr().out
    with (out / "replay.csv").open() as f:
        replayed = list(csv.DictReader(f))
    assert [(float(r["motor_current_cmd_a"]), r["supercap_switch"],
             float(r["supercap_current_cmd_a"])) for r in replayed] == [(0.0, "1", 0.0)] * 10
    s = summary(out)
    assert (s["steps"], s["commands_compared"], s["commands_matching"]) == (10, 10, 3)
    fields = s["fields"]
    assert (fields["motor_current_cmd_a"]["differing"],
            fields["motor_current_cmd_a"]["first_difference_s"]) == (3, pytest.approx(0.006))
    assert (fields["supercap_current_cmd_a"]["differing"],
            fields["supercap_current_cmd_a"]["first_difference_s"]) == (4, pytest.approx(0.012))
    assert fields["supercap_switch"]["differing"] == 0
    assert s["first_difference_s"] == pytest.approx(0.006)
    assert s["max_current_difference_a"] == pytest.approx(1.0)
    assert "largest 1.00 A" in printed and "bank current 4 (from 0.0120 s)" in printed


def test_a_command_one_raw_step_off_differs_and_fails_the_check(sil_bus_log, tmp_path, capsys):
    """A recorded ESC_CMD whose motor current is one of the DBC's 0.01 A steps above the
    firmware's: --check passed it while commands agreed within 0.051 A (a firmware's 25.04 A
    limit in place of 25 A agreed on every command, 5498 of them up to 0.04 A off). Equal means
    equal raw values: it differs, --check exits 1, and the largest difference is 0.01 A, not
    0.010000000000000009."""
    from hil import codec as C

    log = signal_edited_log(sil_bus_log, tmp_path, C.ESC_CMD, 600, "MotorCurrentCmd",
                            lambda amps: amps + 0.01)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--check", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 1
    s = summary(out)
    assert (s["commands_compared"], s["commands_matching"], s["commands_byte_identical"]) \
        == (1000, 999, 999)
    assert s["fields"]["motor_current_cmd_a"]["differing"] == 1
    assert s["max_current_difference_a"] == 0.01
    with (out / "replay.csv").open() as f:
        row = list(csv.DictReader(f))[600]
    assert row["match"] == "0"
    assert f"first difference at {float(row['t_s']):.4f} s, largest 0.01 A" \
        in capsys.readouterr().out


def test_ctrl_c_mid_replay_keeps_the_firmwares_counts(sil_bus_log, tmp_path):
    """Ctrl-C (a KeyboardInterrupt, here from the progress callback) in the middle of an
    in-process replay: the summary still has the firmware's report and the E2E counts of the
    recorded inputs it took (they were null: "recorded inputs not known")."""
    from hil.replay import format_summary, replay
    from hil.scenario import load_scenario

    def progress(done, total):
        if done >= 300:
            raise KeyboardInterrupt

    out = tmp_path / "replay"
    out.mkdir()
    s = replay(sil_bus_log, load_scenario("m365-urban"), out, progress)
    assert s["status"] == "interrupted" and 300 <= s["steps"] < 1000
    assert s["firmware_report"]["steps"] >= s["steps"]
    assert s["inputs_e2e"]["received"] > 0 and s["inputs_e2e"]["crc_errors"] == 0
    assert "recorded inputs 0 CRC / 0 counter of" in format_summary(s, out)
    assert summary(out)["inputs_e2e"] == s["inputs_e2e"]


@pytest.mark.parametrize("recording,assignment,fragment", [
    ("bus.log", "plant.sensors.supply_v=5.1", "a bus log's replay reads no plant.* parameter"),
    ("signals.csv", "plant.vehicle.rider_mass_kg=90", "of the plant, a bench CSV's physical "
     "values read only the sensor chain (plant.sensors.*")])
def test_a_plant_parameter_the_replay_never_reads_is_refused(sil_bus_log, tmp_path, capsys,
                                                             recording, assignment, fragment):
    """Both were accepted and changed nothing: the replay runs the firmware alone."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log.parent / recording), "--set", assignment, "--out", str(out),
                 "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--set {assignment}: " in err[0] and fragment in err[0]
    assert not out.exists()


def test_a_runs_own_plant_overrides_and_a_bench_csvs_sensor_chain_are_replayed(tmp_path):
    """The run's summary.json may set the plant (its ride read it); a bench CSV's physical
    values go through plant.sensors, so --set may change them: with another battery divider
    the SENSOR_ADC frames the replay sends carry other counts."""
    run = tmp_path / "run"
    assert main(["sil", "--duration", "3", "--set", "plant.vehicle.rider_mass_kg=90",
                 "--out", str(run), "--no-progress", "--no-plot", "--bus-log"]) == 0
    out = tmp_path / "log"
    assert main(["replay", str(run / "bus.log"), "--out", str(out), "--no-progress", "--no-plot",
                 "--check"]) == 0
    assert summary(out)["overrides"] == ["plant.vehicle.rider_mass_kg=90"]
    plain, changed = tmp_path / "plain", tmp_path / "changed"
    assert main(["replay", str(run / "signals.csv"), "--out", str(plain), "--no-progress",
                 "--no-plot"]) == 0
    assert main(["replay", str(run / "signals.csv"), "--out", str(changed), "--no-progress",
                 "--no-plot",
                 "--set", "plant.sensors.battery_divider_top_ohm=2300"]) == 0
    def adc_payloads(out):
        return [line.split()[2] for line in (out / "bus.log").read_text().splitlines()
                if line.split()[2].startswith("110#")]

    assert len(adc_payloads(plain)) > 1400 and adc_payloads(plain) != adc_payloads(changed)


def test_a_bad_set_of_the_users_own_gets_no_hint_about_the_recorded_scenario(sil_bus_log,
                                                                            tmp_path, capsys):
    """The hint "(the scenario .../summary.json names; give another with --scenario)" followed
    the user's own bad --set too, pointing away from the value at fault."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--set", "firmware.max_drive_current_a=-5",
                 "--out", str(out), "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("regen-hil: error: --set firmware.max_drive_current_a=-5: ")
    assert "summary.json names" not in err and not out.exists()


def test_a_recorded_scenario_that_no_longer_loads_is_named_with_how_to_give_another(
        sil_bus_log, tmp_path, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(sil_bus_log.parent, run)
    recorded = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**recorded, "scenario_ref": "gone-scenario"}))
    out = tmp_path / "replay"
    assert main(["replay", str(run / "bus.log"), "--out", str(out), "--no-progress",
                 "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "unknown scenario 'gone-scenario'" in err
    assert err.endswith(f"(the scenario {run / 'summary.json'} names; give another with "
                        "--scenario)")


def test_a_second_ctrl_c_while_the_replay_wraps_up_still_writes_its_summary(sil_bus_log,
                                                                          tmp_path,
                                                                          monkeypatch):
    """The first Ctrl-C stops the replay; a second one, as the replay closes its files and
    builds its summary, was raised there and left no summary.json."""
    import signal

    from hil import replay as replay_module
    from hil.scenario import load_scenario

    def progress(done, total):
        if done >= 300:
            raise KeyboardInterrupt

    build = replay_module._summary

    def impatient(*args, **kwargs):  # the user presses Ctrl-C again mid wrap-up
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # where an unprotected wrap-up takes it
        return build(*args, **kwargs)

    monkeypatch.setattr(replay_module, "_summary", impatient)
    out = tmp_path / "replay"
    out.mkdir()
    s = replay_module.replay(sil_bus_log, load_scenario("m365-urban"), out, progress)
    assert s["status"] == "interrupted"
    assert summary(out)["status"] == "interrupted" and summary(out)["steps"] == s["steps"]


def edited_log(log, tmp_path, drop=(), flip=()):
    """``log`` without the lines at ``drop`` and with the last data byte of those at ``flip``
    inverted, as ``edited.log`` (a capture that lost or garbled those frames)."""
    lines = log.read_text().splitlines()
    for i in flip:
        head, data = lines[i].rsplit("#", 1)
        payload, _, rest = data.partition(" ")
        lines[i] = f"{head}#{payload[:-2]}{int(payload[-2:], 16) ^ 0xFF:02X} {rest}".rstrip()
    out = tmp_path / "edited.log"
    out.write_text("\n".join(ln for i, ln in enumerate(lines) if i not in set(drop)) + "\n")
    return out


def frame_lines(log, name):
    from hil import codec as C

    frame_id = C.Codec().ids[name]
    return [i for i, ln in enumerate(log.read_text().splitlines()) if f" {frame_id:03X}#" in ln]


def signal_edited_log(log, tmp_path, message, k, signal, change):
    """A copy of candump ``log`` (tmp_path/edited.log) whose ``k``-th ``message`` frame has
    ``signal`` changed by ``change`` and its counter kept, re-encoded with a valid CRC."""
    from hil import codec as C

    codec = C.Codec()
    lines = log.read_text().splitlines()
    i = frame_lines(log, message)[k]
    head, data = lines[i].rsplit("#", 1)
    payload, _, rest = data.partition(" ")
    name, signals, _ok = codec.decode_signals(int(head.split()[-1], 16), bytes.fromhex(payload))
    counter = signals.pop(f"{message}_Counter")
    signals.pop(f"{message}_CRC")
    signals[signal] = change(signals[signal])
    lines[i] = f"{head}#{codec.encode(name, signals, counter)[1].hex().upper()} {rest}".rstrip()
    edited = tmp_path / "edited.log"
    edited.write_text("\n".join(lines) + "\n")
    return edited


def test_a_capture_that_lost_frames_pairs_each_status_with_the_replayed_one_of_its_place(
        sil_bus_log, tmp_path, capsys):
    """One SENSOR_ADC lost: the replayed firmware makes one step fewer, so from there on each
    of its FW_STATUS comes a period after the recorded one. Compared by period, every one of
    those differed in state and fault bits ("status 11 of 100 agree") though they are the same
    frames; paired by alive counter they agree. FW_STATUS frames lost too (one, and then 20 in
    a row: the 4-bit counter laps) leave the others in their places. Twelve SENSOR_ADC lost
    near the end put the last recorded status after the replayed firmware's last step:
    said so, and no failure of --check (the firmware made fewer steps, it did not go quiet)."""
    from hil import codec as C

    adc, status = frame_lines(sil_bus_log, C.SENSOR_ADC), frame_lines(sil_bus_log, C.FW_STATUS)
    # period 103 sends no status; the 20 lost statuses are periods 400..590
    drop = [adc[103], status[30], *status[40:60]]
    out = tmp_path / "replay"
    assert main(["replay", str(edited_log(sil_bus_log, tmp_path, drop)), "--check", "--out",
                 str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["steps"] == 999 and s["commands_differing"] == 0
    assert (s["status_compared"], s["status_differing"]) == (100 - 21, 0)
    assert s["status_shifted"] == 100 - 21 - 11  # all after period 103: statuses 11..99
    assert s["status_unpaired"] == s["status_after_end"] == 0
    assert s["fields"]["state"]["differing"] == s["fields"]["fault_bits"]["differing"] == 0
    assert "status    79 of 79 recorded FW_STATUS agree (state, fault bits); 68 a period " \
        "or more apart (paired by alive counter)" in capsys.readouterr().out
    out = tmp_path / "tail"
    # (every 8th period from 901: none of them one that sends a status)
    assert main(["replay", str(edited_log(sil_bus_log, tmp_path, adc[901:997:8])), "--check",
                 "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["steps"] == 988 and s["status_after_end"] == 1 and s["status_unpaired"] == 0
    assert s["status_compared"] == 99 and s["status_differing"] == 0
    assert "1 recorded after the replayed firmware's last step" in capsys.readouterr().out


def test_a_firmware_that_stops_sending_status_fails_the_check(sil_bus_log, tmp_path, capsys,
                                                              monkeypatch):
    """The recorded statuses a firmware no longer sends have no replayed one to pair with:
    named as such (not as a state difference), and --check fails."""
    from hil import codec as C
    from hil.nodes import FirmwareNode

    status_id = C.Codec().ids[C.FW_STATUS]
    step = FirmwareNode.step

    def quiet_after_half(self):
        frames = step(self)
        return [f for f in frames if f[0] != status_id or self.step_index <= 500]

    monkeypatch.setattr(FirmwareNode, "step", quiet_after_half)
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--check", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 1
    s = summary(out)
    assert s["commands_differing"] == 0
    assert (s["status_compared"], s["status_differing"], s["status_unpaired"]) == (50, 0, 50)
    assert "50 of 50 recorded FW_STATUS agree (state, fault bits); 50 recorded with no " \
        "replayed one" in capsys.readouterr().out


def test_a_recorded_command_failing_its_crc_is_not_compared(sil_bus_log, tmp_path, capsys):
    """A garbled ESC_CMD in a capture: nothing trustworthy to compare with (as a garbled
    FW_STATUS), so it is counted as such, not as a command the firmware no longer gives."""
    from hil import codec as C

    cmds, status = frame_lines(sil_bus_log, C.ESC_CMD), frame_lines(sil_bus_log, C.FW_STATUS)
    log = edited_log(sil_bus_log, tmp_path, flip=[cmds[500], status[7]])
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--check", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    assert s["steps"] == 1000 and s["commands_crc_failed"] == 1
    assert s["commands_compared"] == s["commands_matching"] == 999
    assert s["status_crc_failed"] == 1 and s["status_compared"] == 99
    printed = capsys.readouterr().out
    assert "999 of 999 recorded ESC_CMD agree (999 byte for byte); 1 failing their CRC, " \
        "not compared" in printed
    assert "1 recorded failing their CRC, not compared" in printed
    with (out / "replay.csv").open() as f:
        row = list(csv.DictReader(f))[500]
    assert row["match"] == "" and row["recorded_motor_current_cmd_a"] in ("", "nan")


def test_fault_steps_between_two_statuses_are_counted_and_shown(sil_bus_log, tmp_path, capsys):
    """Two WHEEL_SPEED frames lost: CAN_TIMEOUT for 2 steps, neither one with a FW_STATUS
    (every 10th step). The in-process replay said "fault bits seen 0x000" (it read FW_STATUS
    alone) while the firmware's own report counted them; now the fault bits and steps are the
    firmware node's, and replay.csv has the controller's state and fault bits of every step.
    (A lock-step bus node fails on a lost frame: the test below is the bus's.)"""
    from firmware import faults

    wheel = frame_lines(sil_bus_log, "WHEEL_SPEED")
    log = edited_log(sil_bus_log, tmp_path, drop=wheel[701:703])  # faults at steps 702, 703
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    steps = s["firmware_report"]["fault_steps"]
    assert steps == s["fault_steps"] == 2 and s["fault_bits_seen"] & faults.CAN_TIMEOUT
    printed = capsys.readouterr().out
    assert f"{s['fault_bits_seen']:03x} ({'|'.join(s['faults_seen'])}) in 2 fault steps" \
        in printed
    # which message it was: the frames of steps 701, 702 lost, timed out at step 702 (t_s
    # 1.406); step 703's rejected (its alive counter jumped), so 8 ms from 700's to 704's
    assert s["input_timeouts"] == {"WHEEL_SPEED": {"count": 1, "first_t_s": 1.406,
                                                   "longest_gap_s": 0.008}}
    assert "  timeout   WHEEL_SPEED timed out 1 time, first at 1.406 s, longest gap 8 ms" \
        in printed.splitlines()
    with open(out / "replay.csv", newline="") as f:
        faulty = [r for r in csv.DictReader(f) if r["fault_bits"] != "0"]
    assert len(faulty) == 2 and int(faulty[0]["fault_bits"]) == faults.CAN_TIMEOUT


def test_a_bus_log_without_rider_input_names_it_as_never_heard(sil_bus_log, tmp_path, capsys):
    """A capture of a bench whose throttle board was unplugged (every RIDER_INPUT dropped):
    the firmware never armed and counted no fault, and the replay's summary said nothing of
    why; it names the message now. The whole log's replay names none."""
    log = edited_log(sil_bus_log, tmp_path, drop=frame_lines(sil_bus_log, "RIDER_INPUT"))
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--out", str(out), "--duration", "0.5", "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    assert s["inputs_never_heard"] == ["RIDER_INPUT"] and s["fault_steps"] == 0
    assert s["firmware_report"]["inputs_never_heard"] == ["RIDER_INPUT"]
    assert ("  inputs    RIDER_INPUT never heard: the firmware never armed (it arms once every "
            "input has arrived)") in capsys.readouterr().out.splitlines()
    whole = tmp_path / "whole"
    assert main(["replay", str(sil_bus_log), "--out", str(whole), "--duration", "0.5",
                 "--no-progress", "--no-plot"]) == 0
    assert summary(whole)["inputs_never_heard"] == []
    assert "never heard" not in capsys.readouterr().out


def test_over_a_bus_the_fault_steps_are_the_firmware_nodes_own(sil_bus_log, tmp_path, capsys):
    """One RIDER_INPUT with the brake lever out of its window: BRAKE_SENSOR_FAULT for its 5
    steps (no hold-off), between two FW_STATUS. The replay over a lock-step bus printed "fault
    bits seen 0x000" while its own firmware.json counted the fault: it shows the node's now."""
    from firmware import faults

    # the step 705 one: faults at 705..709
    log = signal_edited_log(sil_bus_log, tmp_path, "RIDER_INPUT", 141, "BrakeRaw",
                            lambda raw: 4095)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--interface", "udp_multicast", "--set",
                 "firmware.fault_holdoff_s=0", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    fw = json.loads((out / "firmware.json").read_text())
    assert fw["fault_steps"] == s["fault_steps"] == 5
    assert s["fault_bits_seen"] == fw["fault_bits_seen"] == faults.BRAKE_SENSOR_FAULT
    assert "fault bits seen 0x008 (BRAKE_SENSOR_FAULT) in 5 fault steps" in capsys.readouterr().out


def test_a_virtual_replay_writes_the_firmware_report_and_logs_its_start_and_stop(
        sil_bus_log, tmp_path, capsys):
    """Over virtual the firmware node is a thread: it wrote no firmware.json (a node process
    does, and README says every --interface without --external-firmware writes it). Over any
    bus the replay's own HIL_CTRL START and STOP are on it: the firmware counted them among the
    recorded inputs it received (2002 of 2000 sent), bus.log, the replayed session, had
    neither. Now bus.log has both, and link.sent counts them as the firmware does."""
    from hil import codec as C

    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--interface", "virtual", "--check", "--out",
                 str(out), "--no-progress"]) == 0
    assert "bus.log, replay.png, firmware.json)" in capsys.readouterr().out
    s = summary(out)
    fw = json.loads((out / "firmware.json").read_text())
    assert fw["status"] == "completed" and fw["steps"] == s["steps"] == 1000
    assert fw["link"]["received"] == s["inputs_e2e"]["received"] == s["link"]["sent"]
    codec = C.Codec()
    ctrl = [codec.decode(*frame) for frame in
            ((int(ln.split()[2].split("#")[0], 16), bytes.fromhex(ln.split("#")[1].split()[0]))
             for ln in (out / "bus.log").read_text().splitlines()
             if f" {codec.ids[C.HIL_CTRL]:03X}#" in ln)]
    assert [c.command for c in ctrl] == [C.CMD_START, C.CMD_STOP]
    # START at the first step's time, STOP a microsecond after the last frame (it was
    # stamped at steps x period: 2.000000 after a last ESC_CMD at 1.998211)
    stamps = [float(ln.split()[0].strip("()")) for ln in
              (out / "bus.log").read_text().splitlines()]
    assert stamps[0] == stamps[1]  # START, then the first step's inputs
    assert round((stamps[-1] - stamps[-2]) * 1e6) == 1
    sent = sum(1 for ln in (out / "bus.log").read_text().splitlines()
               if int(ln.split()[2].split("#")[0], 16) not in
               (codec.ids[C.ESC_CMD], codec.ids[C.FW_STATUS]))
    assert sent == s["link"]["sent"]
    # the replayed session replays as the recording did
    again = tmp_path / "again"
    assert main(["replay", str(out / "bus.log"), "--check", "--out", str(again),
                 "--no-progress"]) == 0


def shifted_log(log, tmp_path, after_line, shift_s):
    """``log`` with every frame after line ``after_line`` (1-based) ``shift_s`` later."""
    lines = log.read_text().splitlines()
    for i in range(after_line, len(lines)):
        stamp, rest = lines[i].split(") ", 1)
        lines[i] = f"({float(stamp[1:]) + shift_s:.6f}) {rest}"
    out = tmp_path / f"shifted{shift_s:g}.log"
    out.write_text("\n".join(lines) + "\n")
    return out


def test_a_bus_log_with_an_hour_long_hole_is_refused_at_the_line_after_it(sil_bus_log, tmp_path,
                                                                          capsys):
    """Every frame after line 1500 an hour later: the mean spacing of the SENSOR_ADC frames
    made that a 3.6 s control period ("replay with --set firmware.control_period_s=3.6"), for
    a 2 ms log with one hole, and no line. Refused as the bench CSV's 10 s row gap is: at the
    line where the frames resume, naming the SENSOR_ADC before the hole."""
    from hil import codec as C

    adc = frame_lines(sil_bus_log, C.SENSOR_ADC)
    after = next(i for i in adc if i >= 1500) + 1  # the first SENSOR_ADC after the hole
    before = max(i for i in adc if i < 1500) + 1
    log = shifted_log(sil_bus_log, tmp_path, 1500, 3600.0)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--out", str(out), "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"{log}:{after}: field timestamp: this SENSOR_ADC is 3600 s after the one before " \
        f"({log}:{before}, at " in err
    assert "control_period_s" not in err and not out.exists()


def test_a_half_second_hole_in_a_bus_log_replays_with_a_note_saying_where(sil_bus_log,
                                                                          tmp_path, capsys):
    """A capture that stopped for half a second (within the bench CSV's 10 s, which a row gap
    may be): it was refused as a 2.5 ms control period. The firmware steps once per
    SENSOR_ADC, so it sees no hole: every command agrees, and a note says where it was."""
    log = shifted_log(sil_bus_log, tmp_path, 1500, 0.5)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--check", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    assert s["commands_byte_identical"] == s["steps"] == 1000
    note = s["recording_holes"]
    assert note.startswith("the recording's SENSOR_ADC frames have a hole: 0.50") and \
        f"({log}:" in note and s["notes"] == [note]
    # and as figures, for a script (it had the sentence alone)
    assert s["recording_hole_count"] == 1 and 0.5 < s["longest_recording_hole_s"] < 0.503
    assert f"from {s['longest_recording_hole_from_s']:.6f} s after" in note
    assert f"  note      {note}" in capsys.readouterr().out


def test_a_duration_longer_than_the_recording_is_noted(sil_bus_log, tmp_path, capsys):
    """--duration 50 on a 2 s log replays the 2 s; it said nothing (run and sil note a
    --duration past their ride's end)."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--duration", "50", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    note = "--duration 50 s is longer than the recording's 2 s: it replays all of it"
    assert s["steps"] == 1000 and s["notes"] == [note]
    assert f"  note      {note}" in capsys.readouterr().out


def test_a_refused_out_is_the_only_line_even_for_a_run_folders_recording(sil_ride, tmp_path,
                                                                         capsys):
    """`replay REC/bus.log --out X` with X not empty printed `replaying into the firmware of
    scenario ...` before its --out error: a refusal is one line, nothing before it."""
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "x").write_text("")
    assert main(["replay", str(sil_ride / "signals.csv"), "--out", str(taken),
                 "--no-progress", "--no-plot"]) == 2
    assert capsys.readouterr().err == (f"regen-hil: error: output folder {taken} exists and "
                                       "is not empty; choose another --out\n")


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_firmware_node_killed_mid_replay_is_named_at_once(virtual_run, tmp_path, monkeypatch,
                                                            mode):
    """kill -9 of replay's firmware node went unnoticed until the link timed out: `failed: no
    ESC_CMD from the firmware within 10 s at step N`, the kill only in node_exits. Replay now
    polls the node as `run` does and names its death."""
    import signal

    from hil.node_procs import NodeProcesses

    ready = NodeProcesses.await_ready

    def ready_then_killed(self, *args, **kwargs):
        ready(self, *args, **kwargs)
        os.kill(self.procs["firmware"].pid, signal.SIGKILL)
        self.procs["firmware"].wait()

    monkeypatch.setattr(NodeProcesses, "await_ready", ready_then_killed)
    out = tmp_path / "replay"
    assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                 "--mode", mode, "--out", str(out), "--no-progress", "--no-plot"]) == 1
    s = summary(out)
    assert s["status"] == ("failed: firmware node failed before the replay's end: "
                           "killed by SIGKILL"), s["status"]
    assert s["node_exits"]["firmware"]["exit_status"] == -9


def test_a_firmware_node_interrupted_alone_says_interrupted_as_run_does(virtual_run, tmp_path,
                                                                        monkeypatch,
                                                                        udp_multicast_channel):
    """A firmware node that a signal of its own stopped (its report `interrupted`) and that
    exited non-zero once the replay's loop was over made the replay `failed: firmware node
    failed: ...`; `run` says `interrupted: the firmware node was interrupted (a signal to it)`,
    exit 1 (the replay itself was not)."""
    import signal

    from hil import loops
    from hil.node_procs import NodeProcesses

    ready, started = NodeProcesses.await_ready, []

    def ready_and_kept(self, *args, **kwargs):
        ready(self, *args, **kwargs)
        started.append(self.procs["firmware"])

    def loop_then_a_signal_to_the_node(*args, **kwargs):
        time.sleep(1.0)  # the node has START and is riding
        started[0].send_signal(signal.SIGINT)
        started[0].wait(timeout=30)

    monkeypatch.setattr(NodeProcesses, "await_ready", ready_and_kept)
    monkeypatch.setattr(loops, "plant_lockstep", loop_then_a_signal_to_the_node)
    out = tmp_path / "replay"
    assert main(["replay", str(virtual_run / "bus.log"), "--interface", "udp_multicast",
                 "--channel", udp_multicast_channel, "--out", str(out), "--no-progress",
                 "--no-plot"]) == 1
    s = summary(out)
    assert s["status"] == "interrupted: the firmware node was interrupted (a signal to it)", \
        s["status"]
    assert json.loads((out / "firmware.json").read_text())["status"] == "interrupted"


def test_a_replays_bus_log_carries_the_recordings_times_from_bus_log_start_s(sil_bus_log,
                                                                           tmp_path):
    """Each step's inputs at its recorded SENSOR_ADC's time from the recording's first frame,
    counted from summary.json's bus_log_start_s (as a run's), the firmware's answers after."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--duration", "0.2", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    start = summary(out)["bus_log_start_s"]
    assert start == int(start) and abs(start - time.time()) < 600

    def adc_times(log, origin=None):
        stamps = [float(ln.split()[0].strip("()")) for ln in log.read_text().splitlines()]
        origin = stamps[0] if origin is None else origin
        return [round(s - origin, 6) for s, ln in zip(stamps, log.read_text().splitlines())
                if " 110#" in ln]

    replayed = adc_times(out / "bus.log", start)
    assert replayed == adc_times(sil_bus_log)[:len(replayed)] and len(replayed) == 100


@pytest.mark.parametrize("how", ["lost", "malformed"])
def test_a_lost_or_malformed_recorded_command_is_counted_and_its_status_still_compared(
        sil_bus_log, tmp_path, capsys, how):
    """The ESC_CMD of a period with a FW_STATUS lost (or cut to 5 bytes): the period's status
    rode on the recorded command, so it went unchecked with it ("status 99 of 99" of 100) and
    the step without a command was counted nowhere ("commands 999 of 999" of 1000 steps).
    Now the status is compared on its own and the step is counted, with where it is: a note
    on the commands line, not a failure of --check."""
    from hil import codec as C

    lines = sil_bus_log.read_text().splitlines()
    status = frame_lines(sil_bus_log, C.FW_STATUS)[10]  # period 100's
    cmd = next(i for i in frame_lines(sil_bus_log, C.ESC_CMD) if i > status)
    adc = max(i for i in frame_lines(sil_bus_log, C.SENSOR_ADC) if i < status)
    if how == "lost":
        log = edited_log(sil_bus_log, tmp_path, drop=[cmd])
    else:
        head, data = lines[cmd].rsplit("#", 1)
        lines[cmd] = f"{head}#{data.split()[0][:10]} R"
        log = tmp_path / "edited.log"
        log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--check", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    assert s["steps"] == 1000 and s["commands_compared"] == s["commands_matching"] == 999
    assert (s["status_compared"], s["status_differing"]) == (100, 0)
    assert s["commands_missing"] == 1 and s["first_command_missing_s"] == pytest.approx(0.2, abs=1e-3)
    assert s["first_command_missing_where"] == f"{log}:{adc + 1}"
    assert (f"; 1 step with no recorded command (an ESC_CMD lost or malformed), the first at "
            f"{s['first_command_missing_s']:.4f} s ({log}:{adc + 1}), not compared"
            in capsys.readouterr().out)
    with (out / "replay.csv").open() as f:
        row = list(csv.DictReader(f))[100]
    assert row["match"] == "" and row["recorded_state"] != ""


def test_a_bench_row_with_an_empty_command_cell_is_counted_as_not_compared(tmp_path, capsys):
    """A row with motor_current_cmd_a empty has no recorded command: its periods were left
    out of the comparison without a word ("1491 of 1491 agree" of 1496 steps), while an empty
    input cell is refused. They are counted as a bus log's lost ESC_CMD is, with the row."""
    csv_path = tmp_path / "bench.csv"
    rows = [COUNTS_HEADER + ",motor_current_cmd_a,supercap_switch,supercap_current_cmd_a"] + \
        [f"{t / 100:.2f},833,1390,1111,833,65535,662,662,{'' if t == 10 else 0},0,0"
         for t in range(21)]
    csv_path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "replay"
    assert main(["replay", str(csv_path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["steps"] == 101 and s["commands_compared"] == 96 and s["commands_missing"] == 5
    assert s["first_command_missing_s"] == 0.1
    assert s["first_command_missing_where"] == f"{csv_path}:12"
    assert (f"; 5 steps with no recorded command (a row with a command cell empty), the first "
            f"at 0.1000 s ({csv_path}:12), not compared" in capsys.readouterr().out)


def test_the_length_asked_is_the_duration_given_and_a_rounded_one_is_noted(sil_bus_log,
                                                                           tmp_path):
    """--duration 3 on a 2 s log wrote duration_requested_s 2.0, where README says "the
    recording's, or its --duration"; --duration 1.0011 replayed 501 periods with
    duration_requested_s 1.002 and no word, where run and sil note the rounded length."""
    out = tmp_path / "longer"
    assert main(["replay", str(sil_bus_log), "--duration", "3", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    assert (summary(out)["duration_requested_s"], summary(out)["duration_s"]) == (3.0, 2.0)
    out = tmp_path / "rounded"
    assert main(["replay", str(sil_bus_log), "--duration", "1.0011", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert (s["steps"], s["duration_s"], s["duration_requested_s"]) == (501, 1.002, 1.0011)
    note = ("duration 1.0011 s is no whole number of control periods (0.002 s): the replay "
            "is 501 periods, 1.002 s")
    assert s["duration_note"] == note and s["notes"] == [note]
    out = tmp_path / "whole"
    assert main(["replay", str(sil_bus_log), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    assert summary(out)["duration_requested_s"] == 2.0 and summary(out)["notes"] == []


def test_a_bus_logs_hole_shows_in_the_length_figures_and_only_where_it_is_replayed(
        sil_bus_log, tmp_path, capsys):
    """A half-second hole: "steps 1000 (2.0 s)" and duration_s 2.0 while replay.csv ran to
    2.5 s of the recording, which said nowhere how long a stretch of it was replayed. And a
    --duration that stops before the hole noted it all the same."""
    log = shifted_log(sil_bus_log, tmp_path, 1500, 0.5)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["duration_s"] == 2.0 and 2.499 < s["recording_span_s"] < 2.503
    with (out / "replay.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert s["recording_span_s"] == pytest.approx(
        float(rows[-1]["t_s"]) - float(rows[0]["t_s"]) + 0.002, abs=2e-6)
    assert (f"  steps     1000 (2.0 s; {s['recording_span_s']:g} s of the recording, with its "
            "hole), " in capsys.readouterr().out)
    out = tmp_path / "before"
    assert main(["replay", str(log), "--duration", "0.5", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["recording_hole_count"] == 0 and s["recording_holes"] is None and s["notes"] == []
    assert "of the recording" not in capsys.readouterr().out


def test_a_bench_csvs_hole_is_noted_by_the_bus_logs_rule(tmp_path, capsys):
    """Rows every 10 ms with a 2 s jump replayed with no word (recording_hole_count 0), where
    a bus log's hole of over 50 periods is noted: a hole is a gap of more than 50 of the
    recording's usual steps (a bench CSV's: its median row step), so 10 ms rows with none
    missing have none."""
    def bench_csv(name, jump):
        path = tmp_path / name
        rows = [f"{t / 100 + (2.0 if jump and t >= 50 else 0):.2f},833,1390,1111,833,65535,662,"
                "662" for t in range(100)]
        path.write_text("\n".join([COUNTS_HEADER, *rows]) + "\n")
        return path

    out = tmp_path / "even"
    assert main(["replay", str(bench_csv("even.csv", False)), "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    assert summary(out)["recording_hole_count"] == 0 and summary(out)["notes"] == []
    out = tmp_path / "jump"
    path = bench_csv("jump.csv", True)
    assert main(["replay", str(path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = summary(out)
    assert s["recording_hole_count"] == 1 and s["longest_recording_hole_s"] == 2.01
    assert s["longest_recording_hole_from_s"] == 0.49
    note = ("the recording's rows have a hole: 2.010000 s between two, from 0.490000 s after "
            f"its first row ({path}:51); the replay holds the row before a hole through it, as "
            "it holds every row until the next")
    assert s["recording_holes"] == note and s["notes"] == [note]
    assert f"  note      {note}" in capsys.readouterr().out


def test_a_short_replays_length_is_printed_with_the_digits_it_needs(sil_bus_log, tmp_path,
                                                                    capsys):
    """--duration 0.002 printed "steps 1 (0.0 s)"; run and sil print 0.002 s."""
    assert main(["replay", str(sil_bus_log), "--duration", "0.002", "--out",
                 str(tmp_path / "r"), "--no-progress", "--no-plot"]) == 0
    assert "  steps     1 (0.002 s), " in capsys.readouterr().out


@pytest.mark.parametrize("fmt", ["asc", "blf"])
def test_a_replay_writes_its_session_as_asc_or_blf_as_run_and_sil_do(sil_bus_log, tmp_path,
                                                                      capsys, fmt):
    """--bus-log asc|blf, as run and sil take it: the replayed session as bus.asc / bus.blf
    (it could only be bus.log), which replays bit for bit again."""
    out = tmp_path / "replay"
    assert main(["replay", str(sil_bus_log), "--bus-log", fmt, "--out", str(out),
                 "--no-progress"]) == 0
    assert f"replay.csv, bus.{fmt}, replay.png)" in capsys.readouterr().out
    assert not (out / "bus.log").exists()
    again = tmp_path / "again"
    assert main(["replay", str(out / f"bus.{fmt}"), "--check", "--scenario", "m365-urban",
                 "--out", str(again), "--no-progress"]) == 0
    assert summary(again)["commands_byte_identical"] == 1000


def test_a_bench_csv_rolling_back_replays_with_the_hall_edges_running_backwards(tmp_path):
    """A negative speed_mps is a roll back (a run's own signals.csv has them with rollback
    allowed): it replayed as forward, so the firmware coast-regenerated, a current that drives
    a backward roll, where the ride's own firmware, told the direction, asked none."""
    header = "t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a," \
             "speed_mps,throttle,brake"
    commands = {}
    for sign in (1, -1):
        rows = [header]
        for i in range(1500):  # 3 s: the safe start cleared at rest, then coasting at 4 m/s
            t = i * 0.002
            rows.append(f"{t:.3f},0,39.0,39.0,0,{0 if t < 1.0 else sign * 4.0:.1f},0,0")
        path = tmp_path / f"bench{sign}.csv"
        path.write_text("\n".join(rows) + "\n")
        out = tmp_path / f"replay{sign}"
        assert main(["replay", str(path), "--out", str(out), "--no-progress", "--no-plot"]) == 0
        with open(out / "replay.csv", newline="") as f:
            commands[sign] = [float(r["motor_current_cmd_a"]) for r in csv.DictReader(f)
                              if float(r["t_s"]) > 2.0]
    assert min(commands[1]) < -1.0  # coasting forwards regenerates
    assert min(commands[-1]) == 0.0 and max(commands[-1]) == 0.0  # rolling back: none


def test_a_duration_ending_inside_a_bench_csvs_hole_notes_the_hole_it_held_the_row_through(
        tmp_path, capsys):
    """Rows every 10 ms with a 2.01 s hole from 0.49 s, replayed for 1 s: the last 0.51 s held
    the row before the hole, so the note says the hole and that the replay ended inside it (it
    said nothing: only holes wholly replayed counted). One stopping before the hole: no note."""
    path = tmp_path / "jump.csv"
    rows = [f"{t / 100 + (2.0 if t >= 50 else 0):.2f},833,1390,1111,833,65535,662,662"
            for t in range(100)]
    path.write_text("\n".join([COUNTS_HEADER, *rows]) + "\n")
    out = tmp_path / "inside"
    assert main(["replay", str(path), "--out", str(out), "--duration", "1", "--no-progress",
                 "--no-plot"]) == 0
    s = summary(out)
    assert s["recording_hole_count"] == 1 and s["longest_recording_hole_s"] == 2.01
    assert s["recording_holes"] == (
        "the recording's rows have a hole: 2.010000 s between two, from 0.490000 s after "
        f"its first row ({path}:51); the replay holds the row before a hole through it, as it "
        "holds every row until the next; the replay ended inside it, the row before it held "
        "from 0.490000 s to the end")
    assert s["notes"] == [s["recording_holes"]]
    out = tmp_path / "before"
    assert main(["replay", str(path), "--out", str(out), "--duration", "0.4", "--no-progress",
                 "--no-plot"]) == 0
    assert summary(out)["recording_hole_count"] == 0 and summary(out)["notes"] == []


def test_a_realtime_virtual_replays_firmware_report_says_how_late_and_how_far_behind(
        virtual_run, tmp_path):
    """The firmware's report, a node process's or for virtual its thread's (README), says in
    real time how late its latest period ended and how far behind it ended: the thread's
    firmware.json had neither."""
    out = tmp_path / "replay"
    assert main(["replay", str(virtual_run / "bus.log"), "--interface", "virtual", "--mode",
                 "realtime", "--duration", "0.2", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    report = json.loads((out / "firmware.json").read_text())
    assert report["max_lateness_s"] >= 0.0 and report["end_lag_s"] >= 0.0
