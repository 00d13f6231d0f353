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
      "estimate reads each cell at 1.3 x its voltage",
      "plant.sensors.battery_divider_top_ohm/bottom_ohm 2200/256 ohm put the pack's full 54.6 V "
      "at 5.69 V on the ADC, over the 5 V it reads (plant.sensors.supply_v): the firmware reads "
      "the battery voltage as 48.0 V at most"]),
    ("[plant.bank]\nenabled = true\nseries_cells = 24\n",
     ["firmware.bank_rated_voltage_v 54 V for the bank's rated 64.8 V (plant.bank.series_cells x "
      "cell_rated_voltage_v): its state of energy and its strategies' window (half rated to "
      "rated) are 27 to 54 V",
      "plant.sensors.bank_divider_top_ohm/bottom_ohm 2200/200 ohm put the bank's rated 64.8 V "
      "at 5.40 V on the ADC, over the 5 V it reads (plant.sensors.supply_v): the firmware reads "
      "the bank voltage as 60.0 V at most"]),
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
    ("[plant.battery]\ncell_ocv_v = [3.0, 3.5, 3.7, 3.9, 4.2]\n",
     ["firmware.cell_ocv_mv for plant.battery.cell_ocv_v: 10 of its 11 points differ by more "
      "than 1 mV, the most 3460 mV for the plant's 3200 mV at 10 % SOC: its SOC estimate reads "
      "the pack's initial 80 % as 78.8 % (at worst 10 % where it is 23 %)"]),
    ("[firmware]\nbus_current_zero_mv = 2550\n",
     ["firmware.bus_current_zero_mv 2550 for plant.sensors.acs712_zero_v 2.5 V: the firmware "
      "reads a bus current of -0.758 A (charging) where none flows"]),
    # (the firmware's own over-current trip must be under its 5 A part's 13.5 A: refused else)
    ("[plant.sensors]\nacs712_sensitivity_vpa = 0.185\n"
     "[firmware]\nbus_current_sensitivity_mv_per_a = 185\n"
     "bank_current_sensitivity_mv_per_a = 185\novercurrent_a = 13.0\n",
     ["plant.sensors.acs712_sensitivity_vpa/zero_v 0.185 V/A / 2.5 V put -13.5 to 13.5 A of bus "
      "current on the 0 to 5 V the ADC reads (plant.sensors.supply_v): "
      "plant.inverter.battery_current_limit_a 17 A is past it: the bus current reads as 13.5 A "
      "of discharge at most"]),
    ("[plant.bank]\ncell_rated_voltage_v = 2.5\n",
     ["firmware.bank_rated_voltage_v 54 V for the bank's rated 50 V (plant.bank.series_cells x "
      "cell_rated_voltage_v): its state of energy and its strategies' window (half rated to "
      "rated) are 27 to 54 V"]),
], ids=["13-cells", "bank-divider", "constant-48v", "wheel", "under-voltage", "ocv-table",
        "acs712-zero", "acs712-5a", "bank-rating"])
