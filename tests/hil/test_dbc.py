"""The DBC file and its codec: lint, bus load, round trips read back by cantools."""

import cantools
import pytest

from firmware import e2e
from firmware.io import Outputs
from hil import codec as C
from hil.cli import main
from hil.dbc_check import check, format_result
from hil.recorder import frame_bits

DB = cantools.database.load_file(str(C.DBC_PATH), strict=True)


def test_project_dbc_passes_the_lint_with_load_under_half_the_bus():
    result = check(C.DBC_PATH)
    assert result.problems == []
    assert 0 < result.total_load_pct <= 50.0


def test_bus_load_counts_55_plus_10_bits_per_byte():
    result = check(C.DBC_PATH)
    assert result.bitrate_bps == 500_000 and result.bitrate_given
    for row in result.rows:
        assert row.bits == frame_bits(row.dlc) == 55 + 10 * row.dlc
        if row.name == "HIL_CTRL":  # sent on event only: no cyclic load
            assert row.cycle_ms == 0 and row.load_pct == 0.0
            continue
        assert row.load_pct == pytest.approx(100 * row.bits / (row.cycle_ms / 1000) / 500_000)


def test_an_extended_frame_counts_its_longer_header():
    """canbusload's worst case: 67 + 8 n bits and a stuff bit per 4 of the 54 + 8 n stuffable."""
    for n in range(9):
        assert frame_bits(n, extended=True) == 67 + 8 * n + (54 + 8 * n - 1) // 4
        assert frame_bits(n) == 47 + 8 * n + (34 + 8 * n - 1) // 4


def test_the_load_is_figured_at_the_dbcs_own_baudrate(tmp_path, capsys):
    """Another bus's DBC at 250 kbit/s: twice the load, over the limit, named at its rate."""
    text = C.DBC_PATH.read_text()
    assert 'BA_ "Baudrate" 500000;' in text
    slow = tmp_path / "slow.dbc"
    slow.write_text(text.replace('BA_ "Baudrate" 500000;', 'BA_ "Baudrate" 250000;'))
    result = check(slow)
    assert result.bitrate_bps == 250_000
    assert result.total_load_pct == pytest.approx(2 * check(C.DBC_PATH).total_load_pct)
    assert f"{slow}: worst-case bus load 79.8 % exceeds 50 % of 250 kbit/s" in result.problems
    assert main(["dbc", "check", str(slow)]) == 1
    assert "classic CAN at 250 kbit/s" in capsys.readouterr().out.splitlines()[0]
    unstated = tmp_path / "unstated.dbc"
    unstated.write_text(text.replace('BA_ "Baudrate" 500000;\n', ""))
    result = check(unstated)
    assert (result.bitrate_bps, result.bitrate_given) == (500_000, True)  # BA_DEF_DEF_ default
    bare = tmp_path / "bare.dbc"
    bare.write_text(text.replace('BA_ "Baudrate" 500000;\n', "")
                    .replace('BA_DEF_DEF_ "Baudrate" 500000;\n', "")
                    .replace('BA_DEF_ "Baudrate" INT 1000 1000000;\n', ""))
    result = check(bare)
    assert (result.bitrate_bps, result.bitrate_given) == (500_000, False)
    assert main(["dbc", "check", str(bare)]) == 0
    assert "the DBC gives no Baudrate" in capsys.readouterr().out.splitlines()[0]


def test_an_event_message_needs_no_cycle_time_but_a_cyclic_one_does(tmp_path):
    assert DB.get_message_by_name("HIL_CTRL").send_type == "Event"
    assert DB.get_message_by_name("HIL_CTRL").cycle_time is None
    text = C.DBC_PATH.read_text().replace('BA_ "GenMsgSendType" BO_ 2032 1;', "")
    cyclic = tmp_path / "cyclic.dbc"
    cyclic.write_text(text)
    line = text.splitlines().index("BO_ 2032 HIL_CTRL: 5 HARNESS") + 1
    assert any(p.startswith(f"{cyclic}:{line}: HIL_CTRL (0x7F0): no GenMsgCycleTime")
               for p in check(cyclic).problems)


