"""Bad recordings for `regen-hil replay`: each a one-line error naming the file, line and field,
exit status 2 and no output folder; logs cut short (a logger killed) replay as far as they are
whole, and say so; a bench CSV cut short is refused. The logs
here are small and written on the spot (no ride): the recording is read and checked in full
before the firmware takes a step."""

import json
import os

import can
import pytest

from firmware import e2e
from hil import codec as C
from hil.cli import main
from hil.recordings import BENCH_INPUTS

COUNTS_HEADER = "t_s," + ",".join(c for _, c, _p in BENCH_INPUTS)
ROW = "833,1390,1111,833,65535,662,662"
STEPS = 60


def messages(steps=STEPS):
    """A plant's frames for ``steps`` control periods: WHEEL_SPEED, then SENSOR_ADC."""
    codec = C.Codec()
    out, counter = [], 0
    for k in range(steps):
        t = k * 0.002
        for dt, (frame_id, data) in ((0.0, codec.wheel_speed(65535, 0, counter)),
                                     (0.0002, codec.sensor_adc((833, 1390, 1111, 833), counter))):
            out.append(can.Message(timestamp=t + dt, arbitration_id=frame_id, data=data,
                                   is_extended_id=False))
        counter = e2e.next_counter(counter)
    return out


def candump_lines(steps=STEPS):
    return [f"({m.timestamp:.6f}) can0 {m.arbitration_id:03X}#{m.data.hex().upper()} R"
            for m in messages(steps)]


def write_log(path, messages_):
    writer = can.Logger(str(path))
    for m in messages_:
        writer.on_message_received(m)
    writer.stop()


def replay(tmp_path, recording, *extra):
    out = tmp_path / "replay"
    code = main(["replay", str(recording), "--scenario", "m365-urban", "--out", str(out),
                 "--no-progress", "--no-plot", *extra])
    return code, out


def assert_refused(tmp_path, capsys, recording, fragment):
    code, out = replay(tmp_path, recording)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert fragment in err and len(err.splitlines()) == 1, err
    assert not out.exists()


ADC_LINE = 2 * 50  # line of the 50th SENSOR_ADC in candump_lines()


