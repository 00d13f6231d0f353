"""Switched, low-pass and state-of-energy split strategies."""

import math

import pytest

from firmware import split
from firmware.config import FirmwareConfig
from firmware.split import SplitInputs, SplitState


def inputs(bus_a: float, bank_v: float = 40.0, allow_a: float = 5.0, speed: float = 0.0,
           alpha: float = 0.0) -> SplitInputs:
    return SplitInputs(bus_current_a=bus_a, battery_charge_allow_a=allow_a, bank_voltage_v=bank_v,
                       rated_voltage_v=54.0, dcdc_limit_a=10.0, charge_taper_v=2.0,
                       discharge_taper_v=2.0, assist_threshold_a=5.0, speed_mps=speed,
                       lowpass_alpha=alpha)


@pytest.mark.parametrize("bus_a, bank_v, closed", [
    (-5.0, 40.0, True),    # regenerating, room in the bank
    (-5.0, 54.0, False),   # regenerating, bank full
    (12.0, 40.0, True),    # accelerating hard, bank above half rated
    (12.0, 26.0, False),   # accelerating, bank empty
    (2.0, 40.0, False),    # cruising lightly: isolated
    (0.0, 40.0, False),
    (5.0, 40.0, False),    # at the assist threshold: assist needs more
])
def test_switched_table(bus_a: float, bank_v: float, closed: bool) -> None:
    assert split.switched_split(inputs(bus_a, bank_v)) == (closed, 0.0)


def test_lowpass_bank_takes_a_step_then_hands_it_to_the_battery() -> None:
    state = SplitState()
    first = split.lowpass_split(inputs(8.0, alpha=0.01), state)
    assert first.bank_current_a == pytest.approx(8.0 * 0.99)
    for _ in range(2000):
        last = split.lowpass_split(inputs(8.0, alpha=0.01), state)
    assert last.bank_current_a == pytest.approx(0.0, abs=1e-3)
    assert not first.switch_closed


def test_the_lowpass_battery_share_has_the_configured_time_constant() -> None:
    """own_inputs turns lowpass_tau_s into the filter's per-step factor: after a bus-current
    step the battery's share reaches 1 - 1/e of it in lowpass_tau_s."""
    c = FirmwareConfig()
    params = split.own_inputs("lowpass", c, c.control_period_s)
    state = SplitState()
    for _ in range(round(c.lowpass_tau_s / c.control_period_s)):
        split.lowpass_split(SplitInputs(bus_current_a=8.0, battery_charge_allow_a=5.0,
                                        bank_voltage_v=40.0, rated_voltage_v=54.0, **params),
                            state)
    assert state.battery_share_a == pytest.approx(8.0 * (1.0 - math.exp(-1.0)), rel=1e-3)


def test_lowpass_regen_beyond_the_battery_allowance_goes_to_the_bank() -> None:
    state = SplitState()
    state.battery_share_a = -12.0  # filter settled on the regen
    assert split.lowpass_split(inputs(-12.0, allow_a=5.0, alpha=0.01), state).bank_current_a \
        == pytest.approx(-7.0)


@pytest.mark.parametrize("speed, expected_v", [
    (0.0, 54.0),                                   # full for the next start
    (3.0, (54.0 ** 2 - 2 * 0.7 * 0.5 * 89.0 * 9.0) ** 0.5),
    (6.9, 27.0),                                   # a stop from here needs more than the bank holds
])
def test_soe_target_voltage_falls_with_speed(speed: float, expected_v: float) -> None:
    assert split.soe_target_voltage_v(speed, 89.0, 1.0, 54.0, 0.7) == pytest.approx(expected_v)


@pytest.mark.parametrize("bus_a, bank_v, speed, expected_a", [
    (0.0, 40.0, 6.9, 5.0),     # above target at speed: discharge (within what the battery takes)
    (0.0, 40.0, 0.0, -1.0),    # below target at standstill: refill gently from the battery
    (8.0, 40.0, 0.0, 3.0),     # heavy drive: assist, never recharge
    (5.0, 40.0, 0.0, -1.0),    # at the assist threshold: not loaded yet, still refills
    (-12.0, 40.0, 6.9, -7.0),  # regen beyond the battery allowance: bank takes it
    (-3.0, 35.0, 0.5, -4.0),   # low bank, light regen: all the regen plus the gentle refill
    (-12.0, 35.0, 0.5, -10.0),  # low bank, strong regen: the DC/DC limit
])
def test_soe_target_table(bus_a: float, bank_v: float, speed: float, expected_a: float) -> None:
    got = split.soe_target_split(inputs(bus_a, bank_v, speed=speed)).bank_current_a
    assert got == pytest.approx(expected_a)


def test_soe_target_refill_from_the_battery_stays_gentle_around_zero_bus_current() -> None:
    # A low bank (35 V of 54) wants far more than the DC/DC's 10 A. Whatever the sign of the
    # bus current, the bank takes at most the regen plus soe_recharge_a (1 A) from the battery,
    # still takes all the regen, and its command does not jump as the bus current crosses zero.
    recharge_a = 1.0

    def bank_a(bus_a: float) -> float:
        return split.soe_target_split(inputs(bus_a, bank_v=35.0, speed=0.5)).bank_current_a

    for bus_a in [k * 0.01 for k in range(-50, 51)] + [-1e-4, 1e-4]:
        regen_a = max(0.0, -bus_a)
        assert regen_a - 1e-9 <= -bank_a(bus_a) <= regen_a + recharge_a + 1e-9, bus_a
    assert abs(bank_a(-1e-4) - bank_a(0.0)) < 1e-3
    assert abs(bank_a(1e-4) - bank_a(0.0)) < 1e-3


def test_every_mode_has_a_strategy_and_dcdc_modes_an_allowance() -> None:
    assert "switched" not in split.DCDC_MODES and "passive" not in split.DCDC_MODES
    assert split.bank_regen_allowance_a(True, 40.0, 54.0, 10.0, 2.0) == 10.0
    assert split.bank_regen_allowance_a(False, 40.0, 54.0, 10.0, 2.0) == 0.0
