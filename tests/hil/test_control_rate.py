"""Rides at another firmware.control_period_s: the frames go as the run says, or it is refused.

ESC_CMD, SENSOR_ADC and WHEEL_SPEED go every control period (lock-step steps on them); the
other cyclic frames every whole number of periods that makes their DBC cycle. A period that
does not divide a cycle sent RIDER_INPUT every 8 ms at 4 ms (every 20 ms at 20 ms), silently;
a bus log recorded at one period replayed into a firmware at another ran its clock at another
speed, also silently.
"""

import json

import pytest

from hil import codec as C
from hil.cli import main


def ride(capsys, tmp_path, *args, name="o"):
    code = main(["sil", "--no-progress", "--no-plot", "--out", str(tmp_path / name), *args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("period,rider,divides", [
    ("0.004", "2", "does not divide RIDER_INPUT's 10 ms DBC cycle: it would go every 2 periods "
                   "(8 ms) instead; use a period that divides it, e.g. firmware.control_period_s="
                   "0.002 with firmware.rider_cycle_steps=5 or firmware.control_period_s=0.005"),
    ("0.02", "1", "does not divide RIDER_INPUT's 10 ms DBC cycle: it would go every period "
                  "(20 ms) instead"),
])
def test_a_period_that_does_not_divide_a_frames_cycle_is_refused(capsys, tmp_path, period,
                                                                 rider, divides):
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1", "--set",
                        f"firmware.control_period_s={period}", "--set",
                        f"firmware.rider_cycle_steps={rider}")
    assert code == 2 and len(err.splitlines()) == 1
    assert f"firmware.control_period_s {period} s {divides}" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("period", ["0.03", "0.05"])
def test_a_long_period_hears_that_it_does_not_divide_a_cycle_first(capsys, tmp_path, period):
    """Over 28 ms the rider margin (0.014 s) rounds to no period: that refusal came first, and
    once the margin was set to 0 the period was refused anyway. The period is the error."""
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1", "--set",
                        f"firmware.control_period_s={period}")
    assert code == 2 and len(err.splitlines()) == 1
    assert f"firmware.control_period_s {period} s does not divide RIDER_INPUT's" in err, err
    assert "rider_timeout_margin_s" not in err


@pytest.mark.parametrize("period", ["0.004", "0.003", "0.02"])
def test_the_periods_a_refusal_suggests_ride_as_suggested(capsys, tmp_path, period):
    """0.004 s suggested 0.0025 s (plant.step_s 0.001 does not divide it) and 0.005 s (refused
    until firmware.rider_cycle_steps=2 was given too)."""
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1", "--set",
                        f"firmware.control_period_s={period}")
    assert code == 2
    suggested = err.split("e.g. ")[1].strip().split(" or ")
    assert suggested
    for i, settings in enumerate(suggested):
        sets = [a for s in settings.split(" with ") for a in ("--set", s)]
        code, _, err = ride(capsys, tmp_path, "--duration", "0.1", *sets, name=f"s{i}")
        assert code == 0, (settings, err)


@pytest.mark.parametrize("sets,step,suggested", [
    (("firmware.control_period_s=0.0025", "firmware.rider_cycle_steps=4"), "0.001", "0.0005"),
    (("plant.step_s=0.0003",), "0.0003", "0.00025"),
    (("plant.step_s=0.0015",), "0.0015", "0.001"),
    (("firmware.control_period_s=0.005", "firmware.rider_cycle_steps=2", "plant.step_s=0.0015"),
     "0.0015", "0.001"),
    (("plant.step_s=0.003",), "0.003", "0.002")])
def test_a_step_that_does_not_divide_the_period_suggests_the_longest_round_one_that_rides(
        capsys, tmp_path, sets, step, suggested):
    """At 2.5 ms the 1 ms step's hint was 0.000833333 s (the period in three): the longest
    round step (1, 2, 2.5 or 5 times a power of ten) no longer than the one given that divides
    the period is what a user writes, and it rides."""
    args = [a for s in sets for a in ("--set", s)]
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1", *args)
    assert code == 2 and len(err.splitlines()) == 1
    assert f"plant.step_s {step} s does not divide" in err
    assert err.rstrip().endswith(f"use e.g. {suggested} s"), err
    again = [a for s in sets if not s.startswith("plant.step_s=") for a in ("--set", s)]
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1", *again,
                        "--set", f"plant.step_s={suggested}", name="again")
    assert code == 0, err


