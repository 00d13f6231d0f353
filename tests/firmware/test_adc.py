"""Sensor conversions: integer counts -> mV -> mA / mV, Hall period -> speed, lever travel."""

import math

import pytest

from firmware import adc


@pytest.mark.parametrize(
    ("numerator", "denominator", "expected"),
    [(5, 2, 3), (-5, 2, -3), (7, 2, 4), (1, 3, 0), (2, 3, 1), (-2, 3, -1), (0, 7, 0)],
)
def test_div_round_is_nearest_with_halves_away_from_zero(numerator: int, denominator: int,
                                                         expected: int) -> None:
    assert adc.div_round(numerator, denominator) == expected


@pytest.mark.parametrize(
    ("counts", "mv"),
    # 6144 mV over 2048 counts = 3 mV per count exactly.
    [(0, 0), (1, 3), (833, 2499), (1000, 3000), (2047, 6141)],
)
def test_ads1015_counts_to_mv(counts: int, mv: int) -> None:
    assert adc.ads1015_counts_to_mv(counts) == mv


def test_ads1015_other_full_scale_rounds_to_nearest() -> None:
    # 4096 mV over 2048 counts: 2 mV per count; 2048 mV FS: 1 mV; 1 count at 1000 mV FS = 0.488 -> 0
    assert adc.ads1015_counts_to_mv(1234, 4096, 2048) == 2468
    assert adc.ads1015_counts_to_mv(1, 1000, 2048) == 0
    assert adc.ads1015_counts_to_mv(3, 1000, 2048) == 1  # 1.465 mV


@pytest.mark.parametrize(
    ("mv", "ma"),
    [
        (2500, 0),
        (2566, 1000),  # +66 mV = +1 A (discharging)
        (2434, -1000),  # -66 mV = 1 A charging
        (3820, 20000),  # 1320 / 66 = 20 A
        (2533, 500),
        (2501, 15),  # 1000 / 66 = 15.15 mA -> 15
        (2502, 30),  # 2000 / 66 = 30.30 -> 30
        (2498, -30),  # symmetric for negative currents
        (850, -25000),  # -1650 mV
    ],
)
def test_acs712_mv_to_ma_positive_is_discharging(mv: int, ma: int) -> None:
    assert adc.acs712_mv_to_ma(mv, 2500, 66) == ma


def test_acs712_polarity_flips_a_reversed_sensor() -> None:
    assert adc.acs712_mv_to_ma(2566, 2500, 66, polarity=-1) == -1000


@pytest.mark.parametrize(
    ("tap_mv", "top", "bottom", "bus_mv"),
    [
        (4000, 2200, 256, 38375),  # 4000 * 2456 / 256
        (4378, 2200, 256, 42001),  # 42001.4 -> 42001
        (3126, 2200, 256, 29990),  # 29989.9 -> 29990
        (4500, 2200, 200, 54000),  # 4500 * 2400 / 200
        (2251, 2200, 200, 27012),
        (0, 2200, 256, 0),
    ],
)
def test_divider_mv_to_bus_mv(tap_mv: int, top: int, bottom: int, bus_mv: int) -> None:
    assert adc.divider_mv_to_bus_mv(tap_mv, top, bottom) == bus_mv


@pytest.mark.parametrize(("x", "n"), [
    (2.5, 3), (3.5, 4), (-2.5, -3), (0.5, 1), (-0.5, -1), (2.4999999999999996, 2),
    (0.49999999999999994, 0), (1e15 + 0.5, 1_000_000_000_000_001), (0.0, 0), (-0.0, 0),
])
def test_round_half_away_rounds_halves_away_from_zero_as_c_lround(x: float, n: int) -> None:
    assert adc.round_half_away(x) == n


def test_a_half_way_hall_travel_rounds_up_as_a_c_port_would() -> None:
    # A gear that puts the travel per shaft revolution exactly half-way between two whole um,
    # the lower one even: Python's round() took it down to 100000.
    gear = 2.0 * math.pi * 0.1e6 / 100000.5
    assert adc.hall_shaft_travel_um(0.1, gear) == 100000.5
    assert adc.hall_circumference_um(0.1, gear) == 100001


def test_circumference_of_the_m365_wheel() -> None:
    assert adc.hall_circumference_um(0.109) == 684867  # 2 pi 0.109 m = 0.6848672 m


def test_the_hall_shaft_is_the_wheel_unless_a_gear_ratio_is_given() -> None:
    """The default gear ratio is a hub motor's 1: the travel per shaft turn is the wheel's."""
    assert adc.hall_shaft_travel_um(0.109) == adc.hall_shaft_travel_um(0.109, 1.0)


@pytest.mark.parametrize(
    ("period_us", "mmps"),
    [
        # 90 edges per wheel rev (15 pole pairs x 6): 7609.6 um per edge.
        (1522, 5000),  # 684867000 / (90 * 1522) = 4999.76
        (1096, 6943),  # ~25 km/h: 6943.2
        (7610, 1000),  # 999.96
        (65534, 116),
        (65535, 0),  # standstill marker
        (0, 0),  # no measurement
    ],
)
def test_hall_period_to_speed_mmps(period_us: int, mmps: int) -> None:
    assert adc.hall_period_to_speed_mmps(period_us, 684867, 90) == mmps


def lever(counts: int) -> float:
    """The bench lever: idle 662, full 3475, 5 % deadband."""
    return adc.lever_counts_to_fraction(counts, idle_counts=662, full_counts=3475,
                                        deadband=0.05)


@pytest.mark.parametrize(
    ("counts", "fraction"),
    [
        (662, 0.0),  # idle
        (500, 0.0),  # below idle but inside the window: reads 0, not a fault
        (662 + 140, 0.0),  # 4.98 % travel: inside the deadband
        (3475, 1.0),
        (3900, 1.0),  # past full but inside the window: clamped
        (2068, ((2068 - 662) / 2813 - 0.05) / 0.95),  # mid travel, rescaled past the deadband
    ],
)
def test_lever_fraction_with_deadband(counts: int, fraction: float) -> None:
    assert not adc.lever_fault(counts, 250, 3900)
    assert lever(counts) == pytest.approx(fraction)


@pytest.mark.parametrize("counts", [250, 3900])
def test_the_lever_windows_edges_are_valid_readings(counts: int) -> None:
    assert not adc.lever_fault(counts, 250, 3900)


@pytest.mark.parametrize("counts", [0, 249, 3901, 4095])
def test_lever_outside_window_is_a_fault(counts: int) -> None:
    assert adc.lever_fault(counts, 250, 3900)


def test_lever_map_is_continuous_at_the_deadband_edge() -> None:
    edge = 662 + 0.05 * 2813  # 802.65 counts
    assert 0.0 < lever(int(edge) + 1) < 0.001


def test_lever_map_is_monotone() -> None:
    fractions = [lever(n) for n in range(250, 3901)]
    assert all(b >= a for a, b in zip(fractions, fractions[1:]))
