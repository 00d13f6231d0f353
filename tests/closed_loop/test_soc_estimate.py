"""The firmware's SOC estimate (FW_STATUS SocEstimate) of a resting pack agrees with the plant's
pack: the firmware's OCV table is the M365 cells' curve the plant models. With a generic NMC
table it read 77 % for the plant's 80 % (the default ride's start) and 46 % for 50 %."""

import pytest


@pytest.mark.parametrize("soc_pct", [5.0, 20.0, 50.0, 80.0, 95.0])
def test_a_resting_packs_estimate_is_the_plants_soc(plant_loop, soc_pct):
    loop = plant_loop(f"plant.battery.initial_soc_pct={soc_pct}")
    out = loop.run_s(1.0)
    plant_soc_pct = loop.scooter.battery.soc_frac * 100.0
    assert plant_soc_pct == pytest.approx(soc_pct, abs=0.01)  # the pack stood still
    # one ADC count of the battery divider is 2.9 mV a cell: under 1 % of SOC on this curve
    assert out.soc_est_pct == pytest.approx(plant_soc_pct, abs=1.0)