def test_a_period_whose_frames_do_not_fit_the_bus_is_refused(capsys, tmp_path):
    code, _, err = ride(capsys, tmp_path, "--duration", "0.1",
                        "--set", "firmware.control_period_s=0.0005", "--set", "plant.step_s=0.0005",
                        "--set", "firmware.rider_cycle_steps=20")
    assert code == 2 and len(err.splitlines()) == 1
    assert ("firmware.control_period_s 0.0005 s: WHEEL_SPEED, SENSOR_ADC, ESC_CMD every period "
            "and the other frames at their cycles need 146 % of the 500 kbit/s bus") in err


def test_a_ride_at_1_ms_says_how_often_each_frame_went_and_its_log_agrees(capsys, tmp_path):
    code, out, _ = ride(capsys, tmp_path, "--duration", "0.2", "--bus-log",
                        "--set", "firmware.control_period_s=0.001",
                        "--set", "firmware.rider_cycle_steps=10")
    assert code == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["control_period_s"] == 0.001
    assert summary["frame_cycles_ms"] == {"WHEEL_SPEED": 1.0, "RIDER_INPUT": 10.0,
                                          "SPEED_TARGET": 20.0, "SENSOR_ADC": 1.0,
                                          "FW_STATUS": 20.0, "ESC_CMD": 1.0}
    note = ("WHEEL_SPEED, SENSOR_ADC and ESC_CMD went every 1 ms control period, not at their "
            "DBC GenMsgCycleTime of 2 ms (worst-case bus load 75.4 % of 500 kbit/s")
    assert summary["frame_rate_note"].startswith(note) and note in out
    stamps: dict[str, list[float]] = {}
    names = {0x100: "ESC_CMD", 0x130: "RIDER_INPUT", 0x200: "FW_STATUS"}
    for line in (tmp_path / "o" / "bus.log").read_text().splitlines():
        stamp, _, frame = line.split()[:3]
        frame_id = int(frame.split("#")[0], 16)
        if frame_id in names:
            stamps.setdefault(names[frame_id], []).append(float(stamp.strip("()")))
    # Each frame in its period (ESC_CMD the i-th period's, RIDER_INPUT every 10th, FW_STATUS
    # every 20th), the period that carries them all spilling 0.38 ms into the next, as a
    # 500 kbit/s bus would deliver it (the note says so).
    assert "needs 1.38 ms of the bus" in summary["frame_rate_note"]
    t0 = summary["bus_log_start_s"]
    for name, every_ms, count in (("ESC_CMD", 1, 200), ("RIDER_INPUT", 10, 20),
                                  ("FW_STATUS", 20, 10)):
        late = [t - (t0 + i * every_ms / 1000.0) for i, t in enumerate(stamps[name])]
        assert len(late) == count and all(0.0 <= s < 0.00138 for s in late), name


def test_a_ride_at_the_dbcs_period_has_no_frame_rate_note(capsys, tmp_path):
    code, out, _ = ride(capsys, tmp_path, "--duration", "0.1")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert code == 0 and summary["frame_rate_note"] is None and "GenMsgCycleTime" not in out


def test_dbc_check_gives_the_load_at_a_control_period(capsys):
    assert main(["dbc", "check", "--control-period", "0.001"]) == 1
    out = capsys.readouterr().out
    assert "as sent at a 1 ms control period" in out
    assert "ESC_CMD        0x100    6         1   115    23.00" in out
    assert "worst-case bus load 75.4 % exceeds 50 % of 500 kbit/s" in out
    assert main(["dbc", "check", "--control-period", "0.005"]) == 0
    assert "18.60" in capsys.readouterr().out
    assert main(["dbc", "check", "--control-period", "0.004"]) == 1
    assert ("RIDER_INPUT (0x130): cycle 10 ms is no whole number of 4 ms control periods"
            in capsys.readouterr().out)


