"""The receive supervision's times are seconds: they mean the same at any control period.

They were counts of periods (comm_fault_resume_steps 10, target_timeout_steps 50), so a port at
1 ms re-armed the throttle after a 12 ms blip the 2 ms firmware rode through, and one at 10 ms
kept driving on a lost SPEED_TARGET for half a second instead of 0.1 s.
"""

import pytest

from firmware import faults, states
from firmware.config import FirmwareConfig, periods
from firmware.controller import Controller
from hil.pytest_plugin import Frames

#: Control periods a port may run (each divides the DBC's 10 and 20 ms cycles), with the
#: RIDER_INPUT cycle in periods they need.
PERIODS = [(0.001, 10), (0.002, 5), (0.005, 2), (0.01, 1)]
RIDE = {"throttle": 0.5, "speed_mps": 4.0, "battery_v": 39.0}


def driving(period_s: float, rider_steps: int) -> tuple[Controller, Frames]:
    config = FirmwareConfig(control_period_s=period_s, rider_cycle_steps=rider_steps)
    controller, frames = Controller(config), Frames(config)
    frames.power_up(controller)
    assert frames.run(controller, 0.3, **RIDE).motor_current_cmd_a > 0.0
    return controller, frames


@pytest.mark.parametrize("period_s,rider_steps", PERIODS)
def test_a_link_blip_shorter_than_comm_fault_resume_s_resumes_at_any_period(period_s,
                                                                           rider_steps):
    controller, frames = driving(period_s, rider_steps)
    blip = frames.run(controller, 0.016, drop="adc", **RIDE)  # (comm_fault_resume_s 0.02)
    assert blip.fault_bits & faults.CAN_TIMEOUT and blip.motor_current_cmd_a == 0.0
    out = frames.run(controller, 0.02, **RIDE)
    assert out.fault_bits == 0 and out.motor_current_cmd_a > 0.0  # no re-arm asked


@pytest.mark.parametrize("period_s,rider_steps", PERIODS)
def test_an_outage_longer_than_comm_fault_resume_s_needs_the_throttle_re_armed(period_s,
                                                                              rider_steps):
    controller, frames = driving(period_s, rider_steps)
    frames.run(controller, 0.05, drop="adc", **RIDE)
    out = frames.run(controller, 0.1, **RIDE)
    assert out.state == states.INIT and out.motor_current_cmd_a == 0.0
    frames.run(controller, 1.0, throttle=0.0, speed_mps=4.0, battery_v=39.0)
    assert frames.run(controller, 0.3, **RIDE).motor_current_cmd_a > 0.0


@pytest.mark.parametrize("period_s,rider_steps", PERIODS)
def test_the_resume_window_measures_the_outage_from_the_last_good_frame(period_s, rider_steps):
    """comm_fault_resume_s of missing SENSOR_ADC frames resumes at once, one frame more needs a
    re-arm. The window was counted from the fault, raised on the 2nd missing frame, so at 2 ms
    11 missing frames (22 ms) still resumed at once and 12 re-armed."""
    window = periods(0.02, period_s)  # (comm_fault_resume_s 0.02)
    for missing, resumes in ((window, True), (window + 1, False)):
        controller, frames = driving(period_s, rider_steps)
        outage = [frames.step(controller, drop="adc", **RIDE) for _ in range(missing)]
        assert outage[-1].fault_bits & faults.CAN_TIMEOUT
        out = frames.run(controller, 0.02, **RIDE)
        assert out.fault_bits == 0
        assert (out.motor_current_cmd_a > 0.0) == resumes
        assert (out.state == states.INIT) == (not resumes)


def test_with_a_one_period_timeout_the_resume_window_still_counts_from_the_last_good_frame(
        ) -> None:
    """adc_timeout_steps 1 (the fault on the first missing frame): comm_fault_resume_s of
    missing SENSOR_ADC frames right after the interlock cleared still resumes at once, one
    more needs a re-arm."""
    config = FirmwareConfig(adc_timeout_steps=1)
    window = periods(config.comm_fault_resume_s, config.control_period_s)
    for missing, resumes in ((window, True), (window + 1, False)):
        controller, frames = Controller(config), Frames(config)
        frames.power_up(controller)
        for _ in range(missing):
            assert frames.step(controller, drop="adc", **RIDE).fault_bits & faults.CAN_TIMEOUT
        out = frames.run(controller, 0.02, **RIDE)
        assert out.fault_bits == 0 and (out.state == states.INIT) == (not resumes)


@pytest.mark.parametrize("period_s,rider_steps", PERIODS)
def test_a_lost_speed_target_times_out_after_target_timeout_s_at_any_period(period_s,
                                                                           rider_steps):
    controller, frames = driving(period_s, rider_steps)
    ride = {**RIDE, "throttle": 0.0}
    tracking = frames.run(controller, 0.5, target_speed_mps=5.0, **ride)
    assert tracking.state == states.CRUISE and tracking.motor_current_cmd_a > 0.0
    # SPEED_TARGET stops: its last frame came at most one 20 ms cycle ago
    held = frames.run(controller, 0.1 - 0.02 - period_s, **ride)  # (target_timeout_s 0.1)
    assert held.fault_bits == 0 and held.state == states.CRUISE
    lost = frames.run(controller, 0.02 + period_s, **ride)
    assert lost.fault_bits & faults.CAN_TIMEOUT or lost.state == states.INIT


def _steps_to_arm(make_bench, safe_start_zero_s: float) -> int:
    bench = make_bench(safe_start_zero_s=safe_start_zero_s)
    for k in range(1, 100):
        if bench.step().state != states.INIT:
            return k
    raise AssertionError("never armed")


def _steps_held(make_bench, fault_holdoff_s: float) -> int:
    bench = make_bench(fault_holdoff_s=fault_holdoff_s)
    bench.start()
    bench.battery_v = 43.5  # one step over battery_overvoltage_v
    assert bench.step().fault_bits & faults.BATTERY_OVERVOLTAGE
    bench.battery_v = 38.0
    for k in range(100):
        if not bench.step().fault_bits & faults.BATTERY_OVERVOLTAGE:
            return k
    raise AssertionError("held for ever")


@pytest.mark.parametrize("count", [_steps_to_arm, _steps_held])
def test_a_time_half_way_between_two_periods_counts_the_later_one(make_bench, count):
    """The timers count whole periods, config.periods of their time (halves up, as the message
    timeouts): 5 ms at 2 ms is 3 periods. The float sums they were decided by a rounding error
    there (0.004 >= 0.005 - 0.001 held: 2 periods), one way or the other at random."""
    assert count(make_bench, 0.005) == count(make_bench, 0.006) == count(make_bench, 0.004) + 1
