"""What ``read_bus_log`` and ``read_bench_csv`` yield: the control periods a replay steps
through, read from small recordings written on the spot (no ride, no firmware)."""

import math

import pytest

from firmware.io import Outputs
from hil import codec as C
from hil.errors import UserError
from hil.recordings import (BENCH_INPUTS, bench_rows, bench_unread_columns, read_bench_csv,
                             read_bus_log)
from hil.scenario import load_scenario

CODEC = C.Codec()
ADC = CODEC.ids[C.SENSOR_ADC]
CMD = CODEC.ids[C.ESC_CMD]
CTRL = CODEC.ids[C.HIL_CTRL]
COUNTS_HEADER = "t_s," + ",".join(c for _, c, _p in BENCH_INPUTS)


def adc(counter, counts=(833, 1390, 1111, 833)):
    return CODEC.sensor_adc(counts, counter)


def esc(counter, amps=0.0):
    return CODEC.esc_cmd(Outputs(amps, True, 0.0, False, 1, 0, 0, 0.0, 80.0, 50.0), counter)


def candump(path, frames):
    """frames: (seconds, (frame id, payload)) as a candump -L log."""
    path.write_text("".join(f"({t:.6f}) can0 {fid:03X}#{data.hex().upper()} R\n"
                            for t, (fid, data) in frames))
    return path


def steps_of(path):
    return list(read_bus_log(path, CODEC))


def test_periods_are_timed_from_the_logs_first_frame(tmp_path):
    """A capture's clock is often a date or time since boot: the first period is at 0."""
    log = candump(tmp_path / "bus.log", [(1000.0, adc(0)), (1000.0003, esc(0)),
                                         (1000.002, adc(1)), (1000.0023, esc(1))])
    assert [s.t_s for s in steps_of(log)] == pytest.approx([0.0, 0.002])


def test_two_frames_of_one_id_at_the_same_stamp_are_read(tmp_path):
    """A coarse capture clock stamps two periods' SENSOR_ADC alike: not time going backwards."""
    log = candump(tmp_path / "bus.log", [(0.5, adc(0)), (0.5, esc(0)),
                                         (0.5, adc(1)), (0.5, esc(1))])
    steps = steps_of(log)
    assert len(steps) == 2 and all(s.recorded is not None for s in steps)


def test_a_short_esc_cmd_answers_no_period_and_a_short_sensor_adc_triggers_none(tmp_path):
    """A malformed ESC_CMD is no recorded answer (that period has none to compare); a
    malformed SENSOR_ADC goes to the firmware with the next period's inputs, as recorded, but
    is no period of its own (the firmware would not answer it)."""
    short_cmd = (CMD, esc(0)[1][:2])
    short_adc = (ADC, adc(1)[1][:3])
    log = candump(tmp_path / "bus.log", [
        (0.0, adc(0)), (0.0003, short_cmd),
        (0.002, short_adc),
        (0.004, adc(2)), (0.0043, esc(1, amps=5.0)),
    ])
    steps = steps_of(log)
    assert [s.t_s for s in steps] == pytest.approx([0.0, 0.004])
    assert steps[0].recorded is None
    assert steps[1].recorded is not None and steps[1].recorded.motor_current_cmd_a == 5.0
    assert steps[1].inputs == [short_adc, adc(2)]


def test_only_a_recorded_clear_faults_goes_to_the_replayed_firmware(tmp_path):
    """The recording's START and STOP are its own session's: the replay starts and stops the
    firmware itself. A CLEAR FAULTS is part of what the firmware was sent, and is passed on."""
    start = CODEC.hil_ctrl(C.CMD_START, 0, mode="lockstep", period_s=0.002)
    clear = CODEC.hil_ctrl(C.CMD_CLEAR_FAULTS, 1)
    stop = CODEC.hil_ctrl(C.CMD_STOP, 2)
    log = candump(tmp_path / "bus.log", [
        (0.0, start), (0.0001, adc(0)), (0.0003, esc(0)),
        (0.0019, clear), (0.002, adc(1)), (0.0023, esc(1)),
        (0.0039, stop), (0.004, adc(2)), (0.0043, esc(2)),
    ])
    steps = steps_of(log)
    assert [s.inputs for s in steps] == [[adc(0)], [clear, adc(1)], [adc(2)]]
    assert all(f[0] != CTRL or f == clear for s in steps for f in s.inputs)