def test_a_cyclic_message_without_a_cycle_time_shows_it_missing_and_outside_the_total(
        tmp_path, capsys):
    """Not "event" with 0.00 % load: its send type is the default Cyclic, its load unknown."""
    text = C.DBC_PATH.read_text()
    assert 'BA_ "GenMsgCycleTime" BO_ 304 10;\n' in text
    bare = tmp_path / "bare.dbc"
    bare.write_text(text.replace('BA_ "GenMsgCycleTime" BO_ 304 10;\n', ""))
    result = check(bare)
    rider = next(r for r in result.rows if r.name == "RIDER_INPUT")
    assert rider.cycle_missing and rider.load_pct == 0.0
    assert result.total_load_pct == pytest.approx(check(C.DBC_PATH).total_load_pct - 2.1)
    assert main(["dbc", "check", str(bare)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert next(line for line in out if line.startswith("RIDER_INPUT")).split() == [
        "RIDER_INPUT", "0x130", "5", "missing", "105", "-"]
    assert next(line for line in out if line.startswith("HIL_CTRL")).split()[3] == "event"
    total = next(line for line in out if line.startswith("total"))
    assert total.endswith(" 37.80  without RIDER_INPUT (no cycle time: load unknown)")


def test_the_dbc_has_the_attributes_vector_tools_expect():
    """DBName (the C prefix `dbc c-header` uses), VFrameFormat StandardCAN for every message,
    as its 11-bit id is, and a GenSigStartValue for every signal."""
    from hil.c_header import database_name

    assert DB.dbc.attributes["DBName"].value == "scooter" == database_name(C.DBC_PATH)
    assert [b.name for b in DB.buses] == ["scooter"]
    formats = DB.dbc.attribute_definitions["VFrameFormat"].choices
    for message in DB.messages:
        assert formats[message.dbc.attributes["VFrameFormat"].value] == "StandardCAN"
        assert not message.is_extended_frame and not message.is_fd
        for signal in message.signals:
            assert "GenSigStartValue" in signal.dbc.attributes, signal.name


def test_start_values_are_what_the_sensors_give_at_rest_and_zero_elsewhere():
    """The raw value a receiver assumes before the first frame: the plant's ACS712s at 0 A,
    its throttle and brake released, a wheel at standstill; 0 (none, off, Init) otherwise."""
    import random

    from plant.config import SensorConfig
    from plant.sensors import HALL_PERIOD_MAX_US, Ads1015, acs712_front_end, handlebar_counts

    sensors = SensorConfig()
    zero_a = Ads1015(sensors, (acs712_front_end(sensors),) * 4, (0.0,) * 4, random.Random(0),
                     (0.0,) * 4).counts[0]  # what the plant's converter reads at 0 A
    released = handlebar_counts(0.0, sensors)
    at_rest = {("SENSOR_ADC", "BusCurrentRaw"): zero_a,
               ("SENSOR_ADC", "SupercapCurrentRaw"): zero_a,
               ("RIDER_INPUT", "ThrottleRaw"): released, ("RIDER_INPUT", "BrakeRaw"): released,
               ("WHEEL_SPEED", "HallPeriod"): HALL_PERIOD_MAX_US}
    assert (zero_a, released) == (833, 662)
    for message in DB.messages:
        for signal in message.signals:
            assert signal.raw_initial == at_rest.get((message.name, signal.name), 0), signal.name


def test_a_start_value_outside_its_signals_range_is_a_problem_at_its_line(tmp_path):
    text = C.DBC_PATH.read_text()
    line = 'BA_ "GenSigStartValue" SG_ 512 SocEstimate 0;'
    assert line in text
    bad = tmp_path / "bad.dbc"
    bad.write_text(text.replace(line, line.replace(" 0;", " 250;")))
    at = text.splitlines().index(line) + 1
    assert check(bad).problems == [
        f"{bad}:{at}: FW_STATUS (0x200) signal SocEstimate: GenSigStartValue 250 (raw) is 125, "
        "outside [0|100]"]


def test_an_attribute_assigned_twice_and_a_signal_left_without_a_start_value_are_problems(
        tmp_path):
    """HallPeriod's start value line turned into one of HallEdges, before HallEdges' own:
    cantools keeps the later value without a word and HallPeriod has none; both at their lines.
    The Baudrate written twice is the network's attribute assigned again."""
    text = C.DBC_PATH.read_text()
    period = 'BA_ "GenSigStartValue" SG_ 288 HallPeriod 65535;'
    edges = 'BA_ "GenSigStartValue" SG_ 288 HallEdges 0;'
    rate = 'BA_ "Baudrate" 500000;'
    assert period in text and edges in text and rate in text
    bad = tmp_path / "twice.dbc"
    bad.write_text(text.replace(period, 'BA_ "GenSigStartValue" SG_ 288 HallEdges 3;')
                   .replace(rate, rate + "\n" + rate))
    lines = bad.read_text().splitlines()
    first_rate, second_edges = lines.index(rate) + 1, lines.index(edges) + 1
    first_edges = lines.index('BA_ "GenSigStartValue" SG_ 288 HallEdges 3;') + 1  # HallPeriod's
    sg = next(i for i, x in enumerate(lines, 1) if x.strip().startswith("SG_ HallPeriod "))
    assert check(bad).problems == [
        f"{bad}:{first_rate + 1}: the network: attribute Baudrate assigned again (first at line "
        f"{first_rate}); cantools keeps the later value",
        f"{bad}:{second_edges}: WHEEL_SPEED (0x120) signal HallEdges: attribute "
        f"GenSigStartValue assigned again (first at line {first_edges}); cantools keeps the "
        "later value",
        f"{bad}:{sg}: WHEEL_SPEED (0x120) signal HallPeriod: no GenSigStartValue (the DBC "
        "gives its other signals one)"]
    assert main(["dbc", "check", str(bad)]) == 1


def test_fault_codes_and_states_have_the_firmwares_names():
    """cantools, CANalyzer and the like print LastFaultCode and State by name: the same names,
    in the same order, as the firmware's fault and state tables."""
    from firmware import faults, states

    def camel(name):
        return "".join(word.capitalize() for word in name.split("_"))
    fw_status = DB.get_message_by_name("FW_STATUS")
    codes = fw_status.get_signal_by_name("LastFaultCode").choices
    assert {k: str(v) for k, v in codes.items()} == {
        0: "None", **{i + 1: camel(name) for i, name in enumerate(faults.NAMES)}}
    assert len(faults.NAMES) == faults.FAULT_COUNT
    assert {k: str(v) for k, v in fw_status.get_signal_by_name("State").choices.items()} == {
        i: camel(name) for i, name in enumerate(states.NAMES)}
    assert fw_status.get_signal_by_name("FaultBits").length >= faults.FAULT_COUNT


def test_hil_ctrl_names_every_node_that_sends_it():
    """The harness, a plant node started alone (it sends its own START and STOP) and the
    firmware (its REFUSE of a START it cannot ride)."""
    assert sorted(DB.get_message_by_name("HIL_CTRL").senders) == ["FW", "HARNESS", "PLANT"]


def test_hil_ctrl_carries_what_the_sides_must_agree_on_and_how_a_ride_ended():
    """START states the control period and the mode, STOP the outcome; each field documented
    and its values named, and a frame round-trips through the codec."""
    msg = DB.get_message_by_name("HIL_CTRL")
    for name in ("Mode", "Outcome", "ControlPeriod", "Command"):
        assert msg.get_signal_by_name(name).comment, name
    choices = {name: {k: str(v) for k, v in msg.get_signal_by_name(name).choices.items()}
               for name in ("Mode", "Outcome", "Command")}
    assert choices["Mode"] == {0: "Unstated", 1: "Lockstep", 2: "Realtime"}
    assert choices["Outcome"] == {0: "None", 1: "Completed", 2: "Failed", 3: "Interrupted"}
    assert choices["Command"][C.CMD_REFUSE] == "Refuse"
    codec = C.Codec()
    start = codec.decode(*codec.hil_ctrl(C.CMD_START, 3, mode="realtime", period_s=0.004))
    assert start == C.HilCtrl(3, True, C.CMD_START, "realtime", 4000, None)
    stop = codec.decode(*codec.hil_ctrl(C.CMD_STOP, 4, outcome="interrupted"))
    assert (stop.command, stop.mode, stop.period_us, stop.outcome) == (
        C.CMD_STOP, None, 0, "interrupted")


def test_control_frames_run_at_500_hz_or_faster():
    assert DB.get_message_by_name("ESC_CMD").cycle_time <= 2
    assert DB.get_message_by_name("SENSOR_ADC").cycle_time <= 2


def test_lint_reports_a_missing_cycle_time_and_an_overload(tmp_path):
    text = C.DBC_PATH.read_text()
    text = text.replace('BA_ "GenMsgCycleTime" BO_ 512 20;', "")
    text = text.replace('BA_ "GenMsgCycleTime" BO_ 304 10;', 'BA_ "GenMsgCycleTime" BO_ 304 1;')
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    problems = check(bad).problems
    fw_status_line = text.splitlines().index("BO_ 512 FW_STATUS: 8 FW") + 1
    assert any(p.startswith(f"{bad}:{fw_status_line}: FW_STATUS (0x200): no GenMsgCycleTime")
               for p in problems)
    assert any(p.startswith(f"{bad}: worst-case bus load") for p in problems)  # the whole file


def test_lint_reports_a_range_that_does_not_fit_its_bits(tmp_path):
    text = C.DBC_PATH.read_text().replace("HallEdges : 32|8@1+ (1,0) [0|255]",
                                          "HallEdges : 32|8@1+ (1,0) [0|300]")
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    line = next(n for n, t in enumerate(text.splitlines(), 1) if "SG_ HallEdges" in t)
    assert any(p.startswith(f"{bad}:{line}: WHEEL_SPEED (0x120) signal HallEdges: range")
               and "does not fit" in p for p in check(bad).problems)


def test_lint_lines_survive_comments_and_an_extended_id_with_the_same_number(tmp_path):
    text = C.DBC_PATH.read_text().replace("HallEdges : 32|8@1+ (1,0) [0|255]",
                                          "HallEdges : 32|8@1+ (1,0) [0|300]")
    # An extended frame 0x120 (bit 31 set in the file) with a signal of the same name, first.
    extended = ('BO_ 2147483936 EXT_WHEEL: 5 FW\n'
                ' SG_ HallEdges : 32|8@1+ (1,0) [0|255] "edges" PLANT\n\n')
    text = text.replace("BO_ 288 WHEEL_SPEED", extended + "BO_ 288 WHEEL_SPEED")
    text = text.replace(" SG_ HallEdges : 32|8@1+ (1,0) [0|300]",
                        "// a note inside the message\n SG_ HallEdges : 32|8@1+ (1,0) [0|300]")
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    line = text.split("\n").index(' SG_ HallEdges : 32|8@1+ (1,0) [0|300] "edges" FW') + 1
    problems = check(bad).problems
    assert any(p.startswith(f"{bad}:{line}: WHEEL_SPEED (0x120) signal HallEdges: range")
               for p in problems), problems


def test_esc_cmd_round_trip_through_cantools():
    codec = C.Codec()
    out = Outputs(-12.34, True, 5.5, True, 3, 0, 0, 4.2, 80.0, 50.0)
    frame_id, data = codec.esc_cmd(out, counter=7)
    decoded = DB.decode_message(frame_id, data)
    assert decoded["MotorCurrentCmd"] == pytest.approx(-12.34)
    assert decoded["SupercapCurrentCmd"] == pytest.approx(5.5)
    assert decoded["ESC_CMD_Counter"] == 7
    record = codec.decode(frame_id, data)
    assert record.crc_ok and record.counter == 7 and record.supercap_switch_closed


def test_wheel_speed_hall_reverse_round_trip_through_cantools():
    """HallReverse sits in bit 12 (byte 1's bit 4, beside the alive counter); a frame of a log
    recorded before it has that bit 0 and reads forward."""
    codec = C.Codec()
    frame_id, back = codec.wheel_speed(1522, 200, 5, reverse=True)
    decoded = DB.decode_message(frame_id, back, decode_choices=False)
    assert (decoded["HallReverse"], decoded["HallPeriod"], decoded["HallEdges"],
            decoded["WHEEL_SPEED_Counter"]) == (1, 1522, 200, 5)
    assert str(DB.decode_message(frame_id, back)["HallReverse"]) == "Reverse"
    assert back[1] == 0x10 | 5
    record = codec.decode(frame_id, back)
    assert record.crc_ok and record.hall_reverse and record.hall_period_us == 1522
    _, ahead = codec.wheel_speed(1522, 200, 5)
    assert ahead[1] == 5 and not codec.decode(frame_id, ahead).hall_reverse
    assert DB.decode_message(frame_id, ahead)["HallReverse"] == "Forward"


def test_a_flipped_bit_fails_the_crc():
    codec = C.Codec()
    frame_id, data = codec.sensor_adc((833, 1459, 1500, 900), counter=3)
    assert codec.decode(frame_id, data).crc_ok
    corrupt = bytearray(data)
    corrupt[4] ^= 0x10
    assert not codec.decode(frame_id, bytes(corrupt)).crc_ok


def test_sensor_counts_survive_encoding_exactly():
    codec = C.Codec()
    frame_id, data = codec.sensor_adc((0, 2047, 1234, 1), counter=14)
    record = codec.decode(frame_id, data)
    assert (record.bus_current_counts, record.battery_voltage_counts,
            record.supercap_voltage_counts, record.supercap_current_counts) == (0, 2047, 1234, 1)
    assert record.counter == 14


def test_out_of_range_command_is_clamped_to_the_dbc_range():
    codec = C.Codec()
    out = Outputs(500.0, False, -500.0, False, 0, 0, 0, 0.0, 0.0, 0.0)
    decoded = DB.decode_message(*codec.esc_cmd(out, 0))
    assert decoded["MotorCurrentCmd"] == pytest.approx(300.0)
    assert decoded["SupercapCurrentCmd"] == pytest.approx(-60.0)


def test_foreign_or_short_frames_decode_to_none():
    codec = C.Codec()
    assert codec.decode(0x7FF, b"\x00") is None
    assert codec.decode(codec.ids["ESC_CMD"], b"\x00\x01") is None


def test_fw_status_carries_all_twelve_fault_bits():
    codec = C.Codec()
    out = Outputs(0.0, False, 0.0, False, 5, (1 << 10) | 1, 11, 6.5, 80.0, 50.0)
    record = codec.decode(*codec.fw_status(out, 0))
    assert record.fault_bits == (1 << 10) | 1 and record.last_fault_code == 11
    assert record.speed_est_mps == pytest.approx(6.5)


def test_a_clear_faults_frame_clears_a_latched_over_current():
    from firmware import faults
    from hil.nodes import FirmwareNode
    from hil.scenario import load_scenario

    codec = C.Codec()
    node = FirmwareNode(load_scenario("m365-urban"), codec)
    counter = [0]

    def step(bus_counts):
        c = counter[0]
        counter[0] += 1
        for frame in (codec.wheel_speed(65535, 0, c), codec.rider_input(662, 662, False, 0, c),
                      codec.sensor_adc((bus_counts, 1459, 1459, 833), c)):
            node.receive(*frame)
        node.step()
        return node.last_output

    for _ in range(10):
        step(833)  # 0 A
    assert step(2047).fault_bits & faults.OVERCURRENT  # 2047 counts: 55 A on the ACS712-30A
    for _ in range(400):  # well past the hold-off: the fault is latched
        out = step(833)
    assert out.fault_bits & faults.OVERCURRENT
    node.receive(*codec.hil_ctrl(C.CMD_CLEAR_FAULTS, 0))
    assert not step(833).fault_bits & faults.OVERCURRENT


def test_timeouts_still_running_at_stop_are_shutdown_not_ride_faults(fed_firmware):
    from firmware import faults

    codec, node, step = fed_firmware()
    for _ in range(20):
        step()
    for _ in range(10):  # a blip during the ride: counted
        step(feed=False)
    for _ in range(20):
        step()
    blip = node.fault_steps
    assert blip > 0
    for _ in range(50):  # the plant has finished; the firmware steps on until STOP
        out = step(feed=False)
    assert out.fault_bits & faults.CAN_TIMEOUT
    before_stop = node.report()
    assert before_stop["fault_steps"] > blip  # no STOP yet: an outage is an outage
    node.receive(*codec.hil_ctrl(C.CMD_STOP, 0))
    report = node.report()
    assert report["fault_steps"] == blip
    assert report["shutdown_timeout_steps"] == before_stop["fault_steps"] - blip
    assert report["fault_bits_seen"] & faults.CAN_TIMEOUT  # the blip's bits stay reported


def test_each_node_listens_to_the_messages_the_dbc_names_it_a_receiver_of():
    from hil.nodes import FIRMWARE_RECEIVES, PLANT_RECEIVES

    def received_by(node):
        return {m.name for m in DB.messages if any(node in s.receivers for s in m.signals)}

    assert set(FIRMWARE_RECEIVES) == received_by("FW")
    assert set(PLANT_RECEIVES) == received_by("PLANT")


def _variant(tmp_path, old, new, name="bad.dbc"):
    text = C.DBC_PATH.read_text()
    assert old in text
    text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path, text


def _line(text, start):
    return next(n for n, t in enumerate(text.split("\n"), 1) if t.startswith(start))


def test_check_fails_a_duplicate_frame_id_at_the_second_message_with_cantools_kept_quiet(
        tmp_path):
    import subprocess
    import sys

    bad, text = _variant(tmp_path, "BO_ 272 SENSOR_ADC", "BO_ 256 SENSOR_ADC")
    result = subprocess.run([sys.executable, "-m", "hil", "dbc", "check", str(bad)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stdout
    second = _line(text, "BO_ 256 SENSOR_ADC")
    assert (f"{bad}:{second}: SENSOR_ADC (0x100): frame id 0x100 already belongs to ESC_CMD "
            f"(line {_line(text, 'BO_ 256 ESC_CMD')})") in result.stdout.splitlines()
    assert "ok:" not in result.stdout
    assert result.stderr == ""  # no "Overwriting message ..." from cantools' logger


def test_check_fails_a_duplicate_message_name_at_the_second_message(tmp_path):
    bad, text = _variant(tmp_path, "BO_ 320 SPEED_TARGET", "BO_ 320 RIDER_INPUT")
    problems = check(bad).problems
    first, second = _line(text, "BO_ 304 RIDER_INPUT"), _line(text, "BO_ 320 RIDER_INPUT")
    assert (f"{bad}:{second}: RIDER_INPUT (0x140): message name RIDER_INPUT is already used by "
            f"0x130 (line {first})") in problems


def test_check_names_a_signal_written_twice_not_an_overlap(tmp_path):
    # cantools' strict load calls this "HallPeriod and HallPeriod are overlapping"
    bad, text = _variant(tmp_path, " SG_ HallEdges :", " SG_ HallPeriod :")
    first, second = (n for n, t in enumerate(text.split("\n"), 1)
                     if t.startswith(" SG_ HallPeriod :"))
    assert check(bad).problems == [
        f"{bad}:{second}: WHEEL_SPEED (0x120): signal HallPeriod is defined twice "
        f"(first at line {first})"]


def test_an_extended_frame_with_a_standard_frames_number_is_not_a_duplicate(tmp_path):
    bad, _ = _variant(tmp_path, "BO_ 288 WHEEL_SPEED",
                      'BO_ 2147483936 EXT_WHEEL: 2 FW\n SG_ EXT_WHEEL_CRC : 0|8@1+ (1,0) [0|255] '
                      '"" PLANT\n SG_ EXT_WHEEL_Counter : 8|4@1+ (1,0) [0|14] "" PLANT\n\n'
                      "BO_ 288 WHEEL_SPEED")
    result = check(bad)
    problems = result.problems
    assert [p for p in problems if "already" in p] == []
    # its id written as a 29-bit one, told apart from WHEEL_SPEED's 0x120 (both read 0x120)
    assert any("EXT_WHEEL (0x00000120): extended id" in p for p in problems)
    table = format_result(bad, result).splitlines()
    assert any(ln.startswith("EXT_WHEEL") and " 0x00000120 " in ln for ln in table)
    assert any(ln.startswith("WHEEL_SPEED") and " 0x120 " in ln for ln in table)
    assert any(ln.startswith("total (worst case, 55 + 10 n bits per 11-bit frame, 80 + 10 n "
                             "per 29-bit)") for ln in table)


def test_check_says_a_dbc_without_messages_has_none(tmp_path):
    text = C.DBC_PATH.read_text()
    empty = tmp_path / "empty.dbc"
    empty.write_text(text[:text.index("BO_ ")])
    assert f"{empty}: no messages" in check(empty).problems


def test_dbc_path_prints_the_installed_dbc_from_any_folder(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    done = subprocess.run([sys.executable, "-m", "hil", "dbc", "path"], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    path = Path(done.stdout.strip())
    assert path.is_absolute() and path == Path(C.DBC_PATH).resolve()
    assert cantools.database.load_file(str(path)).get_message_by_name("ESC_CMD")


def test_what_the_strict_load_refuses_is_a_problem_at_the_line_it_names(tmp_path):
    """A frame too short for its signals parses, but cantools' strict load refuses it: the
    check lists it at the signal's line, exit 1, as any other problem."""
    from pathlib import Path

    text = Path(C.DBC_PATH).read_text()
    assert "BO_ 256 ESC_CMD: 6 FW" in text
    bad = tmp_path / "short.dbc"
    bad.write_text(text.replace("BO_ 256 ESC_CMD: 6 FW", "BO_ 256 ESC_CMD: 1 FW"))
    result = check(bad)
    strict = [p for p in result.problems if "cantools strict load" in p]
    assert len(strict) == 1 and "does not fit in message ESC_CMD" in strict[0]
    number = int(strict[0].split(":")[1])
    assert bad.read_text().splitlines()[number - 1].lstrip().startswith("SG_ ESC_CMD")


def test_a_file_cantools_cannot_parse_is_one_line_at_its_line(tmp_path, capsys):
    text = C.DBC_PATH.read_text().replace('VAL_ 320 TargetEnable 0 "Off" 1 "On" ;',
                                          'VAL_ 320 TargetEnable 0 "Off" 1 ;')
    bad = tmp_path / "bad.dbc"
    bad.write_text(text)
    line = next(n for n, t in enumerate(text.splitlines(), 1) if t.startswith("VAL_ 320"))
    for argv in (["dbc", "check", str(bad)], ["dbc", "c-header", str(tmp_path / "c"),
                                               "--dbc", str(bad)]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"regen-hil: error: {bad}:{line}: "), err
        assert "cannot parse" in err[0] and "column" in err[0]
    assert not (tmp_path / "c").exists()


def test_only_a_stop_states_an_outcome_and_one_stating_none_ends_the_firmware_completed():
    """Outcome 0 meant "Completed", so every START and REFUSE decoded (by cantools, by any DBC
    tool) as a completed ride. It is "None" now, and a ride's three outcomes follow it; a STOP
    stating none (another tool's, its Outcome left 0) reads "unstated" and ends a firmware
    node as completed, saying so, not as failed."""
    from hil.cli import _firmware_end
    from hil.nodes import FirmwareNode
    from hil.scenario import load_scenario

    codec = C.Codec()
    for command in (C.CMD_START, C.CMD_REFUSE, C.CMD_CLEAR_FAULTS):
        frame = codec.hil_ctrl(command, 1, mode="lockstep", period_s=0.002)
        assert str(DB.decode_message(*frame)["Outcome"]) == "None"
        assert codec.decode(*frame).outcome is None
    for outcome in C.OUTCOMES:
        frame = codec.hil_ctrl(C.CMD_STOP, 2, outcome=outcome)
        assert str(DB.decode_message(*frame)["Outcome"]).lower() == outcome
        assert codec.decode(*frame).outcome == outcome
    frame_id, data = codec.hil_ctrl(C.CMD_STOP, 5, outcome="interrupted")
    raw = bytearray(data)
    raw[1] &= 0x3F  # Outcome: bits 14..15, raw 0
    e2e.protect(frame_id, raw, 5)
    firmware = FirmwareNode(load_scenario("m365-urban", duration_s=0.1), codec)
    firmware.receive(frame_id, bytes(raw))
    assert firmware.stop_requested and firmware.stop_outcome == "unstated"
    assert _firmware_end(firmware) == ("completed", " (HIL_CTRL STOP, stating no outcome)")


def test_receive_filters_of_an_extended_message_pass_only_its_own_29_bit_id(tmp_path):
    """A DBC with a 29-bit message: its filter compares all 29 bits, so a foreign extended id
    that agrees with it only in the low 11 bits (0x10000120 against 0x120) never reaches the
    node (python-can's own filtering on the virtual bus, the kernel's on SocketCAN)."""
    import can

    path, _ = _variant(tmp_path, "BO_ 288 WHEEL_SPEED",
                       'BO_ 2147483936 EXT_WHEEL: 2 FW\n SG_ EXT_WHEEL_CRC : 0|8@1+ (1,0) [0|255] '
                       '"" PLANT\n SG_ EXT_WHEEL_Counter : 8|4@1+ (1,0) [0|14] "" PLANT\n\n'
                       "BO_ 288 WHEEL_SPEED", name="ext.dbc")
    codec = C.Codec(path)
    ext = [f for f in codec.can_filters() if f["extended"]]
    assert ext == [{"can_id": 0x120, "can_mask": 0x1FFFFFFF, "extended": True}]
    channel = f"filters-{tmp_path.name}"
    with can.Bus(interface="virtual", channel=channel) as rx, \
            can.Bus(interface="virtual", channel=channel) as tx:
        rx.set_filters(codec.can_filters())
        for frame_id in (0x10000120, 0x120):
            tx.send(can.Message(arbitration_id=frame_id, is_extended_id=True, data=[0, 0]))
        got = rx.recv(timeout=1.0)
        assert got is not None and got.arbitration_id == 0x120 and got.is_extended_id
        assert rx.recv(timeout=0.05) is None


def test_a_codec_reads_a_dbc_rewritten_since_it_was_last_loaded(tmp_path):
    """The parsed DBC is kept per process (a sweep built thousands of codecs): a file changed
    since is read again, not answered from what was kept."""
    path = tmp_path / "scooter.dbc"
    text = C.DBC_PATH.read_text()
    path.write_text(text)
    assert C.Codec(path).cycle_s["ESC_CMD"] == 0.002
    path.write_text(text.replace('BA_ "GenMsgCycleTime" BO_ 256 2;',
                                 'BA_ "GenMsgCycleTime" BO_ 256 4;'))
    assert C.Codec(path).cycle_s["ESC_CMD"] == 0.004
    assert C.Codec().db is C.Codec().db  # the package's DBC, parsed once


def test_a_signal_without_a_range_is_a_one_line_error_naming_the_dbc_line(tmp_path):
    """It was an assert, which python -O drops: the check then compared None with a float."""
    from hil.errors import UserError

    text = C.DBC_PATH.read_text()
    line = next(i for i, row in enumerate(text.splitlines(), 1) if "SG_ MotorCurrentCmd " in row)
    path = tmp_path / "no-range.dbc"
    path.write_text(text.replace("(0.01,0) [-300|300]", "(0.01,0) [0|0]", 1))
    with pytest.raises(UserError) as refused:
        C.Codec(path).signal_range("ESC_CMD", "MotorCurrentCmd")
    assert str(refused.value) == (f"{path}:{line}: field ESC_CMD.MotorCurrentCmd: has no "
                                  "[minimum|maximum] range, which the codec clamps to")
    assert C.Codec(path).signal_range("ESC_CMD", "SupercapCurrentCmd") == (-60.0, 60.0)


def test_a_scale_past_what_a_float_holds_is_checked_not_a_traceback(tmp_path, capsys):
    """cantools reads a whole-number scale such as 1e308 as a Python int: the raw range times
    it was an int too large for the float range check (OverflowError in dbc check)."""
    text = C.DBC_PATH.read_text()
    path = tmp_path / "huge-scale.dbc"
    path.write_text(text.replace("MotorCurrentCmd : 16|16@1- (0.01,0)",
                                 "MotorCurrentCmd : 16|16@1- (1e308,0)", 1))
    assert main(["dbc", "check", str(path)]) == 0  # its [-300|300] fits, coarse as it is
    assert "ok: strict load" in capsys.readouterr().out
