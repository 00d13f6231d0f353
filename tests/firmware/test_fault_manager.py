"""Fault manager: latching, hold-off, clear command, derating and the new fault sources."""

from typing import TYPE_CHECKING, Callable

import pytest

from firmware import faults, states
from firmware.faults import FaultManager

if TYPE_CHECKING:
    from conftest import Bench

HOLD_STEPS = 250  # fault_holdoff_s = 0.5 s at 2 ms


@pytest.mark.parametrize("temperature, factor", [
    (25.0, 1.0), (80.0, 1.0), (90.0, 0.5), (100.0, 0.0), (120.0, 0.0)])
def test_temperature_derate_table(temperature: float, factor: float) -> None:
    assert faults.temperature_derate(temperature, 80.0, 100.0) == pytest.approx(factor)


@pytest.mark.parametrize("counts, fault", [(0, True), (1, False), (1000, False), (2046, False),
                                            (2047, True)])
def test_adc_range_fault_table(counts: int, fault: bool) -> None:
    assert faults.adc_range_fault(counts, 2048) is fault


@pytest.mark.parametrize("bit, latched", [
    (faults.OVERCURRENT, True), (faults.SENSOR_FAULT, True),
    (faults.BATTERY_OVERVOLTAGE, False), (faults.OVER_TEMPERATURE, False),
    (faults.THROTTLE_FAULT, False)])
def test_which_faults_latch(bit: int, latched: bool) -> None:
    fm = FaultManager()
    fm.update(bit, 0)
    for _ in range(10):
        fm.update(0, 0)
    assert bool(fm.active_bits & bit) is latched


def test_latched_fault_clears_on_command() -> None:
    fm = FaultManager()
    fm.update(faults.OVERCURRENT, 0)
    fm.update(0, 0)
    fm.clear()
    assert fm.update(0, 0) == 0


def test_latched_fault_clears_on_power_cycle() -> None:
    fm = FaultManager()
    fm.update(faults.OVERCURRENT, 0)
    fm.reset()
    assert fm.update(0, 0) == 0


@pytest.mark.parametrize("steps_after, active", [(1, True), (249, True), (251, False)])
def test_non_link_fault_is_held_for_the_holdoff_time(steps_after: int, active: bool) -> None:
    fm = FaultManager()
    fm.update(faults.BATTERY_OVERVOLTAGE, HOLD_STEPS)
    for _ in range(steps_after):
        fm.update(0, HOLD_STEPS)
    assert bool(fm.active_bits & faults.BATTERY_OVERVOLTAGE) is active


@pytest.mark.parametrize("gone, persistent", [
    (faults.BATTERY_OVERVOLTAGE, faults.BANK_UNDERVOLTAGE),
    (faults.THROTTLE_FAULT, faults.BATTERY_UNDERVOLTAGE),
    (faults.BANK_OVERVOLTAGE, faults.OVER_TEMPERATURE),
])
@pytest.mark.parametrize("steps_after, active", [(1, True), (249, True), (251, False)])
def test_each_fault_is_held_on_its_own_timer(gone: int, persistent: int, steps_after: int,
                                             active: bool) -> None:
    """Another fault that stays detected does not extend the hold-off of one whose cause went."""
    fm = FaultManager()
    fm.update(gone, HOLD_STEPS)
    for _ in range(steps_after):
        fm.update(persistent, HOLD_STEPS)
    assert bool(fm.active_bits & gone) is active
    assert fm.active_bits & persistent


def test_one_overvoltage_step_does_not_block_regen_behind_a_persistent_bank_fault() -> None:
    fm = FaultManager()
    fm.update(faults.BATTERY_OVERVOLTAGE, HOLD_STEPS)  # one step over the limit (a regen spike)
    for _ in range(50_000):  # 100 s of an empty bank
        fm.update(faults.BANK_UNDERVOLTAGE, HOLD_STEPS)
    assert fm.active_bits == faults.BANK_UNDERVOLTAGE
    assert fm.regen_allowed() and not fm.bank_switch_allowed()


@pytest.mark.parametrize("steps, first_active, second_active", [
    (250, True, True), (251, False, True), (350, False, True), (351, False, False)])
def test_a_later_fault_does_not_extend_an_earlier_ones_hold(
        steps: int, first_active: bool, second_active: bool) -> None:
    fm = FaultManager()
    fm.update(faults.BATTERY_OVERVOLTAGE, HOLD_STEPS)  # step 0
    for k in range(1, steps + 1):
        fm.update(faults.THROTTLE_FAULT if k == 100 else 0, HOLD_STEPS)
    assert bool(fm.active_bits & faults.BATTERY_OVERVOLTAGE) is first_active
    assert bool(fm.active_bits & faults.THROTTLE_FAULT) is second_active


