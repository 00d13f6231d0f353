"""Whole runs through the CLI: SIL, lock-step over real python-can buses, bad input."""

import argparse
import ast
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools
import pytest

from hil import codec as C
from hil.cli import build_parser, main
from hil.params import iter_params
from hil.scenario import load_vehicle

DB = cantools.database.load_file(str(C.DBC_PATH), strict=True)
README = Path(__file__).resolve().parents[2] / "README.md"
# A start, the pull-away (3 s to 7 s) and a second at 4.17 m/s (12 s rode five more of it).
SHORT = ["--duration", "8", "--no-progress"]
# The default scenario's first 40 s: a start, a brake from 22 s to a stop and a start again (its
# first cruise engages only at 44.98 s); the whole 170 s took two minutes of the suite's ten on
# two cores.
DEFAULT_PART = ["--duration", "40", "--no-progress"]


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          timeout=600)


@pytest.fixture
def cli(capsys, monkeypatch):
    """``cli(*args)``: `regen-hil ARGS` in this process (``hil.cli.main``), returned as run_cli
    returns it (returncode, stdout, stderr): for what a command prints and exits with, where
    its processes are not the point (a process of its own is 0.8 s of imports)."""
    monkeypatch.setenv("COLUMNS", os.environ.get("COLUMNS", "80"))  # help wrapped as in a pipe

    def run(*args):
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse: --help, a usage error
            code = exc.code
        printed = capsys.readouterr()
        return subprocess.CompletedProcess(list(args), code, printed.out, printed.err)

    return run


def read_summary(out):
    return json.loads((out / "summary.json").read_text())


def decode_log(path):
    frames = list(can.LogReader(str(path)))
    for msg in frames:
        DB.decode_message(msg.arbitration_id, msg.data)  # raises on anything undecodable
    return frames


@pytest.fixture(scope="module")
def sil_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sil") / "run"
    assert main(["sil", "--out", str(out), *SHORT]) == 0
    return out


@pytest.fixture(scope="module")
def udp_run(tmp_path_factory):
    """The README's main job: `regen-hil run` with its defaults, over the default scenario's
    first 40 s (DEFAULT_PART)."""
    out = tmp_path_factory.mktemp("udp") / "run"
    result = run_cli("run", "--out", str(out), *DEFAULT_PART, "--no-plot")  # (no test reads it)
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def sil_full(tmp_path_factory):
    out = tmp_path_factory.mktemp("silfull") / "run"
    assert main(["sil", "--out", str(out), *DEFAULT_PART, "--bus-log", "--no-plot"]) == 0
    return out


def test_sil_writes_signals_summary_and_plot(sil_run):
    for name in ("signals.csv", "summary.json", "run.png"):
        assert (sil_run / name).stat().st_size > 0
    header = (sil_run / "signals.csv").read_text().splitlines()[0].split(",")
    for column in ("t_s", "speed_mps", "distance_m", "accel_mps2", "throttle", "brake",
                   "motor_current_a", "motor_torque_nm", "battery_current_a",
                   "supercap_current_a", "battery_voltage_v", "supercap_voltage_v", "soc_pct",
                   "state"):
        assert column in header


def test_default_two_process_udp_multicast_run_is_clean(udp_run):
    s = read_summary(udp_run)
    assert s["interface"] == "udp_multicast" and s["mode"] == "lockstep"
    assert s["scenario"] == "m365-urban" and s["vehicle"] == "m365-bench"
    assert s["status"] == "completed"
    assert s["frames_lost"] == 0 and s["e2e_errors"] == 0 and s["faults"] == 0
    assert s["bus_log_dropped"] == 0  # counted (Linux), and the recorder kept up
    for role in ("plant", "firmware"):  # and each node's own socket
        assert json.loads((udp_run / f"{role}.json").read_text())["socket_drops"] == 0
    assert s["input_timeouts"] == {}  # no input message timed out
    assert s["inputs_never_heard"] == []  # and the firmware heard every one
    assert s["processes"]["plant"] != s["processes"]["firmware"]
    assert s["max_battery_voltage_v"] <= 42.0
    assert s["energy_recovered_wh"] > 0 and s["distance_m"] > 100


