"""Regen law: lever mapping, coast regen at KERS levels, ramp, speed fade, battery limits."""

import pytest

from firmware import regen

DT = 0.002


@pytest.mark.parametrize(
    ("fraction", "expected_a"),
    [(0.0, 0.0), (1e-9, 4.0), (0.25, 8.0), (0.5, 12.0), (1.0, 20.0), (1.5, 20.0)],
)
def test_lever_maps_linearly_from_min_to_max_regen(fraction: float, expected_a: float) -> None:
    assert regen.lever_regen_a(fraction, 4.0, 20.0) == pytest.approx(expected_a)


def test_kers_levels_are_ordered_weak_medium_strong() -> None:
    weak, medium, strong = (regen.coast_regen_target_a(level, 2.0, 4.0, 7.0)
                            for level in (regen.KERS_WEAK, regen.KERS_MEDIUM, regen.KERS_STRONG))
    assert 0.0 < weak < medium < strong


def test_kers_level_names_map_to_codes() -> None:
    assert [regen.kers_level_code(n) for n in ("weak", "medium", "strong")] == [1, 2, 3]


def test_unknown_kers_level_gives_no_coast_regen() -> None:
    assert regen.coast_regen_target_a(0, 2.0, 4.0, 7.0) == 0.0


def test_ramp_rises_no_faster_than_the_attack_rate() -> None:
    value_a, values = 0.0, []
    for _ in range(1000):
        value_a = regen.ramp_toward(value_a, 7.0, 10.0, 100.0, DT)
        values.append(value_a)
    steps = [b - a for a, b in zip([0.0] + values, values)]
    assert max(steps) <= 10.0 * DT + 1e-12
    assert values[-1] == 7.0  # reaches the target exactly, no overshoot


def test_ramp_falls_at_the_release_rate() -> None:
    assert regen.ramp_toward(7.0, 0.0, 10.0, 100.0, DT) == pytest.approx(7.0 - 100.0 * DT)


@pytest.mark.parametrize(
    ("speed_mps", "factor"),
    [(0.0, 0.0), (1.0, 0.0), (1.5, 0.5), (2.0, 1.0), (6.0, 1.0)],
)
def test_fade_factor_cuts_regen_below_the_cutoff(speed_mps: float, factor: float) -> None:
    assert regen.fade_factor(speed_mps, 2.0, 1.0) == pytest.approx(factor)


def test_fade_is_monotone_in_speed() -> None:
    factors = [regen.fade_factor(0.001 * i, 2.0, 1.0) for i in range(3000)]
    assert all(b >= a for a, b in zip(factors, factors[1:]))


@pytest.mark.parametrize("centre_mps", [1.0, 1.2, 1.5, 2.0])
def test_fade_does_not_chatter_when_speed_hovers(centre_mps: float) -> None:
    # Speed dithering by +-1 cm/s moves the fade by at most its slope bound (1.5 / band) times that.
    wobble = 0.01
    hi = regen.fade_factor(centre_mps + wobble, 2.0, 1.0)
    lo = regen.fade_factor(centre_mps - wobble, 2.0, 1.0)
    assert abs(hi - lo) <= 1.5 * 2 * wobble + 1e-12


@pytest.mark.parametrize(
    ("voltage_v", "factor"),
    [(36.0, 1.0), (41.0, 1.0), (41.25, 0.75), (41.5, 0.5), (41.75, 0.25), (42.0, 0.0), (43.0, 0.0)],
)
def test_voltage_foldback_is_linear_from_41_to_42_v(voltage_v: float, factor: float) -> None:
    assert regen.voltage_foldback(voltage_v, 41.0, 42.0) == pytest.approx(factor)


def test_coast_gate_has_hysteresis() -> None:
    gate = regen.SpeedGate(1.389, 1.667)
    assert not gate.update(1.5)
    assert gate.update(1.7)
    assert gate.update(1.5)  # stays on inside the band
    assert not gate.update(1.3)


def test_bus_to_motor_current_by_power_balance() -> None:
    # 5 A into a 40 V bus from 20 V of back-EMF needs 10 A of motor current.
    assert regen.bus_to_motor_current_a(5.0, 40.0, 20.0, 20.0) == pytest.approx(10.0)
    assert regen.bus_to_motor_current_a(5.0, 40.0, 2.0, 20.0) == 20.0  # bounded
    assert regen.bus_to_motor_current_a(5.0, 40.0, 0.0, 20.0) == 20.0  # standstill: no power


def test_motor_to_bus_current_by_power_balance() -> None:
    assert regen.motor_to_bus_current_a(-10.0, 40.0, 20.0) == pytest.approx(-5.0)


def test_charge_limiter_reduces_the_allowance_while_the_battery_takes_too_much() -> None:
    limiter = regen.ChargeLimiter()
    allowances = [limiter.update(battery_charge_a=7.0, battery_allow_a=5.0,
                                 feedforward_allow_a=5.0, gain_per_s=20.0, period_s=DT)
                  for _ in range(50)]
    assert allowances[0] < 5.0
    assert all(b < a for a, b in zip(allowances, allowances[1:]))  # keeps reducing
    assert allowances[-1] >= 0.0


def test_charge_limiter_unwinds_when_there_is_margin() -> None:
    limiter = regen.ChargeLimiter()
    for _ in range(50):
        limiter.update(7.0, 5.0, 5.0, 20.0, DT)
    for _ in range(1000):
        allowance = limiter.update(0.0, 5.0, 5.0, 20.0, DT)
    assert allowance == 5.0


def test_charge_limiter_never_exceeds_the_feedforward() -> None:
    limiter = regen.ChargeLimiter()
    assert limiter.update(0.0, 5.0, 8.0, 20.0, DT) == 8.0
