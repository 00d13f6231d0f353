"""Controller safety: INIT interlock, brake over throttle, stale and corrupt inputs."""

from typing import TYPE_CHECKING, Callable

import pytest

from firmware import faults, states
from firmware.io import Outputs

if TYPE_CHECKING:  # the bench fixture comes from conftest.py
    from conftest import Bench


def assert_rearms_and_drives(bench: "Bench") -> None:
    """Levers released for a second (the safe-start interlock clears), then half throttle
    drives again."""
    bench.brake(0.0)
    bench.throttle(0.0)
    bench.run_s(1.0)
    bench.throttle(0.5)
    assert bench.run_s(1.0).motor_current_cmd_a > 5.0


def test_throttle_open_at_power_up_keeps_init(bench: "Bench") -> None:
    bench.throttle(0.5)
    bench.speed_mps = 3.0
    for _ in range(500):
        out = bench.step()
        assert out.state == states.INIT
        assert out.motor_current_cmd_a == 0.0


def test_throttle_released_clears_init(instant_bench: "Bench") -> None:
    bench = instant_bench
    bench.throttle(0.5)
    bench.run(50)
    bench.throttle(0.0)
    assert bench.run(10).state == states.IDLE


def test_init_clears_on_the_first_rider_frame_with_a_closed_throttle(instant_bench: "Bench") -> None:
    bench = instant_bench
    assert bench.step().state == states.IDLE


def test_throttle_drives_in_torque_mode(instant_bench: "Bench") -> None:
    bench = instant_bench
    bench.start()
    bench.speed_mps = 3.0
    # 40 % of the travel beyond the deadband
    bench.throttle_counts = 662 + round(0.05 * 2813) + round(0.95 * 2813 * 0.4)
    out = bench.run(10)
    assert out.state == states.DRIVE
    assert out.motor_current_cmd_a == pytest.approx(0.4 * 25.0, abs=0.02)


