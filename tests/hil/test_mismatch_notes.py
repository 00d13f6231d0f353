"""A vehicle whose scooter firmware does not fit its plant rides (a mis-set firmware is a
legitimate HIL test) and says so: one note each, in summary.json and the printout, with both
values and what follows. A 13-cell pack under the 10-cell firmware, a 48 V constant-voltage pack
or a 0.2 m wheel for the firmware's 0.109 m rode silently (15000 of 15000 steps
BATTERY_OVERVOLTAGE, no regen, no note)."""

import json

import pytest

from hil.cli import main
from hil.scenario import builtin_names, load_scenario


@pytest.mark.parametrize("toml, says", [
    ("[plant.battery]\nseries_cells = 13\n",
     ["the pack's 13 cells (plant.battery.series_cells) rest at 51.6 V at its initial 80 % SOC, "
      "over the firmware's 43 V over-voltage (firmware.battery_overvoltage_v): no regen",
      "firmware.cell_count 10 for the pack's 13 cells (plant.battery.series_cells): its SOC "
      "estimate reads each cell at 1.3 x its voltage"]),
    ('[plant.battery]\nmodel = "constant_voltage"\nconstant_ocv_v = 48.0\n',
     ["the constant-voltage pack (plant.battery.constant_ocv_v) rests at 48.0 V, over the "
      "firmware's 43 V over-voltage (firmware.battery_overvoltage_v): no regen"]),
    ("[plant.vehicle]\nwheel_radius_m = 0.2\n",
     ["firmware.wheel_radius_m 0.109 for plant.vehicle.wheel_radius_m 0.2: the firmware reads "
      "the speed as 0.545 x the road's (its speed limits, cruise, speed target and regen fade "
      "act at other speeds)"]),
    ("[plant.battery]\nseries_cells = 7\n[firmware]\ncell_count = 7\n"
     "battery_undervoltage_v = 30.0\nbattery_undervoltage_recover_v = 31.0\n",
     ["the pack's 7 cells (plant.battery.series_cells) rest at 29.4 V even full, under the "
      "firmware's 30 V under-voltage cut-off (firmware.battery_undervoltage_v): no drive"]),
], ids=["13-cells", "constant-48v", "wheel", "under-voltage"])
def test_a_firmware_that_does_not_fit_its_plant_rides_with_a_note_saying_so(tmp_path, capsys,
                                                                            toml, says):
    vehicle = tmp_path / "mis.toml"
    vehicle.write_text(toml)
    out = tmp_path / "sil"
    assert main(["sil", "--vehicle", str(vehicle), "--duration", "0.5", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [n for n in summary["notes"] if "firmware" in n] == says
    printed = capsys.readouterr().out
    for note in says:
        assert f"  note      {note}\n" in printed


def test_a_set_that_makes_them_fit_again_leaves_no_note(tmp_path):
    vehicle = tmp_path / "s13.toml"
    vehicle.write_text("[plant.battery]\nseries_cells = 13\n")
    scenario = load_scenario("m365-urban", ("firmware.cell_count=13",
                                            "firmware.battery_overvoltage_v=56.0",
                                            "firmware.battery_undervoltage_v=42.9",
                                            "firmware.battery_undervoltage_recover_v=44.2"),
                             0.5, 1, vehicle=str(vehicle))
    from hil.mismatch import mismatch_notes
    assert mismatch_notes(scenario.tree) == []


@pytest.mark.parametrize("scenario", builtin_names("scenarios"))
def test_no_built_in_scenario_has_a_mismatch(scenario):
    from hil.mismatch import mismatch_notes
    assert mismatch_notes(load_scenario(scenario).tree) == []
