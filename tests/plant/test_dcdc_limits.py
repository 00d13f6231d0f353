"""The bank's DC/DC: the current limit holds on the bank side too (docstring: "clamped to the
current limit on both sides"), and a leaky bank is still the Thevenin source it promises."""

import pytest

from plant.config import BankConfig
from plant.supercap import Bank, DcDc, bank_current_for_power_a

H = 0.001
CFG = BankConfig(coupling="dcdc", dcdc_current_limit_a=20.0, dcdc_efficiency=0.9)


def _bank_side_current(command_a, bank_v=30.0, bus_v=48.0):
    """Bank current that carries the DC/DC's bus-side current for ``command_a``."""
    bank = Bank(CFG, H, bank_v)
    dcdc = DcDc(CFG, bank.rated_voltage_v)
    i_bus = dcdc.bus_current_a(command_a, bank, bus_v)
    e, r = bank.thevenin()
    return i_bus, bank_current_for_power_a(e, r, dcdc.bank_power_w(i_bus * bus_v))


def test_discharging_the_bank_side_current_is_at_the_limit_not_above():
    # The bank (30 V, rated 54 V) is below the bus (48 V): the bus-side limit of 20 A would
    # need more than 20 A from the bank, so the bank-side limit binds.
    i_bus, i_bank = _bank_side_current(1000.0)
    assert 0.0 < i_bus < CFG.dcdc_current_limit_a
    assert i_bank == pytest.approx(CFG.dcdc_current_limit_a, rel=1e-9)


def test_charging_the_bank_side_current_is_at_the_limit_not_above():
    i_bus, i_bank = _bank_side_current(-1000.0)
    assert -CFG.dcdc_current_limit_a < i_bus < 0.0
    assert i_bank == pytest.approx(-CFG.dcdc_current_limit_a, rel=1e-9)


def test_a_command_within_both_limits_is_passed_through():
    i_bus, i_bank = _bank_side_current(5.0)
    assert i_bus == 5.0 and 0.0 < i_bank < CFG.dcdc_current_limit_a


@pytest.mark.parametrize("current_a", [15.0, -15.0])
def test_a_leaky_bank_step_mean_terminal_voltage_is_its_thevenin_source(current_a):
    # Leakage time constant 0.1 s against a 10 ms step: the old voltage's weight in the
    # step mean is well below 1.
    leaky = CFG._replace(cell_leakage_resistance_ohm=0.005)
    bank = Bank(leaky, 0.01, 40.0)
    e, r = bank.thevenin()
    assert bank.k.mean_weight < 0.96
    assert bank.step(current_a).terminal_voltage_v == pytest.approx(e - r * current_a, rel=1e-12)
