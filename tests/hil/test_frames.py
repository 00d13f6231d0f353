"""`regen-hil dbc frames`: a bus log's frames decoded, each with its E2E verdict, or --stats per
message. The logs are a short `sil --bus-log` ride's, read back here with python-can and
decoded with cantools on their own, and copies of them with a byte corrupted, a frame left out
or repeated, a frame cut short."""

import os
import re
import subprocess
import sys
from collections import Counter

import can
import cantools
import pytest

from hil.cli import main
from hil.codec import DBC_PATH

DB = cantools.database.load_file(str(DBC_PATH))
NAMES = {m.frame_id: m.name for m in DB.messages}
LINE = re.compile(r"\s*(?P<t>\d+\.\d{6})  (?:(?P<chan>\S+)  )?(?P<id>[0-9A-F]{3,8})  "
                  r"(?P<rest>.*)")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A 2 s candump ride and 1 s ASC and BLF ones, by format."""
    found = {}
    for fmt, seconds in (("candump", "2"), ("asc", "1"), ("blf", "1")):
        out = tmp_path_factory.mktemp("ride") / fmt
        assert main(["sil", "--duration", seconds, "--bus-log", fmt, "--out", str(out),
                     "--no-progress", "--no-plot"]) == 0
        found[fmt] = next(out.glob("bus.*"))
    return found


@pytest.fixture
def log(logs):
    return logs["candump"]


def frames(capsys, *args):
    """(exit status, stdout lines, stderr) of `regen-hil dbc frames ARGS`."""
    code = main(["dbc", "frames", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out.splitlines(), err


def parsed(lines):
    return [LINE.fullmatch(line).groupdict() for line in lines]


def read_back(path):
    """The log's data frames as python-can reads them, and its first frame's time stamp."""
    with can.LogReader(str(path)) as reader:
        msgs = [m for m in reader if not m.is_error_frame and not m.is_remote_frame]
    return msgs, msgs[0].timestamp


def copy_with(log, tmp_path, edit):
    """A copy of the candump log with ``edit(lines)`` applied to its lines."""
    lines = log.read_text().splitlines()
    edit(lines)
    path = tmp_path / "edited.log"
    path.write_text("\n".join(lines) + "\n")
    return path


def candump_line(line):
    """(stamp, channel, id, data) of a candump -L line."""
    stamp, channel, frame = line.split()[:3]
    ident, data = frame.split("#")
    return float(stamp.strip("()")), channel, int(ident, 16), bytes.fromhex(data)


def index_of(lines, name, nth):
    """The line index of the nth frame of message ``name``."""
    ident = DB.get_message_by_name(name).frame_id
    found = [i for i, line in enumerate(lines) if candump_line(line)[2] == ident]
    return found[nth]


@pytest.mark.parametrize("fmt", ["candump", "asc", "blf"])
def test_every_frame_is_printed_once_at_its_time_with_its_message(logs, capsys, fmt):
    code, lines, err = frames(capsys, logs[fmt])
    assert code == 0 and err == ""
    msgs, t0 = read_back(logs[fmt])
    rows = parsed(lines)
    assert len(rows) == len(msgs)
    assert Counter(r["rest"].split("(")[0] for r in rows) == Counter(
        NAMES[m.arbitration_id] for m in msgs)
    for row, msg in zip(rows, msgs):
        assert int(row["id"], 16) == msg.arbitration_id
        assert float(row["t"]) == pytest.approx(msg.timestamp - t0, abs=1.5e-6)
        assert row["chan"] is None  # one channel: none printed
    # a lock-step ride: every frame's CRC and counter are right, and none is late
    assert all(r["rest"].endswith(")  E2E ok") for r in rows)


def signal_values(rest):
    """{signal: text} of ``NAME(Signal: value unit, ...)  E2E ...``."""
    inside = rest[rest.index("(") + 1:rest.rindex(")  E2E")]
    return dict(part.split(": ", 1) for part in inside.split(", "))


def test_signals_are_the_values_cantools_decodes_with_units_and_value_table_names(log, capsys):
    _, lines, _ = frames(capsys, log)
    msgs, _ = read_back(log)
    checked = Counter()
    for row, msg in list(zip(parsed(lines), msgs))[::7]:
        message = DB.get_message_by_frame_id(msg.arbitration_id)
        decoded = message.decode(msg.data, decode_choices=True)
        shown = signal_values(row["rest"])
        assert list(shown) == [s.name for s in message.signals]
        for signal in message.signals:
            value, text = decoded[signal.name], shown[signal.name]
            if isinstance(value, cantools.database.namedsignalvalue.NamedSignalValue):
                assert text == value.name
                continue
            number = text.split()[0]
            assert float(number) == pytest.approx(value, abs=signal.scale / 2)
            if signal.unit:  # FaultBits too ("0 bitfield"), its set bits named after it
                assert text == f"{number} {signal.unit}" or (
                    signal.name == "FaultBits" and text.startswith(f"{number} bitfield ("))
        checked[message.name] += 1
    assert set(checked) == {"ESC_CMD", "SENSOR_ADC", "WHEEL_SPEED", "RIDER_INPUT", "FW_STATUS"}


def test_fault_bits_are_named_by_the_fault_code_table(tmp_path, capsys):
    """FaultBits bit i is LastFaultCode i + 1: bits 1 and 10 are E2eError and SensorFault."""
    from hil.codec import Codec

    codec = Codec()
    frame_id, data = codec.encode("FW_STATUS", {"State": 5, "FaultBits": (1 << 1) | (1 << 10),
                                                "LastFaultCode": 11, "SpeedEstimate": 0.57,
                                                "SocEstimate": 50, "BankSoe": 60}, 3)
    path = tmp_path / "one.log"
    path.write_text(f"(10.000000) can0 {frame_id:03X}#{data.hex().upper()}\n")
    code, lines, _ = frames(capsys, path)
    assert code == 0
    values = signal_values(parsed(lines)[0]["rest"])
    assert values["FaultBits"] == "1026 bitfield (E2eError|SensorFault)"  # the unit as cantools
    assert values["State"] == "Fault" and values["LastFaultCode"] == "SensorFault"
    assert values["SpeedEstimate"] == "0.57 m/s"  # cantools says 0.5700000000000001


def errors_of(capsys, path):
    code, lines, _ = frames(capsys, path, "--errors")
    assert code == 0
    return [(float(r["t"]), int(r["id"], 16), r["rest"]) for r in parsed(lines)]


def test_a_corrupted_byte_is_a_crc_error_at_its_frame_and_the_only_error(log, tmp_path, capsys):
    _, t0 = read_back(log)
    at = {}

    def corrupt(lines):
        i = at["i"] = index_of(lines, "ESC_CMD", 40)
        stamp, channel, ident, data = candump_line(lines[i])
        data = data[:3] + bytes([data[3] ^ 0x10]) + data[4:]
        at["t"] = stamp
        lines[i] = f"({stamp:.6f}) {channel} {ident:03X}#{data.hex().upper()} R"

    path = copy_with(log, tmp_path, corrupt)
    found = errors_of(capsys, path)
    assert len(found) == 1  # the next frame's counter steps over it: no jump reported there
    t, ident, rest = found[0]
    assert ident == 0x100 and t == pytest.approx(at["t"] - t0, abs=1.5e-6)
    assert "E2E CRC error (byte 0 is" in rest
    _, lines, _ = frames(capsys, path)
    assert lines[at["i"]].endswith(rest) and sum("E2E ok" not in x for x in lines) == 1


def test_a_frame_left_out_is_a_counter_jump_at_the_next_one(log, tmp_path, capsys):
    _, t0 = read_back(log)
    at = {}

    def drop(lines):
        i = index_of(lines, "SENSOR_ADC", 100)
        before = candump_line(lines[i])[3][1] & 0x0F
        del lines[i]
        j = index_of(lines, "SENSOR_ADC", 100)  # the one after it, now the 100th
        at["t"], at["counter"] = candump_line(lines[j])[0], candump_line(lines[j])[3][1] & 0x0F
        at["before"] = (before - 1) % 15

    found = errors_of(capsys, copy_with(log, tmp_path, drop))
    assert len(found) == 1
    t, ident, rest = found[0]
    assert ident == 0x110 and t == pytest.approx(at["t"] - t0, abs=1.5e-6)
    assert rest.endswith(f"E2E counter jump {at['before']} -> {at['counter']} (1 frame lost); "
                         "late: 4.00 ms after the previous (cycle 2 ms)")


def _with_counters(counters, bad=()):
    """A candump log of WHEEL_SPEED frames 2 ms apart with these alive counters, each with its
    CRC (those at the indices ``bad``: a wrong one)."""
    from firmware import e2e

    lines = []
    for i, counter in enumerate(counters):
        data = bytearray(DB.get_message_by_name("WHEEL_SPEED").encode(
            {"WHEEL_SPEED_CRC": 0, "WHEEL_SPEED_Counter": 0, "HallPeriod": 1000,
             "HallEdges": i, "HallReverse": 0}))
        e2e.protect(0x120, data, counter)
        data[0] ^= 0xFF * (i in bad)
        lines.append(f"({1798134472 + i * 0.002:.6f}) can0 120#{data.hex().upper()} R")
    return "\n".join(lines) + "\n"


def test_a_counter_jump_says_how_many_frames_were_lost_counting_modulo_15(tmp_path, capsys):
    """2 -> 4 is one frame lost, 5 -> 1 (the counter wraps at 15) ten; a frame between with a
    CRC error came, and is no lost one; 15 is no counter value (its own verdict)."""
    path = tmp_path / "jumps.log"
    path.write_text(_with_counters([1, 2, 4, 5, 1, 2, 3, 5, 6, 15], bad=(6,)))
    verdicts = [rest.split("E2E ")[1] for _, _, rest in errors_of(capsys, path)]
    assert verdicts[:3] == ["counter jump 2 -> 4 (1 frame lost)",
                            "counter jump 5 -> 1 (10 frames lost)"] + verdicts[2:3]
    assert verdicts[2].startswith("CRC error")
    assert verdicts[3:] == ["counter jump 2 -> 5 (1 frame lost, besides 1 with an error)",
                            "invalid counter 15 (0..14)"]
    _, table, _ = frames(capsys, path, "--stats")
    assert any("1 frames with an invalid alive counter (15)" in line for line in table)


def test_a_frame_sent_twice_is_a_repeated_counter(log, tmp_path, capsys):
    def repeat(lines):
        i = index_of(lines, "WHEEL_SPEED", 10)
        lines.insert(i + 1, lines[i])

    found = errors_of(capsys, copy_with(log, tmp_path, repeat))
    assert [(ident, rest.split("E2E ")[1]) for _, ident, rest in found] == [
        (0x120, f"repeated counter {10 % 15}")]


def test_errors_lists_exactly_the_damaged_frames_and_stats_counts_them(log, tmp_path, capsys):
    damaged = {}

    def damage(lines):
        for name, nth, how in (("ESC_CMD", 5, "crc"), ("FW_STATUS", 3, "crc"),
                               ("RIDER_INPUT", 7, "short"), ("SENSOR_ADC", 300, "drop")):
            i = index_of(lines, name, nth)
            stamp, channel, ident, data = candump_line(lines[i])
            if how == "drop":
                del lines[i]
                stamp = candump_line(lines[index_of(lines, name, nth)])[0]
            else:
                data = data[:-1] if how == "short" else data[:-1] + bytes([data[-1] ^ 1])
                lines[i] = f"({stamp:.6f}) {channel} {ident:03X}#{data.hex().upper()} R"
            damaged[(round(stamp, 6), ident)] = how

    path = copy_with(log, tmp_path, damage)
    _, t0 = read_back(path)
    found = errors_of(capsys, path)
    assert {(round(t + t0, 6), ident) for t, ident, _ in found} == set(damaged)
    kinds = Counter(damaged.values())
    code, lines, _ = frames(capsys, path, "--stats")
    assert code == 0
    total = total_row(lines)
    late, crc, jumps, repeats, malformed = map(int, total[3:])
    assert (crc, jumps, repeats, malformed) == (kinds["crc"], kinds["drop"], 0, kinds["short"])
    # the SENSOR_ADC after the one left out, and the RIDER_INPUT after the short one: RIDER_INPUT's
    # periods leave that one out (a row of its own), so its next frame is two cycles after the last
    assert late == 2


def stats_table(lines):
    """The --stats table's header and rows by message, up to its total row."""
    header = re.split(r"\s{2,}", lines[0].strip())
    rows = {}
    for line in lines[1:]:
        cells = line.split()
        if cells[0] == "total":
            break
        rows[cells[0]] = dict(zip(header, cells))
    return header, rows