def test_summary_has_every_documented_key(udp_run):
    keys = set(read_summary(udp_run))
    for key in ("scenario", "vehicle", "mode", "interface", "channel", "seed", "duration_s",
                "steps", "distance_m", "energy_battery_out_wh", "energy_battery_in_wh",
                "energy_supercap_in_wh", "energy_supercap_out_wh", "energy_recovered_wh",
                "speed_mean_abs_err_mps", "speed_rmse_mps", "max_battery_voltage_v",
                "max_battery_charge_current_a", "max_supercap_voltage_v", "max_motor_current_a",
                "frames_sent", "frames_received", "frames_lost", "bus_log_dropped", "e2e_errors",
                "deadline_misses",
                "faults", "input_timeouts", "inputs_never_heard", "wall_s", "realtime_factor",
                "processes"):
        assert key in keys, key


def test_bus_log_is_read_back_by_python_can_and_decoded_by_cantools(udp_run):
    s = read_summary(udp_run)
    frames = decode_log(udp_run / "bus.log")
    assert len(frames) == s["frames_sent"] == s["frames_logged"]
    stamps = [m.timestamp for m in frames]
    assert stamps == sorted(stamps)
    # Simulated time in lock-step, from the whole wall-clock second the run started at.
    start = s["bus_log_start_s"]
    assert start == int(start) and abs(start - time.time()) < 3600
    assert stamps[0] >= start
    assert stamps[-1] - start == pytest.approx(s["duration_s"], abs=0.01)


def test_lockstep_and_sil_write_byte_identical_signals(sil_full, udp_run):
    assert (sil_full / "signals.csv").read_bytes() == (udp_run / "signals.csv").read_bytes()


def test_sil_logs_the_frames_the_two_process_run_put_on_the_bus(sil_full, udp_run):
    """`sil --bus-log`: every frame of the two-process run but the harness's HIL_CTRL, byte for
    byte and in the same order, each at the same time from its log's start (the first
    period's frames in the run follow START's 170 us on the wire)."""
    ctrl = 0x7F0

    def frames(run):
        start = read_summary(run)["bus_log_start_s"]
        return [(round(m.timestamp - start, 6), m.arbitration_id, bytes(m.data))
                for m in can.LogReader(str(run / "bus.log")) if m.arbitration_id != ctrl]

    sil, hil = frames(sil_full), frames(udp_run)
    assert len(sil) == len(hil) == read_summary(sil_full)["frames_logged"] > 60_000
    assert [f[1:] for f in sil] == [f[1:] for f in hil]
    period_s = 0.002
    later = [(a[0], b[0]) for a, b in zip(sil, hil) if b[0] >= period_s]
    assert len(later) > len(sil) - 10 and all(a == b for a, b in later)


def test_virtual_interface_runs_both_nodes_in_one_process(tmp_path, sil_run):
    out = tmp_path / "virtual"
    assert main(["run", "--interface", "virtual", "--out", str(out), *SHORT, "--no-plot"]) == 0
    s = read_summary(out)
    assert s["processes"]["plant"] == s["processes"]["firmware"]
    assert s["frames_lost"] == 0
    assert (out / "signals.csv").read_bytes() == (sil_run / "signals.csv").read_bytes()


def test_realtime_mode_paces_to_the_wall_clock(tmp_path):
    out = tmp_path / "rt"
    result = run_cli("run", "--mode", "realtime", "--duration", "3", "--no-progress", "--no-plot",
                     "--out", str(out))
    assert result.returncode == 0, result.stderr
    s = read_summary(out)
    assert s["wall_s"] >= 3.0
    assert s["status"] == "completed"
    # Missed deadlines make the figures load-dependent: the summary says so exactly then.
    misses = s["deadline_misses"]
    noted = (f"{misses} deadline miss{'es' if misses != 1 else ''}: this machine did not keep "
             "real time") in result.stdout
    assert noted == (s["deadline_misses"] > 0), result.stdout
    queued = "found two or more frames of one message queued" in result.stdout
    assert queued == (noted and s["queued_frame_steps"] > 0), result.stdout
    decode_log(out / "bus.log")


