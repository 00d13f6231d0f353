"""Battery / bank split strategies and the bank state of energy."""

import pytest

from firmware import split
from firmware.config import FirmwareConfig
from firmware.split import SplitInputs


def inputs(bus_current_a: float, battery_allow_a: float = 5.0, bank_voltage_v: float = 40.0
           ) -> SplitInputs:
    return SplitInputs(bus_current_a=bus_current_a, battery_charge_allow_a=battery_allow_a,
                       bank_voltage_v=bank_voltage_v, rated_voltage_v=54.0, dcdc_limit_a=10.0,
                       charge_taper_v=2.0, discharge_taper_v=2.0, assist_threshold_a=5.0)


@pytest.mark.parametrize(
    ("voltage_v", "soe_pct"),
    [(27.0, 0.0), (20.0, 0.0), (54.0, 100.0), (60.0, 100.0),
     ((0.5 * (54.0 ** 2 + 27.0 ** 2)) ** 0.5, 50.0)],  # half the usable energy
)
def test_bank_soe_is_energy_between_half_and_full_rated_voltage(voltage_v: float,
                                                                soe_pct: float) -> None:
    assert split.bank_soe_pct(voltage_v, 54.0) == pytest.approx(soe_pct)


def test_passive_closes_the_switch_and_commands_nothing() -> None:
    assert split.passive_split(inputs(-12.0)) == (True, 0.0)


def test_dcdc_opens_the_switch() -> None:
    assert split.dcdc_split(inputs(0.0)).switch_closed is False


def test_dcdc_sends_regen_beyond_the_battery_allowance_to_the_bank() -> None:
    command = split.dcdc_split(inputs(-12.0, battery_allow_a=5.0))
    assert command.bank_current_a == pytest.approx(-7.0)  # battery keeps 12 - 7 = 5 A


def test_dcdc_leaves_regen_within_the_allowance_to_the_battery() -> None:
    assert split.dcdc_split(inputs(-4.0, battery_allow_a=5.0)).bank_current_a == 0.0


def test_dcdc_takes_all_regen_when_the_battery_is_full() -> None:
    assert split.dcdc_split(inputs(-6.0, battery_allow_a=0.0)).bank_current_a == pytest.approx(-6.0)


def test_dcdc_bank_charge_is_bounded_by_the_converter() -> None:
    assert split.dcdc_split(inputs(-30.0, battery_allow_a=0.0)).bank_current_a == -10.0


def test_dcdc_stops_charging_a_full_bank() -> None:
    assert split.dcdc_split(inputs(-12.0, bank_voltage_v=54.0)).bank_current_a == 0.0


def test_dcdc_assists_drive_above_the_threshold() -> None:
    assert split.dcdc_split(inputs(12.0)).bank_current_a == pytest.approx(7.0)


def test_dcdc_does_not_assist_light_drive() -> None:
    assert split.dcdc_split(inputs(4.0)).bank_current_a == 0.0


def test_dcdc_does_not_discharge_below_half_rated_voltage() -> None:
    assert split.dcdc_split(inputs(12.0, bank_voltage_v=27.0)).bank_current_a == 0.0


def test_bank_regen_allowance_only_in_dcdc_mode() -> None:
    assert split.bank_regen_allowance_a(False, 40.0, 54.0, 10.0, 2.0) == 0.0
    assert split.bank_regen_allowance_a(True, 40.0, 54.0, 10.0, 2.0) == 10.0
    assert split.bank_regen_allowance_a(True, 53.0, 54.0, 10.0, 2.0) == pytest.approx(5.0)


def test_every_split_mode_has_a_strategy() -> None:
    from firmware.config import SPLIT_MODES
    assert set(split.STRATEGIES) == set(SPLIT_MODES)


def test_split_inputs_left_out_take_the_firmware_defaults() -> None:
    """SplitInputs built without the soe_target parameters (mass, capacitance, gain,
    efficiency, recharge) commands what the firmware's default configuration does."""
    c = FirmwareConfig()
    base = inputs(2.0, bank_voltage_v=38.0)._replace(speed_mps=5.0)
    explicit = base._replace(mass_kg=c.vehicle_mass_kg, capacitance_f=c.bank_capacitance_f,
                             soe_gain_a_per_v=c.soe_gain_a_per_v,
                             soe_efficiency=c.soe_regen_efficiency,
                             soe_recharge_a=c.soe_recharge_a)
    assert split.soe_target_split(base) == split.soe_target_split(explicit)
    assert split.soe_target_split(base).bank_current_a != 0.0