@pytest.fixture(scope="module")
def log_at_5_ms(tmp_path_factory):
    """A 1 s ride's bus log at a 5 ms control period, alone (no summary.json beside it)."""
    out = tmp_path_factory.mktemp("ride5")
    assert main(["sil", "--no-progress", "--no-plot", "--out", str(out / "run"), "--duration", "1",
                 "--bus-log", "--set", "firmware.control_period_s=0.005",
                 "--set", "firmware.rider_cycle_steps=2"]) == 0
    lone = out / "lone"
    lone.mkdir()
    (lone / "bus.log").write_text((out / "run" / "bus.log").read_text())
    return out


def test_a_bus_log_at_another_period_is_refused_by_its_frame_spacing(capsys, log_at_5_ms,
                                                                    tmp_path):
    capsys.readouterr()
    code = main(["replay", str(log_at_5_ms / "lone" / "bus.log"), "--no-progress", "--no-plot",
                 "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert ("field timestamp: its SENSOR_ADC frames are 5000 us apart (the median of their "
            "spacing over stretches of 50 frames); this firmware runs 2000 us") in err
    assert "--set firmware.control_period_s=0.005" in err and not (tmp_path / "r").exists()


def test_a_bus_log_whose_start_states_another_period_is_refused_at_that_line(capsys,
                                                                            log_at_5_ms,
                                                                            tmp_path):
    capsys.readouterr()
    codec = C.Codec()
    _, data = codec.hil_ctrl(C.CMD_START, 0, mode="lockstep", period_s=0.005)
    lines = (log_at_5_ms / "lone" / "bus.log").read_text().splitlines()
    first = float(lines[0].split()[0].strip("()"))
    start = f"({first - 0.0005:.6f}) can0 7F0#{data.hex().upper()} R"
    path = tmp_path / "bus.log"
    path.write_text("\n".join([start, *lines]) + "\n")
    code = main(["replay", str(path), "--no-progress", "--no-plot", "--out", str(tmp_path / "r"),
                 "--set", "firmware.control_period_s=0.0025",
                 "--set", "firmware.rider_cycle_steps=4"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(
        f"regen-hil: error: {path}:1: field ControlPeriod: the recording's HIL_CTRL START "
        "states a 5000 us control period; this firmware runs 2500 us")


def test_a_bus_log_beside_its_summary_replays_at_its_own_period(capsys, log_at_5_ms,
                                                               tmp_path):
    capsys.readouterr()
    assert main(["replay", str(log_at_5_ms / "run" / "bus.log"), "--no-progress",
                 "--no-plot", "--check",
                 "--out", str(tmp_path / "r")]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["commands_compared"] == 200 and summary["commands_differing"] == 0


@pytest.mark.parametrize("period,rider", [("0.001", "10"), ("0.01", "1")])
def test_a_lockstep_run_at_another_period_writes_sils_signals_and_replays_bit_for_bit(
        capsys, tmp_path, period, rider):
    """README: a run at 1, 5 and 10 ms writes the signals.csv sil does, and its bus.log replays
    byte for byte. Over `virtual` (both nodes as threads: the period reaches them as it does
    over any bus, by their settings and the HIL_CTRL START), the fastest and slowest periods."""
    sets = ["--set", f"firmware.control_period_s={period}",
            "--set", f"firmware.rider_cycle_steps={rider}"]
    short = ["--duration", "0.6", "--no-progress", "--no-plot"]
    assert main(["sil", *short, *sets, "--out", str(tmp_path / "sil")]) == 0
    assert main(["run", "--interface", "virtual", *short, *sets,
                 "--out", str(tmp_path / "run")]) == 0
    assert (tmp_path / "run" / "signals.csv").read_bytes() == \
        (tmp_path / "sil" / "signals.csv").read_bytes()
    assert main(["replay", str(tmp_path / "run" / "bus.log"), "--check", "--no-progress",
                 "--no-plot", "--out", str(tmp_path / "replay")]) == 0
    replayed = json.loads((tmp_path / "replay" / "summary.json").read_text())
    steps = round(0.6 / float(period))
    assert replayed["commands_byte_identical"] == replayed["commands_compared"] == steps