@pytest.fixture(scope="module")
def m365():
    return load_scenario("m365-urban").tree


def bench(tmp_path, header, rows):
    path = tmp_path / "bench.csv"
    path.write_text("\n".join([header] + rows) + "\n")
    return path


def test_a_bench_row_at_a_period_is_used_in_that_period(tmp_path, m365):
    """Rows 2 ms apart on a 2 ms loop: period k replays row k (the latest row at or before
    its time), not the row before it."""
    rows = [f"{k * 0.002:.3f},{800 + k},1390,1111,833,65535,662,662" for k in range(5)]
    steps = list(read_bench_csv(bench(tmp_path, COUNTS_HEADER, rows), m365, CODEC))
    assert len(steps) == 5
    sent = [CODEC.decode(*s.inputs[-1]).bus_current_counts for s in steps]
    assert sent == [800, 801, 802, 803, 804]


def test_a_bench_speed_becomes_the_hall_period_of_the_motor_shaft_through_the_gear(tmp_path):
    """The Hall sensors turn with the motor: on the geared go-kart a wheel speed v gives
    edges at v * pole pairs * edges per electrical turn * gear / (2 pi r) per second."""
    tree = load_scenario("gokart-coast-regen").tree
    p = tree.plant
    assert p.drivetrain.gear_ratio != 1.0
    v = 5.0
    rate = (v * p.motor.pole_pairs * p.sensors.hall_edges_per_electrical_rev
            * p.drivetrain.gear_ratio / (2 * math.pi * p.vehicle.wheel_radius_m))
    header = "t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a," \
             "speed_mps,throttle,brake"
    path = bench(tmp_path, header, [f"{t},0,48,40,0,{v},0,0" for t in (0, 0.002)])
    steps = list(read_bench_csv(path, tree, CODEC))
    wheel = [CODEC.decode(*f) for f in steps[0].inputs if f[0] == CODEC.ids[C.WHEEL_SPEED]]
    assert len(wheel) == 1 and wheel[0].hall_period_us == round(1e6 / rate)


def test_a_millisecond_clock_with_one_short_step_is_still_refused_by_its_median(tmp_path):
    """t_s in ms at 500 Hz (rows 2 apart) with one row a hair after another: the median step,
    not the smallest, says the clock is not in seconds."""
    times = [12000, 12002, 12002.001, 12004, 12006, 12008]
    path = bench(tmp_path, COUNTS_HEADER,
                 [f"{t},833,1390,1111,833,65535,662,662" for t in times])
    with pytest.raises(UserError) as info:
        bench_rows(path, period_s=0.002)
    assert "its rows are 2 apart (the median step, e.g. 12000 to 12002 on lines 2 and 3)" \
        in str(info.value)
    assert "t_s looks like milliseconds" in str(info.value)
    assert str(info.value).startswith(f"{path}:1: field t_s")  # the column's unit: the header


def test_an_optional_column_with_its_unit_after_its_name_is_named_as_not_read(tmp_path):
    """``hall_edges [1]`` is not ``hall_edges``: left out, it is named with the column meant,
    as a misspelling is (names carry their units)."""
    path = bench(tmp_path, COUNTS_HEADER + ",hall_edges [1],Speed_Target_mps (m/s)",
                 ["0,833,1390,1111,833,65535,662,662,0,1"])
    assert bench_unread_columns(path) == [
        "hall_edges [1] (did you mean hall_edges?)",
        "Speed_Target_mps (m/s) (did you mean speed_target_mps?)"]