def test_a_firmware_that_does_not_fit_its_plant_rides_with_a_note_saying_so(tmp_path, capsys,
                                                                            toml, says):
    vehicle = tmp_path / "mis.toml"
    vehicle.write_text(toml)
    out = tmp_path / "sil"
    assert main(["sil", "--vehicle", str(vehicle), "--duration", "0.5", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [n for n in summary["notes"] if "firmware" in n or n.startswith("plant.")] == says
    printed = capsys.readouterr().out
    for note in says:
        assert f"  note      {note}\n" in printed


def test_a_set_that_makes_them_fit_again_leaves_no_note(tmp_path):
    vehicle = tmp_path / "s13.toml"
    vehicle.write_text("[plant.battery]\nseries_cells = 13\n"
                       "[plant.sensors]\nbattery_divider_top_ohm = 3000.0\n")
    scenario = load_scenario("m365-urban", ("firmware.cell_count=13",
                                            "firmware.battery_divider_top_ohm=3000",
                                            "firmware.battery_overvoltage_v=56.0",
                                            "firmware.battery_undervoltage_v=42.9",
                                            "firmware.battery_undervoltage_recover_v=44.2"),
                             0.5, 1, vehicle=str(vehicle))
    from hil.mismatch import mismatch_notes
    assert mismatch_notes(scenario.tree) == []


def _notes(*sets):
    from hil.mismatch import mismatch_notes
    return mismatch_notes(load_scenario("m365-urban-nobank", sets, 0.5, 1).tree)


def test_an_ocv_table_is_compared_at_the_firmware_points_within_a_mv():
    """The plant's table in volts, at other points (21 for the firmware's 11) or a fraction of
    a mV off the firmware's whole mV, is the same curve; 2 mV off at one point is not."""
    stock = [3.20, 3.46, 3.55, 3.62, 3.68, 3.74, 3.81, 3.89, 3.97, 4.07, 4.20]
    finer = [v for a, b in zip(stock, stock[1:]) for v in (a, (a + b) / 2)] + [4.20]
    assert _notes(f"plant.battery.cell_ocv_v={finer}") == []
    assert _notes(f"plant.battery.cell_ocv_v={[3.2004, 3.4596] + stock[2:]}") == []
    assert _notes(f"plant.battery.cell_ocv_v={[3.202] + stock[1:]}") == [
        "firmware.cell_ocv_mv for plant.battery.cell_ocv_v: 1 of its 11 points differs by more "
        "than 1 mV, the most 3200 mV for the plant's 3202 mV at 0 % SOC: its SOC estimate reads "
        "the pack's initial 80 % as 80 % (at worst 0.0769 % where it is 0 %)"]
    assert _notes('plant.battery.model="constant_voltage"', "plant.battery.constant_ocv_v=40",
                  "firmware.cell_ocv_mv=[3000, 4200]") == []  # the plant's pack has no curve


def test_an_acs712_zero_within_one_adc_count_is_the_same_and_the_supply_scales_it():
    assert _notes("firmware.bus_current_zero_mv=2503") == []  # 3 mV: one ADS1015 count
    assert _notes("firmware.bus_current_zero_mv=2504") == [
        "firmware.bus_current_zero_mv 2504 for plant.sensors.acs712_zero_v 2.5 V: the firmware "
        "reads a bus current of -0.0606 A (charging) where none flows"]
    # The ratiometric ACS712 at 4.5 V: 2.25 V at zero, 59.4 mV/A, whatever its 5 V fields say.
    assert _notes("plant.sensors.supply_v=4.5") == [
        "firmware.bus_current_sensitivity_mv_per_a 66 for plant.sensors.acs712_sensitivity_vpa "
        "0.066 (V/A) at the 4.5 V supply (plant.sensors.supply_v): the firmware reads that "
        "current as 0.9 x its own",
        "firmware.bus_current_zero_mv 2500 for plant.sensors.acs712_zero_v 2.5 V at the 4.5 V "
        "supply (plant.sensors.supply_v): the firmware reads a bus current of -3.79 A "
        "(charging) where none flows"]


def test_a_current_past_one_end_of_what_the_sensor_reads_names_that_end():
    """An off-centre zero leaves one side short: at 3.5 V the discharge side, cut by the 5 V
    supply, which the firmware's own check (the ADS1015's counts, firmware.config) cannot know
    of; at 1 V the charge side, where that check already holds the trip under it (a 15 A trip
    fits, no note); the 30 A part's +-37.9 A hold a 37.9 A limit but not a 38 A one."""
    assert _notes("plant.sensors.acs712_zero_v=1.0", "firmware.bus_current_zero_mv=1000",
                  "firmware.overcurrent_a=15") == []
    assert _notes("plant.sensors.acs712_zero_v=3.5", "firmware.bus_current_zero_mv=3500") == [
        "plant.sensors.acs712_sensitivity_vpa/zero_v 0.066 V/A / 3.5 V put -53 to 22.7 A of bus "
        "current on the 0 to 5 V the ADC reads (plant.sensors.supply_v): firmware.overcurrent_a "
        "35 A is past it: OVERCURRENT cannot set on discharge"]
    assert _notes("plant.inverter.battery_current_limit_a=37.9") == []  # within one count
    assert _notes("plant.inverter.battery_current_limit_a=38") == [
        "plant.sensors.acs712_sensitivity_vpa/zero_v 0.066 V/A / 2.5 V put -37.9 to 37.9 A of "
        "bus current on the 0 to 5 V the ADC reads (plant.sensors.supply_v): "
        "plant.inverter.battery_current_limit_a 38 A is past it: the bus current reads as 37.9 A "
        "of discharge at most"]


@pytest.mark.parametrize("scenario", builtin_names("scenarios"))
def test_no_built_in_scenario_has_a_mismatch(scenario):
    from hil.mismatch import mismatch_notes
    assert mismatch_notes(load_scenario(scenario).tree) == []


CELLS_13 = ("the pack's 13 cells (plant.battery.series_cells) rest at 51.6 V at its initial 80 % "
            "SOC, over the firmware's 43 V over-voltage (firmware.battery_overvoltage_v): no regen")
FW_CELLS = ("firmware.cell_count 10 for the pack's 13 cells (plant.battery.series_cells): its SOC "
            "estimate reads each cell at 1.3 x its voltage")
DIVIDER_13 = ("plant.sensors.battery_divider_top_ohm/bottom_ohm 2200/256 ohm put the pack's full "
              "54.6 V at 5.69 V on the ADC, over the 5 V it reads (plant.sensors.supply_v): the "
              "firmware reads the battery voltage as 48.0 V at most")


def test_a_sweep_notes_the_mismatch_of_the_cases_that_have_it_and_no_other(tmp_path, capsys):
    """A sweep of plant.battery.series_cells=10,13 rode its 13-cell case under the 10-cell
    firmware without a word: neither its row, summary.json nor the printout said so."""
    out = tmp_path / "sweep"
    assert main(["sweep", "--duration", "0.1", "--vary", "plant.battery.series_cells=10,13",
                 "--vary", "firmware.kers_level=weak,strong", "--jobs", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [(r["plant.battery.series_cells"], r["mismatch_notes"]) for r in summary["rows"]] == [
        (10, []), (10, []), (13, [CELLS_13, FW_CELLS, DIVIDER_13]),
        (13, [CELLS_13, FW_CELLS, DIVIDER_13])]
    assert summary["mismatch_notes"] == [f"cases 2, 3: {CELLS_13}", f"cases 2, 3: {FW_CELLS}",
                                         f"cases 2, 3: {DIVIDER_13}"]
    printed = capsys.readouterr().out.splitlines()
    assert [line for line in printed if line.startswith("note:")] == [
        f"note: cases 2, 3: {CELLS_13}", f"note: cases 2, 3: {FW_CELLS}",
        f"note: cases 2, 3: {DIVIDER_13}"]


def test_a_note_of_many_cases_is_one_line_naming_them_in_runs():
    from hil.mismatch import by_case

    notes = [(i, ["a"] if i in (0, 1, 2, 3, 5, 7, 8) else []) for i in range(10)]
    assert by_case(notes) == ["cases 0-3, 5, 7, 8: a"]
    assert by_case([(i, ["b"]) for i in range(3)]) == ["every case: b"]
    assert by_case([(i, ["c"] if i % 2 else []) for i in range(40)]) == [
        "cases 1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, ... (20 cases in all): c"]


def _split_report(tmp_path, setting):
    """A 0.1 s split-report with one --set, in one process: its summary.json."""
    out = tmp_path / "split"
    assert main(["split-report", "--duration", "0.1", "--set", setting, "--jobs", "1", "--out",
                 str(out), "--no-progress"]) == 0
    return json.loads((out / "summary.json").read_text())


def test_split_report_notes_a_firmware_that_does_not_fit_in_every_case(tmp_path, capsys):
    """A --set firmware.wheel_radius_m=0.2 for the 0.109 m wheel: split-report said nothing."""
    summary = _split_report(tmp_path, "firmware.wheel_radius_m=0.2")
    note = ("firmware.wheel_radius_m 0.2 for plant.vehicle.wheel_radius_m 0.109: the firmware "
            "reads the speed as 1.83 x the road's (its speed limits, cruise, speed target and "
            "regen fade act at other speeds)")
    assert summary["mismatch_notes"] == [f"every case: {note}"]
    assert all(r["mismatch_notes"] == [note] for r in summary["rows"])
    assert f"note: every case: {note}\n" in capsys.readouterr().out


def test_split_report_notes_the_bank_capacitance_for_the_strategy_that_reads_it(tmp_path,
                                                                                capsys):
    """README's `--set plant.bank.cell_capacitance_f=80` (a 4 F bank) left soe_target's
    firmware steering a 1 F bank, silently."""
    summary = _split_report(tmp_path, "plant.bank.cell_capacitance_f=80")
    note = ("firmware.bank_capacitance_f 1 F for the bank's 4 F (plant.bank.cell_capacitance_f / "
            "series_cells): its state-of-energy target leaves the bank room for 4 x the energy "
            "it plans for the next stop")
    assert [r["mismatch_notes"] for r in summary["rows"]] == [[]] * 5 + [[note]]
    assert f"note: case 5: {note}\n" in capsys.readouterr().out


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("ride") / "run"
    assert main(["sil", "--duration", "0.5", "--bus-log", "--out", str(out), "--no-progress"]) == 0
    return out


FW_9_CELLS = ("firmware.cell_count 9 for the pack's 10 cells (plant.battery.series_cells): its "
              "SOC estimate reads each cell at 1.11 x its voltage")


def test_a_replay_into_a_firmware_that_does_not_fit_the_recorded_plant_notes_it(
        run_folder, tmp_path, capsys):
    """A run's bus log replayed into a 9-cell firmware (--set), or another vehicle's (the
    gokart's, --vehicle: the plant is still the run's 10-cell m365), said nothing of it."""
    out = tmp_path / "replay"
    assert main(["replay", str(run_folder / "bus.log"), "--set", "firmware.cell_count=9",
                 "--out", str(out), "--no-progress"]) == 0
    got = json.loads((out / "summary.json").read_text())
    assert got["mismatch_notes"] == [FW_9_CELLS] and FW_9_CELLS in got["notes"]
    assert f"  note      {FW_9_CELLS}\n" in capsys.readouterr().out
    other = tmp_path / "gokart"
    assert main(["replay", str(run_folder / "bus.log"), "--vehicle", "gokart-regen",
                 "--out", str(other), "--no-progress"]) == 0
    assert ("firmware.cell_count 13 for the pack's 10 cells (plant.battery.series_cells): its "
            "SOC estimate reads each cell at 0.769 x its voltage"
            ) in json.loads((other / "summary.json").read_text())["mismatch_notes"]


def test_a_bench_csv_replay_notes_a_firmware_that_does_not_fit_the_plant_it_reads_through(
        run_folder, tmp_path, capsys):
    out = tmp_path / "replay"
    assert main(["replay", str(run_folder / "signals.csv"), "--set",
                 "firmware.wheel_radius_m=0.2", "--out", str(out), "--no-progress"]) == 0
    note = ("firmware.wheel_radius_m 0.2 for plant.vehicle.wheel_radius_m 0.109: the firmware "
            "reads the speed as 1.83 x the road's (its speed limits, cruise, speed target and "
            "regen fade act at other speeds)")
    assert json.loads((out / "summary.json").read_text())["mismatch_notes"] == [note]
    assert f"  note      {note}\n" in capsys.readouterr().out


def test_a_bus_log_of_no_known_plant_has_no_mismatch_notes_to_give(run_folder, tmp_path):
    """Without its run's summary.json the recording's plant is not known: null, not []."""
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "bus.log").write_bytes((run_folder / "bus.log").read_bytes())
    out = tmp_path / "replay"
    assert main(["replay", str(alone / "bus.log"), "--set", "firmware.cell_count=9",
                 "--out", str(out), "--no-progress"]) == 0
    got = json.loads((out / "summary.json").read_text())
    assert got["mismatch_notes"] is None and FW_9_CELLS not in got["notes"]
