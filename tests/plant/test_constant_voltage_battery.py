"""plant.battery.ConstantVoltageBattery (go-kart, EV and AWD presets) against its closed forms."""

import pytest

from plant.battery import ConstantVoltageBattery

V, R, H = 48.0, 0.05, 0.001


def _battery(soc_by="energy"):
    return ConstantVoltageBattery(V, R, 500.0, 50.0, H, soc_by)


def test_power_beyond_the_maximum_is_capped_at_v_over_2r():
    bat = _battery()
    p_max = V * V / (4.0 * R)
    for power in (p_max, 1.0001 * p_max, 2.0 * p_max):
        i = bat.current_for_power_a(power)
        assert isinstance(i, float)
        assert i == pytest.approx(V / (2.0 * R), rel=1e-12)


def test_current_for_power_delivers_that_power_at_the_terminals():
    bat = _battery()
    for power in (500.0, -800.0):
        i = bat.current_for_power_a(power)
        assert (V - R * i) * i == pytest.approx(power, rel=1e-12)


@pytest.mark.parametrize("current_a", [120.0, -60.0])
def test_step_terminal_voltage_and_energies(current_a):
    step = _battery().step(current_a)
    assert step.terminal_voltage_v == pytest.approx(V - R * current_a, rel=1e-15)
    assert step.chemical_j == pytest.approx(V * current_a * H, rel=1e-15)
    assert step.loss_j == pytest.approx(R * current_a ** 2 * H, rel=1e-15)
    assert step.terminal_j == pytest.approx(step.chemical_j - step.loss_j, rel=1e-12)


@pytest.mark.parametrize("soc_by", ["energy", "charge"])
def test_soc_falls_by_charge_or_energy_over_capacity(soc_by):
    # With a constant OCV both definitions give dSOC = I h V_oc / (capacity_wh 3600).
    bat = _battery(soc_by)
    bat.step(100.0)
    assert bat.soc_frac == pytest.approx(0.5 - 100.0 * H * V / (500.0 * 3600.0), rel=1e-12)
    assert bat.capacity_as == pytest.approx(500.0 * 3600.0 / V, rel=1e-15)