def test_controller_regen_resumes_after_an_overvoltage_blip_while_the_bank_stays_empty(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="dcdc")
    bench.bank_v = 15.0  # below bank_undervoltage_v: BANK_UNDERVOLTAGE all along
    bench.start()
    bench.speed_mps = 5.0
    bench.battery_v = 43.5  # 6 ms over battery_overvoltage_v
    bench.run(3)
    bench.battery_v = 38.0
    bench.brake(1.0)
    out = bench.run_s(1.0)  # twice fault_holdoff_s
    assert out.fault_bits & faults.BANK_UNDERVOLTAGE
    assert not out.fault_bits & faults.BATTERY_OVERVOLTAGE
    assert out.motor_current_cmd_a < 0.0  # the lever regenerates again


def test_link_faults_are_not_held() -> None:
    fm = FaultManager()
    fm.update(faults.CAN_TIMEOUT, HOLD_STEPS)
    assert fm.update(0, HOLD_STEPS) == 0


def test_last_code_names_the_newest_fault() -> None:
    fm = FaultManager()
    fm.update(faults.OVER_TEMPERATURE, 0)
    assert fm.last_code == faults.code_of(faults.OVER_TEMPERATURE) == 10


@pytest.mark.parametrize("temperature, drive_factor", [(None, 1.0), (25.0, 1.0), (90.0, 0.5)])
def test_controller_derates_drive_current_by_temperature(
        make_bench: Callable[..., "Bench"], temperature: object, drive_factor: float) -> None:
    bench = make_bench(throttle_ramp_up_s=0.0)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(1.0)
    bench.run_s(0.2)
    orig_step = bench.controller.step
    bench.controller.step = lambda i: orig_step(i._replace(temperature_c=temperature))  # type: ignore
    out = bench.run(10)
    assert out.motor_current_cmd_a == pytest.approx(25.0 * drive_factor, abs=0.05)


def test_controller_over_temperature_is_zero_torque(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(1.0)
    orig_step = bench.controller.step
    bench.controller.step = lambda i: orig_step(i._replace(temperature_c=105.0))  # type: ignore
    out = bench.run(10)
    assert out.fault_bits & faults.OVER_TEMPERATURE
    assert out.motor_current_cmd_a == 0.0 and out.state == states.FAULT


@pytest.mark.parametrize("sensor", ["bus_a", "bank_a"])
def test_current_sensor_at_its_rail_is_a_latched_sensor_fault(bench: "Bench",
                                                              sensor: str) -> None:
    """Either ACS712 (the bus's or the bank's) reading 0 counts: an open sensor."""
    bench.start()
    setattr(bench, sensor, -60.0)
    bench.run(3)
    setattr(bench, sensor, 0.0)
    out = bench.run(300)
    assert out.fault_bits & faults.SENSOR_FAULT and out.state == states.FAULT


def test_stuck_current_reading_while_driving_is_a_sensor_fault(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(sensor_stuck_steps=100)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.5)
    out = bench.run_s(0.5)  # bench bus current never changes: stuck
    assert out.fault_bits & faults.SENSOR_FAULT


def test_a_stuck_current_reading_is_a_sensor_fault_after_sensor_stuck_steps_exactly(
        make_bench: Callable[..., "Bench"]) -> None:
    """The stuck count starts with the first step whose previous command exceeded
    sensor_stuck_min_current_a (the bench's bus current never changes) and SENSOR_FAULT comes
    when it reaches sensor_stuck_steps, not before."""
    bench = make_bench(sensor_stuck_steps=100)
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.5)
    outs = [bench.step() for _ in range(250)]
    driving = next(k for k, o in enumerate(outs)
                   if abs(o.motor_current_cmd_a) > bench.config.sensor_stuck_min_current_a)
    faulted = next(k for k, o in enumerate(outs) if o.fault_bits & faults.SENSOR_FAULT)
    assert faulted - driving == 100


def test_bank_undervoltage_opens_the_switch_and_stops_the_dcdc(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="switched")
    bench.start()
    bench.bank_v = 15.0
    bench.speed_mps = 4.0
    bench.throttle(1.0)
    out = bench.run_s(0.5)
    assert out.fault_bits & faults.BANK_UNDERVOLTAGE
    assert not out.supercap_switch_closed and out.supercap_current_cmd_a == 0.0
    assert out.motor_current_cmd_a > 0.0  # the scooter still drives on the battery
