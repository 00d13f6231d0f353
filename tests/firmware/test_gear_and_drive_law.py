"""gear_ratio (motor revolutions per wheel revolution) and drive_law, table-driven.

The Hall sensors sit on the motor shaft, so a geared drive sees G edges' worth of motor
revolutions per wheel revolution; back-EMF, the torque envelope T_max(w) and the target-decel
current all use the motor speed w = v G / r. Gear 1 and drive_law "current" are the hub-motor
scooter, unchanged.
"""

import math
from typing import TYPE_CHECKING, Any, Callable

import pytest

from firmware import adc, regen
from firmware.config import FirmwareConfig, validate

if TYPE_CHECKING:
    from conftest import Bench

KART_G, KART_R = 6.1935, 0.15
#: Go-kart-like firmware (REFERENCE section 5: 9.971 N m, 1800 W) on the test bench's 38 V,
#: with the gokart-regen preset's 20 mV/A current sensors and 90 A over-current (200 A on the
#: 66 mV/A sensors, which read 37.8 A at most, was a trip that could never set).
KART = dict(wheel_radius_m=KART_R, gear_ratio=KART_G, motor_pole_pairs=4,
            motor_bemf_v_per_mps=0.07 / KART_R, motor_torque_constant_nm_per_a=0.07,
            motor_max_torque_nm=9.971, motor_max_power_w=1800.0, max_drive_current_a=142.443,
            max_regen_current_a=71.222, speed_limit_mps=20.0, cruise_enabled=False,
            bus_current_sensitivity_mv_per_a=20, bank_current_sensitivity_mv_per_a=20,
            throttle_deadband=0.0, overcurrent_a=90.0, safe_start_zero_s=0.0,
            throttle_filter_length=1, throttle_ramp_up_s=0.0, abs_enabled=False,
            speed_filter_tau_s=0.0)


def test_defaults_are_the_hub_motor_and_the_current_law() -> None:
    c = FirmwareConfig()
    assert (c.gear_ratio, c.drive_law) == (1.0, "current")


@pytest.mark.parametrize("field, value", [("gear_ratio", 0.0), ("gear_ratio", -6.0),
                                          ("drive_law", "torque"), ("drive_law", "")])
def test_bad_gear_and_drive_law_are_rejected(field: str, value: Any) -> None:
    with pytest.raises(ValueError, match=field):
        validate(FirmwareConfig()._replace(**{field: value}))


@pytest.mark.parametrize("radius, gear, expected_um", [
    (0.109, 1.0, round(2.0 * math.pi * 0.109e6)),       # the scooter: the wheel's circumference
    (0.15, 1.0, 942478),
    (0.15, KART_G, 152172),                              # 942478 um / 6.1935 per motor rev
    (0.15, 2.0, 471239),
])
def test_hall_travel_per_shaft_revolution(radius: float, gear: float, expected_um: int) -> None:
    assert adc.hall_circumference_um(radius, gear) == expected_um


@pytest.mark.parametrize("radius, gear, travel_um, torque_nm", [
    # travel = 2 pi r / G per Hall-shaft revolution; at 5 m/s w = 5 G / r, T = min(10, 350 / w)
    (0.109, 1.0, 684867, 7.63),     # the scooter's hub motor: w = 45.9 rad/s, power-limited
    (0.109, 2.0, 342434, 3.815),    # w = 91.7 rad/s: half the torque
    (0.109, KART_G, 110578, 350.0 * 0.109 / (5.0 * KART_G)),  # 1.23 N m
    (0.3, 1.0, 1884956, 10.0),      # w = 16.7 rad/s: P/w = 21 N m, torque-limited
    (0.3, 2.0, 942478, 10.0),       # w = 33.3 rad/s: P/w = 10.5 N m, still torque-limited
    (0.3, KART_G, 304344, 350.0 * 0.3 / (5.0 * KART_G)),  # 3.39 N m on the power envelope
])
def test_a_scooter_sized_gear_divides_the_hall_travel_and_the_power_limited_torque(
        radius: float, gear: float, travel_um: int, torque_nm: float) -> None:
    assert adc.hall_circumference_um(radius, gear) == travel_um
    assert regen.available_torque_nm(5.0, radius, 10.0, 350.0, gear) == \
        pytest.approx(torque_nm, rel=1e-12)


@pytest.mark.parametrize("speed, gear, expected_nm", [
    (0.0, KART_G, 9.971),
    (3.0, 1.0, 9.971),                           # w = 20 rad/s: torque-limited
    (3.0, KART_G, 9.971),                        # w = 123.9 rad/s: P/w = 14.5 > T_max
    (7.2, KART_G, 1800.0 / (7.2 * KART_G / KART_R)),    # w = 297 rad/s: 6.05 N m
    (13.7, KART_G, 1800.0 / (13.7 * KART_G / KART_R)),  # w = 566 rad/s: 3.18 N m
])
def test_torque_envelope_uses_the_motor_speed(speed: float, gear: float,
                                              expected_nm: float) -> None:
    got = regen.available_torque_nm(speed, KART_R, 9.971, 1800.0, gear)
    assert got == pytest.approx(expected_nm)