@pytest.mark.parametrize("edit, fragment", [
    # A frame stamped before the previous frame of its id, inserted after line 100.
    (lambda lines: lines[:ADC_LINE] + ["(0.000100) can0 110#5F004133564F1434 R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE + 1}: field timestamp: 0.000100 s goes backwards "
                         f"from line {ADC_LINE}'s 0.098200 s, the previous frame 110 (times from "
                         "the log's first frame)"),
    # A SENSOR_ADC's stamp edited 0.5 s on: the error, at the next one, names the edited line.
    (lambda lines: lines[:ADC_LINE - 1] + ["(0.598200) can0 110#5F004133564F1434 R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE + 2}: field timestamp: 0.100200 s goes backwards "
                         f"from line {ADC_LINE}'s 0.598200 s, the previous frame 110"),
    # ... stamped 1e300: its time in powers of ten (it printed 300 digits)
    (lambda lines: lines[:ADC_LINE - 1] + ["(1e300) can0 110#5F004133564F1434 R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE + 2}: field timestamp: 0.100200 s goes backwards "
                         f"from line {ADC_LINE}'s 1e+300 s, the previous frame 110"),
    (lambda lines: lines[:ADC_LINE - 1] + ["(nan) can0 110#5F004133564F1434 R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE}: field timestamp: 'nan' is not a finite number"),
    (lambda lines: lines[:ADC_LINE - 1] + ["(0.099000) can0 110#5F004133564F143 R"]
     + lines[ADC_LINE:],
     f"bus.log:{ADC_LINE}: field data: '5F004133564F143' has an odd number of hex digits"),
    (lambda lines: lines[:ADC_LINE - 1] + ["(0.099000) can0 110#5F0041ZZ564F1434 R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE}: field data: '5F0041ZZ564F1434' is not hex"),
    # Ids and lengths no CAN bus carries, which python-can reads as frames (as dbc frames).
    (lambda lines: lines[:ADC_LINE] + ["(0.098100) can0 800#00 R"] + lines[ADC_LINE:],
     f"bus.log:{ADC_LINE + 1}: field id: 800 is above 7FF, the largest 11-bit id"),
    (lambda lines: lines[:ADC_LINE] + ["(0.098100) can0 0110#00 R"] + lines[ADC_LINE:],
     f"bus.log:{ADC_LINE + 1}: field id: '0110' has 4 hex digits"),
    (lambda lines: lines[:ADC_LINE] + ["(0.098100) can0 110##1" + "00" * 19 + " R"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE + 1}: field data: 19 bytes, not a CAN FD frame's"),
    # python-can's reader takes R or T after a space only: after a tab it raised ValueError.
    (lambda lines: lines[:ADC_LINE - 1] + ["(0.099000)\tcan0\t110#5F004133564F1434\tR"]
     + lines[ADC_LINE:], f"bus.log:{ADC_LINE}: not a readable bus log: expected a candump -L "
                         "line, (SECONDS) IFACE ID#HEXDATA, got '(0.099000)\\tcan0"),
])
def test_a_bad_frame_in_a_candump_log_is_named_by_line_and_field(tmp_path, capsys, edit,
                                                                 fragment):
    log = tmp_path / "bus.log"
    log.write_text("\n".join(edit(candump_lines())) + "\n")
    assert_refused(tmp_path, capsys, log, fragment)


def replayed_cut(tmp_path, capsys, recording, said, steps):
    """A log cut short replays as far as it is whole: exit 0, ``steps`` steps, and its summary
    and printout say it is truncated (``said`` begins what they say)."""
    code, out = replay(tmp_path, recording)
    printed = capsys.readouterr().out
    assert code == 0, printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == steps and summary["status"] == "completed"
    assert summary["recording_truncated"].startswith(f"truncated: {said}")
    assert f"  note      the recording is {summary['recording_truncated']}" in printed
    for item in out.iterdir():
        item.unlink()
    out.rmdir()
    return summary


def test_a_candump_log_cut_mid_line_replays_up_to_its_last_whole_line(tmp_path, capsys):
    """A logger killed mid-line: the log was refused; its whole lines replay, the cut one is
    left out (`(0.118200) can0 110#5F00413356` would be a 5-byte SENSOR_ADC)."""
    lines = candump_lines()
    log = tmp_path / "bus.log"
    log.write_text("\n".join(lines) + "\n" + lines[-1][:30])  # cut at an even hex digit
    summary = replayed_cut(tmp_path, capsys, log, f"its last line {len(lines) + 1} has no end "
                           "of line, so it is left out", STEPS)
    assert f"{len(lines)} frames, the last at 0.118200 s" in summary["recording_truncated"]


def test_a_bench_csv_cut_mid_row_is_refused_naming_its_last_line(tmp_path, capsys):
    """A logger stopped mid-row: the last row's last number cut short ("662" as "66") is still
    a number in range, and used to replay as if the log were whole."""
    rows = [COUNTS_HEADER] + [f"{k * 0.002:.3f},{ROW}" for k in range(STEPS)]
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text("\n".join(rows)[:-1])
    assert_refused(tmp_path, capsys, csv_path,
                   f"bench.csv:{len(rows)}: the last line has no end of line: the file was cut "
                   "short here (truncated)")
    csv_path.write_text("\n".join(rows) + "\n")  # the same log whole replays
    assert replay(tmp_path, csv_path)[0] == 0, capsys.readouterr().err


@pytest.mark.parametrize("name, fragment", [
    ("cap.csv", "cap.csv:1: a python-can CSV bus log, not a bench CSV: convert it to a candump "
                "log with python -m can.logconvert"),
    ("cap.trc", "cap.trc: expected a bus log (.log, .asc, .blf) or a bench CSV (.csv); convert "
                "it to a candump log with python -m can.logconvert"),
])
def test_a_log_in_another_python_can_format_is_named_with_how_to_convert_it(tmp_path, capsys,
                                                                            name, fragment):
    """can.Logger("cap.csv") writes python-can's CSV log: it was read as a bench CSV ("no t_s
    column"), and a PCAN .trc was only "expected a bus log"; the converted log replays."""
    log = tmp_path / name
    write_log(log, messages())
    assert_refused(tmp_path, capsys, log, fragment)
    converted = tmp_path / "converted.log"  # as python -m can.logconvert does
    with can.LogReader(str(log)) as reader, can.Logger(str(converted)) as writer:
        for msg in reader:
            writer.on_message_received(msg)
    assert replayed(tmp_path, capsys, converted)["steps"] == STEPS


def test_senders_interleaved_a_few_ms_out_of_order_still_replay(tmp_path, capsys):
    """A real-time capture stamps each frame when its sender sent it: another sender's frame
    may land after one stamped later. Only a frame before the previous one of its id is time
    going backwards."""
    lines = candump_lines()
    lines[ADC_LINE:ADC_LINE] = ["(0.090000) can0 130#0000000000 R"]  # before 0.0982: fine
    log = tmp_path / "bus.log"
    log.write_text("\n".join(lines) + "\n")
    code, out = replay(tmp_path, log)
    assert code == 0, capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["steps"] == STEPS


def test_time_going_backwards_in_a_blf_names_the_frame_it_goes_back_from(tmp_path, capsys):
    """A BLF has no lines: the frames are numbered, the earlier one named by its number."""
    frames = messages()
    frames[99].timestamp += 0.5  # the 50th SENSOR_ADC, frame 100
    write_log(tmp_path / "bus.blf", frames)
    assert_refused(tmp_path, capsys, tmp_path / "bus.blf",
                   "bus.blf: frame 102: field timestamp: 0.100200 s goes backwards from frame "
                   "100's 0.598200 s, the previous frame 110")


def test_a_whole_asc_and_blf_replay_and_a_truncated_one_as_far_as_it_is_whole(tmp_path,
                                                                              capsys):
    for suffix in (".asc", ".blf"):
        whole = tmp_path / f"bus{suffix}"
        write_log(whole, messages())
        code, out = replay(tmp_path, whole)
        assert code == 0, capsys.readouterr().err
        assert json.loads((out / "summary.json").read_text())["steps"] == STEPS
        for item in out.iterdir():
            item.unlink()
        out.rmdir()

    data = (tmp_path / "bus.blf").read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[:len(data) // 2])  # head -c: python-can reads what there is, quietly
    kept = sum(m.arbitration_id == 0x110 for m in can.BLFReader(str(cut)))
    assert 0 < kept < STEPS
    replayed_cut(tmp_path, capsys, cut, f"{len(data) // 2} bytes of the {len(data)} its header "
                 "gives", kept)
    # A writer killed before it closed the file: its header still gives the header's size.
    open_blf = tmp_path / "open.blf"
    open_blf.write_bytes(data[:16] + (144).to_bytes(8, "little") + data[24:])  # file size
    replayed_cut(tmp_path, capsys, open_blf, "its header was never completed", STEPS)
    # empty, or cut inside the file header's fixed part (python-can: "unpack requires a buffer
    # of 72 bytes"): both were "shorter than a BLF file header (72 bytes)", though an empty log
    # is "no frames" as an empty candump or ASC file is, and a cut one is cut short
    stub = tmp_path / "stub0.blf"
    stub.write_bytes(b"")
    assert_refused(tmp_path, capsys, stub, "stub0.blf: no frames")
    for size, given in ((10, ""), (50, f", 50 bytes of the {len(data)} its header gives")):
        stub = tmp_path / f"stub{size}.blf"
        stub.write_bytes(data[:size])
        assert_refused(tmp_path, capsys, stub, f"stub{size}.blf: cut short (truncated): it ends "
                       f"inside its header ({size} of its 144 bytes){given}; no frame in it is "
                       "whole")
    other = tmp_path / "other.blf"  # not a BLF at all
    other.write_bytes(b"1234567890")
    assert_refused(tmp_path, capsys, other, "other.blf: not a readable bus log: 10 bytes, and "
                   "not a BLF file (it starts b'1234', not b'LOGG')")
    # cut inside the rest of its header (head -c 100), or before its first object ends: it
    # was refused as "no frames", as an empty log is; it is a log cut short
    for size in (100, 200):
        stub = tmp_path / f"head{size}.blf"
        stub.write_bytes(data[:size])
        inside = f"it ends inside its header ({size} of its 144 bytes), " if size < 144 else ""
        assert_refused(tmp_path, capsys, stub, f"head{size}.blf: cut short (truncated): {inside}"
                       f"{size} bytes of the {len(data)} its header gives; no frame in it is "
                       "whole")

    text = (tmp_path / "bus.asc").read_text()
    lines = text.splitlines()
    at = next(i for i, ln in enumerate(lines) if " 110 " in ln and i > 60)
    mid = tmp_path / "mid.asc"  # cut after the DLC: the frame's bytes are missing
    mid.write_text("\n".join(lines[:at]) + "\n" + lines[at][:lines[at].index(" d 8") + 7] + "\n")
    assert_refused(tmp_path, capsys, mid, f"mid.asc:{at + 1}: field data: 1 bytes, its DLC says 8")
    end = tmp_path / "end.asc"  # cut between two lines: no End TriggerBlock
    end.write_text("\n".join(lines[:at]) + "\n")
    kept = sum(" 110 " in line for line in lines[:at])
    replayed_cut(tmp_path, capsys, end, f"it ends at line {at} inside its trigger block (no End "
                 "TriggerBlock)", kept)


@pytest.mark.parametrize("text, fragment", [
    ("t_s," + COUNTS_HEADER + f"\n0,0,{ROW}\n",
     "bench.csv:1: field t_s: the header names it twice (columns 1 and 2)"),
    (COUNTS_HEADER + f"\n0,{ROW}\n20000000,{ROW}\n",
     "bench.csv:3: field t_s: 2e+07 is 2e+07 s after the row before; rows more than 10 s apart"),
    # A 500 Hz log stamped in ms: rows 2 apart pass the gap check, but would each be held for
    # 1000 control periods (38 ms of bench data replayed as 38 s).
    # The unit is the column's: the error is at the header, with a step as found.
    (COUNTS_HEADER + "".join(f"\n{12000 + 2 * k},{ROW}" for k in range(20)) + "\n",
     "bench.csv:1: field t_s: its rows are 2 apart (the median step, e.g. 12018 to 12020 on "
     "lines 11 and 12): as seconds, one row per 1000 control periods of 2 ms; t_s looks like "
     "milliseconds"),
    # Raw counts and a physical value of one input: which one the bench meant is refused,
    # not guessed (the counts were used and the physical column ignored without a word).
    (COUNTS_HEADER + f",speed_mps\n0,{ROW},1.5\n0.1,{ROW},1.5\n",
     "bench.csv:1: the wheel twice: columns hall_period_us and speed_mps (raw counts and "
     "physical value); keep one of them"),
    (COUNTS_HEADER.replace("throttle_counts", "throttle") + f",throttle_counts\n0,{ROW},662\n",
     "bench.csv:1: the throttle twice: columns throttle_counts and throttle"),
    # Every missing recorded-command column is named, not the first alone.
    (COUNTS_HEADER + f",motor_current_cmd_a\n0,{ROW},0\n",
     "bench.csv:1: recorded commands need all of motor_current_cmd_a, supercap_switch, "
     "supercap_current_cmd_a: supercap_switch and supercap_current_cmd_a are missing"),
    (COUNTS_HEADER + f",motor_current_cmd_a,supercap_switch\n0,{ROW},0,1\n",
     "supercap_current_cmd_a is missing"),
    (COUNTS_HEADER + f"\n0,{ROW}\n0.1,{ROW.replace('833', '8_33', 1)}\n",
     "bench.csv:3: field bus_current_counts: '8_33' is not a number"),
    # An unclosed quote: csv runs the field on into the next lines ('833\n0.2,...' read as
    # "not a number"), and every line number after it would be off.
    (COUNTS_HEADER + f"\n0,{ROW}\n0.1," + ROW.replace("833", '"833', 1) + f"\n0.2,{ROW}\n",
     "bench.csv:3: field bus_current_counts: a quote opened and not closed ("
     "'833,1390,1111,833,65535,662,662'...): its field runs on into the lines after"),
    # A quote closed on the next line: the field spans two lines, which no field may.
    (COUNTS_HEADER + f"\n0,{ROW}\n0.1," + ROW.replace("833,1390", '"833\n1390"', 1)
     + f"\n0.2,{ROW}\n",
     "bench.csv:3: field bus_current_counts: a quoted field spans lines 3 to 4 (it opens here "
     "with '833' and its quote closes on line 4): a field may not span lines"),
    (COUNTS_HEADER + f"\n0,{ROW}\n0.1," + ROW.replace("833,1390", '"833\r\n\r\n1390"', 1)
     + f"\n0.2,{ROW}\n",
     "bench.csv:3: field bus_current_counts: a quoted field spans lines 3 to 5"),
    ("t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a,speed_mps,"
     "throttle,brake\n0,0,40,40,0,1e9,0,0\n",
     "bench.csv:2: field speed_mps: '1e9' is not a number within -100..100"),
    (f"{COUNTS_HEADER},speed_target_mps\n0,{ROW},3\n0.1,{ROW},-5\n",
     "bench.csv:3: field speed_target_mps: '-5' is not a number within 0..100"),
    # Common exports that are no bench CSV as they are: each refused saying what it saw.
    (f"{COUNTS_HEADER}\n0,{ROW}\n".replace(",", ";"), "bench.csv:1: no t_s column in the "
     "header: the header is split by ';', not ',' (a bench CSV is comma-separated"),
    (f"{COUNTS_HEADER}\n0,{ROW}\n".replace(",", "\t"), "the header is split by tabs, not ','"),
    (f"{COUNTS_HEADER.upper()}\n0,{ROW}\n", "bench.csv:1: no t_s column in the header; "
     "columns are lower-case: found 'T_S', give t_s"),
    (f"{COUNTS_HEADER.replace('t_s', 't_s [s]')}\n0,{ROW}\n",
     "bench.csv:1: no t_s column in the header; 't_s [s]': units go in the name, as t_s"),
    (f"# exported by the bench\n# 2026-12-24\n{COUNTS_HEADER}\n0,{ROW}\n",
     "bench.csv:1: no t_s column in the header: lines 1 to 2 start with '#': no comment lines "
     "before the header"),
    (f"{COUNTS_HEADER.replace('brake_counts', 'Brake_Counts')}\n0,{ROW}\n",
     "bench.csv:1: no brake column: give brake_counts or brake; columns are lower-case: found "
     "'Brake_Counts', give brake_counts"),
])
def test_a_bench_csv_with_a_column_twice_a_clock_in_ms_or_an_implausible_value_is_refused(
        tmp_path, capsys, text, fragment):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_text(text)
    assert_refused(tmp_path, capsys, csv_path, fragment)


def test_a_utf8_byte_order_mark_is_dropped_and_utf16_is_named(tmp_path, capsys):
    csv_path = tmp_path / "bench.csv"
    csv_path.write_bytes(b"\xef\xbb\xbf" + f"{COUNTS_HEADER}\n0,{ROW}\n0.1,{ROW}\n".encode())
    assert replay(tmp_path, csv_path)[0] == 0, capsys.readouterr().err
    log = tmp_path / "bom.log"
    log.write_bytes(b"\xef\xbb\xbf" + ("\n".join(candump_lines()) + "\n").encode())
    assert main(["replay", str(log), "--scenario", "m365-urban", "--out", str(tmp_path / "r2"),
                 "--no-progress", "--no-plot"]) == 0, capsys.readouterr().err
    wide = tmp_path / "wide.csv"
    wide.write_bytes(f"{COUNTS_HEADER}\n0,{ROW}\n".encode("utf-16"))
    capsys.readouterr()
    out = tmp_path / "r3"
    assert main(["replay", str(wide), "--out", str(out), "--no-progress", "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "wide.csv: UTF-16 text (it starts with a UTF-16 byte-order mark): save it as UTF-8" \
        in err
    assert not out.exists()


def test_a_bench_csv_not_in_utf8_is_named_at_its_line_and_column(tmp_path, capsys):
    """A Latin-1 byte in a row (an exporter's degree sign) is named where it is, as a profile's
    is, not as a byte offset into the file."""
    csv_path = tmp_path / "bench.csv"
    csv_path.write_bytes(f"{COUNTS_HEADER}\n0,{ROW}\n0.1,{ROW}\n".encode()
                         .replace(b"\n0.1,", b"\n0.1\xb0,"))
    assert_refused(tmp_path, capsys, csv_path, "bench.csv:3: not UTF-8 text: byte 0xb0 at column 4")


def test_a_bad_recording_leaves_no_runs_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    log = tmp_path / "bus.log"
    log.write_text("\n".join(candump_lines()[:-1] + ["(nan) can0 110#00 R"]) + "\n")
    assert main(["replay", str(log), "--scenario", "m365-urban", "--no-progress", "--no-plot"]) == 2
    assert "field timestamp" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["bus.log"]


def asc_lines(tmp_path):
    """messages() as python-can's ASC writer writes them, and the line of the 50th SENSOR_ADC."""
    path = tmp_path / "whole.asc"
    write_log(path, messages())
    lines = path.read_text().splitlines()
    at = [i for i, ln in enumerate(lines) if " 110 " in ln][49]
    return lines, at


@pytest.mark.parametrize("edit, fragment", [
    (lambda ln: "garbage line here", "not a readable bus log: expected an ASC event line"),
    (lambda ln: " nan" + ln[ln.index(" ", 1):], "field timestamp: 'nan' is not a finite number"),
    (lambda ln: ln.replace(" d 8 ", " d 9 "), "field dlc: '9' is not a classic CAN frame's DLC"),
    (lambda ln: ln[:-2] + "ZZ", "field data: 'ZZ' is not a byte in hex"),
    (lambda ln: ln + " 00", "field data: more bytes than its DLC (8) says"),
    # Lines python-can's reader skipped, or failed on with its own exception: each is a frame's.
    (lambda ln: ln.replace(" Rx ", " Qx "), "field direction: 'Qx' is not Rx or Tx"),
    (lambda ln: ln.replace(" 1  110 ", " X  110 "), "field channel: 'X' is not a channel number"),
    (lambda ln: ln[:ln.index(" 110") + 4], "field direction: missing, the line ends after its id"),
    (lambda ln: ln.split()[0], "field channel: missing, the line ends after its time"),
    (lambda ln: ln.replace(" 110 ", " 1G0 "), "field id: '1G0' is not a CAN id in hex"),
    (lambda ln: ln.replace(" 110 ", " 810 "), "field id: 810 is above 7FF, the largest 11-bit id"),
    (lambda ln: ln.replace(" d 8 ", " q 8 "), "field type: 'q' is not d (a data frame) or r"),
    # A time python-can's reader does not match (digits, a point, digits): it skipped the frame.
    (lambda ln: " 5" + ln[ln.index(" ", 1):], "field timestamp: '5' is not written as an ASC"),
    (lambda ln: " 9.81e-2" + ln[ln.index(" ", 1):], "field timestamp: '9.81e-2' is not written"),
    (lambda ln: " -0.5" + ln[ln.index(" ", 1):], "field timestamp: '-0.5' is not written"),
])
def test_a_bad_line_in_an_asc_log_is_named_by_line_and_field(tmp_path, capsys, edit, fragment):
    """python-can's ASC reader skips a line it cannot match: without a check of its own the
    replay would lose that period and still pass --check."""
    lines, at = asc_lines(tmp_path)
    lines[at] = edit(lines[at])
    log = tmp_path / "bus.asc"
    log.write_text("\n".join(lines) + "\n")
    assert_refused(tmp_path, capsys, log, f"bus.asc:{at + 1}: {fragment}")


def replayed(tmp_path, capsys, log, *extra):
    code, out = replay(tmp_path, log, *extra)
    assert code == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    for item in out.iterdir():
        item.unlink()
    out.rmdir()
    return s


@pytest.mark.parametrize("frame", [
    "(0.098100) can0 00000110#0000000000000000 R",  # a 29-bit id 0x00000110: a BMS, J1939
    "(0.098100) can0 110##10000000000000000 R",     # CAN FD with the id of SENSOR_ADC
    "(0.098100) can0 20000080#0000000000000000 R",  # an error frame
    "(0.098100) can0 20000004#0000100000000000 R",  # one of another class (controller)
    "(0.098100) can0 110#R",                        # a remote frame of SENSOR_ADC's id
])
def test_29_bit_fd_and_error_frames_are_not_the_dbcs_frames(tmp_path, capsys, frame):
    lines = candump_lines()
    lines[ADC_LINE:ADC_LINE] = [frame]
    log = tmp_path / "bus.log"
    log.write_text("\n".join(lines) + "\n")
    assert replayed(tmp_path, capsys, log)["steps"] == STEPS

    asc, at = asc_lines(tmp_path)
    asc[at:at] = [" 0.098100 1  110x            Rx   d 8 00 00 00 00 00 00 00 00",
                  " 0.098100 1  110             Rx   r 8", " 0.098100 1  ErrorFrame"]
    log = tmp_path / "bus.asc"
    log.write_text("\n".join(asc) + "\n")
    assert replayed(tmp_path, capsys, log)["steps"] == STEPS


def test_the_codec_takes_a_frame_only_with_the_dbcs_id_format():
    codec = C.Codec()
    frame_id, data = codec.sensor_adc((833, 1390, 1111, 833), 0)
    assert codec.decode(frame_id, data) is not None
    assert codec.decode(frame_id, data, extended=True) is None
    assert codec.decode(frame_id, data, fd=True) is None
    ok = can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)
    assert codec.frame_of(ok) == (frame_id, data)
    for other in (can.Message(arbitration_id=frame_id, data=data, is_extended_id=True),
                  can.Message(arbitration_id=frame_id, data=data, is_extended_id=False,
                              is_fd=True),
                  can.Message(arbitration_id=frame_id, is_extended_id=False,
                              is_remote_frame=True, dlc=8)):
        assert codec.frame_of(other) is None
    # On a bus the filters drop the 29-bit frame before any node sees it.
    rx = can.Bus(interface="virtual", channel="codec-filters")
    tx = can.Bus(interface="virtual", channel="codec-filters")
    try:
        rx.set_filters(codec.can_filters())
        tx.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=True))
        tx.send(ok)
        got = rx.recv(timeout=1.0)
        assert got is not None and not got.is_extended_id
        assert rx.recv(timeout=0.05) is None
    finally:
        rx.shutdown()
        tx.shutdown()


def test_a_log_of_two_buses_is_refused_unless_log_channel_picks_one(tmp_path, capsys):
    lines = candump_lines()
    other = [ln.replace(" can0 ", " can1 ") for ln in candump_lines()[:10]]
    log = tmp_path / "bus.log"
    log.write_text("\n".join(lines[:ADC_LINE] + other + lines[ADC_LINE:]) + "\n")
    assert_refused(tmp_path, capsys, log,
                   f"bus.log:{ADC_LINE + 1}: field channel: frame 120 on channel can1, this "
                   "DBC's frames before it on channel can0 (")
    s = replayed(tmp_path, capsys, log, "--log-channel", "can0")
    assert s["steps"] == STEPS and s["log_channel"] == "can0"
    assert replayed(tmp_path, capsys, log, "--log-channel", "can1")["steps"] == 5
    # a channel the log does not have: the ones it has, named as the several-buses error does
    # (it said "no SENSOR_ADC frame on channel can7 ... nothing to replay" alone)
    code, out = replay(tmp_path, log, "--log-channel", "can7")
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists() and len(err.splitlines()) == 1
    assert err.endswith("bus.log: no SENSOR_ADC frame on channel can7 (--log-channel) in it: "
                        "nothing to replay; this DBC's frames are on channels can0, can1: "
                        "replay one with --log-channel can0 or --log-channel can1")

    asc, at = asc_lines(tmp_path)
    asc[at] = asc[at].replace(" 1  110 ", " 2  110 ")
    log = tmp_path / "bus.asc"
    log.write_text("\n".join(asc) + "\n")
    assert_refused(tmp_path, capsys, log, f"bus.asc:{at + 1}: field channel: frame 110 on "
                                          "channel 2, this DBC's frames before it on channel 1")
    assert replayed(tmp_path, capsys, log, "--log-channel", "1")["steps"] == STEPS - 1


@pytest.mark.parametrize("name", ["bus.log", "bus.asc"])
def test_a_log_with_no_frame_is_refused_as_such(tmp_path, capsys, name):
    log = tmp_path / name
    log.write_text("")
    assert_refused(tmp_path, capsys, log, f"{name}: no frames")


def test_an_asc_with_relative_timestamps_replays(tmp_path, capsys, asc_relative):
    """Each time is since the previous event (Vector's timestamps relative): it was refused,
    its second frame of an id going backwards."""
    lines, _ = asc_lines(tmp_path)
    log = tmp_path / "rel.asc"
    log.write_text(asc_relative("\n".join(lines)))
    assert replayed(tmp_path, capsys, log)["steps"] == STEPS


@pytest.mark.parametrize("name", ["bus.log", "bus.asc", "bus.blf"])
def test_a_bug_in_the_frame_checks_is_no_unreadable_log(tmp_path, monkeypatch, name):
    """Only the reader's own parsing is "not a readable bus log": a bug in the project's code
    that takes its frames (here the channel's) read as one, and lost its traceback."""
    from hil import recordings

    def broken(msg, path):
        raise ZeroDivisionError("a bug")

    write_log(tmp_path / name, messages(2))
    monkeypatch.setattr(recordings, "log_channel", broken)
    with pytest.raises(ZeroDivisionError, match="a bug"):
        list(recordings.read_log_frames(tmp_path / name))