def total_row(lines):
    """The cells of the --stats table's total row (the bus load lines follow it)."""
    return next(line.split() for line in lines if line.startswith("total"))


@pytest.mark.parametrize("fmt", ["candump", "blf"])
def test_stats_periods_are_the_dbcs_cycle_times_on_a_lock_step_log(logs, capsys, fmt):
    code, lines, err = frames(capsys, logs[fmt], "--stats")
    assert code == 0 and err == ""
    header, rows = stats_table(lines)
    assert header == ["message", "id", "count", "load %", "cycle ms", "mean ms", "min ms",
                      "max ms", "late", "CRC errors", "jumps", "repeats", "malformed"]
    msgs, _ = read_back(logs[fmt])
    counts = Counter(NAMES[m.arbitration_id] for m in msgs)
    # SPEED_TARGET, a cyclic message, none sent: a row of 0; HIL_CTRL, an event one: no row
    assert set(rows) == {m.name for m in DB.messages} - {"HIL_CTRL"}
    for message in (m for m in DB.messages if m.name in rows):
        row = rows[message.name]
        assert int(row["count"]) == counts[message.name]
        assert row["id"] == f"0x{message.frame_id:03X}"
        assert all(row[k] == "0" for k in ("late", "CRC errors", "jumps", "repeats",
                                           "malformed"))
        if counts[message.name] > 1:
            assert float(row["mean ms"]) == message.cycle_time
            # each frame stamped within its period, after those sent before it
            assert message.cycle_time - 0.5 < float(row["min ms"]) <= message.cycle_time
            assert message.cycle_time <= float(row["max ms"]) < message.cycle_time + 0.5
    assert rows["SPEED_TARGET"]["count"] == "0" and rows["SPEED_TARGET"]["mean ms"] == "-"
    assert total_row(lines)[:2] == ["total", str(len(msgs))]


def test_stats_give_the_bus_load_the_frames_put_on_the_bus_over_the_logs_span(log, capsys):
    """Counted by hand: 55 + 10 n bits a standard frame (dbc check's worst case) over the time
    from the first frame to the last, at the DBC's 500 kbit/s; set against dbc check's figure."""
    from hil.dbc_check import check

    msgs, t0 = read_back(log)
    span = msgs[-1].timestamp - t0
    bits = Counter()
    for m in msgs:
        bits[NAMES[m.arbitration_id]] += 55 + 10 * len(m.data)
    code, lines, _ = frames(capsys, log, "--stats")
    _, rows = stats_table(lines)
    for name, row in rows.items():
        assert float(row["load %"]) == pytest.approx(100 * bits[name] / span / 500e3,
                                                     abs=0.005), name
    whole = 100 * sum(bits.values()) / span / 500e3
    assert 30 < whole < check(DBC_PATH).total_load_pct  # no SPEED_TARGET, HIL_CTRL sent
    assert float(total_row(lines)[2]) == pytest.approx(whole, abs=0.01)
    assert lines[-1] == (f"bus load: {whole:.2f} % of 500 kbit/s, {sum(bits.values())} bits "
                         f"(55 + 10 n a frame, as dbc check counts) in the {span:.3f} s from "
                         f"the earliest frame to the latest; the DBC's worst case: "
                         f"{check(DBC_PATH).total_load_pct:.2f} %")
    # over a window: --start to the last frame up to --end, the frames --message picks
    _, lines, _ = frames(capsys, log, "--stats", "--start", "0.5", "--end", "0.6",
                         "--message", "WHEEL_SPEED")
    _, rows = stats_table(lines)
    assert rows["WHEEL_SPEED"]["load %"] == f"{100 * 51 * 105 / 0.1 / 500e3:.2f}"
    assert " 5355 bits " in lines[-1] and " in the 0.100 s " in lines[-1]
    # the line says that window, and sets the load against WHEEL_SPEED's worst case alone
    wheel = next(r for r in check(DBC_PATH).rows if r.name == "WHEEL_SPEED").load_pct
    assert lines[-1].endswith(" in the 0.100 s from --start 0.5 s to the latest frame up to "
                              f"--end 0.6 s; the DBC's worst case for WHEEL_SPEED: {wheel:.2f} %")
    _, lines, _ = frames(capsys, log, "--stats", "--start", "0.5")
    assert f" in the {span - 0.5:.3f} s from --start 0.5 s to the latest frame; " in lines[-1]


