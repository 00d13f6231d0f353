"""Throttle/brake mapping over time: moving average, ramps, safe start."""

from typing import TYPE_CHECKING, Callable

import pytest

from firmware import faults, states
from firmware.input_mapping import (MAX_FILTER_LENGTH, MovingAverage, SafeStart, ramp,
                                    throttle_engaged)

if TYPE_CHECKING:
    from conftest import Bench


@pytest.mark.parametrize("length, samples, expected", [
    (1, [100, 200, 300], 300),
    (2, [100, 200, 300], 250),
    (3, [100, 200, 300], 200),
    (4, [100, 200, 300], 200),  # fewer samples than slots: average of those seen
    (2, [1, 2], 2),  # 1.5 rounds half away from zero
    (MAX_FILTER_LENGTH, [10] * 40, 10),
])
def test_moving_average_table(length: int, samples: list[int], expected: int) -> None:
    f = MovingAverage(length)
    for x in samples:
        out = f.update(x)
    assert out == expected


def test_moving_average_reset_forgets_history() -> None:
    f = MovingAverage(4)
    for x in (4000, 4000, 4000):
        f.update(x)
    f.reset()
    assert f.update(600) == 600


@pytest.mark.parametrize("length", [0, MAX_FILTER_LENGTH + 1])
def test_moving_average_length_out_of_range_is_rejected(length: int) -> None:
    with pytest.raises(ValueError):
        MovingAverage(length)


@pytest.mark.parametrize("value, target, rise_s, fall_s, expected", [
    (0.0, 1.0, 0.2, 0.1, 0.01),    # 0.002 s / 0.2 s
    (0.5, 0.0, 0.2, 0.1, 0.48),    # 0.002 s / 0.1 s
    (0.0, 1.0, 0.0, 0.1, 1.0),     # no rise limit
    (1.0, 0.0, 0.2, 0.0, 0.0),     # no fall limit
    (0.995, 1.0, 0.2, 0.1, 1.0),   # never overshoots
    (0.3, 0.3, 0.2, 0.1, 0.3),
])
def test_ramp_table(value: float, target: float, rise_s: float, fall_s: float,
                    expected: float) -> None:
    assert ramp(value, target, rise_s, fall_s, 0.002) == pytest.approx(expected)


@pytest.mark.parametrize("zero_steps, armed", [(249, False), (250, True), (400, True)])
def test_safe_start_needs_the_throttle_zero_for_the_whole_time(zero_steps: int,
                                                                armed: bool) -> None:
    s = SafeStart()
    out = False
    for _ in range(zero_steps):
        out = s.update(True, 250)
    assert out == armed


def test_safe_start_timer_restarts_when_the_throttle_opens() -> None:
    s = SafeStart()
    for _ in range(200):
        s.update(True, 250)
    s.update(False, 250)
    for _ in range(200):
        assert not s.update(True, 250)


def test_controller_stays_in_init_until_half_a_second_of_zero_throttle(bench: "Bench") -> None:
    assert bench.run_s(0.45).state == states.INIT
    assert bench.run_s(0.1).state == states.IDLE