def test_a_realtime_virtual_rides_node_reports_say_how_late_and_how_far_behind(tmp_path):
    """README: each real-time node's report says how late its latest period ended and how
    far behind the wall clock it ended. The node processes' did; a virtual ride's (both
    nodes threads of the run) had neither."""
    out = tmp_path / "rt"
    assert main(["run", "--mode", "realtime", "--interface", "virtual", "--duration", "0.3",
                 "--no-progress", "--no-plot", "--out", str(out)]) == 0
    for role in ("plant", "firmware"):
        report = json.loads((out / f"{role}.json").read_text())
        assert report["max_lateness_s"] >= 0.0 and report["end_lag_s"] >= 0.0, role
    firmware = json.loads((out / "firmware.json").read_text())
    # its skipped periods are lag: it stepped that much less
    assert firmware["end_lag_s"] >= firmware["deadline_misses"] * 0.002 - 1e-6


def test_a_realtime_summary_points_at_the_supervision_only_when_stalls_went_with_faults(sil_run):
    from hil.report import format_summary

    base = {**read_summary(sil_run), "mode": "realtime", "interface": "udp_multicast",
            "channel": "x"}
    hint = 'README "Bus options" says how to widen them'
    cases = [(0, 0, False, False), (12, 0, True, False), (12, 7, True, True), (0, 7, False, False)]
    for misses, faults, noted, hinted in cases:
        text = format_summary({**base, "deadline_misses": misses, "faults": faults}, sil_run)
        assert ("did not keep real time" in text) == noted, (misses, faults)
        assert (hint in text) == hinted, (misses, faults)
        if hinted:
            assert "Its 7 fault steps" in text


def test_a_realtime_summary_counts_the_firmware_steps_that_found_frames_queued(sil_run):
    """A firmware step that found two or more frames of one message queued: the deadline
    misses' note says how often (its firmware.json's queued_frame_steps), and plurals agree."""
    from hil.report import format_summary

    base = {**read_summary(sil_run), "mode": "realtime", "interface": "udp_multicast",
            "channel": "x", "deadline_misses": 12}
    assert "frames of one message queued" not in format_summary(base, sil_run)
    text = format_summary({**base, "queued_frame_steps": 40}, sil_run)
    # It counts frames that arrived queued, not why: no claim that the firmware stepped late.
    assert ("40 firmware steps found two or more frames of one message queued (a burst from "
            "the plant or a late firmware step;") in text
    assert "came late" not in text
    one = format_summary({**base, "deadline_misses": 1, "queued_frame_steps": 1, "faults": 1},
                         sil_run)
    assert "1 deadline miss: " in one and "1 firmware step found" in one
    assert "Its 1 fault step may be" in one