def test_message_filter_takes_names_and_ids_and_repeats(log, capsys):
    msgs, _ = read_back(log)
    _, lines, _ = frames(capsys, log, "--message", "FW_STATUS", "--message", "0x130")
    rows = parsed(lines)
    assert len(rows) == sum(m.arbitration_id in (0x200, 0x130) for m in msgs)
    assert {r["id"] for r in rows} == {"200", "130"}
    _, bare_hex, _ = frames(capsys, log, "--message", "200")  # as candump and these lines
    assert bare_hex == [line for line in lines if " 200  FW_STATUS(" in line]


def test_time_window_counts_from_the_first_frame_and_keeps_its_ends(log, capsys):
    msgs, t0 = read_back(log)
    _, lines, _ = frames(capsys, log, "--start", "0.5", "--end", "0.6")
    times = [float(r["t"]) for r in parsed(lines)]
    expected = [round(m.timestamp - t0, 6) for m in msgs
                if 0.5 <= round(m.timestamp - t0, 6) <= 0.6]
    assert times == expected and times[0] == 0.5 and times[-1] == 0.6
    _, stats, _ = frames(capsys, log, "--stats", "--start", "0.5", "--end", "0.6",
                         "--message", "WHEEL_SPEED")
    _, rows = stats_table(stats)
    assert rows["WHEEL_SPEED"]["count"] == "51" and list(rows) == ["WHEEL_SPEED"]


def test_frames_stamped_before_the_first_line_are_all_counted_from_the_earliest(log, tmp_path,
                                                                                 capsys):
    """Two captures put one after the other, the second on can1 and 1 s earlier, with a CRC
    error in it: every frame is listed, counted and found by --errors, times from the earliest
    stamp, the span from the earliest frame to the latest; and a log whose first two lines
    are swapped loses neither."""
    head = log.read_text().splitlines()[:200]
    second = []
    for line in head:
        stamp, _, ident, data = candump_line(line)
        second.append(f"({stamp - 1:.6f}) can1 {ident:03X}#{data.hex().upper()} R")
    i = index_of(second, "ESC_CMD", 3)
    stamp, _, ident, data = candump_line(second[i])
    second[i] = f"({stamp:.6f}) can1 {ident:03X}#{bytes([data[0] ^ 1]).hex().upper()}" \
                f"{data[1:].hex().upper()} R"
    path = tmp_path / "two.log"
    path.write_text("\n".join(head + second) + "\n")
    t0 = candump_line(second[0])[0]
    code, lines, err = frames(capsys, path)
    assert code == 0 and len(lines) == 400
    assert "earliest" in err and f"{path}:201" in err  # said once where times count from
    assert sorted(float(r["t"]) for r in parsed(lines))[0] == 0.0
    assert float(parsed(lines)[0]["t"]) == pytest.approx(candump_line(head[0])[0] - t0,
                                                         abs=1.5e-6)
    code, found, _ = frames(capsys, path, "--errors")
    assert code == 0 and len(found) == 1 and "can1" in found[0] and "CRC error" in found[0]
    assert float(parsed(found)[0]["t"]) == pytest.approx(stamp - t0, abs=1.5e-6)
    code, on_can1, _ = frames(capsys, path, "--log-channel", "can1")
    assert code == 0 and len(on_can1) == 200
    code, table, _ = frames(capsys, path, "--stats")
    assert code == 0 and total_row(table)[:2] == ["total", "400"]
    assert any(line.startswith("can1 ") for line in table)
    span = candump_line(head[-1])[0] - t0
    assert all(f" in the {span:.3f} s " in line for line in table if line.startswith("bus load"))

    swapped = log.read_text().splitlines()[:40]
    swapped[0], swapped[1] = swapped[1], swapped[0]
    path.write_text("\n".join(swapped) + "\n")
    code, lines, _ = frames(capsys, path)
    assert code == 0 and [r["id"] for r in parsed(lines)] == [
        f"{candump_line(x)[2]:03X}" for x in swapped]
    assert float(parsed(lines)[1]["t"]) == 0.0


def test_a_log_of_two_buses_shows_channels_and_log_channel_picks_one(log, tmp_path, capsys):
    """can1 carries the same frames a microsecond later, and a foreign id once."""
    def second_bus(lines):
        doubled = []
        for line in lines[:200]:
            stamp, _, ident, data = candump_line(line)
            doubled += [line, f"({stamp + 1e-6:.6f}) can1 {ident:03X}#{data.hex().upper()} R"]
        doubled.append(f"({stamp + 1e-3:.6f}) can1 7FF#010203 R")
        lines[:] = doubled

    path = copy_with(log, tmp_path, second_bus)
    _, lines, _ = frames(capsys, path)
    rows = parsed(lines)
    assert Counter(r["chan"] for r in rows) == {"can0": 200, "can1": 201}
    assert lines[-1].endswith("can1  7FF  unknown [3] 01 02 03")
    assert all(r["rest"].endswith("E2E ok") for r in rows[:-1])  # each bus's counters apart
    _, only, _ = frames(capsys, path, "--log-channel", "can1")
    assert only == [line.replace("can1  ", "") for line in lines if "  can1  " in line]
    _, stats, _ = frames(capsys, path, "--stats")
    table = stats[:next(i for i, line in enumerate(stats) if line.startswith("total"))]
    on = Counter(line.split()[0] for line in table[1:])
    assert [line.split()[:2] for line in table[-2:]] == [["can1", "FW_STATUS"],
                                                           ["can1", "unknown"]]
    # SPEED_TARGET, never sent, has its row of 0 on one channel (the first of the most DBC
    # frames), not on every channel of the log
    assert [line.split()[:4] for line in table if "SPEED_TARGET" in line] == [
        ["can0", "SPEED_TARGET", "0x140", "0"]]
    assert on == {"can0": 6, "can1": 6}


@pytest.mark.parametrize("make, args, message", [
    (None, ["missing.log"], "missing.log: no such bus log"),
    ("folder", ["dir.log"], "dir.log: is a folder, not a bus log"),
    ("cap.trc", ["cap.trc"], "cap.trc: expected a bus log (.log, .asc, .blf); convert it to a "
                             "candump log with python -m can.logconvert"),
    ("bad", ["bad.log"], "bad.log:2: field data: '0102F' has an odd number of hex digits"),
    ("good", ["good.log", "--message", "ESC_CDM"],
     "--message ESC_CDM: no such message in the DBC (did you mean ESC_CMD?"),
    ("good", ["good.log", "--log-channel", "can7"],
     "good.log: no frame on channel can7 (--log-channel); its channels: can0"),
    ("good", ["good.log", "--start", "2", "--end", "1"], "--end 1 is before --start 2"),
    ("good", ["good.log", "--stats", "--errors"], "--errors lists the frames with an error"),
])
def test_bad_input_is_one_line_naming_file_and_line_and_exit_2(tmp_path, capsys, monkeypatch,
                                                               make, args, message):
    monkeypatch.chdir(tmp_path)
    frame = "(1.000000) can0 7FF#0102"
    if make == "folder":
        (tmp_path / "dir.log").mkdir()
    elif make == "cap.trc":
        (tmp_path / "cap.trc").write_text("")
    elif make == "bad":
        (tmp_path / "bad.log").write_text(f"{frame}\n(1.002000) can0 7FF#0102F\n")
    elif make == "good":
        (tmp_path / "good.log").write_text(f"{frame}\n")
    code, lines, err = frames(capsys, *args)
    assert code == 2 and lines == []
    assert err.startswith(f"regen-hil: error: {message}") and err.count("\n") == 1


@pytest.mark.parametrize("fmt, name, kind", [
    ("blf", "copy.log", "a BLF file (it starts with LOGG) named .log: rename it copy.blf"),
    ("asc", "copy.log", "a Vector ASC log (its first line is an ASC header's) named .log: "
                        "rename it copy.asc"),
    ("candump", "copy.asc", "a candump -L log (its first line is a candump frame's) named "
                            ".asc: rename it copy.log"),
    ("asc", "copy.blf", "a Vector ASC log (its first line is an ASC header's) named .blf: "
                        "rename it copy.asc"),
])
def test_a_log_under_another_formats_suffix_is_named_as_what_it_is(logs, tmp_path, capsys, fmt,
                                                                     name, kind):
    """A BLF copied to .log was "not a readable bus log ... got 'LOGG\\x00...'"."""
    path = tmp_path / name
    path.write_bytes(logs[fmt].read_bytes())
    for args in ([], ["--stats"]):
        code, lines, err = frames(capsys, path, *args)
        assert (code, lines, err) == (2, [], f"regen-hil: error: {path}: not a readable bus "
                                             f"log: {kind}\n")