@pytest.mark.parametrize("throttle, speed, expected_a", [
    (0.0, 7.2, 0.0),
    (-0.1, 7.2, 0.0),
    (1.0, 0.0, 9.971 / 0.07),                                  # 142.4 A from rest
    (0.3, 2.0, 0.3 * 9.971 / 0.07),                            # constant-torque region
    (0.3, 7.2, 0.3 * 1800.0 / (7.2 * KART_G / KART_R) / 0.07),  # 25.9 A on the power envelope
    (0.6, 10.5, 0.6 * 1800.0 / (10.5 * KART_G / KART_R) / 0.07),
    (1.0, 13.7, 1800.0 / (13.7 * KART_G / KART_R) / 0.07),
])
def test_torque_envelope_drive_law_table(throttle: float, speed: float, expected_a: float) -> None:
    got = regen.torque_envelope_drive_a(throttle, speed, KART_R, KART_G, 9.971, 1800.0, 0.07)
    assert got == pytest.approx(expected_a)


@pytest.mark.parametrize("speed, expected_a", [
    (2.5, 0.0),
    (3.0, 0.5 * 9.971 / 0.07),
    (13.7, 0.5 * 1800.0 / (13.7 * KART_G / KART_R) / 0.07),
])
def test_constant_fraction_law_with_a_gear(speed: float, expected_a: float) -> None:
    got = regen.constant_fraction_regen_a(speed, 0.5, 2.5, KART_R, 9.971, 1800.0, 0.07, KART_G)
    assert got == pytest.approx(expected_a)


@pytest.mark.parametrize("gear, expected_a", [
    (1.0, 0.5 * 150.0 * KART_R / 0.07),          # 160.7 A on a hub motor
    (KART_G, 0.5 * 150.0 * KART_R / (KART_G * 0.07)),  # 25.9 A: the gear multiplies the torque
])
def test_target_decel_law_with_a_gear(gear: float, expected_a: float) -> None:
    assert regen.target_decel_regen_a(0.5, 150.0, KART_R, 0.07, gear) == pytest.approx(expected_a)


@pytest.mark.parametrize("speed", [1.0, 5.0, 7.2, 13.7])
def test_controller_reads_wheel_speed_from_motor_shaft_halls(
        make_bench: Callable[..., "Bench"], speed: float) -> None:
    bench = make_bench(**KART)
    bench.start()
    bench.speed_mps = speed
    out = bench.run(5)
    # Hall period resolution: 1 us in ~0.7 ms at 1 m/s, ~53 us at 13.7 m/s.
    assert out.speed_est_mps == pytest.approx(speed, rel=0.01)


@pytest.mark.parametrize("law, throttle, speed, expected_a", [
    ("current", 0.3, 7.2, 0.3 * 142.443),
    ("current", 1.0, 13.7, 142.443),
    ("torque_envelope", 0.3, 2.0, 0.3 * 9.971 / 0.07),
    ("torque_envelope", 0.3, 7.2, 0.3 * 1800.0 / (7.2 * KART_G / KART_R) / 0.07),
    ("torque_envelope", 0.6, 10.5, 0.6 * 1800.0 / (10.5 * KART_G / KART_R) / 0.07),
    ("torque_envelope", 1.0, 13.7, 1800.0 / (13.7 * KART_G / KART_R) / 0.07),
])
def test_controller_drives_with_the_selected_law(make_bench: Callable[..., "Bench"], law: str,
                                                 throttle: float, speed: float,
                                                 expected_a: float) -> None:
    bench = make_bench(drive_law=law, **KART)
    bench.start()
    bench.speed_mps = speed
    bench.throttle(throttle)
    out = bench.run_s(0.1)
    # 2813-count throttle span and the Hall period's quantisation: ~0.5 %.
    assert out.motor_current_cmd_a == pytest.approx(expected_a, rel=0.006)


@pytest.mark.parametrize("gear, expected_a", [
    (1.0, 10.0 * 38.0 / (4.75 * 1.0 * 5.0)),   # 16 A: power balance I_m Ke v = I_bus V
    (2.0, 10.0 * 38.0 / (4.75 * 2.0 * 5.0)),   # twice the motor speed: half the current
])
def test_regen_allowance_uses_the_geared_back_emf(make_bench: Callable[..., "Bench"], gear: float,
                                                  expected_a: float) -> None:
    bench = make_bench(gear_ratio=gear, battery_charge_current_limit_a=10.0, abs_enabled=False,
                       max_regen_current_a=30.0)
    bench.start()
    bench.speed_mps = 5.0
    bench.brake(1.0)
    out = bench.run_s(0.5)
    assert -out.motor_current_cmd_a == pytest.approx(expected_a, rel=0.01)
