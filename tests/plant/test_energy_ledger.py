"""plant.energy.EnergyLedger against hand values: the balance identity, the documented
balance-error percentage and the named flows (summary.json's energy_flows_wh)."""

import pytest

from plant.energy import EnergyLedger

LOSS_FIELDS = ("battery_loss_j", "supercap_loss_j", "copper_loss_j", "inverter_loss_j",
               "dcdc_loss_j", "brake_j", "rolling_j", "aero_j", "motor_loss_j",
               "drivetrain_loss_j", "tyre_slip_j")


def _ledger():
    """A ride with every term non-zero: initial speed, bank, RC pair and inductor."""
    led = EnergyLedger(kinetic_j=400.0, supercap_stored_j=900.0, battery_rc_stored_j=3.0,
                       inductor_stored_j=0.5)
    led.battery_chemical_j = 1000.0
    led.supercap_stored_j = 700.0  # drop 200
    led.battery_rc_stored_j = 2.0  # drop 1
    led.inductor_stored_j = 0.125  # drop 0.375
    led.kinetic_j = 650.0  # gain 250
    led.potential_j = -120.0
    for k, name in enumerate(LOSS_FIELDS):
        setattr(led, name, 10.0 * (k + 1))  # 10 .. 110, 660 in all
    return led


def test_every_loss_field_is_a_sink():
    led = _ledger()
    assert led.losses_j() == pytest.approx(660.0, abs=1e-12)
    for name in LOSS_FIELDS:  # each loss on its own moves the sinks by exactly its value
        one = EnergyLedger()
        setattr(one, name, 7.0)
        assert one.losses_j() == 7.0 and one.sinks_j() == 7.0, name


def test_sources_are_the_chemistry_plus_each_stored_drop():
    led = _ledger()
    assert led.sources_j() == pytest.approx(1000.0 + 200.0 + 1.0 + 0.375, abs=1e-12)
    only_inductor = EnergyLedger(inductor_stored_j=2.0)
    only_inductor.inductor_stored_j = 0.5
    assert only_inductor.sources_j() == pytest.approx(1.5, abs=1e-15)


def test_sinks_are_kinetic_gain_plus_potential_plus_losses():
    assert _ledger().sinks_j() == pytest.approx(250.0 - 120.0 + 660.0, abs=1e-12)


def test_balance_error_pct_is_the_docstring_closed_form():
    # chem 100 J, losses 99 J, potential -50 J, kinetic +50 J: sinks 99, imbalance 1 J.
    led = EnergyLedger()
    led.battery_chemical_j = 100.0
    led.rolling_j = 99.0
    led.potential_j = -50.0
    led.kinetic_j = 50.0
    moved = 99.0 + 50.0 + 50.0  # losses + |kinetic change| + |potential|
    assert moved > abs(led.sources_j())
    assert led.balance_error_pct() == pytest.approx(100.0 * 1.0 / moved, rel=1e-12)


def test_balance_error_pct_scales_by_the_sources_when_they_are_larger():
    led = EnergyLedger()
    led.battery_chemical_j = 100.0
    led.rolling_j = 40.0  # 60 J unaccounted for
    assert led.balance_error_pct() == pytest.approx(60.0, rel=1e-12)


def test_balance_error_pct_of_an_empty_ledger_is_zero():
    assert EnergyLedger().balance_error_pct() == 0.0


def test_flows_equal_their_ledger_fields_and_sources_equal_sinks():
    led = _ledger()
    f = led.flows_j()
    assert f["battery_chemical"] == 1000.0
    assert f["bank_stored_drop"] == pytest.approx(200.0)
    assert f["other_stored_drop"] == pytest.approx(1.375)
    assert f["kinetic_gain"] == pytest.approx(250.0)
    assert f["potential_gain"] == -120.0
    named = {"battery_loss": "battery_loss_j", "bank_loss": "supercap_loss_j",
             "motor_copper": "copper_loss_j", "inverter": "inverter_loss_j", "dcdc": "dcdc_loss_j",
             "motor_efficiency_loss": "motor_loss_j", "drivetrain_damping": "drivetrain_loss_j",
             "friction_brake": "brake_j", "rolling": "rolling_j", "aero": "aero_j",
             "tyre_slip": "tyre_slip_j"}
    for flow, field in named.items():
        assert f[flow] == getattr(led, field), flow
    sources = f["battery_chemical"] + f["bank_stored_drop"] + f["other_stored_drop"]
    sinks = sum(v for k, v in f.items()
                if k not in ("battery_chemical", "bank_stored_drop", "other_stored_drop"))
    assert sources == pytest.approx(led.sources_j(), abs=1e-9)
    assert sinks == pytest.approx(led.sinks_j(), abs=1e-9)
