"""A short SIL ride of every layout from a nearly empty pack (0.001 %) ends at or above empty
with its ledger closed: the study cars' drive falls to what the battery holds, the scooter
layout's constant-voltage pack (gokart-regen) is cut off by its BMS. Before, each rode below
0 % (ev-speed-pi -0.19 %, hev-brake -0.73 %, awd-regen -0.34 %, gokart-regen -0.04 %) with a
note that the pack had no cut-off."""

import pytest

from hil import harness
from hil.report import format_summary
from hil.scenario import load_scenario
from hil.studies.phase_ride import format_study_summary

RIDE = """name = "empty"
vehicle = "{vehicle}"
[[phase]]
duration_s = 3
throttle = {throttle}
[[phase]]
duration_s = 2
brake = 0.5
[set]
"plant.vehicle.initial_speed_mps" = 10.0
"""


def _ride(tmp_path, scenario):
    out = tmp_path / "out"
    out.mkdir()
    summary = harness.ride_sil(scenario, harness.plan_sil(scenario, None), out)
    assert 0.0 <= summary["min_soc_pct"] < 1e-5  # it drew the pack down to empty, no further
    assert summary["energy_balance_error_pct"] <= 0.1
    return summary


@pytest.mark.parametrize("vehicle,throttle", [("ev-speed-pi", 0.3), ("ev-iswara", 0.5),
                                              ("hev-brake", 0.5), ("awd-regen", 0.5)])
def test_a_study_car_from_nearly_empty_stops_at_empty_and_still_regenerates(tmp_path, vehicle,
                                                                            throttle):
    path = tmp_path / "empty.toml"
    path.write_text(RIDE.format(vehicle=vehicle, throttle=throttle))
    summary = _ride(tmp_path, load_scenario(str(path), ("plant.battery.initial_soc_pct=0.001",)))
    # the pedal after the throttle charged the emptied pack (min_soc_pct is below 1e-5 %)
    assert summary["final_soc_pct"] > 1e-4 and summary["energy_battery_in_wh"] > 0.0
    assert "SOC went" not in format_study_summary(summary, tmp_path)


def test_the_go_kart_from_nearly_empty_is_cut_off_by_its_packs_bms(tmp_path):
    scenario = load_scenario("gokart-coast-regen", ("plant.battery.initial_soc_pct=0.001",),
                             duration_s=4.0)
    summary = _ride(tmp_path, scenario)
    assert summary["bms_openings"] >= 1
    text = format_summary(summary, tmp_path)
    assert "SOC went" not in text and "the pack's BMS cut it off empty" in text