def _cut_logs(logs, tmp_path):
    """(name, the whole log, a copy cut short as a crash or a full disk leaves it, what the line
    says of it, how many of the whole log's frames it still holds whole)."""
    out = []
    text = logs["candump"].read_text()
    lines = text.splitlines(keepends=True)
    cut = tmp_path / "cut.log"  # the writer killed mid-line: a frame cut in half
    cut.write_text("".join(lines[:300]) + lines[300][:30])
    out.append(("candump", logs["candump"], cut, "its last line 301 has no end of line, so it is "
                "left out (it may be a frame cut in half); read up to there, 300 frames", 300))
    asc = logs["asc"].read_text().splitlines(keepends=True)
    events = [i for i, line in enumerate(asc) if " Rx " in line]
    at = events[len(events) // 2]
    cut = tmp_path / "cut.asc"  # mid-line, no End TriggerBlock
    cut.write_text("".join(asc[:at]) + asc[at][:len(asc[at]) // 2])
    kept = len(events) // 2
    out.append(("asc", logs["asc"], cut, f"its last line {at + 1} has no end of line, so it is "
                "left out (it may be a frame cut in half), and it ends inside its trigger block "
                f"(no End TriggerBlock); read up to there, {kept} frames", kept))
    blf = logs["blf"].read_bytes()
    cut = tmp_path / "cut.blf"  # head -c: a full disk, the header written when it was closed
    cut.write_bytes(blf[:len(blf) // 2])
    whole = len(list(can.BLFReader(str(cut))))
    out.append(("blf", logs["blf"], cut, f"{len(blf) // 2} bytes of the {len(blf)} its header "
                f"gives; read up to there, {whole} frames", whole))
    return out


def test_a_log_cut_short_is_read_as_far_as_it_is_whole_and_said_so(logs, tmp_path, capsys):
    """A rig that crashed (SIGKILL, a full disk) leaves its log cut short: it was refused (exit
    2), while python-can reads its frames. It is read as far as it is whole, each frame as the
    whole log's (a frame cut in half is left out), exit 0, with one line on stderr first
    saying so, where it ends and how many frames it holds; --stats too."""
    for name, whole, cut, said, kept in _cut_logs(logs, tmp_path):
        _, all_lines, _ = frames(capsys, whole)
        code, lines, err = frames(capsys, cut)
        assert code == 0, (name, err)
        assert lines == all_lines[:kept], name  # never misread, none made up
        last_s = parsed(lines)[-1]["t"]
        assert err == (f"regen-hil: {cut}: truncated: {said}, the last at {last_s} s from the "
                       "first\n"), name
        code, stats, err = frames(capsys, cut, "--stats")
        total = next(line for line in stats if line.startswith("total"))
        assert code == 0 and total.split()[:2] == ["total", str(kept)], (name, stats)
        assert err.startswith(f"regen-hil: {cut}: truncated: "), name


def test_a_blf_whose_writer_was_killed_is_read_with_its_times_from_0_and_said_so(logs,
                                                                                tmp_path,
                                                                                capsys):
    """python-can's BLF writer killed before it closed its file leaves the header's size and
    start time unwritten: python-can reads its frames with times from 0. Its frames are the
    whole log's."""
    data = logs["blf"].read_bytes()
    header = can.BLFReader(str(logs["blf"]))
    header.stop()
    left = tmp_path / "open.blf"  # as BLFWriter leaves it: header size, no start time
    left.write_bytes(data[:16] + (144).to_bytes(8, "little") + data[24:40] + bytes(32)
                     + data[72:])
    assert can.BLFReader(str(left)).start_timestamp == 0
    _, all_lines, _ = frames(capsys, logs["blf"])
    code, lines, err = frames(capsys, left)
    assert code == 0 and lines == all_lines
    assert err == (f"regen-hil: {left}: truncated: its header was never completed (the writer "
                   f"did not close the file); read up to there, {len(lines)} frames, the last "
                   f"at {parsed(lines)[-1]['t']} s from the first (its header gives no start "
                   "time, so python-can gives its times from 0, the log's start, not from a "
                   "date)\n")


def test_a_blf_ride_killed_outright_reads_back_with_its_absolute_times(logs, tmp_path, capsys):
    """`sil --bus-log blf` SIGKILLed mid-ride: its BLF's header had no start time (python-can
    writes the header as it closes the file), so python-can read its frames with times from
    0, and `dbc frames` said so. Now they read back dated: the first at the whole second the
    ride started, each at the time a candump log of the ride has for it."""
    import signal
    import time

    out = tmp_path / "killed"
    launched = time.time()
    proc = subprocess.Popen([sys.executable, "-m", "hil", "sil", "--bus-log", "blf", "--out",
                             str(out), "--no-progress", "--no-plot"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    blf = out / "bus.blf"
    try:
        deadline = time.monotonic() + 120
        while not (blf.exists() and blf.stat().st_size > 20_000):  # some 2000 frames
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    killed = [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in can.BLFReader(str(blf))]
    start = killed[0][0]
    assert start == int(start) and int(launched) <= start <= time.time()
    msgs, ride_start = read_back(logs["candump"])  # the same ride's first 2 s, another start
    ride = [(m.timestamp - ride_start, m.arbitration_id, bytes(m.data)) for m in msgs]
    n = min(len(killed), len(ride))
    assert n >= 1000
    assert [(i, d) for _, i, d in killed[:n]] == [(i, d) for _, i, d in ride[:n]]
    assert max(abs(t - start - t0) for (t, _, _), (t0, _, _) in zip(killed, ride)) < 1e-6
    code, lines, err = frames(capsys, blf)
    assert code == 0 and len(lines) == len(killed)
    assert err.endswith(f"{len(killed)} frames, the last at {parsed(lines)[-1]['t']} s from "
                        "the first\n"), err


def command(*args):
    """`regen-hil dbc frames ARGS` as a process whose stdout is a pipe, block-buffered as in a
    shell (``PYTHONUNBUFFERED`` unset)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.Popen([sys.executable, "-m", "hil", "dbc", "frames", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)


def test_a_pipe_closed_early_ends_it_quietly(log):
    """`| head -1`: no traceback, no "Exception ignored" at exit, status 1."""
    proc = command(log)
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert first.decode().startswith("  0.000000  120  WHEEL_SPEED(")
    assert err == "" and proc.returncode == 1


def test_a_pipe_closed_before_a_short_output_ends_it_quietly(log):
    """`--stats | true`: the table fits in stdout's buffer, so the write fails at the last
    flush; that used to print "Exception ignored ... BrokenPipeError" and exit 120."""
    proc = command(log, "--stats")
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert err == "" and proc.returncode == 1


@pytest.fixture(scope="module")
def short_logs(tmp_path_factory):
    """0.1 s rides' logs, by format: each of the 12 ways below decodes its log whole."""
    found = {}
    for fmt in ("candump", "asc", "blf"):
        out = tmp_path_factory.mktemp("short") / fmt
        assert main(["sil", "--duration", "0.1", "--bus-log", fmt, "--out", str(out),
                     "--no-progress", "--no-plot"]) == 0
        found[fmt] = next(out.glob("bus.*"))
    return found


# `regen-hil dbc frames NAME --stats` for each log given, with its standard input (fd 0) each
# of: a pipe read as `-` and as /dev/stdin, and the log redirected (`< bus.log`) read as
# /dev/stdin and /dev/fd/0: a process, as from a shell, for the 12 ways (one each was 13 s of
# imports). Prints their (exit status, stdout lines, stderr) as JSON.
STDIN_FORMS = """
import contextlib, io, json, os, sys, threading
from hil.cli import main
done = []
for path in sys.argv[1:]:
    for name, piped in (("-", True), ("/dev/stdin", True), ("/dev/stdin", False),
                        ("/dev/fd/0", False)):
        writer = None
        if piped:
            read, write = os.pipe()
            data = open(path, "rb").read()
            writer = threading.Thread(target=lambda w=write: open(w, "wb").write(data))
            writer.start()
        else:
            read = os.open(path, os.O_RDONLY)
        os.dup2(read, 0)
        os.close(read)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["dbc", "frames", name, "--stats"])
        if writer is not None:
            writer.join()
        done.append([path, name, piped, code, out.getvalue().splitlines(), err.getvalue()])
print(json.dumps(done))
"""


def test_a_log_on_standard_input_or_a_pipe_reads_as_the_file_does(short_logs, tmp_path,
                                                                  capsys):
    """`head log | regen-hil dbc frames -`, `/dev/stdin` or a FIFO: the same lines as from the
    file, any of the three formats (told by its first bytes); a bad line named as
    <stdin>'s."""
    import json
    import threading

    done = subprocess.run([sys.executable, "-c", STDIN_FORMS, *map(str, short_logs.values())],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    ways = json.loads(done.stdout)
    assert len(ways) == 12
    expected = {str(path): frames(capsys, path, "--stats")[1] for path in short_logs.values()}
    for path, name, piped, code, lines, err in ways:
        assert code == 0 and lines == expected[path], (path, name, piped, err)
    log = short_logs["candump"]
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    writer = threading.Thread(target=lambda: fifo.write_bytes(log.read_bytes()))
    writer.start()
    assert frames(capsys, fifo, "--start", "0.05")[:2] == frames(capsys, log,
                                                                 "--start", "0.05")[:2]
    writer.join(timeout=60)
    done = subprocess.run([sys.executable, "-m", "hil", "dbc", "frames", "-"],
                          input=b"(1.000000) can0 120#00\nnot a frame\n", capture_output=True,
                          timeout=120)
    assert done.returncode == 2 and done.stdout == b""
    assert done.stderr.decode().startswith("regen-hil: error: <stdin>:2: not a readable bus "
                                           "log"), done.stderr


def test_a_live_capture_piped_in_is_read_up_to_ctrl_c(log):
    """`candump -L can0 | regen-hil dbc frames -`, then Ctrl-C: what came is the log."""
    import signal
    import time

    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    proc = subprocess.Popen([sys.executable, "-m", "hil", "dbc", "frames", "-", "--stats"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    lines = log.read_text().splitlines(True)[:100]
    proc.stdin.write("".join(lines).encode() + b"(1798134472.9) can0 12")  # a line cut off
    proc.stdin.flush()
    wchan = f"/proc/{proc.pid}/wchan"
    for _ in range(600):  # until it waits on the pipe for more (not a timing of it)
        with open(wchan) as f:
            if "pipe" in f.read():
                break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    proc.stdin.close()
    assert proc.returncode == 0, err
    assert total_row(out.decode().splitlines())[:2] == ["total", "100"]
    assert "truncated: its last line 101 has no end of line" in err.decode()


def test_help_explains_the_line_and_gives_examples(capsys):
    with pytest.raises(SystemExit) as done:
        main(["dbc", "frames", "--help"])
    text = capsys.readouterr().out
    assert done.value.code == 0
    assert "usage: regen-hil dbc frames" in text and "examples:" in text
    assert "regen-hil dbc frames capture.blf --stats" in text
    # every verdict a line can end with is named (a test above prints each)
    flat = " ".join(text.split())
    assert all(v in flat for v in ("ok, CRC error", "counter jump A -> B (N frames lost",
                                   "repeated counter", "invalid counter 15"))


def test_a_message_name_or_3_digit_id_picks_no_29_bit_frame_of_that_id(log, tmp_path, capsys):
    """A J1939 node's 29-bit 0x00000110 is not SENSOR_ADC; 8 hex digits pick it, as candump."""
    path = copy_with(log, tmp_path, lambda lines: lines.insert(
        3, f"({candump_line(lines[2])[0]:.6f}) can0 00000110#0102030405060708 R"))
    for pick in ("SENSOR_ADC", "0x110", "110"):
        _, lines, _ = frames(capsys, path, "--message", pick)
        assert lines and {r["id"] for r in parsed(lines)} == {"110"}, pick
        _, stats, _ = frames(capsys, path, "--message", pick, "--stats")
        assert [line.split()[0] for line in stats[1:]] == ["SENSOR_ADC", "total", "bus"], pick
    for pick in ("0x00000110", "00000110"):
        _, lines, _ = frames(capsys, path, "--message", pick)
        assert [r["id"] for r in parsed(lines)] == ["00000110"], pick


def test_a_bare_id_is_hex_as_candump_writes_it_and_a_foreign_one_is_picked_too(log, tmp_path,
                                                                               capsys):
    """110 is SENSOR_ADC's 0x110, not the 0x06E that 110 is in decimal (a frame here too)."""
    path = copy_with(log, tmp_path, lambda lines: lines.insert(
        3, f"({candump_line(lines[2])[0]:.6f}) can0 06E#0102 R"))
    _, lines, _ = frames(capsys, path, "--message", "110")
    assert lines and {r["id"] for r in parsed(lines)} == {"110"}
    for pick in ("06E", "0x6E", "0x06e"):
        _, lines, _ = frames(capsys, path, "--message", pick)
        assert [r["id"] for r in parsed(lines)] == ["06E"], pick


@pytest.mark.parametrize("pick, message", [
    ("272", "--message 272: ids are read in hex, as candump writes them, but 272 in decimal is "
            "SENSOR_ADC's id (0x110): give SENSOR_ADC or 110 for that frame, 0x272 for the frame "
            "0x272"),
    ("512", "--message 512: ids are read in hex, as candump writes them, but 512 in decimal is "
            "FW_STATUS's id (0x200)"),
    ("2032", "--message 2032: no message of the DBC, nor an id in hex as candump writes one: 3 "
             "digits for an 11-bit id (110), 8 for a 29-bit one (00000110), or 0x and 1 to 8 "
             "digits (0x110); 2032 in decimal is HIL_CTRL's id, 0x7F0"),
    ("6E", "--message 6E: no message of the DBC, nor an id in hex as candump writes one"),
    ("0x123456789", "--message 0x123456789: no message of the DBC, nor an id in hex"),
    ("800", "--message 800: not a CAN id (at most 7FF with 3 digits, 1FFFFFFF with 8)"),
    ("20000000", "--message 20000000: not a CAN id"),
])
def test_an_id_that_is_ambiguous_or_malformed_is_refused_in_one_line(log, capsys, pick,
                                                                     message):
    code, lines, err = frames(capsys, log, "--message", pick)
    assert code == 2 and lines == []
    assert err.startswith(f"regen-hil: error: {message}") and err.count("\n") == 1


@pytest.fixture(scope="module")
def log_5ms(tmp_path_factory):
    out = tmp_path_factory.mktemp("ride5")
    assert main(["sil", "--duration", "0.5", "--bus-log", "--out", str(out), "--no-progress",
                 "--no-plot",
                 "--set", "firmware.control_period_s=0.005",
                 "--set", "firmware.rider_cycle_steps=2"]) == 0
    return out / "bus.log"


def test_a_log_at_another_period_is_timed_by_its_start_or_the_stats_say_why_all_is_late(
        log_5ms, tmp_path, capsys):
    """sil --bus-log at 5 ms has no HIL_CTRL START: all every-period frames late against the
    DBC's 2 ms, and --stats says why. With a START stating 5000 us, as run's log has, they
    are judged against the 5 ms they are sent at, and the note says so."""
    _, lines, _ = frames(capsys, log_5ms, "--stats")
    _, rows = stats_table(lines[:-1])
    assert rows["ESC_CMD"]["late"] == str(int(rows["ESC_CMD"]["count"]) - 1)
    assert lines[-1].startswith("note: every frame of ESC_CMD (mean period 5.00 ms, cycle 2 ms)")
    from hil import codec as C
    ident, data = C.Codec().hil_ctrl(C.CMD_START, 0, mode="lockstep", period_s=0.005)
    path = copy_with(log_5ms, tmp_path, lambda lines: lines.insert(0, (
        f"({candump_line(lines[0])[0] - 1e-4:.6f}) can0 {ident:03X}#{data.hex().upper()} R")))
    _, lines, err = frames(capsys, path, "--stats")
    _, rows = stats_table(lines[:-1])
    assert (rows["ESC_CMD"]["cycle ms"], rows["ESC_CMD"]["late"]) == ("5", "0")
    assert (rows["RIDER_INPUT"]["cycle ms"], rows["FW_STATUS"]["cycle ms"]) == ("10", "20")
    assert lines[-1].startswith("note: the log's HIL_CTRL START states a 5 ms control period")
    _, lines, err = frames(capsys, path)
    assert not any("late" in line for line in lines)
    assert err.startswith("regen-hil: the log's HIL_CTRL START states a 5 ms control period")


def cells(line):
    return re.split(r"\s{2,}", line.strip())


def test_remote_and_error_frames_are_printed_counted_and_shown_by_errors(log, tmp_path,
                                                                         capsys):
    """They used to be dropped without a word; an error frame is what to look at first."""
    def add(lines):
        stamp = candump_line(lines[3])[0]
        lines[4:4] = [f"({stamp + 1e-5:.6f}) can0 110#R",
                      f"({stamp + 2e-5:.6f}) can0 20000080#0000000000000000",
                      f"({stamp + 3e-5:.6f}) can0 20000024#0000100000000000 R"]

    path = copy_with(log, tmp_path, add)
    code, lines, _ = frames(capsys, path, "--end", "0.01")
    assert code == 0
    assert lines[4].endswith("  110  SENSOR_ADC remote frame [0]")
    assert lines[5].endswith("  error frame (bus error) [8] 00 00 00 00 00 00 00 00")
    assert lines[6].endswith("  error frame (controller problem|no ack) [8] 00 00 10 00 00 00 "
                             "00 00")
    code, errors, _ = frames(capsys, path, "--errors")
    assert (code, errors) == (0, lines[5:7])
    _, table, _ = frames(capsys, path, "--stats")
    rows = [cells(line) for line in table]
    assert rows[1][:3] == ["error frames", "-", "2"]  # first: what to look at first
    assert ["remote", "0x110", "1"] == [r for r in rows if r[0] == "remote"][0][:3]
    msgs, _ = read_back(log)
    assert rows[-2][:2] == ["total", str(len(msgs) + 3)]
    assert rows[1][3] == "-"  # no load figure for error frames: their bits are not known
    assert "; leaves out 2 error frames, whose bits it cannot count;" in table[-1]
    _, picked, _ = frames(capsys, path, "--message", "SENSOR_ADC", "--end", "0.01")
    assert lines[4] in picked and not any("error frame" in line for line in picked)


def test_remote_and_error_frames_of_an_asc_log(logs, tmp_path, capsys):
    text = logs["asc"].read_text().splitlines()
    end = text.index("End TriggerBlock")
    text[end:end] = [" 0.999990 1  110             Rx   r 8", " 0.999995 1  ErrorFrame"]
    path = tmp_path / "special.asc"
    path.write_text("\n".join(text) + "\n")
    _, lines, _ = frames(capsys, path)
    assert lines[-2:] == ["  0.999990  110  SENSOR_ADC remote frame [8]",
                          "  0.999995  error frame"]


def test_vectors_other_asc_events_are_no_frames_and_not_refused(logs, tmp_path, capsys):
    """Status, statistics, error frames, J1939 transport and CAN FD lines (as CANoe writes
    them) are no classic frame's line: the frame check passes them to python-can's reader."""
    text = logs["asc"].read_text().splitlines()
    end = text.index("End TriggerBlock")
    text[end:end] = [
        " 0.999900 CAN 1 Status:chip status error passive - TxErr: 132 RxErr: 0",
        " 0.999910 1  Statistic: D 0 R 0 XD 0 XR 0 E 0 O 0 B 0.00%",
        " 0.999920 1 ErrorFrame Flags = 0xe CodeExt = 0x20a2 Code = 0x82 ID = 0 DLC = 0",
        " 0.999930 1  J1939TP FEE3p        6    0  0   -   Rx   d 9 A0 0F A6 60 3B D1 40 1F DE",
        " 0.999940 CANFD   1 Rx        300      Name_1 1 0 8  8 01 02 03 04 05 06 07 08   1 2",
        " 0.999950 1  6F9             Rx   d 2 05 0C  Length = 240015 BitCount = 124 ID = 1785"]
    path = tmp_path / "events.asc"
    path.write_text("\n".join(text) + "\n")
    code, lines, err = frames(capsys, path)
    assert (code, err) == (0, "")
    assert lines[-3:] == ["  0.999920  error frame", "  0.999940  300  unknown FD [8] 01 02 03 "
                          "04 05 06 07 08", "  0.999950  6F9  unknown [2] 05 0C"]


@pytest.mark.parametrize("text", ["", "date Thu Dec 24 04:39:31.920 2026\nbase hex  timestamps "
                                      "absolute\ninternal events logged\nBegin Triggerblock Thu "
                                      "Dec 24 04:39:31.920 2026\nEnd TriggerBlock\n"])
@pytest.mark.parametrize("suffix", [".log", ".asc"])
def test_a_log_with_no_frame_is_refused(tmp_path, capsys, text, suffix):
    if suffix == ".log" and text:
        text = "\n"  # a candump log of one empty line
    path = tmp_path / f"empty{suffix}"
    path.write_text(text)
    for args in ([], ["--stats"]):
        code, lines, err = frames(capsys, path, *args)
        assert (code, lines, err) == (2, [], f"regen-hil: error: {path}: no frames\n")


def test_a_selection_that_matches_nothing_says_so_and_exits_1(log, capsys):
    code, lines, err = frames(capsys, log, "--message", "SPEED_TARGET", "--start", "0.5")
    assert (code, lines) == (1, [])
    assert err == f"regen-hil: {log}: no frame matches --message SPEED_TARGET --start 0.5\n"
    code, lines, err = frames(capsys, log, "--errors")  # a clean log: grep finds nothing
    assert (code, lines, err) == (1, [], f"regen-hil: {log}: no frame matches --errors\n")
    code, lines, err = frames(capsys, log, "--stats", "--message", "0x7AA")
    assert code == 1 and total_row(lines)[:2] == ["total", "0"]
    assert err == f"regen-hil: {log}: no frame matches --message 0x7AA\n"


def test_an_asc_with_relative_timestamps_reads_as_the_same_log_absolute(logs, tmp_path, capsys,
                                                                         asc_relative):
    """It was refused, its second SENSOR_ADC "going backwards"."""
    path = tmp_path / "rel.asc"
    path.write_text(asc_relative(logs["asc"].read_text()))
    assert "timestamps relative" in path.read_text()
    code, lines, _ = frames(capsys, path)
    _, absolute, _ = frames(capsys, logs["asc"])
    assert code == 0 and lines == absolute


@pytest.mark.parametrize("frame, message", [
    ("800#00", "field id: 800 is above 7FF, the largest 11-bit id"),
    ("FFFF#00", "field id: 'FFFF' has 4 hex digits: a candump id has 3 (an 11-bit id) or 8"),
    ("40000110#00", "field id: 40000110 is above 1FFFFFFF, the largest 29-bit id"),
    ("110##1" + "00" * 19, "field data: 19 bytes, not a CAN FD frame's length (0 to 8, 12, 16, "
                           "20, 24, 32, 48, 64)"),
    ("110#R9", "field data: 'R9' is not a remote frame's R and DLC (0 to 8)"),
])
def test_a_candump_frame_no_bus_carries_is_refused_at_its_line(log, tmp_path, capsys, frame,
                                                              message):
    path = copy_with(log, tmp_path, lambda lines: lines.insert(
        5, f"({candump_line(lines[4])[0]:.6f}) can0 {frame}"))
    code, lines, err = frames(capsys, path)
    assert (code, lines) == (2, [])
    assert err.startswith(f"regen-hil: error: {path}:6: {message}") and err.count("\n") == 1


def test_a_can_fd_frame_is_marked_fd_in_the_stats_too(log, tmp_path, capsys):
    path = copy_with(log, tmp_path, lambda lines: lines.insert(
        5, f"({candump_line(lines[4])[0]:.6f}) can0 110##1" + "00" * 12))
    _, lines, _ = frames(capsys, path, "--end", "0.001")
    assert any(line.endswith("  110  unknown FD [12] " + " ".join(["00"] * 12))
               for line in lines)
    _, table, _ = frames(capsys, path, "--stats")
    assert [cells(line)[:3] for line in table if line.startswith("unknown")] == [
        ["unknown", "0x110 FD", "1"]]


def test_time_going_backwards_is_named_in_seconds_from_the_first_frame(log, tmp_path, capsys):
    """The candump error printed the log's epoch stamps (1798088150.000420), an ASC's times
    from its start."""
    def back(lines):
        i = index_of(lines, "SENSOR_ADC", 5)
        stamp, channel, ident, data = candump_line(lines[index_of(lines, "SENSOR_ADC", 0)])
        lines.insert(i + 1, f"({stamp:.6f}) {channel} {ident:03X}#{data.hex().upper()}")

    path = copy_with(log, tmp_path, back)
    _, t0 = read_back(log)
    adc = [m.timestamp - t0 for m in read_back(log)[0] if m.arbitration_id == 0x110]
    code, _, err = frames(capsys, path)
    assert code == 2
    line = index_of(path.read_text().splitlines(), "SENSOR_ADC", 5) + 2
    assert err == (f"regen-hil: error: {path}:{line}: field timestamp: {adc[0]:.6f} s goes "
                   f"backwards from line {line - 1}'s {adc[5]:.6f} s, the previous frame 110 "
                   "(times from the log's first frame)\n")


BENCH_DBC = """VERSION ""

NS_ :

BS_:

BU_: BMS

BO_ 256 PACK: 6 BMS
 SG_ Voltage : 0|16@1+ (0.01,0) [0|100] "V" Vector__XXX
 SG_ Current : 16|16@1- (0.01,0) [-300|300] "A" Vector__XXX

BA_DEF_ BO_ "GenMsgCycleTime" INT 0 10000;
BA_ "GenMsgCycleTime" BO_ 256 2;
"""


def test_dbc_decodes_with_another_dbc_and_gives_no_e2e_verdict_where_it_has_none(log, tmp_path,
                                                                                capsys):
    """A bench capture made with another DBC: its messages by its names, no E2E verdict for a
    message without <NAME>_CRC and <NAME>_Counter, the project's ids unknown."""
    dbc = tmp_path / "bench.dbc"
    dbc.write_text(BENCH_DBC)
    msgs, t0 = read_back(log)
    pack = next(m for m in msgs if m.arbitration_id == 0x100)
    volts = int.from_bytes(pack.data[:2], "little") * 0.01
    code, lines, err = frames(capsys, log, "--dbc", dbc, "--message", "PACK", "--end", "0.01")
    assert (code, err) == (0, "")
    assert lines[0] == f"{pack.timestamp - t0:10.6f}  100  PACK(Voltage: {volts:.2f} V, Current: " \
                       f"{int.from_bytes(pack.data[2:4], 'little', signed=True) * 0.01:.2f} A)"
    _, lines, _ = frames(capsys, log, "--dbc", dbc, "--message", "110", "--end", "0.01")
    assert lines and all(" 110  unknown [8] " in line for line in lines)
    _, lines, _ = frames(capsys, log, "--dbc", dbc, "--stats")
    assert stats_table(lines)[1]["PACK"]["count"] == str(sum(m.arbitration_id == 0x100
                                                             for m in msgs))


def _malformed_pack_log(tmp_path):
    """(dbc, log): the bench DBC and a candump log of PACK every 2 ms, with a malformed (short)
    PACK 4 ms after the second frame and a good one 2 ms later."""
    dbc = tmp_path / "bench.dbc"
    dbc.write_text(BENCH_DBC)
    log = tmp_path / "cap.log"
    good, short = "100#010203040506", "100#01020304"
    log.write_text("".join(f"({t:.6f}) can0 {frame}\n" for t, frame in [
        (0.0, good), (0.002, good), (0.006, short), (0.008, good)]))
    return dbc, log


def test_a_messages_late_frames_are_those_its_periods_show_a_malformed_frame_apart(tmp_path,
                                                                                   capsys):
    """PACK every 2 ms, with a malformed (short) PACK 4 ms after the second frame and a good one
    2 ms later: PACK's row, whose periods leave the malformed frame out, showed a 6 ms max and
    0 late, and the malformed row (no periods) 1 late, by the gap that counted it."""
    dbc, log = _malformed_pack_log(tmp_path)
    code, lines, err = frames(capsys, log, "--dbc", dbc, "--stats")
    assert (code, err) == (0, "")
    rows = stats_table(lines)[1]
    assert (rows["PACK"]["count"], rows["PACK"]["max ms"], rows["PACK"]["late"]) == (
        "3", "6.00", "1")
    assert (rows["malformed"]["count"], rows["malformed"]["late"]) == ("1", "0")
    assert total_row(lines)[3] == "1"


def test_the_listing_says_late_the_frames_stats_count_late_a_malformed_frame_apart(tmp_path,
                                                                                   capsys):
    """The log above listed: the malformed PACK late (4 ms after the previous good one) and the
    good one after it on time (2 ms after the malformed one), where --stats counts the good one
    late (6 ms since the last good one) and the malformed one not. The listing now measures
    as --stats does."""
    dbc, log = _malformed_pack_log(tmp_path)
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err, len(lines)) == (0, "", 4)
    assert ["late" in line for line in lines] == [False, False, False, True], lines
    assert lines[2].endswith("malformed: 4 bytes, the DBC's PACK has 6")
    assert lines[3].endswith("; late: 6.00 ms after the previous (cycle 2 ms)")
    code, stat_lines, err = frames(capsys, log, "--dbc", dbc, "--stats")
    assert stats_table(stat_lines)[1]["PACK"]["late"] == str(sum("late" in ln for ln in lines))


MUX_DBC = BENCH_DBC.replace("BA_DEF_", """BO_ 1280 MODE: 3 BMS
 SG_ Page M : 0|8@1+ (1,0) [0|255] "" Vector__XXX
 SG_ CellVolt m0 : 8|16@1+ (0.001,0) [0|65.535] "V" Vector__XXX
 SG_ CellTemp m1 : 8|16@1- (0.5,0) [-40|200] "degC" Vector__XXX

BA_DEF_""", 1)


def test_a_multiplexed_message_of_another_dbc_shows_the_signals_its_page_carries(tmp_path,
                                                                                 capsys):
    """A multiplexed message lists the signals of the multiplexer value the frame carries, as
    cantools decode prints them (a signal of another page is not in the frame); a value the
    DBC gives no signals for is the frame raw with cantools' reason. Both ended the listing
    with a traceback (KeyError, cantools' DecodeError)."""
    dbc = tmp_path / "mux.dbc"
    dbc.write_text(MUX_DBC)
    log = tmp_path / "cap.log"
    log.write_text("(0.000000) can0 500#00D20F\n(0.010000) can0 500#01B5FF\n"
                   "(0.020000) can0 500#070102\n")
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err) == (0, "")
    assert lines == ["  0.000000  500  MODE(Page: 0, CellVolt: 4.050 V)",
                     "  0.010000  500  MODE(Page: 1, CellTemp: -37.5 degC)",
                     "  0.020000  500  MODE [3] 07 01 02  undecodable: expected multiplexer "
                     "id 0 or 1, but got 7"]


def test_a_float_signal_of_another_dbc_is_shown_with_its_fraction(tmp_path, capsys):
    """An IEEE float signal (SIG_VALTYPE_) is shown as cantools decode prints it: 1.75 m was
    shown as 1 m, its raw value taken for an integer count of its scale 1."""
    dbc = tmp_path / "float.dbc"
    dbc.write_text(BENCH_DBC.replace("BA_DEF_", """BO_ 1536 POS: 6 BMS
 SG_ Distance : 0|32@1- (1,0) [-1000|1000] "m" Vector__XXX
 SG_ Heading : 32|16@1- (0.25,0) [-180|180] "deg" Vector__XXX

SIG_VALTYPE_ 1536 Distance : 1;

BA_DEF_""", 1))
    log = tmp_path / "cap.log"
    log.write_text("(0.000000) can0 600#0000E03FF7FF\n")
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err) == (0, "")
    assert lines == ["  0.000000  600  POS(Distance: 1.75 m, Heading: -2.25 deg)"]


@pytest.mark.parametrize("text, message", [
    (None, ": no such file"),
    (BENCH_DBC + "\nBO_ 256 AGAIN: 2 BMS\n SG_ X : 0|8@1+ (1,0) [0|255] \"\" Vector__XXX\n",
     ":16: AGAIN (0x100): frame id 0x100 already belongs to PACK (line 9)"),
    ("BO_ 256 PACK: 6 BMS\n SG_ Voltage : 0|16@1+ >>garbage\n", ":2: cantools cannot parse it"),
])
def test_a_bad_dbc_is_one_line_naming_it_and_nothing_is_printed(log, tmp_path, capsys, text,
                                                                message):
    dbc = tmp_path / "bad.dbc"
    if text is not None:
        dbc.write_text(text)
    for args in ([], ["--stats"]):
        code, lines, err = frames(capsys, log, "--dbc", dbc, *args)
        assert (code, lines) == (2, [])
        assert err.startswith(f"regen-hil: error: {dbc}{message}") and err.count("\n") == 1


def test_stats_give_an_event_message_no_period_count_malformed_frames_apart_and_list_the_seen(
        log, tmp_path, capsys):
    """HIL_CTRL's START and STOP 2 s apart were its "period"; a malformed SENSOR_ADC was in
    SENSOR_ADC's count, periods and load; one frame on can1 listed every DBC message there."""
    from hil import codec as C

    codec = C.Codec()
    at = {}

    def edit(lines):
        first, _, _, _ = candump_line(lines[0])
        last, _, _, _ = candump_line(lines[-1])
        i = at["i"] = index_of(lines, "SENSOR_ADC", 10)
        stamp, channel, ident, data = candump_line(lines[i])
        lines[i] = f"({stamp:.6f}) {channel} {ident:03X}#{data[:7].hex().upper()} R"
        start, stop = (codec.hil_ctrl(command, k, period_s=0.002 if k == 0 else None)
                       for k, command in enumerate((C.CMD_START, C.CMD_STOP)))
        lines[:0] = [f"({first:.6f}) can0 7F0#{start[1].hex().upper()} R"]
        lines += [f"({last:.6f}) can0 7F0#{stop[1].hex().upper()} R",
                  f"({last:.6f}) can1 110#{data.hex().upper()} R"]

    path = copy_with(log, tmp_path, edit)
    msgs, t0 = read_back(log)
    span = msgs[-1].timestamp - t0
    adc = [m for m in msgs if m.arbitration_id == 0x110]
    code, lines, err = frames(capsys, path, "--stats")
    assert (code, err) == (0, "")
    table = lines[:next(i for i, line in enumerate(lines) if line.startswith("total"))]
    header = re.split(r"\s{2,}", table[0].strip())
    rows = [dict(zip(header, line.split())) for line in table[1:]]
    by = {(r["channel"], r["message"], r["id"]): r for r in rows}
    assert by[("can0", "HIL_CTRL", "0x7F0")] | {"load %": ""} == {
        "channel": "can0", "message": "HIL_CTRL", "id": "0x7F0", "count": "2", "load %": "",
        "cycle ms": "event", "mean ms": "-", "min ms": "-", "max ms": "-", "late": "0",
        "CRC errors": "0", "jumps": "0", "repeats": "0", "malformed": "0"}
    sensor, malformed = by[("can0", "SENSOR_ADC", "0x110")], by[("can0", "malformed", "0x110")]
    assert (sensor["count"], sensor["malformed"]) == (str(len(adc) - 1), "0")
    assert float(sensor["max ms"]) == pytest.approx(4.0, abs=0.5)  # over the malformed one
    assert float(sensor["load %"]) == pytest.approx(
        100 * (len(adc) - 1) * (55 + 80) / span / 500e3, abs=0.005)
    assert (malformed["count"], malformed["malformed"], malformed["mean ms"]) == ("1", "1", "-")
    assert float(malformed["load %"]) == pytest.approx(100 * (55 + 70) / span / 500e3, abs=0.005)
    assert [(r["message"], r["count"]) for r in rows if r["channel"] == "can1"] == [
        ("SENSOR_ADC", "1")]
    assert total_row(lines)[1] == str(len(msgs) + 3)


@pytest.mark.parametrize("args", [["--stats"], ["--dbc"], ["--dbc", "--stats"]])
def test_each_call_parses_the_dbc_once(log, tmp_path, capsys, monkeypatch, args):
    """The DBC is parsed once a call (0.19 s a parse): --dbc's check of the file and the codec,
    and --stats' bus load at the DBC's cycle times, take the one load (it was 3 to 5)."""
    from hil import codec as C

    dbc = tmp_path / "copy.dbc"
    dbc.write_bytes(DBC_PATH.read_bytes())
    args = [a for arg in args for a in ((arg, dbc) if arg == "--dbc" else (arg,))]
    expected = frames(capsys, log, *args)
    C._load_database.cache_clear()
    loads = []
    real = cantools.database.load_file
    monkeypatch.setattr(cantools.database, "load_file",
                        lambda *a, **k: loads.append(a) or real(*a, **k))
    assert frames(capsys, log, *args) == expected
    assert len(loads) == 1


def test_a_message_of_another_dbc_without_signals_is_listed(tmp_path, capsys):
    """A message with no signals (a placeholder, a wake-up or sync frame, of 0 or more bytes) is
    listed as cantools decode prints it: the codec's packing code for it did not compile, an
    IndentationError traceback before a line was printed."""
    dbc = tmp_path / "sync.dbc"
    dbc.write_text(BENCH_DBC.replace("BA_DEF_", "BO_ 1792 SYNC: 0 BMS\n\nBO_ 1793 WAKE: 2 BMS\n\n"
                                                "BA_DEF_", 1))
    log = tmp_path / "cap.log"
    log.write_text("(0.000000) can0 700#\n(0.001000) can0 701#0000\n")
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err) == (0, "")
    assert lines == ["  0.000000  700  SYNC()", "  0.001000  701  WAKE()"]


def test_a_signal_of_more_than_53_bits_is_shown_to_its_last_digit(tmp_path, capsys):
    """A 64-bit counter or a 63-bit signed field is shown as cantools decode prints it, every
    digit: its raw value went through a float, so 2**62 - 1 read 4611686018427387904 and a
    63-bit field of 0.001 steps showed float noise as its decimals."""
    dbc = tmp_path / "wide.dbc"
    dbc.write_text(BENCH_DBC.replace("BA_DEF_", """BO_ 1794 WIDE: 8 BMS
 SG_ Serial : 0|64@1+ (1,0) [0|0] "" Vector__XXX

BO_ 1795 FINE: 8 BMS
 SG_ Energy : 0|63@1- (0.001,-5) [0|0] "Wh" Vector__XXX

BA_DEF_""", 1))
    serial, energy = 2**64 - 1 - 2**62 - 1, -(2**62) + 12345
    data = serial.to_bytes(8, "little").hex(), (energy & (2**63 - 1)).to_bytes(8, "little").hex()
    log = tmp_path / "cap.log"
    log.write_text(f"(0.000000) can0 702#{data[0]}\n(0.001000) can0 703#{data[1]}\n")
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err) == (0, "")
    from decimal import Decimal

    assert lines == [f"  0.000000  702  WIDE(Serial: {serial})",
                     f"  0.001000  703  FINE(Energy: {energy * Decimal('0.001') - 5} Wh)"]
    assert lines[1].endswith("380.559 Wh)")


def test_an_11_bit_and_a_29_bit_message_of_one_id_number_are_each_decoded(tmp_path, capsys):
    """A DBC may give an 11-bit and a 29-bit frame the same id number (0x100 and 0x00000100
    are two frames on the bus): the 11-bit PACK was listed unknown, since the message looked
    up by the number was the 29-bit one, and --stats counted PACK's frames as unknown and
    PACK as never sent."""
    dbc = tmp_path / "both.dbc"
    dbc.write_text(BENCH_DBC.replace("BA_DEF_", """BO_ 2147483904 CELLS: 2 BMS
 SG_ Cell : 0|16@1+ (0.001,0) [0|65.535] "V" Vector__XXX

BA_DEF_""", 1))
    log = tmp_path / "cap.log"
    log.write_text("(0.000000) can0 100#E80302000000\n(0.001000) can0 00000100#A00F\n"
                   "(0.002000) can0 100#E80302000000\n")
    code, lines, err = frames(capsys, log, "--dbc", dbc)
    assert (code, err) == (0, "")
    assert lines == ["  0.000000  100  PACK(Voltage: 10.00 V, Current: 0.02 A)",
                     "  0.001000  00000100  CELLS(Cell: 4.000 V)",
                     "  0.002000  100  PACK(Voltage: 10.00 V, Current: 0.02 A)"]
    code, lines, err = frames(capsys, log, "--dbc", dbc, "--stats")
    rows = stats_table(lines)[1]
    assert (rows["PACK"]["count"], rows["CELLS"]["count"]) == ("2", "1")
    assert "unknown" not in rows