@pytest.mark.parametrize("args,fragment", [
    (["run", "--scenario", "nope"], "unknown scenario 'nope'"),
    (["run", "--set", "plant.vehicle.wings=2"], "unknown parameter 'plant.vehicle.wings'"),
    (["run", "--set", "firmware.kers_level"], "expected NAME=VALUE"),
    (["run", "--interface", "carrier-pigeon"], "unknown interface 'carrier-pigeon'"),
    (["sil", "--scenario", "m365-urban", "--set", "plant.vehicle.mass_kg=heavy"], "wrong type"),
    (["sil", "--record-hz", "0"], "--record-hz 0: must be above 0"),
    (["run", "--duration", "-1"], "duration must be a positive"),
    (["run", "--interface", "socketcan", "--channel", "vcan-missing"], "does not exist"),
    # a udp_multicast channel given to socketcan: refused as no device name, not suggested as
    # one (`ip link add dev ff15::1@47301 type vcan`)
    (["run", "--interface", "socketcan", "--channel", "ff15::1@47301"],
     "socketcan channel 'ff15::1@47301': not a SocketCAN device name (such as vcan0"),
    (["run", "--scenario", "ev-throttle-brake"], "only 'scooter' layouts ride over CAN"),
    (["sil", "--scenario", "ev-throttle-brake", "--record-hz", "1000"], "--record-hz 1000"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, cli, args, fragment):
    out = tmp_path / "out"
    result = cli(*args, "--out", str(out), "--no-progress")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("args,fragment", [
    (["--interface", "carrier-pigeon"], "unknown interface 'carrier-pigeon'"),
    (["--interface", "socketcan", "--channel", "vcan-missing"], "does not exist"),
])
def test_a_node_on_a_bad_bus_exits_2_before_writing(tmp_path, args, fragment):
    out = tmp_path / "out"
    result = run_cli("node", "plant", *args, "--out", str(out))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    assert not out.exists()


def test_a_node_given_an_unknown_interface_lists_only_those_a_node_takes(capsys):
    """It listed virtual too, which a node then refuses."""
    assert main(["node", "plant", "--interface", "kvaser"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "regen-hil: error: unknown interface 'kvaser': choose one of udp_multicast, socketcan"]


def test_malformed_scenario_file_exits_2_naming_its_line(tmp_path, cli):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nprofile = "m365-urban"\nseed = [1,\n')
    out = tmp_path / "out"
    result = cli("run", "--scenario", str(bad), "--out", str(out))
    assert result.returncode == 2
    assert f"{bad}:" in result.stderr and "malformed TOML" in result.stderr
    assert not out.exists()


def test_help_of_every_subcommand_says_what_it_writes(cli):
    def commands(parser, prefix=()):
        """Every leaf subcommand, from argparse itself, so none can be left out."""
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            return [prefix]
        return [c for name, sub in subs[0].choices.items() for c in commands(sub, (*prefix, name))]

    found = list(commands(build_parser()))
    assert {("run",), ("compare",), ("dbc", "check"), ("dbc", "c-header")} <= set(found)
    for args in found:
        result = cli(*args, "--help")
        assert result.returncode == 0, args
        assert "usage: regen-hil" in result.stdout
        assert f"`regen-hil {' '.join(args)}" in README.read_text(encoding="utf-8"), args
    assert "bus.log" in cli("run", "--help").stdout
    replay_help = cli("replay", "--help").stdout
    assert "replay.csv" in replay_help and "bus_current_counts | bus_current_a" in replay_help
    assert "sweep.csv" in cli("sweep", "--help").stdout
    assert "compare.png" in cli("compare", "--help").stdout


def test_params_lists_every_parameter_with_unit_and_meaning(cli):
    from hil.scenario import refused_as_is

    result = cli("params", "m365", "--all")
    assert result.returncode == 0, result.stderr
    header, *lines = result.stdout.splitlines()
    tree = load_vehicle("m365")[1]
    everything = list(iter_params(tree))
    read = [p for p in everything if refused_as_is(tree, p.name) is None]
    refused = [p for p in everything if refused_as_is(tree, p.name) is not None]
    assert header.startswith(f"# m365: {len(read)} parameters its rides read"), header
    assert f"; {len(refused)} more refused as it stands (listed last, with why)" in header
    assert {"plant.tyre.surface", "plant.layout", "plant.drivetrain.boost_max_ratio",
            "plant.battery.constant_ocv_v", "plant.bank.cell_capacitance_f"} <= {
                p.name for p in refused}  # the m365 has no bank
    expected = read + refused
    assert len(lines) == len(expected)
    # columns: name, value, unit, meaning; separated by 2+ spaces (a unit may be "N m/A")
    rows = [re.split(r" {2,}", line.strip()) for line in lines]
    assert all(len(row) == 4 for row in rows), [r for r in rows if len(r) != 4][:3]
    assert [row[0] for row in rows] == [p.name for p in expected]
    for (name, value, unit, meaning), p in zip(rows, expected):
        assert ast.literal_eval(value) == p.value, name  # 'medium' quoted, tuples as tuples
        why = refused_as_is(tree, name)
        assert unit == p.unit and meaning == (p.doc if why is None else f"refused: {why}"), name
        assert unit and meaning, name
    default = cli("params", "m365").stdout.splitlines()
    assert default[0].endswith(f"; {len(refused)} more refused as it stands (--all lists them)")
    assert default[1:] == lines[:len(read)]
    by_name = {row[0]: row[1:] for row in rows}
    # the vehicle's own values, not the defaults (m365: 7.8 Ah, no bank), with their units
    assert by_name["plant.battery.capacity_ah"][:2] == ["7.8", "A h"]
    assert by_name["plant.bank.enabled"][0] == "False"
    assert by_name["firmware.kers_level"][0] == "'medium'"


@pytest.mark.parametrize("args", [("params", ""), ("params", "--vehicle", "")])
def test_params_of_an_empty_vehicle_name_is_refused_as_a_ride_refuses_it(cli, args):
    """`params ''` listed the default m365-bench, where `sil --vehicle ''` refuses the name."""
    done = cli(*args)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("regen-hil: error: vehicle '': an empty name (a vehicle is a TOML "
                           "file (name, [firmware] and [plant] tables; see `regen-hil list "
                           "vehicles`))\n")


def test_params_of_a_study_vehicle_lists_what_its_rides_read(cli):
    """`params ev-speed-pi` listed the scooter firmware's 130 parameters, each refused by
    --set on that car."""
    names = [line.split()[0] for line in cli("params", "ev-speed-pi").stdout.splitlines()[1:]]
    assert not [n for n in names if n.startswith(("firmware.", "plant.bank.", "plant.motor."))]
    # read on a profile ride only (the PI speed loop), and on every ride
    assert {"plant.study.speed_kp_nm_per_mps", "plant.friction_brake.theta_radps",
            "plant.dc_machine.resistance_ohm"} <= set(names)
    assert "plant.study.target_slip" not in names  # only with study.brake_slip_control = true


def test_params_of_the_hev_lists_no_speed_loop_gain_it_never_reads(cli):
    """`params hev-brake` listed the EV speed loop's gains, which only a profile ride reads and
    the HEV (slip control) rides no profile: --set refused them on every ride it allows."""
    names = [line.split()[0] for line in cli("params", "hev-brake").stdout.splitlines()[1:]]
    assert "plant.study.target_slip" in names
    assert not [n for n in names if n.startswith("plant.study.speed_k")]
    refused = [line for line in cli("params", "hev-brake", "--all").stdout.splitlines()
               if line.startswith("plant.study.speed_kp_nm_per_mps ")]
    assert len(refused) == 1 and "this vehicle rides no profile" in refused[0]


def test_params_takes_the_vehicle_as_option_too(cli):
    """Every other command takes --vehicle; `params --vehicle X` was "unrecognized"."""
    by_option = cli("params", "--vehicle", "ev-speed-pi")
    assert by_option.returncode == 0, by_option.stderr
    assert by_option.stdout == cli("params", "ev-speed-pi").stdout
    both = cli("params", "m365", "--vehicle", "ev-speed-pi")
    assert both.returncode == 2 and both.stderr.splitlines() == [
        "regen-hil: error: params: vehicle given twice, m365 and --vehicle ev-speed-pi; give one"]


def test_dbc_check_prints_the_load_and_passes(cli):
    result = cli("dbc", "check")
    assert result.returncode == 0, result.stdout
    assert "total" in result.stdout and "ok:" in result.stdout


VCAN = "vcan0"


def _vcan_up(name: str) -> bool:
    """The device exists and is up (a vcan added but never set up would fail the test)."""
    try:
        flags = int(open(f"/sys/class/net/{name}/flags").read(), 16)
    except (OSError, ValueError):
        return False
    return bool(flags & 0x1)  # IFF_UP


@pytest.mark.skipif(not _vcan_up(VCAN),
                    reason="no vcan0 up here (ip link add dev vcan0 type vcan && ip link set up vcan0)")
def test_two_process_socketcan_run_matches_sil(tmp_path, sil_run):
    out = tmp_path / "socketcan"
    result = run_cli("run", "--interface", "socketcan", "--channel", VCAN, "--out", str(out),
                     *SHORT)
    assert result.returncode == 0, result.stderr
    s = read_summary(out)
    assert s["frames_lost"] == 0 and s["e2e_errors"] == 0
    assert (out / "signals.csv").read_bytes() == (sil_run / "signals.csv").read_bytes()
    # The log names the device the frames were on, as candump would.
    assert {m.channel for m in can.LogReader(str(out / "bus.log"))} == {VCAN}


@pytest.mark.parametrize("fmt,name,option", [("asc", "bus.asc", "--bus-log"),
                                             ("blf", "bus.blf", "--log-format")])
def test_vector_log_formats_are_read_back_whole(tmp_path, fmt, name, option):
    """run's option is spelt as sil's, --bus-log; its old name, --log-format, still works."""
    out = tmp_path / fmt
    assert main(["run", "--interface", "virtual", "--duration", "2", option, fmt,
                 "--out", str(out), "--no-progress", "--no-plot"]) == 0
    s = read_summary(out)
    frames = decode_log(out / name)
    assert len(frames) == s["frames_sent"] == s["frames_logged"] and s["bus_log"] == name
    replayed = tmp_path / "replay"  # and the firmware gives back its commands from it
    assert main(["replay", str(out / name), "--check", "--out", str(replayed),
                 "--no-progress", "--no-plot"]) == 0
    assert read_summary(replayed)["commands_byte_identical"] == 1000


@pytest.mark.skipif(__import__("shutil").which("log2asc") is None, reason="can-utils not installed")
def test_can_utils_reads_the_candump_log(udp_run, tmp_path):
    asc = tmp_path / "bus.asc"
    subprocess.run(["log2asc", "-I", str(udp_run / "bus.log"), "-O", str(asc), "can0"], check=True)
    assert sum(1 for _ in can.ASCReader(str(asc))) == read_summary(udp_run)["frames_logged"]
    # One header, and the frames at the log's own times from its first frame: log2asc takes a
    # zero timestamp for "no start yet" (it gave a log stamped from 0 a header per frame for
    # its first second, and every later frame 1 s early).
    text = asc.read_text()
    assert text.count("\ndate ") + text.startswith("date ") == 1
    stamps = [m.timestamp for m in can.LogReader(str(udp_run / "bus.log"))]
    rows = [float(line.split()[0]) for line in text.splitlines()
            if line[:1] == " " and line.split()[0][0].isdigit() and len(line.split()) > 3]
    assert len(rows) == len(stamps)
    assert max(abs(r - (t - stamps[0])) for r, t in zip(rows, stamps)) < 2e-6


def test_a_ride_that_never_clears_the_throttle_interlock_says_so(tmp_path, cli):
    # open-loop phases hold the throttle open from power-up (a profile's rider lets go of it
    # while the firmware waits in INIT)
    (tmp_path / "go.toml").write_text('name = "go"\n[[phase]]\nduration_s = 10\n'
                                      'throttle = 0.5\n')
    out = tmp_path / "out"
    result = cli("sil", "--scenario", str(tmp_path / "go.toml"), "--out", str(out),
                     "--no-progress", "--no-plot")
    assert result.returncode == 0, result.stderr
    assert "throttle interlock" in result.stdout and "standstill" in result.stdout
    assert read_summary(out)["interlock_s"] == pytest.approx(10.0, abs=0.1)
    ok = tmp_path / "ok"
    result = cli("sil", "--duration", "5", "--out", str(ok), "--no-progress", "--no-plot")
    assert result.returncode == 0 and "interlock" not in result.stdout
    assert read_summary(ok)["interlock_s"] < 1.0


def test_the_readme_inspection_commands_read_a_bus_log(tmp_path):
    out = tmp_path / "v"
    assert main(["run", "--interface", "virtual", "--duration", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    dbc = str(C.DBC_PATH)
    log = (out / "bus.log").read_text()
    decoded = subprocess.run([sys.executable, "-m", "cantools", "decode", dbc], input=log,
                             capture_output=True, text=True, timeout=120)
    assert decoded.returncode == 0, decoded.stderr
    assert "ESC_CMD(" in decoded.stdout and "MotorCurrentCmd:" in decoded.stdout
    assert "SENSOR_ADC(" in decoded.stdout and "HIL_CTRL(" in decoded.stdout
    png = tmp_path / "frames.png"
    plotted = subprocess.run([sys.executable, "-m", "cantools", "plot", dbc,
                              "FW_STATUS.SpeedEstimate", "ESC_CMD.MotorCurrentCmd", "-o", str(png)],
                             input=log, capture_output=True, text=True, timeout=120,
                             env={**os.environ, "MPLBACKEND": "Agg"})
    assert plotted.returncode == 0, plotted.stderr
    assert png.stat().st_size > 10_000


def test_the_two_process_bus_log_replays_into_the_firmware_bit_for_bit(udp_run, tmp_path):
    """`regen-hil replay` feeds the recorded plant frames to the firmware core: a lock-step
    run's log gives back every recorded ESC_CMD byte for byte; a changed firmware does not."""
    same, changed = tmp_path / "same", tmp_path / "changed"
    # The log's first 9 s, beside the run's summary.json: a replay reads (and checks) every
    # line of its recording before its first step; the whole 40 s log was over half the time
    # of an 8 s replay.
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_bytes((udp_run / "summary.json").read_bytes())
    start = read_summary(udp_run)["bus_log_start_s"]
    with (udp_run / "bus.log").open() as log, (run / "bus.log").open("w") as part:
        part.writelines(line for line in log if float(line[1:line.index(")")]) < start + 9.0)
    assert main(["replay", str(run / "bus.log"), "--duration", "8", "--check",
                 "--out", str(same), "--no-progress", "--no-plot"]) == 0
    s = read_summary(same)
    assert s["steps"] == 4000 and s["commands_compared"] == 4000
    assert s["commands_byte_identical"] == 4000 and s["link"]["crc_errors"] == 0
    assert len(decode_log(same / "bus.log")) > 8000  # the replayed session, decodable
    assert main(["replay", str(run / "bus.log"), "--duration", "8", "--check",
                 "--set", "firmware.max_drive_current_a=20", "--out", str(changed),
                 "--no-progress", "--no-plot"]) == 1
    c = read_summary(changed)
    assert c["commands_differing"] > 0 and 0.0 < c["first_difference_s"] < 8.0
    assert c["max_current_difference_a"] == pytest.approx(5.0, abs=0.06)  # 25 A vs 20 A cap


def test_a_run_started_in_a_folder_holding_dbc_and_plant_folders_uses_the_projects(tmp_path):
    """A user's bench folder may well hold a dbc/ or plant/ of its own; the nodes must not
    import those in place of the project's packages (`python -m` puts the working directory
    first on sys.path)."""
    for name in ("dbc", "plant", "firmware"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "notes.txt").write_text("not the project's\n")
    # The nodes import the packages as they start: two seconds of ride show it as twelve did.
    result = subprocess.run([sys.executable, "-P", "-m", "hil", "run", "--out", "ride",
                             "--duration", "2", "--no-progress", "--no-plot"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert read_summary(tmp_path / "ride")["status"] == "completed"


def test_python_m_hil_run_in_a_source_tree_runs_that_trees_nodes(tmp_path):
    """`python -m hil run` in a source tree (a clone, an unpacked sdist) runs that tree's
    harness, but its nodes (`python -P -m hil node`: the working folder kept off their path)
    imported another hil: whatever was installed (an older `pip install .`, silently), or none
    (`firmware node exited early: No module named hil`). They import the harness's own now."""
    import shutil

    tree = tmp_path / "tree"
    for name in ("hil", "firmware", "plant", "dbc"):
        shutil.copytree(Path(__file__).resolve().parents[2] / name, tree / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    imported = tmp_path / "imported"
    (tree / "hil" / "__init__.py").write_text(
        f"with open({str(imported)!r}, 'a') as _f:\n    _f.write(__file__ + '\\n')\n")
    result = subprocess.run([sys.executable, "-m", "hil", "run", "--out", str(tmp_path / "ride"),
                             "--duration", "1", "--no-progress", "--no-plot"], cwd=tree,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    files = imported.read_text().splitlines()  # the harness's, the firmware's, the plant's
    assert len(files) == 3
    assert {Path(f).resolve() for f in files} == {tree / "hil" / "__init__.py"}


def test_a_summary_missing_a_node_report_leaves_its_counts_unknown(tmp_path):
    """A node that died left no report: the summary does not count its frames as 0 (that made
    every frame the other side sent "lost"), and without the plant's report the ride is as long
    as signals.csv says, not 0 s."""
    from hil.report import build_summary, format_summary
    from hil.scenario import load_scenario

    ride = tmp_path / "ride"
    assert main(["run", "--interface", "virtual", "--duration", "2", "--out", str(ride),
                 "--no-progress", "--no-plot"]) == 0
    summary = read_summary(ride)
    plant = json.loads((ride / "plant.json").read_text())
    firmware = json.loads((ride / "firmware.json").read_text())
    frames = {"logged": summary["frames_logged"], "harness_sent": 2, "log_file": "bus.log",
              "log_start_s": summary["bus_log_start_s"]}
    common = dict(mode="lockstep", interface="virtual", channel="c", bus_frames=frames,
                  wall_s=1.0, processes={}, status="failed")
    sc = load_scenario("m365-urban", (), 2.0)
    no_fw = build_summary(sc, plant=plant, firmware={}, **common)
    assert no_fw["frames_lost"] is None and no_fw["frames_sent"] is None
    assert no_fw["faults"] is None and no_fw["duration_s"] == plant["duration_s"]
    assert no_fw["input_timeouts"] is None and no_fw["inputs_never_heard"] is None
    no_plant = build_summary(sc, plant={}, firmware=firmware, recorded_s=3.2, **common)
    assert no_plant["duration_s"] == 3.2 and no_plant["steps"] is None
    assert no_plant["frames_lost"] is None and no_plant["faults"] == firmware["fault_steps"]
    assert "- frames sent, - lost" in format_summary(no_plant, ride)
    whole = build_summary(sc, plant=plant, firmware=firmware, **common)
    assert whole["frames_lost"] == 0 and whole["frames_sent"] == summary["frames_sent"]


def _node_pid(parent, role, timeout_s=60.0):
    """The pid of ``parent``'s ``regen-hil node ROLE`` child, once it is there."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        children = Path(f"/proc/{parent}/task/{parent}/children").read_text().split()
        for pid in children:
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"node" in cmd and role.encode() in cmd:
                return int(pid)
        time.sleep(0.1)
    raise AssertionError(f"no {role} node started")


def test_a_run_whose_firmware_node_alone_is_interrupted_says_interrupted(tmp_path):
    """A Ctrl-C to the firmware node alone: the node says `interrupted (SIGINT)`, and so does
    the run (it said `failed: firmware node failed ... exit status 1`); exit 1 either way."""
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    run = subprocess.Popen([sys.executable, "-m", "hil", "run", "--duration", "600",
                            "--no-progress", "--no-plot", "--out", str(out)], env=env, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        firmware = _node_pid(run.pid, "firmware")
        deadline = time.monotonic() + 60.0
        while not (out / "signals.csv").is_file() or (out / "signals.csv").stat().st_size < 2000:
            assert time.monotonic() < deadline and run.poll() is None
            time.sleep(0.1)
        os.kill(firmware, signal.SIGINT)
        stdout, stderr = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 1, stderr
    s = read_summary(out)
    assert s["status"] == ("interrupted: the firmware node was interrupted before the plant's "
                           "end (a signal to it)"), s["status"]
    assert json.loads((out / "firmware.json").read_text())["status"] == "interrupted"
    assert "exit status 1" not in stdout + stderr


def test_nodes_that_cannot_be_started_leave_no_partial_folder(tmp_path, monkeypatch, capsys,
                                                             udp_multicast_channel):
    """A node's python that cannot be run (permission denied) left a folder with an empty
    bus.log, no summary.json and no marker: a failed start is now one line and no output."""
    from hil import node_procs

    python = tmp_path / "python"
    python.write_text("not an executable\n")
    python.chmod(0o644)
    monkeypatch.setattr(node_procs.sys, "executable", str(python))
    out = tmp_path / "run"
    assert main(["run", "--duration", "1", "--channel", udp_multicast_channel, "--out", str(out),
                 "--no-progress", "--no-plot"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == (f"regen-hil: error: {python}: cannot start a node process: "
                       "Permission denied"), err
    assert not out.exists()