def test_controller_safe_start_time_is_settable(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(safe_start_zero_s=1.0)
    assert bench.run_s(0.9).state == states.INIT
    assert bench.run_s(0.2).state == states.IDLE


def test_throttle_ramps_up_over_the_set_time(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(throttle_ramp_up_s=0.4, throttle_filter_length=1)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(1.0)
    half = bench.run_s(0.2).motor_current_cmd_a
    assert 0.4 * 25.0 < half < 0.6 * 25.0
    assert bench.run_s(0.3).motor_current_cmd_a == pytest.approx(25.0)


def test_throttle_ramps_down_over_the_set_time(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(throttle_ramp_down_s=0.2, throttle_filter_length=1, coast_regen_on_speed_mps=9.0,
                       coast_regen_off_speed_mps=9.0)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(1.0)
    bench.run_s(1.0)
    bench.throttle(0.0)
    assert bench.run_s(0.1).motor_current_cmd_a > 0.3 * 25.0
    assert bench.run_s(0.15).motor_current_cmd_a == 0.0


def test_filter_smooths_a_single_spike(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(throttle_filter_length=4, throttle_ramp_up_s=0.0)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.2)
    base = bench.run_s(0.2).motor_current_cmd_a
    bench.throttle(1.0)
    spike = bench.run(bench.config.rider_cycle_steps).motor_current_cmd_a
    assert spike < base + 0.3 * 25.0  # a quarter of the jump gets through, not all of it


def test_out_of_window_reading_is_a_throttle_fault_even_with_the_filter(
        bench: "Bench") -> None:
    bench.start()
    bench.throttle_counts = 4050  # shorted sensor
    out = bench.run(bench.config.rider_cycle_steps + 1)
    assert out.fault_bits & faults.THROTTLE_FAULT


def test_deadband_reads_zero(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.04)
    assert bench.run_s(0.5).motor_current_cmd_a <= 0.0


# --- drive/coast hysteresis on the throttle's deadband edge ---------------------------------
# Bench lever: idle 662, full 3475 counts (span 2813), 5 % deadband: a reading of 803 counts
# (141 past idle) is the first past the edge; with the default 28-count hysteresis a released
# throttle drives from 803 + 28 = 831 counts (6 % of the travel) on.
EDGE_COUNTS = 803
DRIVE_COUNTS = EDGE_COUNTS + 28


@pytest.mark.parametrize("was_engaged, counts, engaged", [
    (False, EDGE_COUNTS - 1, False),
    (False, EDGE_COUNTS, False),       # past the deadband, inside the hysteresis
    (False, DRIVE_COUNTS - 1, False),
    (False, DRIVE_COUNTS, True),
    (True, DRIVE_COUNTS, True),
    (True, EDGE_COUNTS, True),         # engaged: drives down to the deadband's edge
    (True, EDGE_COUNTS - 1, False),    # back inside the deadband: coast
    (True, 3475, True),
    (False, 3600, True),               # a little past the end stop is full travel
])
def test_throttle_engages_past_the_hysteresis_and_releases_at_the_deadband(
        was_engaged: bool, counts: int, engaged: bool) -> None:
    assert throttle_engaged(was_engaged, counts, 662, 3475, 0.05, 28) == engaged


def test_without_hysteresis_the_throttle_engages_exactly_past_the_deadband() -> None:
    assert not throttle_engaged(False, EDGE_COUNTS - 1, 662, 3475, 0.05, 0)
    assert throttle_engaged(False, EDGE_COUNTS, 662, 3475, 0.05, 0)


def _drive_regen_switches(codes: list[int]) -> int:
    return sum(1 for a, b in zip(codes, codes[1:]) if a != b and {a, b} == {states.DRIVE,
                                                                           states.REGEN})


@pytest.mark.parametrize("pressed_first", [False, True])
def test_a_throttle_wavering_on_the_deadband_edge_does_not_switch_drive_and_coast_regen(
        bench: "Bench", pressed_first: bool) -> None:
    """Three counts either side of the edge, frame by frame (the filter averages three): the
    firmware switched DRIVE <-> REGEN every frame or two. Released, it stays in coast regen;
    let back to the edge after a press, it goes to coast regen once and stays there."""
    bench.start()
    bench.speed_mps = 4.0  # coast regen is on
    if pressed_first:
        bench.throttle(0.3)
        assert bench.run_s(0.5).state == states.DRIVE
    codes = []
    for k in range(200):
        bench.throttle_counts = EDGE_COUNTS + (3 if k % 2 else -3)
        codes.append(bench.run(bench.config.rider_cycle_steps).state)
    assert _drive_regen_switches(codes) == (1 if pressed_first else 0)
    assert codes[-1] == states.REGEN and bench.last is not None
    assert bench.last.motor_current_cmd_a < 0.0


def test_a_touch_inside_the_hysteresis_does_not_drive(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle_counts = DRIVE_COUNTS - 3  # past the deadband, short of the drive point
    out = bench.run_s(0.5)
    assert out.state == states.REGEN and out.motor_current_cmd_a < 0.0


def test_a_clear_press_still_drives_and_a_clear_release_still_regenerates(
        bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.07)  # 7 % of the travel: past the drive point
    out = bench.run_s(0.1)
    assert out.state == states.DRIVE and out.motor_current_cmd_a > 0.0
    bench.throttle(0.0)
    out = bench.run_s(0.2)
    assert out.state == states.REGEN and out.motor_current_cmd_a < 0.0
    bench.throttle(0.07)  # and drives again on the next press
    assert bench.run_s(0.1).state == states.DRIVE
