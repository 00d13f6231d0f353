"""Fault bits, codes, masks and the (non-latched) fault manager."""

import pytest

from firmware import faults


def test_fault_bits_are_the_documented_positions() -> None:
    assert [faults.CAN_TIMEOUT, faults.E2E_ERROR, faults.THROTTLE_FAULT, faults.BRAKE_SENSOR_FAULT,
            faults.BATTERY_OVERVOLTAGE, faults.BATTERY_UNDERVOLTAGE, faults.BANK_OVERVOLTAGE,
            faults.OVERCURRENT] == [1 << i for i in range(8)]


@pytest.mark.parametrize("battery_v, tripped", [(33.0, False), (32.99, True)])
def test_battery_undervoltage_is_below_the_trip_voltage_not_at_it(battery_v: float,
                                                                   tripped: bool) -> None:
    bits = faults.measurement_faults(battery_v, 40.0, 0.0, 0.0, battery_overvoltage_v=42.0,
                                     battery_undervoltage_v=33.0, bank_overvoltage_v=60.0,
                                     overcurrent_a=50.0)
    assert bool(bits & faults.BATTERY_UNDERVOLTAGE) is tripped


@pytest.mark.parametrize("battery_v, low", [(33.99, True), (34.0, False)])
def test_a_low_pack_recovers_once_it_reaches_the_recover_voltage(battery_v: float,
                                                                  low: bool) -> None:
    """A pack found low stays low below battery_undervoltage_recover_v and recovers at it."""
    bits = faults.measurement_faults(battery_v, 40.0, 0.0, 0.0, battery_overvoltage_v=42.0,
                                     battery_undervoltage_v=33.0, bank_overvoltage_v=60.0,
                                     overcurrent_a=50.0, battery_low=True,
                                     battery_undervoltage_recover_v=34.0)
    assert bool(bits & faults.BATTERY_UNDERVOLTAGE) is low


def test_a_fresh_manager_reports_its_first_fault_whichever_it_is() -> None:
    """Nothing is active at power-up: the first CAN_TIMEOUT (bit 0) is a newly raised fault
    and its code the last one."""
    manager = faults.FaultManager()
    assert manager.active_bits == 0
    manager.update(faults.CAN_TIMEOUT)
    assert manager.last_code == faults.code_of(faults.CAN_TIMEOUT)


def test_fault_codes_are_bit_index_plus_one() -> None:
    assert faults.code_of(faults.CAN_TIMEOUT) == 1
    assert faults.code_of(faults.OVERCURRENT) == 8
    assert faults.code_of(0) == faults.CODE_NONE


@pytest.mark.parametrize("bit", [faults.CAN_TIMEOUT, faults.E2E_ERROR, faults.OVERCURRENT,
                                 faults.BRAKE_SENSOR_FAULT])
def test_stale_corrupt_and_overcurrent_faults_zero_the_torque(bit: int) -> None:
    manager = faults.FaultManager()
    manager.update(bit)
    assert manager.zero_torque() and not manager.drive_allowed() and not manager.regen_allowed()


def test_throttle_fault_stops_drive_but_keeps_lever_regen() -> None:
    manager = faults.FaultManager()
    manager.update(faults.THROTTLE_FAULT)
    assert not manager.drive_allowed() and manager.regen_allowed()


def test_battery_overvoltage_stops_regen_only() -> None:
    manager = faults.FaultManager()
    manager.update(faults.BATTERY_OVERVOLTAGE)
    assert manager.drive_allowed() and not manager.regen_allowed()


def test_bank_overvoltage_opens_the_switch_and_stops_the_dcdc() -> None:
    manager = faults.FaultManager()
    manager.update(faults.BANK_OVERVOLTAGE)
    assert not manager.bank_switch_allowed() and not manager.bank_current_allowed()


def test_faults_clear_when_their_cause_goes_but_the_last_code_stays() -> None:
    manager = faults.FaultManager()
    manager.update(faults.E2E_ERROR)
    manager.update(0)
    assert manager.active_bits == 0
    assert manager.last_code == faults.code_of(faults.E2E_ERROR)


def test_last_code_reports_the_newest_fault() -> None:
    manager = faults.FaultManager()
    manager.update(faults.OVERCURRENT)
    manager.update(faults.OVERCURRENT | faults.CAN_TIMEOUT)
    assert manager.last_code == faults.code_of(faults.CAN_TIMEOUT)


@pytest.mark.parametrize(
    ("battery_v", "bank_v", "bus_a", "bank_a", "bits"),
    [
        (38.0, 38.0, 10.0, 0.0, 0),
        (43.5, 38.0, 0.0, 0.0, faults.BATTERY_OVERVOLTAGE),
        (27.0, 38.0, 0.0, 0.0, faults.BATTERY_UNDERVOLTAGE),
        (38.0, 55.5, 0.0, 0.0, faults.BANK_OVERVOLTAGE),
        (38.0, 38.0, -36.0, 0.0, faults.OVERCURRENT),
        (38.0, 38.0, 0.0, 36.0, faults.OVERCURRENT),
    ],
)
def test_measurement_faults(battery_v: float, bank_v: float, bus_a: float, bank_a: float,
                            bits: int) -> None:
    assert faults.measurement_faults(battery_v, bank_v, bus_a, bank_a, 43.0, 28.0, 55.0,
                                     35.0) == bits


@pytest.mark.parametrize("steps, command_a, speed_mps, expected", [
    (3, 20.0, 0.49, 4),    # at least stall_current_a, below stall_speed_mps: counts
    (3, 19.99, 0.0, 0),    # less current: restarts
    (3, 20.0, 0.5, 0),     # at the stall speed the wheel turns: restarts
    (10, 25.0, 0.0, 10),   # saturates at limit_steps
])
def test_the_stall_count_needs_at_least_the_stall_current_below_the_stall_speed(
        steps: int, command_a: float, speed_mps: float, expected: int) -> None:
    assert faults.stall_steps(steps, command_a, speed_mps, stall_current_a=20.0,
                              stall_speed_mps=0.5, limit_steps=10) == expected