def test_brake_overrides_throttle(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 5.0
    bench.throttle(1.0)
    bench.run(20)
    bench.brake(0.5)
    out = bench.run(bench.config.rider_cycle_steps)
    assert out.motor_current_cmd_a < 0.0
    assert out.state == states.REGEN
    assert out.brake_light


def brake_and_drive_steps(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    bench.run(20)
    assert bench.last is not None and bench.last.motor_current_cmd_a > 0.0


@pytest.mark.parametrize("message", ["adc", "wheel"])
def test_missing_every_step_frame_zeroes_current_within_three_steps(bench: "Bench",
                                                                    message: str) -> None:
    brake_and_drive_steps(bench)
    outs = [bench.step(drop=[message]) for _ in range(3)]
    assert outs[-1].motor_current_cmd_a == 0.0
    assert outs[-1].fault_bits & faults.CAN_TIMEOUT
    assert outs[-1].state == states.FAULT
    assert outs[1].motor_current_cmd_a == 0.0  # timeout after 2 missed steps


def test_one_missed_adc_frame_is_tolerated(bench: "Bench") -> None:
    brake_and_drive_steps(bench)
    out = bench.step(drop=["adc"])
    assert out.motor_current_cmd_a > 0.0 and out.fault_bits == 0


def test_rider_timeout_after_cycle_plus_its_margin(bench: "Bench") -> None:
    brake_and_drive_steps(bench)
    while bench.k % bench.config.rider_cycle_steps != 1:  # just after a rider frame
        bench.step()
    c = bench.config
    limit = c.rider_cycle_steps + round(c.rider_timeout_margin_s / c.control_period_s)
    outs = [bench.step(drop=["rider"]) for _ in range(limit)]
    assert all(o.fault_bits == 0 for o in outs[:limit - 2])
    assert outs[-1].fault_bits & faults.CAN_TIMEOUT
    assert outs[-1].motor_current_cmd_a == 0.0


def steady_twins(bench: "Bench", make_bench: Callable[..., "Bench"]) -> "Bench":
    """``bench`` driving at a steady current, and a twin driven through the same steps."""
    twin = make_bench()
    for b in (bench, twin):
        brake_and_drive_steps(b)
        b.run_s(1.0)
    return twin


@pytest.mark.parametrize("message", ["adc", "wheel"])
def test_a_rejected_frame_is_held_over_as_a_missing_one_is(
        bench: "Bench", make_bench: Callable[..., "Bench"], message: str) -> None:
    """One CRC error zeroed the current for its step (E2E_ERROR at once), where one missing
    frame did nothing: a link with one bad frame in ten chopped the motor 0 <-> full current
    every 20 ms. The rejected frame's data is now discarded and the last good data held."""
    twin = steady_twins(bench, make_bench)
    before = bench.last
    assert before is not None and before.motor_current_cmd_a > 5.0
    out = bench.step(corrupt=[message])
    assert out == twin.step(drop=[message])
    assert out.fault_bits == 0 and out.motor_current_cmd_a == before.motor_current_cmd_a
    after = [bench.step() for _ in range(10)]
    assert after == [twin.step() for _ in range(10)]  # the next good frame: as after a lost one


def test_a_rejected_frame_past_the_timeout_is_an_e2e_error_not_a_can_timeout(
        bench: "Bench") -> None:
    """The link delivers garbage, not nothing: the timeout rejected frames cause reports
    E2E_ERROR (CAN_TIMEOUT and E2E_ERROR both, before); nothing arriving for as long stays a
    CAN_TIMEOUT."""
    brake_and_drive_steps(bench)
    first, second = bench.step(corrupt=["adc"]), bench.step(corrupt=["adc"])
    assert first.motor_current_cmd_a > 0.0 and first.fault_bits == 0
    assert second.motor_current_cmd_a == 0.0 and second.state == states.FAULT
    assert second.fault_bits & faults.COMM_MASK == faults.E2E_ERROR
    assert second.last_fault_code == faults.code_of(faults.E2E_ERROR)
    # the sender falls silent: once its last rejected frame is older than the timeout
    bench.step(drop=["adc"])
    assert bench.step(drop=["adc"]).fault_bits & faults.COMM_MASK == faults.CAN_TIMEOUT


@pytest.mark.parametrize("message", ["adc", "wheel"])
def test_a_run_of_corrupt_frames_past_the_timeout_zeroes_torque_and_then_resumes(
        bench: "Bench", message: str) -> None:
    brake_and_drive_steps(bench)
    bench.throttle(0.6)
    bench.run_s(0.5)
    outs = [bench.step(corrupt=[message]) for _ in range(5)]
    assert outs[0].motor_current_cmd_a > 0.0 and outs[0].fault_bits == 0
    assert all(o.motor_current_cmd_a == 0.0 and o.fault_bits == faults.E2E_ERROR
               for o in outs[1:])
    out = bench.run(2)  # an outage of 5 frames (10 ms): a blip, no re-arm
    assert out.fault_bits == 0 and out.motor_current_cmd_a > 5.0


def test_a_rejected_rider_frame_is_a_lost_one_and_its_timeout_an_e2e_error(
        bench: "Bench") -> None:
    """RIDER_INPUT rides through one lost frame (its timeout is its cycle plus one more and
    4 ms of jitter): one rejected frame is held the same (it cut the motor for 3 steps), and two
    in a row time out, as E2E_ERROR, when the timeout after the last good frame runs out."""
    brake_and_drive_steps(bench)
    c = bench.config
    while bench.k % c.rider_cycle_steps != 0:
        bench.step()
    one = [bench.step(corrupt=["rider"])] + [bench.step() for _ in range(2 * c.rider_cycle_steps)]
    assert all(o.fault_bits == 0 and o.motor_current_cmd_a > 0.0 for o in one)
    limit = c.rider_cycle_steps + round(c.rider_timeout_margin_s / c.control_period_s)
    while bench.k % c.rider_cycle_steps != 0:
        bench.step()
    # The last good frame came one cycle before the first of these steps.
    two = [bench.step(corrupt=["rider"]) for _ in range(c.rider_cycle_steps + 1)]
    two += [bench.step() for _ in range(limit)]
    cut = [i for i, o in enumerate(two) if o.motor_current_cmd_a == 0.0]
    assert cut and cut[0] == limit - c.rider_cycle_steps
    assert two[cut[0]].fault_bits & faults.COMM_MASK == faults.E2E_ERROR


@pytest.mark.parametrize("message", ["adc", "wheel"])
def test_a_repeated_counter_is_held_and_a_frozen_sender_is_an_e2e_error(bench: "Bench",
                                                                       message: str) -> None:
    brake_and_drive_steps(bench)
    once = bench.step(repeat=[message])
    assert once.motor_current_cmd_a > 0.0 and once.fault_bits == 0
    frozen = bench.step(repeat=[message])
    assert frozen.motor_current_cmd_a == 0.0
    assert frozen.fault_bits & faults.COMM_MASK == faults.E2E_ERROR


def test_a_counter_jump_costs_one_frame_held_over(bench: "Bench") -> None:
    brake_and_drive_steps(bench)
    bench.counters["adc"] = (bench.counters["adc"] + 2) % 15  # two frames lost
    out = bench.step()
    assert out.motor_current_cmd_a > 0.0 and out.fault_bits == 0
    out = bench.run(5)  # the monitor resynchronised on the jump
    assert out.motor_current_cmd_a > 0.0 and out.fault_bits == 0


def test_recovers_when_good_frames_return_with_the_throttle_closed(instant_bench: "Bench") -> None:
    bench = instant_bench
    brake_and_drive_steps(bench)
    bench.run(10, drop=["adc"])
    bench.throttle(0.0)
    out = bench.run(bench.config.rider_cycle_steps + 1)
    assert out.fault_bits == 0
    assert out.state in (states.IDLE, states.REGEN)


def test_after_a_long_outage_the_throttle_must_close_again_before_driving(instant_bench: "Bench") -> None:
    bench = instant_bench
    brake_and_drive_steps(bench)
    bench.run(50, drop=["adc"])
    out = bench.run(20)  # frames are back, throttle still open
    assert out.fault_bits == 0
    assert out.state == states.INIT and out.motor_current_cmd_a == 0.0
    bench.throttle(0.0)
    bench.run(bench.config.rider_cycle_steps)
    bench.throttle(0.6)
    assert bench.run(bench.config.rider_cycle_steps).motor_current_cmd_a > 0.0


def test_a_short_link_blip_resumes_driving_without_re_arming(bench: "Bench") -> None:
    brake_and_drive_steps(bench)
    bench.throttle(0.6)
    assert bench.run(bench.config.rider_cycle_steps).motor_current_cmd_a > 0.0
    blip = bench.run(4, drop=["adc"])  # times out after 2 steps: zero torque for 2 steps
    assert blip.motor_current_cmd_a == 0.0 and blip.fault_bits & faults.CAN_TIMEOUT
    out = bench.run(2)
    assert out.fault_bits == 0 and out.motor_current_cmd_a > 0.0


def test_a_non_link_fault_always_needs_re_arming(bench: "Bench") -> None:
    brake_and_drive_steps(bench)
    bench.throttle(0.6)
    bench.run(bench.config.rider_cycle_steps)
    bench.bus_a = 60.0  # over-current: not a link fault
    bench.run(2)
    bench.bus_a = 5.0
    # over-current is latched (deliberate change): it needs the clear command first
    assert bench.run(10).state == states.FAULT
    bench.controller.clear_faults()
    out = bench.run(10)
    assert out.state == states.INIT and out.motor_current_cmd_a == 0.0


def test_bank_dcdc_is_stopped_when_measurements_are_stale(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="dcdc")
    brake_and_drive_steps(bench)
    bench.bus_a = 15.0
    bench.bank_v = 45.0
    assert bench.run(5).supercap_current_cmd_a > 0.0
    assert bench.run(3, drop=["adc"]).supercap_current_cmd_a == 0.0


def test_throttle_sensor_fault_stops_drive_but_lever_still_brakes(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 5.0
    bench.throttle_counts = 4000  # shorted to supply
    out = bench.run(10)
    assert out.fault_bits & faults.THROTTLE_FAULT
    assert out.motor_current_cmd_a <= 0.0
    bench.brake(1.0)
    assert bench.run(10).motor_current_cmd_a < -4.0


def test_a_throttle_fault_at_power_up_still_lets_the_lever_brake(bench: "Bench") -> None:
    """The interlock cannot clear with a bad throttle, so the scooter stays unarmed (INIT), but
    braking needs no interlock: it used to command nothing at all in INIT."""
    bench.throttle_counts = 4000  # shorted at power-up
    bench.speed_mps = 5.0
    bench.brake(1.0)
    out = bench.run_s(2.0)
    assert out.state == states.INIT and out.fault_bits & faults.THROTTLE_FAULT
    assert out.motor_current_cmd_a < -4.0
    bench.brake(0.0)
    assert bench.run_s(0.5).motor_current_cmd_a <= 0.0  # and never drives


def test_a_throttle_back_from_a_fault_inside_the_drive_hysteresis_is_released(
        instant_bench: "Bench") -> None:
    """A throttle fault forgets the drive/coast decision: a reading that comes back just past
    the deadband but within throttle_drive_hysteresis_counts is a released throttle (it had
    not engaged drive), so the interlock re-arms on it and the scooter coasts, not drives."""
    bench = instant_bench
    c = bench.config
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    assert bench.run(100).motor_current_cmd_a > 5.0
    bench.throttle_counts = 4000  # shorted to supply
    assert bench.run(20).fault_bits & faults.THROTTLE_FAULT
    edge = c.throttle_idle_counts + c.throttle_deadband * (c.throttle_full_counts
                                                          - c.throttle_idle_counts)
    bench.throttle_counts = round(edge + c.throttle_drive_hysteresis_counts / 2)
    out = bench.run_s(1.0)
    assert out.state != states.INIT and out.fault_bits == 0 and out.motor_current_cmd_a <= 0.0


def test_before_the_first_rider_input_the_brake_reads_released(bench: "Bench") -> None:
    """No RIDER_INPUT heard yet (the handlebar node starts late): no lever is pulled, so the
    brake light stays off."""
    bench.speed_mps = 4.0
    outs = [bench.step(drop=["rider"]) for _ in range(20)]
    assert not any(o.brake_light for o in outs)


def test_a_throttle_fault_while_riding_needs_the_throttle_closed_before_it_drives_again(
        bench: "Bench") -> None:
    """A throttle wire that drops out for 100 ms while held open comes back reading 60 %: the
    rider must show zero throttle first (as after any other fault), the lever brakes meanwhile."""
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    assert bench.run_s(1.0).motor_current_cmd_a > 5.0
    bench.throttle_counts = 4000
    assert bench.run_s(0.1).state == states.INIT
    bench.throttle(0.6)  # the reading is back, the throttle still open
    for _ in range(round(2.0 / bench.config.control_period_s)):
        out = bench.step()
        assert out.motor_current_cmd_a <= 0.0 and out.state == states.INIT
    bench.brake(1.0)
    assert bench.run_s(0.2).motor_current_cmd_a < -4.0
    assert_rearms_and_drives(bench)


def test_cruise_drops_out_when_the_wheel_stops(bench: "Bench") -> None:
    """Engaged at 3 m/s with the throttle released, then the wheel reads standstill (blocked,
    stalled, or its sensor reads zero): cruise drove 25 A into it for as long as it lasted."""
    bench.start()
    bench.speed_mps = 3.0
    bench.run(50)
    bench.cruise_button = True
    bench.run(5)
    bench.cruise_button = False
    assert bench.run(5).state == states.CRUISE
    bench.speed_mps = 0.0
    out = bench.run_s(0.5)
    assert out.state != states.CRUISE and out.motor_current_cmd_a <= 0.0
    assert max(bench.step().motor_current_cmd_a for _ in range(500)) <= 0.0


def test_cruise_engages_from_the_current_commanded_near_the_speed_limit(bench: "Bench") -> None:
    """At 6.8 m/s the limiter's taper cuts full throttle to ~13 A; cruise seeded its PI with the
    untapered 25 A and stepped to it in one period (the rate limit allows 0.5 A per period)."""
    bench.start()
    bench.speed_mps = 6.8
    bench.throttle(1.0)
    bench.run_s(1.0)
    step_a = bench.config.speed_loop_rate_a_per_s * bench.config.control_period_s
    prev = bench.step()
    engaged = False
    for _ in range(round(6.0 / bench.config.control_period_s)):
        out = bench.step()
        assert abs(out.motor_current_cmd_a - prev.motor_current_cmd_a) <= step_a + 1e-9
        engaged |= out.state == states.CRUISE
        prev = out
    assert engaged


def test_losing_the_speed_target_hands_back_to_the_rider_after_a_re_arm(bench: "Bench") -> None:
    """SPEED_TARGET with enable set, then its sender goes quiet: one CAN timeout, then the
    rider's levers after the safe-start re-arm. The last frame's enable used to hold, a CAN
    timeout every step and zero torque (no lever regen) that CLEAR FAULTS could not lift."""
    from firmware.io import TargetFrame

    bench.start()
    bench.speed_mps = 4.0
    step = bench.controller.step
    counter = [0]
    sending = [True]

    def with_target(inputs):  # type: ignore[no-untyped-def]
        if sending[0] and bench.k % 10 == 0:
            counter[0] = (counter[0] + 1) % 15
            inputs = inputs._replace(target=TargetFrame(counter[0], True, 4.0, True))
        return step(inputs)

    bench.controller.step = with_target  # type: ignore[method-assign]
    assert bench.run_s(1.0).state == states.CRUISE  # tracking the target
    sending[0] = False
    seen = 0
    for _ in range(round(1.0 / bench.config.control_period_s)):
        seen |= bench.step().fault_bits
    assert seen & faults.CAN_TIMEOUT
    bench.brake(1.0)
    out = bench.run_s(1.0)
    assert out.fault_bits == 0 and out.motor_current_cmd_a < -4.0
    assert_rearms_and_drives(bench)


def test_brake_sensor_fault_zeroes_torque(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 5.0
    bench.throttle(0.5)
    bench.brake_counts = 100  # open circuit
    out = bench.run(10)
    assert out.fault_bits & faults.BRAKE_SENSOR_FAULT
    assert out.motor_current_cmd_a == 0.0 and out.state == states.FAULT


def test_battery_overvoltage_blocks_regen(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 5.0
    bench.battery_v = 43.5
    bench.brake(1.0)
    out = bench.run(10)
    assert out.fault_bits & faults.BATTERY_OVERVOLTAGE
    assert out.motor_current_cmd_a == 0.0


def test_overcurrent_zeroes_torque(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 5.0
    bench.throttle(0.5)
    bench.bus_a = 37.0
    out = bench.run(10)
    assert out.fault_bits & faults.OVERCURRENT and out.motor_current_cmd_a == 0.0


def test_bank_overvoltage_opens_the_switch(bench: "Bench") -> None:
    bench.start()
    bench.bank_v = 56.0
    out = bench.run(5)
    assert out.fault_bits & faults.BANK_OVERVOLTAGE and not out.supercap_switch_closed


def test_no_frames_at_all_is_a_timeout(bench: "Bench") -> None:
    out = bench.run(3, drop=["adc", "wheel", "rider"])
    assert out.fault_bits & faults.CAN_TIMEOUT and out.motor_current_cmd_a == 0.0


def test_an_empty_pack_must_not_be_drained_but_may_be_charged(bench: "Bench") -> None:
    """Below battery_undervoltage_v the throttle drives nothing; the throttle closed coast
    regen and the lever still regenerate (charging is what an empty pack needs)."""
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.8)
    assert bench.run_s(0.5).motor_current_cmd_a > 5.0
    bench.battery_v = bench.config.battery_undervoltage_v - 1.0
    out = bench.run_s(0.2)
    assert out.fault_bits & faults.BATTERY_UNDERVOLTAGE and out.motor_current_cmd_a <= 0.0
    bench.throttle(0.0)
    out = bench.run_s(0.5)
    assert out.fault_bits & faults.BATTERY_UNDERVOLTAGE and out.motor_current_cmd_a < 0.0
    bench.brake(1.0)
    assert bench.run_s(0.2).motor_current_cmd_a < -4.0


def _ride_a_sagging_pack(bench: "Bench", ocv_v: float, seconds: float) -> list["Outputs"]:
    """Full throttle at 5 m/s on a pack of ``ocv_v`` behind 0.15 ohm (the firmware's own
    battery_internal_resistance_ohm): the bus current each command draws sags the voltage."""
    r_ohm = bench.config.battery_internal_resistance_ohm
    bench.start()
    bench.speed_mps = 5.0
    bench.throttle(1.0)
    command_a, log = 0.0, []
    for _ in range(round(seconds / bench.config.control_period_s)):
        bench.bus_a = command_a * bench.config.motor_bemf_v_per_mps * bench.speed_mps / ocv_v
        bench.battery_v = ocv_v - r_ohm * bench.bus_a
        out = bench.step()
        command_a = out.motor_current_cmd_a
        log.append(out)
    return log


def test_a_pack_sagging_under_load_is_not_an_empty_pack(bench: "Bench") -> None:
    """2.6 V above the cut-off open-circuit, the pack sags below it at full throttle: judged on
    the sagging terminal voltage it tripped, stopped, recovered and tripped again every
    hold-off (25 A for 2 ms, then nothing). Judged on the voltage plus the sag, it drives on."""
    log = _ride_a_sagging_pack(bench, bench.config.battery_undervoltage_v + 2.6, 4.0)
    assert not any(o.fault_bits & faults.BATTERY_UNDERVOLTAGE for o in log)
    assert all(o.motor_current_cmd_a > 20.0 for o in log[-1000:])


def test_an_empty_pack_trips_and_freewheels_with_the_throttle_open(
        make_bench: Callable[..., "Bench"]) -> None:
    """Below the cut-off even unloaded: drive stops and stays stopped, and holding the throttle
    open gives no coast regen either (it braked a rider asking to go)."""
    bench = make_bench()
    log = _ride_a_sagging_pack(bench, bench.config.battery_undervoltage_v - 1.0, 2.0)
    assert all(o.fault_bits & faults.BATTERY_UNDERVOLTAGE for o in log[-500:])
    assert all(o.motor_current_cmd_a == 0.0 for o in log[-500:])


def test_an_empty_pack_stays_empty_until_charged_past_its_recovery_voltage(
        bench: "Bench") -> None:
    """Once under-voltage, the pack recovering a little as its sag and polarisation go away
    (or as regen's charge current lifts the terminal voltage) gives no drive back: drive came
    and went with the sag at the trip voltage. Only reading the recovery voltage (charged)
    brings it back, and with it the throttle drives at once."""
    c = bench.config
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.8)
    assert bench.run_s(0.5).motor_current_cmd_a > 5.0
    bench.battery_v = c.battery_undervoltage_v - 0.2  # tripped
    assert bench.run_s(0.2).fault_bits & faults.BATTERY_UNDERVOLTAGE
    between_v = 0.5 * (c.battery_undervoltage_v + c.battery_undervoltage_recover_v)
    bench.battery_v = between_v  # rested: above the trip voltage, below the recovery one
    log = [bench.step() for _ in range(round(3.0 / c.control_period_s))]
    assert all(o.fault_bits & faults.BATTERY_UNDERVOLTAGE and o.motor_current_cmd_a <= 0.0
               for o in log)
    # regen's charge current: the terminal voltage reads the recovery voltage, its I R does not
    bench.bus_a = -5.0
    bench.battery_v = between_v + 5.0 * c.battery_internal_resistance_ohm
    assert all(o.fault_bits & faults.BATTERY_UNDERVOLTAGE
               for o in (bench.step() for _ in range(round(2.0 / c.control_period_s))))
    bench.bus_a = 0.0
    bench.battery_v = c.battery_undervoltage_recover_v + 0.1  # charged
    out = bench.run_s(c.fault_holdoff_s + 0.5)
    assert not out.fault_bits & faults.BATTERY_UNDERVOLTAGE and out.motor_current_cmd_a > 5.0


def test_sustained_e2e_errors_escalate_and_stop_the_chopping(bench: "Bench") -> None:
    """Every other SENSOR_ADC corrupt (above 1 in e2e_error_weight + 1): each rejected frame is
    held over, so the motor drives on until the leaky bucket fills; then E2E_ERROR is the fault
    on every step, good frames in between or not, and after the link is clean the throttle
    must be re-armed. It was E2E_ERROR on the corrupt steps only, the current chopping."""
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    bench.run_s(1.0)
    steps = round(2.0 / bench.config.control_period_s)
    outs = [bench.step(corrupt=["adc"] if k % 2 else []) for k in range(steps)]
    assert all(o.motor_current_cmd_a > 5.0 and o.fault_bits == 0 for o in outs[:50])
    assert all(o.motor_current_cmd_a == 0.0 and o.fault_bits & faults.E2E_ERROR
               and o.state == states.FAULT for o in outs[100:])  # after 0.2 s: escalated
    # clean frames, the throttle still open: the bucket drains, then INIT until re-armed
    out = bench.run_s(1.0)
    assert out.fault_bits == 0 and out.state == states.INIT and out.motor_current_cmd_a == 0.0
    assert_rearms_and_drives(bench)


def test_an_escalated_e2e_error_stays_until_the_bucket_has_drained(bench: "Bench") -> None:
    """Escalated, E2E_ERROR is no blip that the next good frame ends: it stays until the link
    has been clean for as many steps as the full bucket holds (e2e_escalate_score, 0.5 s)."""
    c = bench.config
    bench.start()
    bench.speed_mps = 4.0
    bench.run_s(0.5)
    outs = [bench.step(corrupt=["adc"] if k % 2 else []) for k in range(400)]
    assert outs[-1].fault_bits & faults.E2E_ERROR
    clean = [bench.step() for _ in range(c.e2e_escalate_score)]
    assert all(o.fault_bits == faults.E2E_ERROR for o in clean[:-1])
    assert clean[-1].fault_bits == 0


@pytest.mark.parametrize("clean_steps, score", [(0, 3), (500, 3), (0, 1)])
def test_the_e2e_bucket_starts_empty_and_a_clean_link_takes_it_no_lower(
        make_bench: Callable[..., "Bench"], clean_steps: int, score: int) -> None:
    """The score is 0 at power-up and after any clean run, no credit and no debt: with
    e2e_error_weight 1, exactly e2e_escalate_score rejected steps in a row escalate (the
    timeout longer than that, so that it is the bucket's verdict), a score of 1 on the first."""
    bench = make_bench(e2e_error_weight=1, e2e_escalate_score=score, adc_timeout_steps=10)
    for _ in range(clean_steps):
        bench.step()
    outs = [bench.step(corrupt=["adc"]) for _ in range(3)]
    assert [bool(o.fault_bits & faults.E2E_ERROR) for o in outs] == [k + 1 >= score
                                                                     for k in range(3)]


def test_an_occasional_e2e_error_is_still_a_blip(bench: "Bench") -> None:
    """One corrupt frame in 20 (5 %, below 1 in e2e_error_weight + 1): each is held over."""
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    bench.run_s(1.0)
    outs = [bench.step(corrupt=["adc"] if k % 20 == 0 else [])
            for k in range(round(3.0 / bench.config.control_period_s))]
    assert all(o.motor_current_cmd_a > 5.0 and o.fault_bits == 0 for o in outs)
    assert outs[-1].state == states.DRIVE


def test_one_corrupt_frame_in_ten_never_cuts_the_motor(controller, frames) -> None:
    """A user's link with one CRC error in ten frames: each zeroed the current for its step,
    200 zero-current steps in 2000 (0 <-> full current every 20 ms), and the bucket never
    escalated at exactly 1 in 10. The rejected frames are held over: none now."""
    frames.power_up(controller)
    frames.run(controller, 0.5, throttle=0.5, speed_mps=4)
    outs = [frames.step(controller, throttle=0.5, speed_mps=4,
                        corrupt=("adc",) if k % 10 == 0 else ()) for k in range(2000)]
    assert sum(o.motor_current_cmd_a == 0.0 for o in outs) == 0
    assert all(o.fault_bits == 0 and o.state == states.DRIVE for o in outs)


def test_one_hall_glitch_leaves_the_ride_alone_and_a_run_of_them_is_a_sensor_fault(
        bench: "Bench") -> None:
    """A WHEEL_SPEED with a good CRC and a 20 us period (380 m/s) while riding at 3 m/s: it
    took the filtered speed to 66 m/s and the limiter braked. Held at the last reading now; one
    implausible reading after another is a SENSOR_FAULT."""
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.4)
    steady = bench.run_s(1.0)
    real_period = bench.hall_period_us
    bench.hall_period_us = lambda speed_mps: 20  # type: ignore[method-assign]
    glitch = bench.step()
    bench.hall_period_us = real_period  # type: ignore[method-assign]
    after = [bench.step() for _ in range(100)]
    for out in [glitch, *after]:
        assert out.speed_est_mps == pytest.approx(steady.speed_est_mps, abs=0.05)
        assert out.motor_current_cmd_a == pytest.approx(steady.motor_current_cmd_a, abs=0.5)
        assert not out.fault_bits
    bench.hall_period_us = lambda speed_mps: 20  # type: ignore[method-assign]
    out = bench.run(10)
    assert out.fault_bits & faults.SENSOR_FAULT and out.motor_current_cmd_a == 0.0


def test_full_throttle_into_a_blocked_wheel_is_a_stall_until_the_throttle_closes(
        bench: "Bench") -> None:
    """Front wheel against a kerb, throttle held open: 25 A into a motor that does not turn,
    for as long as the rider held it. After stall_time_s it is MOTOR_STALL, no drive while the
    throttle stays open, and a re-arm drives again."""
    c = bench.config
    bench.start()
    bench.throttle(1.0)
    pushing = [bench.step() for _ in range(round((c.stall_time_s - 0.2) / c.control_period_s))]
    assert pushing[-1].motor_current_cmd_a == pytest.approx(c.max_drive_current_a)
    assert not any(out.fault_bits & faults.MOTOR_STALL for out in pushing)
    out = bench.run_s(0.4)
    assert out.fault_bits & faults.MOTOR_STALL and out.last_fault_code == faults.code_of(
        faults.MOTOR_STALL)
    held = [bench.step() for _ in range(round(5.0 / c.control_period_s))]
    assert max(o.motor_current_cmd_a for o in held) == 0.0
    assert held[-1].state == states.INIT and held[-1].fault_bits == 0
    bench.speed_mps = 2.0  # freed from the kerb
    assert_rearms_and_drives(bench)


@pytest.mark.parametrize("throttle, speed_mps, stalls", [
    (1.0, 0.0, True), (0.5, 0.0, False), (1.0, 0.5, False)])
def test_the_stall_check_needs_both_the_current_and_a_still_wheel(
        bench: "Bench", throttle: float, speed_mps: float, stalls: bool) -> None:
    """Half throttle (12.5 A, below stall_current_a) or a wheel turning at 0.5 m/s (above
    stall_speed_mps) is no stall, however long it lasts."""
    bench.start()
    bench.speed_mps = speed_mps
    bench.throttle(throttle)
    seen = 0
    for _ in range(round(10.0 / bench.config.control_period_s)):
        seen |= bench.step().fault_bits
    assert bool(seen & faults.MOTOR_STALL) is stalls


def test_a_stall_off_by_config_drives_on(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(stall_time_s=0.0)
    bench.start()
    bench.throttle(1.0)
    out = bench.run_s(10.0)
    assert out.fault_bits == 0 and out.motor_current_cmd_a == pytest.approx(25.0)


def test_a_can_target_into_a_blocked_wheel_stalls_until_its_source_withdraws_it(
        bench: "Bench") -> None:
    """SPEED_TARGET asks for 4 m/s with the wheel blocked: the tracking PI winds to full
    drive and held it there for as long as the frames came. A stall drops the target until a
    frame reads enable = 0; the lever still brakes meanwhile."""
    from firmware.io import TargetFrame

    c = bench.config
    bench.start()
    step = bench.controller.step
    counter = [0]
    enable = [True]

    def with_target(inputs):  # type: ignore[no-untyped-def]
        if bench.k % 10 == 0:
            counter[0] = (counter[0] + 1) % 15
            inputs = inputs._replace(target=TargetFrame(counter[0], True, 4.0, enable[0]))
        return step(inputs)

    bench.controller.step = with_target  # type: ignore[method-assign]
    seen = 0
    for _ in range(round((c.stall_time_s + 1.0) / c.control_period_s)):
        seen |= bench.step().fault_bits
    assert seen & faults.MOTOR_STALL
    held = [bench.step() for _ in range(round(5.0 / c.control_period_s))]
    assert max(o.motor_current_cmd_a for o in held) == 0.0  # enable still set: withheld
    assert held[-1].fault_bits == 0 and held[-1].state != states.CRUISE
    bench.speed_mps = 3.0
    bench.brake(1.0)
    assert bench.run_s(0.5).motor_current_cmd_a < -4.0
    bench.brake(0.0)
    assert bench.run_s(1.0).motor_current_cmd_a <= 0.0  # still withheld, rider at rest
    enable[0] = False
    bench.run_s(0.1)
    enable[0] = True
    out = bench.run_s(1.0)
    assert out.state == states.CRUISE and out.motor_current_cmd_a > 5.0


def test_a_temperature_that_is_no_number_is_a_sensor_fault(bench: "Bench") -> None:
    """NaN compares false with every limit: the derating came out NaN and went out as the
    motor command, state DRIVE, no fault."""
    bench.start()
    bench.throttle(0.5)
    bench.speed_mps = 3.0
    bench.run_s(0.5)
    step = bench.controller.step
    bench.controller.step = lambda inputs: step(  # type: ignore[method-assign]
        inputs._replace(temperature_c=float("nan")))
    out = bench.step()
    assert out.motor_current_cmd_a == 0.0 and out.fault_bits & faults.SENSOR_FAULT
    assert out.state == states.FAULT


def test_a_speed_target_that_is_no_number_fails_its_check(controller, frames) -> None:
    """A NaN target (only an API caller can send one) is rejected as a corrupt frame: the last
    good target is held, and NaNs only for its timeout lose it as an E2E_ERROR."""
    frames.power_up(controller)
    tracking = frames.run(controller, 1.0, target_speed_mps=4.0, speed_mps=3.0)
    assert tracking.state == states.CRUISE and tracking.motor_current_cmd_a > 0.0
    nan = {"target_speed_mps": float("nan"), "speed_mps": 3.0}
    held = [frames.step(controller, **nan) for _ in range(40)]
    assert all(o.state == states.CRUISE and o.fault_bits == 0 for o in held)
    assert held[-1].motor_current_cmd_a == pytest.approx(tracking.motor_current_cmd_a, abs=1.0)
    outs = [frames.step(controller, **nan) for _ in range(40)]
    assert any(o.fault_bits & faults.COMM_MASK == faults.E2E_ERROR for o in outs)
    assert not any(o.fault_bits & faults.CAN_TIMEOUT for o in outs)
    assert outs[-1].state == states.INIT and outs[-1].motor_current_cmd_a == 0.0


def _first_armed_s(bench: "Bench", seconds: float, drop_every: int = 0, drop: int = 0,
                   name: str = "wheel") -> float:
    """Ride ``seconds`` at rest, dropping ``drop`` consecutive ``name`` frames every
    ``drop_every`` steps; the time the state first leaves INIT and FAULT (inf: never)."""
    period = bench.config.control_period_s
    for k in range(round(seconds / period)):
        dropped = drop_every and 0 < k % drop_every <= drop
        out = bench.step(drop=[name] if dropped else ())
        if out.state not in (states.INIT, states.FAULT):
            return k * period
    return float("inf")


def test_input_blips_that_resume_by_themselves_do_not_restart_the_safe_start_count(
        bench: "Bench") -> None:
    """Three WHEEL_SPEED frames lost every 0.3 s (a CAN timeout that resumes at once) kept a
    real-time ride in INIT for good: each restarted the 0.5 s throttle-at-zero count. The count
    pauses through such a blip instead (its 2 fault steps do not count as seen at rest)."""
    c = bench.config
    steps = round(0.3 / c.control_period_s)
    armed_s = _first_armed_s(bench, 3.0, drop_every=steps, drop=3)
    assert c.safe_start_zero_s <= armed_s <= c.safe_start_zero_s + 0.02
    bench.throttle(0.5)
    assert bench.run_s(0.5).motor_current_cmd_a > 0.0


def test_an_outage_past_the_resume_window_still_restarts_the_safe_start_count(
        bench: "Bench") -> None:
    c = bench.config
    period = c.control_period_s
    resume = round(c.comm_fault_resume_s / period)
    bench.run_s(0.4)  # 0.4 s of the 0.5 s seen at rest
    bench.run(resume + 2, drop=["wheel"])  # an outage of 22 ms from the last good frame
    armed_s = _first_armed_s(bench, 1.0)
    assert c.safe_start_zero_s - 0.01 <= armed_s <= c.safe_start_zero_s + 0.01


def test_a_throttle_read_open_during_a_blip_restarts_the_safe_start_count(
        make_bench: Callable[..., "Bench"]) -> None:
    """The count pauses through a SENSOR_ADC blip, but RIDER_INPUT still comes: a throttle
    opened then is no throttle at rest, though it closed again by the time the blip ended."""
    bench = make_bench(throttle_filter_length=1, throttle_ramp_up_s=0.0)
    c = bench.config
    assert c.rider_cycle_steps == 5 and c.adc_timeout_steps == 2  # the steps below
    bench.run_s(0.4)  # 0.4 s of the 0.5 s seen at rest; k = 200
    bench.run(2)
    out = bench.run(3, drop=["adc"])  # k = 202..204: CAN_TIMEOUT from k = 203
    assert out.fault_bits & faults.CAN_TIMEOUT
    bench.throttle(0.5)
    bench.step(drop=["adc"])  # k = 205: RIDER_INPUT reads the throttle open
    bench.throttle(0.0)
    out = bench.run(4, drop=["adc"])  # k = 206..209: 8 frames lost in all, a blip
    assert out.fault_bits & faults.CAN_TIMEOUT
    armed_s = _first_armed_s(bench, 1.0)  # from k = 210, RIDER_INPUT reading it closed again
    assert armed_s >= c.safe_start_zero_s - 0.01  # counted afresh, not 0.1 s more
