"""Bad input: one line naming the file, the line and the field, exit status 2, nothing written.

Values in TOML files are typed (a string is not a number there), floats must be finite, and
the cross-field checks name where the offending value was set."""

import os
import re
import subprocess
import sys

import pytest

from hil.errors import UserError
from hil.scenario import load_profile, load_scenario, load_vehicle


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def scenario_error(tmp_path, text, *overrides, name="s.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UserError) as err:
        load_scenario(str(path), overrides)
    return str(err.value)


def test_a_wrong_type_in_set_names_its_own_line(tmp_path):
    text = 'name = "s"\nprofile = "udds"\n\n# a comment\n\n[set]\n"firmware.kers_level" = 5\n'
    msg = scenario_error(tmp_path, text)
    assert msg.startswith(f"{tmp_path / 's.toml'}:7: ") and "firmware.kers_level" in msg


def test_a_quoted_number_in_a_vehicle_file_is_a_wrong_type_at_its_line(tmp_path):
    (tmp_path / "v.toml").write_text('name = "v"\n[plant.bank]\nenabled = true\n'
                                     '[plant.battery]\ncapacity_ah = "4.4"\n')
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg.startswith(f"{tmp_path / 'v.toml'}:5: wrong type for plant.battery.capacity_ah")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_float_that_is_not_finite_is_refused_in_a_file(tmp_path, value):
    (tmp_path / "v.toml").write_text(f'name = "v"\n[plant.battery]\ncapacity_ah = {value}\n')
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg.startswith(f"{tmp_path / 'v.toml'}:3: plant.battery.capacity_ah must be a finite")


@pytest.mark.parametrize("assignment", ["plant.battery.capacity_ah=nan",
                                        "plant.vehicle.rider_mass_kg=inf",
                                        "plant.battery.cell_ocv_v=3,nan"])
def test_a_float_that_is_not_finite_is_refused_in_set(assignment):
    with pytest.raises(UserError, match=f"^--set {assignment}: .* must be a finite number"):
        load_scenario("m365-urban", (assignment,))


@pytest.mark.parametrize("vehicle,layout,fits", [
    ("m365-bench", "single_wheel", "(ev-iswara, ev-speed-pi, hev-brake)"),
    ("ev-speed-pi", "two_axle", "(awd-regen)"),
    ("awd-regen", "scooter", "(gokart-regen, m365, m365-bench)")])
def test_a_scenario_cannot_switch_its_vehicles_layout(tmp_path, vehicle, layout, fits):
    """The m365 as a single_wheel car, or ev-speed-pi as a two_axle one, rode to "completed"
    (the second never moved): a layout comes with its vehicle's parts and laws."""
    text = (f'name = "s"\nvehicle = "{vehicle}"\n[set]\n"plant.layout" = "{layout}"\n'
            '[[phase]]\nduration_s = 2\nthrottle = 0.5\n')
    msg = scenario_error(tmp_path, text)
    assert msg.startswith(f"{tmp_path / 's.toml'}:4: plant.layout: the vehicle's own "
                          f"({vehicle} is a ")
    assert msg.endswith(f"choose a {layout!r} vehicle with the scenario's vehicle field {fits}")
    msg = scenario_error(tmp_path, text.replace(layout, "scooter" if vehicle == "m365-bench"
                                                else load_vehicle(vehicle)[1].plant.layout),
                         f"plant.layout={layout}")
    assert msg.startswith(f"--set plant.layout={layout}: plant.layout: the vehicle's own")


def test_a_range_error_names_the_file_and_line_that_set_the_value(tmp_path):
    (tmp_path / "v.toml").write_text('name = "v"\n[plant.bank]\ninitial_voltage_v = 10.0\n'
                                     '[plant.battery]\ncapacity_ah = -4.4\n')
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg == f"{tmp_path / 'v.toml'}:5: plant.battery.capacity_ah must be > 0, got -4.4"


def test_a_part_the_ride_does_not_read_is_refused_at_its_line(tmp_path):
    msg = scenario_error(tmp_path, 'profile = "udds"\n[set]\n"plant.tyre.model" = "pacejka"\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:3: plant.tyre.model: a scooter-layout ride "
                          "does not read plant.tyre")


def test_the_study_parts_stay_settable_where_they_are_read():
    """The refusal is the scooter's: a single_wheel study reads its tyre (the rigid-wheeled
    two_axle does not, and refuses it), and a scooter's tyre_slip settings apply once it is
    enabled."""
    wet = load_scenario("ev-throttle-brake", ("plant.tyre.surface=wet",))
    assert wet.tree.plant.tyre.surface == "wet"
    icy = load_scenario("m365-urban", ("plant.tyre_slip.enabled=true",
                                       "plant.tyre_slip.surface=ice"))
    assert icy.tree.plant.tyre_slip.surface == "ice"


@pytest.mark.parametrize("vehicle_scenario,assignment,fragment", [
    # the go-kart's CAN path never read the study's own switches (regeneration stayed on)
    ("gokart-coast-regen", "plant.study.coast_mode=LOW", "does not read plant.study"),
    ("gokart-coast-regen", "plant.axles.drag_coefficient=2", "drag is plant.vehicle.drag_area_m2"),
    ("gokart-coast-regen", "plant.battery.capacity_ah=10", "model = 'constant_voltage'; this is "
     "the ecm model's parameter"),
    ("m365-urban", "plant.battery.constant_ocv_v=40", "model = 'ecm'"),
    # the study plants have no scooter firmware, motor, or (two_axle) tyre
    ("hev-coast-brake", "firmware.kers_level=strong", "does not read firmware.*"),
    ("hev-coast-brake", "plant.motor.resistance_ohm=1", "does not read plant.motor"),
    ("hev-coast-brake", "plant.battery.capacity_ah=10", "not the ecm pack"),
    ("ev-throttle-brake", "plant.vehicle.drag_area_m2=5", "plant.axles.drag_coefficient x "
     "plant.axles.frontal_area_m2"),
    ("awd-throttle-coast", "plant.tyre.surface=ice", "the two_axle car's wheels are rigid"),
    ("hev-coast-brake", "plant.study.brake_delay_s=1", "read only by `regen-hil reproduce`"),
    ("ev-throttle-brake", "plant.study.cycle_speed_scale=0.5", "fitted by the scenario's "
     "cycle_fit"),
])
def test_a_parameter_the_ride_never_reads_is_refused(vehicle_scenario, assignment, fragment):
    with pytest.raises(UserError) as err:
        load_scenario(vehicle_scenario, (assignment,))
    assert str(err.value).startswith(f"--set {assignment}: ") and fragment in str(err.value)


def test_a_range_error_names_the_field_the_user_wrote(tmp_path):
    msg = scenario_error(tmp_path, 'profile = "udds"\n[set]\n"plant.vehicle.rider_mass_kg" = -75\n')
    assert msg == f"{tmp_path / 's.toml'}:3: plant.vehicle.rider_mass_kg must be >= 0, got -75.0"


@pytest.mark.parametrize("assignment,fragment", [
    ("plant.battery.initial_soc_pct=150", "initial_soc_pct must be within 0..100"),
    ("plant.battery.initial_soc_pct=-20", "initial_soc_pct must be within 0..100"),
    ("plant.bank.initial_voltage_v=-10", "initial_voltage_v must be >= 0"),
    ("plant.bank.initial_voltage_v=60", "at most the bank's rated 54 V"),
    ("plant.vehicle.initial_speed_mps=-5", "initial_speed_mps must be >= 0"),
    ("firmware.rider_cycle_steps=0", "firmware.rider_cycle_steps = 0: must be >= 1"),
    # RIDER_INPUT then timed out every cycle: the scooter never left INIT, "completed"
    ("firmware.rider_cycle_steps=2", "does not match RIDER_INPUT's 10 ms DBC cycle at "
     "firmware.control_period_s 0.002 s (5 periods)"),
    ("firmware.control_period_s=0.001", "set firmware.rider_cycle_steps=10"),
    ("firmware.target_timeout_s=0.02", "SPEED_TARGET's 20 ms DBC cycle"),
    # the codec clamped it to the DBC's range, silently (the go-kart's 142 A went out as 100 A)
    ("firmware.max_drive_current_a=350", "firmware.max_drive_current_a 350 A is beyond what "
     "ESC_CMD.MotorCurrentCmd carries (-300..300 A in the DBC): the command would be clamped "
     "to 300 A"),
    ("firmware.max_regen_current_a=301", "firmware.max_regen_current_a 301 A is beyond"),
    # ignored by the scooter plant: a dry-road ride recorded as an icy one
    ("plant.tyre.surface=ice", "a scooter-layout ride does not read plant.tyre (a part of the "
     "single_wheel and two_axle layouts; the scooter's front tyre is plant.tyre_slip)"),
    ("plant.friction_brake.tau_s=5", "does not read plant.friction_brake"),
    ("plant.dc_machine.supply_v=48", "does not read plant.dc_machine"),
    ("plant.drivetrain.boost_max_ratio=2", "a scooter-layout ride does not read it (the "
     "single_wheel layout's DC-machine controller ratio K)"),
    ("plant.drivetrain.max_torque_nm=20", "a scooter-layout ride's torque envelope is the "
     "firmware's firmware.motor_max_torque_nm"),
    ("plant.tyre_slip.surface=ice", "no effect while plant.tyre_slip.enabled is false"),
])
def test_out_of_range_values_are_refused_naming_the_set(assignment, fragment):
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", (assignment,))
    assert str(err.value).startswith(f"--set {assignment}: ") and fragment in str(err.value)


@pytest.mark.parametrize("field,value", [("throttle", '"0.5"'), ("brake", "true"),
                                         ("grade_pct", "nan"), ("grade_pct", "inf")])
def test_a_phase_field_must_be_a_finite_number_at_its_line(tmp_path, field, value):
    text = (f'vehicle = "gokart-regen"\n[[phase]]\nduration_s = 5\n\n[[phase]]\n'
            f'duration_s = 2\n{field} = {value}\n')
    msg = scenario_error(tmp_path, text)
    kind = "a finite number" if value in ("nan", "inf") else "a number"
    assert msg == f"{tmp_path / 's.toml'}:7: [[phase]] 2: field {field} must be {kind}, got {value}"


@pytest.mark.parametrize("line", ["seed = true", "duration_s = true"])
def test_a_boolean_is_not_a_number(tmp_path, line):
    msg = scenario_error(tmp_path, f'profile = "udds"\n{line}\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:2: ")


@pytest.mark.parametrize("name", ["../../escape", "/tmp/abs", "", ".hidden", "a/b", " lead"])
def test_a_scenario_name_that_is_not_a_plain_folder_name_is_refused(tmp_path, name):
    msg = scenario_error(tmp_path, f'name = "{name}"\nprofile = "udds"\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:1: field name: ")


@pytest.mark.parametrize("value", ["5", "true", "[1, 2]"])
def test_a_description_that_is_not_text_is_refused_as_a_name_is(tmp_path, value):
    """A vehicle file's `description = 5` rode with exit 0 while `name = 5` was refused; a
    scenario's too."""
    (tmp_path / "v.toml").write_text(f'name = "v"\ndescription = {value}\n')
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg == (f"{tmp_path / 'v.toml'}:2: field description must be the vehicle's "
                   f"description (text), got {load_toml_value(value)!r}")
    msg = scenario_error(tmp_path, f'name = "s"\ndescription = {value}\nprofile = "udds"\n')
    assert msg == (f"{tmp_path / 's.toml'}:2: field description must be the scenario's "
                   f"description (text), got {load_toml_value(value)!r}")
    (tmp_path / "v.toml").write_text('name = "v"\ndescription = "a text"\n')
    assert load_vehicle(str(tmp_path / "v.toml"))[0] == "v"


def load_toml_value(value):
    import tomllib
    return tomllib.loads(f"x = {value}")["x"]


@pytest.mark.parametrize("table, refused", [("[3.2, 3.2, 3.2]", True), ("[4.2, 3.2]", True),
                                           ("[3.2, 3.2, 4.2]", False)])
def test_the_plants_cell_table_must_rise_as_the_firmwares_must(tmp_path, table, refused):
    """A flat plant.battery.cell_ocv_v rode, while the firmware's cell_ocv_mv must "rise from
    its first point to its last"."""
    (tmp_path / "v.toml").write_text(f'name = "v"\n[plant.battery]\ncell_ocv_v = {table}\n')
    if not refused:
        tree = load_scenario("m365-urban", vehicle=str(tmp_path / "v.toml")).tree
        assert tree.plant.battery.cell_ocv_v == (3.2, 3.2, 4.2)
        return
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg == (f"{tmp_path / 'v.toml'}:3: plant.battery.cell_ocv_v must not decrease with "
                   "SOC, and rise from its first point to its last")


def test_without_a_name_the_file_name_is_made_safe_for_a_folder(tmp_path):
    path = tmp_path / "my ride (v2).toml"
    path.write_text('profile = "udds"\n')
    assert load_scenario(str(path)).name == "my-ride-v2"


def test_a_profile_value_that_is_not_finite_names_line_and_field(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("t_s,speed_mps,grade_pct\n0,0,0\n1,nan,0\n2,1,0\n")
    with pytest.raises(UserError, match=r"p\.csv:3: field speed_mps: not a finite number"):
        load_profile(str(path))


@pytest.mark.parametrize("row,what", [("1,2", "no field grade_pct"),
                                      ("1,2,0,5", "1 field(s) past the header's last, grade_pct")])
def test_a_profile_row_of_the_wrong_width_names_the_missing_column(tmp_path, row, what):
    path = tmp_path / "p.csv"
    path.write_text(f"t_s,speed_mps,grade_pct\n0,0,0\n{row}\n")
    with pytest.raises(UserError) as err:
        load_profile(str(path))
    assert str(err.value) == (f"{path}:3: expected 3 fields (t_s, speed_mps, grade_pct), got "
                              f"{len(row.split(','))}: {what}")


def test_a_profile_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "p.csv"
    path.write_bytes("t_s,speed_mps\r\n0,0\r\n10,5\r\n".encode("utf-8-sig"))
    assert load_profile(str(path)).speed_mps == (0.0, 5.0)


def test_a_byte_that_is_not_utf8_is_named_by_line(tmp_path):
    path = tmp_path / "p.csv"
    path.write_bytes(b"t_s,speed_mps\n0,0\n# caf\xe9\n10,5\n")
    with pytest.raises(UserError, match=r"p\.csv:3: not UTF-8 text: byte 0xe9 at column 6"):
        load_profile(str(path))


def test_cli_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path):
    (tmp_path / "afile").write_text("x")
    cases = [
        ("sil", "--duration", "abc"),
        ("run", "--mode", "fast"),
        ("sil", "--duration", "1", "--set", "plant.battery.capacity_ah=nan"),
        ("sil", "--duration", "1", "--out", "afile/sub"),
        ("sil", "--duration", "1", "--out", "afile"),
        ("run", "--duration", "1", "--channel", "notagroup"),
    ]
    for args in cases:
        done = cli(*args, "--no-progress", cwd=tmp_path)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, (args, done.stderr)
        assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # no runs/, nothing else


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_an_out_folder_where_none_can_be_made_is_refused_before_the_ride(tmp_path):
    """/proc takes no folder even from root, whom access() tells it is writable: the ride ran
    and failed writing, exit 1; now it is refused up front like any bad --out."""
    done = cli("sil", "--duration", "1", "--out", "/proc/regen-hil-x", "--no-progress",
               cwd=tmp_path)
    lines = done.stderr.strip().splitlines()  # as root: "no folder can be made in /proc: ..."
    assert done.returncode == 2 and len(lines) == 1 and \
        lines[0].startswith("regen-hil: error: --out /proc/regen-hil-x: "), done.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_record_rate_defaults_to_the_control_rate_where_that_is_below_100_hz(tmp_path):
    # (a study plant's loop: the scooter's control period is at most RIDER_INPUT's 10 ms)
    done = cli("sil", "--scenario", "awd-throttle-coast", "--duration", "1",
               "--set", "plant.step_s=0.02", "--no-progress", "--out", str(tmp_path / "o"))
    assert done.returncode == 0, done.stderr
    rows = (tmp_path / "o" / "signals.csv").read_text().splitlines()
    assert len(rows) - 1 == pytest.approx(50, abs=2)  # 1 s at 50 Hz


@pytest.mark.parametrize("assignment,refused,fits", [
    ("firmware.max_regen_current_a=8", "firmware.target_max_regen_a", "8"),
    ("firmware.coast_regen_medium_a=20", "firmware.coast_regen_strong_a", "20"),
    ("plant.bank.coupling=dcdc", "firmware.split_mode", "dcdc")])
def test_a_rule_broken_by_another_parameter_says_to_set_the_refused_one_too(assignment, refused,
                                                                           fits):
    """"firmware.target_max_regen_a = 10.0: must be in [0, max_regen_current_a]" for a --set of
    max_regen_current_a said what was wrong, not what to do; the value it suggests rides."""
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", (assignment,))
    assert str(err.value).startswith(f"--set {assignment}: {refused}")
    assert str(err.value).endswith(f"; set {refused} too (e.g. {refused}={fits})")
    load_scenario("m365-urban", (assignment, f"{refused}={fits}"))


def test_a_pair_given_together_that_breaks_a_rule_names_where_each_is_set(tmp_path):
    """min_regen_current_a = 9 and max_regen_current_a = 8 in one file were refused at the max
    line with "set firmware.min_regen_current_a too", though the file sets it a line above."""
    path = tmp_path / "mm.toml"
    path.write_text('name = "mm"\n\n[firmware]\nmin_regen_current_a = 9\n'
                    'max_regen_current_a = 8\n')
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", vehicle=str(path))
    assert str(err.value).startswith(f"{path}:5: firmware.min_regen_current_a = 9.0: ")
    assert str(err.value).endswith(f"(firmware.min_regen_current_a is set at {path}:4)")
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", ("firmware.min_regen_current_a=9",
                                     "firmware.max_regen_current_a=8"))
    assert "too" not in str(err.value) and str(err.value).endswith(
        "(firmware.min_regen_current_a is set at --set firmware.min_regen_current_a=9)")


def test_a_rule_broken_by_the_refused_parameter_itself_gets_no_set_too_hint():
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", ("firmware.target_max_regen_a=40",))
    assert str(err.value) == ("--set firmware.target_max_regen_a=40: firmware.target_max_regen_a "
                              "= 40.0: must be in [0, max_regen_current_a] (max_regen_current_a "
                              "= 20.0)")


@pytest.mark.parametrize("overrides,named", [
    (("firmware.split_mode=dcdc",), "--set firmware.split_mode=dcdc"),
    (("plant.bank.coupling=dcdc",), "--set plant.bank.coupling=dcdc"),
])
def test_a_split_mode_that_does_not_fit_the_bank_coupling_is_refused(overrides, named):
    """A DC/DC strategy on a passive bank (or the reverse) would leave the bank idle."""
    with pytest.raises(UserError, match="a mismatch leaves the bank idle") as err:
        load_scenario("m365-urban", overrides)
    assert str(err.value).startswith(named + ": ")


def test_a_dcdc_split_on_a_dcdc_bank_and_the_passive_one_without_a_bank_load():
    load_scenario("m365-urban", ("firmware.split_mode=soe_target", "plant.bank.coupling=dcdc"))
    load_scenario("m365-urban", ("firmware.split_mode=passive", "plant.bank.enabled=false"))
    load_scenario("m365-urban-nobank", ("firmware.split_mode=passive",))


@pytest.mark.parametrize("overrides", [("firmware.split_mode=switched",),
                                       ("firmware.split_mode=dcdc", "plant.bank.coupling=dcdc")])
def test_a_split_strategy_on_a_bankless_scooter_is_refused(overrides):
    """The stock m365 with `switched` rode every period with BANK_UNDERVOLTAGE set, silently."""
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban-nobank", overrides)
    assert str(err.value).startswith(f"--set {overrides[0]}: firmware.split_mode ")
    assert "needs the ionistor bank, and plant.bank.enabled is false" in str(err.value)


@pytest.mark.parametrize("assignment", ["plant.bank.cell_capacitance_f=80",
                                        "plant.bank.initial_voltage_v=30",
                                        "plant.bank.coupling=dcdc"])
def test_a_bank_parameter_on_a_bankless_scooter_is_refused_as_unread(assignment):
    """The m365's 5 F and 80 F cells rode identical rides (no bank is built to read them)."""
    with pytest.raises(UserError) as err:
        load_scenario("m365-coast", (assignment,), vehicle="m365")
    name = assignment.partition("=")[0]
    assert str(err.value) == (f"--set {assignment}: {name}: has no effect while "
                              "plant.bank.enabled is false (no ionistor bank: set "
                              "plant.bank.enabled=true too)")
    load_scenario("m365-coast", (assignment, "plant.bank.enabled=true", "firmware.split_mode="
                  + ("dcdc" if "dcdc" in assignment else "passive")), vehicle="m365")



@pytest.mark.parametrize("name", ["urban ride", "Stadtfahrt-München", "m365-urban"])
def test_a_scenario_name_with_spaces_or_letters_beyond_ascii_loads(tmp_path, name):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "{name}"\nprofile = "udds"\n', encoding="utf-8")
    assert load_scenario(str(path)).name == name


@pytest.mark.parametrize("assignment,fragment", [
    ("plant.bank.series_cells=0", "plant.bank.series_cells must be > 0"),
    ("plant.battery.series_cells=0", "plant.battery.series_cells must be > 0"),
    ("plant.tyre.surface=ice", "plant.tyre.surface must be one of dry, wet, dry-usual"),
])
def test_counts_and_surfaces_that_cannot_work_are_refused(assignment, fragment):
    scenario = "hev-coast-brake" if "tyre" in assignment else "m365-urban"
    with pytest.raises(UserError, match=f"^--set {assignment}: {fragment}"):
        load_scenario(scenario, (assignment,))


def test_a_bank_its_default_start_charges_past_its_rating_is_refused_at_its_line(tmp_path):
    """initial_voltage_v 0 starts the bank at the battery's initial OCV: a 13S pack at 100 %
    charged an 18-cell (48.6 V) bank to 54.6 V silently, while a given 54.6 V was refused."""
    path = tmp_path / "v.toml"
    path.write_text("[plant.battery]\nseries_cells = 13\ninitial_soc_pct = 100.0\n"
                    "[plant.bank]\nenabled = true\nseries_cells = 18\n")
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", vehicle=str(path))
    assert str(err.value).startswith(
        f"{path}:6: plant.bank.initial_voltage_v 0 starts the bank at the battery's initial "
        "54.6 V (plant.battery.series_cells, initial_soc_pct), over the bank's rated 48.6 V")
    load_scenario("m365-urban", ("plant.bank.initial_voltage_v=48", "plant.bank.coupling=dcdc",
                                 "firmware.split_mode=dcdc"), vehicle=str(path))


def test_a_passive_bank_rated_below_the_battery_is_refused_whatever_its_start():
    """In parallel through its switch the bank sits at the battery's voltage: a 30 V bank
    started at 25 V beside the 39.7 V pack rode charged to 39.7 V, past its rating, silently."""
    low = ("plant.bank.cell_rated_voltage_v=1.5", "plant.bank.initial_voltage_v=25")
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", low)
    assert str(err.value).startswith(
        "--set plant.bank.cell_rated_voltage_v=1.5: plant.bank.cell_rated_voltage_v x "
        "series_cells rates the bank at 30 V, under the battery's initial 39.7 V")
    load_scenario("m365-urban", low + ("plant.bank.coupling=dcdc",
                                       "firmware.split_mode=dcdc"))


def test_the_surface_names_the_checks_know_are_the_tyre_tables():
    from plant import config, tyre

    assert set(config.BURCKHARDT_SURFACES) == set(tyre.BURCKHARDT)
    assert set(config.HEV_SURFACES) == set(tyre.HEV_ABC)


def test_an_integer_too_large_for_a_float_is_not_finite(tmp_path):
    (tmp_path / "v.toml").write_text('name = "v"\n[plant.battery]\ncapacity_ah = 1' + "0" * 400
                                     + "\n")
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n')
    assert msg.startswith(f"{tmp_path / 'v.toml'}:3: plant.battery.capacity_ah must be a finite")


def test_a_firmware_pair_check_names_the_set_that_broke_it(tmp_path):
    """The check names coast_regen_strong_a against max_regen_current_a; the [set] line that
    lowered the limit is the one to blame, not where the other was set."""
    (tmp_path / "v.toml").write_text('name = "v"\n[firmware]\ncoast_regen_strong_a = 8.0\n')
    msg = scenario_error(tmp_path, 'vehicle = "v.toml"\nprofile = "udds"\n\n[set]\n'
                                   '"firmware.max_regen_current_a" = 5.0\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:5: firmware.coast_regen_strong_a")
    with pytest.raises(UserError, match=r"^--set firmware.max_regen_current_a=5: "):
        load_scenario("m365-urban", ("firmware.max_regen_current_a=5",))


def test_an_out_folder_that_is_a_dangling_link_is_bad_input(tmp_path):
    (tmp_path / "d").symlink_to(tmp_path / "nowhere")
    done = cli("sil", "--duration", "1", "--out", "d", "--no-progress", cwd=tmp_path)
    assert done.returncode == 2 and "a link to nothing" in done.stderr


@pytest.mark.parametrize("body", ['[phase]\nduration_s = 3\n', 'phase = 3\n',
                                  'phase = {duration_s = 3}\n', 'phase = []\n'])
def test_a_phase_that_is_not_an_array_of_tables_names_its_line(tmp_path, body):
    msg = scenario_error(tmp_path, 'name = "s"\nseed = 1\n' + body)
    assert msg.startswith(f"{tmp_path / 's.toml'}:3: phase must be an array of tables"), msg


def test_a_profile_and_phases_together_name_the_lines_of_both(tmp_path):
    msg = scenario_error(tmp_path, 'name = "s"\nprofile = "m365-urban"\n\n[[phase]]\n'
                                   'duration_s = 3\n')
    assert msg == (f"{tmp_path / 's.toml'}:2: field profile: give either profile or [[phase]] "
                   "(line 4), not both"), msg


def test_a_files_duration_shorter_than_one_step_is_refused_at_its_line(tmp_path):
    """As --duration's: 0.001 s rode no step of the scooter's 2 ms control period and said
    "completed" (ride 0.0 s)."""
    msg = scenario_error(tmp_path, 'name = "s"\nduration_s = 0.0001\n[[phase]]\nduration_s = 2\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:2: field duration_s: 0.0001 s is shorter than "
                          "one step of this ride"), msg


@pytest.mark.parametrize("fit", ['"scale"', '"clip"', '"bogus"'])
def test_cycle_fit_on_a_phase_ride_is_refused_at_its_line(tmp_path, fit):
    msg = scenario_error(tmp_path, f'name = "s"\ncycle_fit = {fit}\n[[phase]]\nduration_s = 2\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:2: field cycle_fit needs a profile"), msg


@pytest.mark.parametrize("vehicle", ["ev-speed-pi", "hev-brake", "awd-regen", "ev-iswara"])
def test_target_speed_on_a_study_preset_is_refused_at_its_line(tmp_path, vehicle):
    """A study plant has no firmware node to take SPEED_TARGET: the field was ignored."""
    msg = scenario_error(tmp_path, f'name = "s"\nvehicle = "{vehicle}"\nprofile = "udds"\n'
                         'target_speed = true\n')
    assert msg.startswith(f"{tmp_path / 's.toml'}:4: field target_speed: vehicle {vehicle!r} "
                          "rides on the "), msg
    assert "\n" not in msg


@pytest.mark.parametrize("text, line, got", [("# a profile\nt_s,speed_mps\n", 2, 0),
                                             ("t_s,speed_mps\r\n\r\n0,0\r\n", 3, 1)])
def test_a_profile_of_fewer_than_two_rows_names_its_last_line(tmp_path, text, line, got):
    (tmp_path / "p.csv").write_text(text, newline="")
    with pytest.raises(UserError) as err:
        load_profile(str(tmp_path / "p.csv"))
    assert str(err.value) == (f"{tmp_path / 'p.csv'}:{line}: a profile needs at least two "
                              f"points (rows of t_s, speed_mps), got {got}"), str(err.value)


@pytest.mark.parametrize("rows", ["-10,0\n-5,0\n", "-10,0\n0,0\n5,3\n"])
def test_a_profile_time_before_the_start_names_its_line_and_field(tmp_path, rows):
    """A ride starts at 0 s: rows before it were skipped without a word, and a profile ending
    before it was 'duration must be a positive number of seconds' at the scenario alone."""
    (tmp_path / "p.csv").write_text("t_s,speed_mps\n" + rows)
    msg = scenario_error(tmp_path, 'name = "s"\nprofile = "p.csv"\n')
    assert msg == f"{tmp_path / 'p.csv'}:2: field t_s: negative time -10 (a ride starts at 0 s)"


@pytest.mark.parametrize("body", ['[set]\nfirmware.kers_level = "strong"\n"firmware.kers_level" = "weak"\n',
                                  '[set]\n"firmware.kers_level" = "weak"\n[set.firmware]\n'
                                  'kers_level = "strong"\n'])
def test_a_parameter_set_twice_in_set_is_refused_not_silently_one_of_them(tmp_path, body):
    """TOML takes a quoted "a.b" key and a bare a.b (or [set.a] b) as two keys: both loaded,
    and the ride took one (here 'weak') without a word about the other. The error is at the
    second line, naming the first."""
    msg = scenario_error(tmp_path, 'name = "s"\n[[phase]]\nduration_s = 2\n' + body)
    second = 6 if body.count("\n") == 3 else 7  # the line that sets it again, not the first
    assert msg.startswith(f"{tmp_path / 's.toml'}:{second}: firmware.kers_level: set twice "
                          "(first at line 5)"), msg


@pytest.mark.parametrize("text,csv_text,fragment", [
    ('[[phase]]\nduration_s = 5\nthrottle = 0.5\ngrade_pct = -120\n', None,
     "s.toml:5: [[phase]] 1: field grade_pct -120 % is steeper than 100 %"),
    ('profile = "p.csv"\n', "t_s,speed_mps,grade_pct\n0,0,0\n10,5,5000\n20,0,0\n",
     "p.csv:3: field grade_pct: 5000 % is steeper than 100 %"),
    ('profile = "p.csv"\n', "t_s,speed_mps,altitude_m\n0,1,0\n1,1,0.8\n2,1,1.6\n3,1,1.6\n",
     "p.csv:3: field altitude_m: a grade of 133.3 % from t_s 0 is steeper than 100 %")])
def test_a_grade_steeper_than_45_degrees_is_refused_at_its_line(tmp_path, text, csv_text,
                                                               fragment):
    """5000 % in a profile rode the scooter backwards into a firmware restart that the summary
    blamed on the throttle interlock."""
    if csv_text is not None:
        (tmp_path / "p.csv").write_text(csv_text)
    msg = scenario_error(tmp_path, 'name = "s"\n' + text)
    assert fragment in msg and msg.startswith(str(tmp_path))
    # 100 % itself (45 degrees) is a grade a scenario may give
    (tmp_path / "ok.toml").write_text('name = "s"\n[[phase]]\nduration_s = 1\ngrade_pct = 100\n')
    assert load_scenario(str(tmp_path / "ok.toml")).phases[0].grade_pct == 100.0
    # and so is a 45-degree climb given by its altitudes, 100.00000000000001 % in floats (it
    # was refused as "a grade of 100 % ... steeper than 100 %")
    (tmp_path / "p45.csv").write_text("t_s,speed_mps,altitude_m\n0,5,0\n5,5,0\n"
                                      "6,5,3.5355339059327378\n7,5,3.5355339059327378\n")
    (tmp_path / "ok45.toml").write_text('name = "s"\nprofile = "p45.csv"\n')
    assert load_scenario(str(tmp_path / "ok45.toml")).name == "s"


@pytest.mark.parametrize("speed", ["100.5", "1e308"])
def test_a_profile_faster_than_any_road_vehicle_is_refused_at_its_line(tmp_path, speed):
    """1e308 m/s rode, its note saying the profile peaks at inf km/h (and 'scaled by 0.000'
    with cycle_fit = "scale"); 100 m/s itself is a speed a profile may give."""
    (tmp_path / "p.csv").write_text(f"t_s,speed_mps\n0,0\n10,{speed}\n20,0\n")
    msg = scenario_error(tmp_path, 'name = "s"\nprofile = "p.csv"\n')
    assert msg.startswith(f"{tmp_path / 'p.csv'}:3: field speed_mps: {speed} m/s is faster "
                          "than 100 m/s (360 km/h)"), msg
    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n10,100\n20,0\n")
    assert max(load_profile(str(tmp_path / "p.csv")).speed_mps) == 100.0


def test_a_negative_seed_is_refused_in_a_file_and_on_the_command_line(tmp_path, capsys):
    """Python's random takes -4 as 4: seed -4 rode seed 4's sensor noise, so a sweep over
    seeds -5..5 rode most of them twice."""
    msg = scenario_error(tmp_path, 'name = "s"\nseed = -3\n[[phase]]\nduration_s = 1\n')
    assert msg == (f"{tmp_path / 's.toml'}:2: field seed must be 0 or more, got -3 (Python's "
                   "random seeds with its absolute value: -3 would ride seed 3's noise)")
    out = tmp_path / "out"
    assert cli("sil", "--seed", "-4", "--duration", "1", "--out", str(out)).returncode == 2
    assert not out.exists()
    with pytest.raises(UserError, match=r"^--seed -4: must be 0 or more"):
        load_scenario("m365-urban", seed=-4)
    assert load_scenario("m365-urban", seed=0).seed == 0


@pytest.mark.parametrize(("args", "line"), [
    # an option of the command, misspelt: argparse's top parser refused it as its own
    (("run", "--duraton", "20"), "regen-hil run: error: unrecognized arguments: --duraton 20; "
                                 "did you mean --duration? (see regen-hil run --help)"),
    (("dbc", "frames", "x.log", "--mesage", "ESC_CMD"),
     "regen-hil dbc frames: error: unrecognized arguments: --mesage ESC_CMD; did you mean "
     "--message? (see regen-hil dbc frames --help)"),
    (("sil", "extra"), "regen-hil sil: error: unrecognized arguments: extra "
                       "(see regen-hil sil --help)"),
    (("rn",), "regen-hil: error: argument COMMAND: invalid choice: 'rn' (choose from 'run', "
              "'sil', 'node', 'dbc', 'params', 'list', 'reproduce', 'replay', 'sweep', "
              "'split-report', 'compare'); did you mean run? (see regen-hil --help)"),
    (("run", "--mode", "lockstp"), "regen-hil run: error: argument --mode: invalid choice: "
                                   "'lockstp' (choose from 'lockstep', 'realtime'); did you "
                                   "mean lockstep? (see regen-hil run --help)"),
    (("sil", "--bus-log", "ascc"), "regen-hil sil: error: argument --bus-log: 'ascc' is no log "
                                   "format (candump, asc or blf); did you mean asc? (see "
                                   "regen-hil sil --help)"),
    # --bus-log's value is optional: a recording written after it was taken for the format,
    # "invalid choice: 'ride.log'" with no word of why
    (("replay", "--bus-log", "ride.log"), "regen-hil replay: error: argument --bus-log: "
     "'ride.log' is no log format (candump, asc or blf): a recording's name? its value is "
     "optional, so put the recording before --bus-log, or give the format (--bus-log candump) "
     "(see regen-hil replay --help)"),
])
def test_a_misspelt_option_or_command_is_refused_by_its_command_with_the_one_meant(
        args, line, capsys):
    from hil.cli import main

    with pytest.raises(SystemExit) as ended:
        main(list(args))
    assert ended.value.code == 2
    assert capsys.readouterr().err.splitlines() == [line]


@pytest.mark.parametrize(("call", "meant"), [
    (lambda: load_scenario("m365-urbn"), "did you mean m365-urban? the built-ins are "),
    (lambda: load_vehicle("m365-bnch"), "did you mean m365-bench? the built-ins are "),
    (lambda: load_scenario("m365-urban", vehicle="gokart-regn"), "did you mean gokart-regen?"),
])
def test_a_misspelt_built_in_is_refused_with_the_one_meant(call, meant):
    with pytest.raises(UserError, match=re.escape(meant)):
        call()


@pytest.mark.parametrize("said, meant", [("plant.rider.kp", "plant.rider.kp_per_mps"),
                                         ("firmware.max_regen_current",
                                          "firmware.max_regen_current_a")])
def test_a_parameter_without_its_unit_is_taken_for_the_one_with_it(said, meant):
    """Names carry their units; one given without it got difflib's nearest whole name
    (plant.rider.kp offered plant.rider.ki_per_m)."""
    with pytest.raises(UserError, match=re.escape(f"did you mean {meant}?")):
        load_scenario("m365-urban", (f"{said}=1",))


def test_a_misspelt_study_is_refused_with_the_one_meant():
    from hil.reproduce import study_name

    assert study_name("ev-speed-pi") == study_name("ev_speed_pi") == "ev_speed_pi"
    with pytest.raises(UserError, match=r"unknown study 'gokartt': did you mean gokart\? "
                                        r"choose one of .*vehicle preset \(m365-bench, "):
        study_name("gokartt")
    with pytest.raises(UserError) as refused:
        study_name("xyz")
    assert "did you mean" not in str(refused.value)


def test_a_vehicle_file_given_as_a_scenario_or_the_reverse_is_named_as_the_other_kind(tmp_path):
    """A scenario given as --vehicle was 'unknown section 'vehicle' (expected firmware,
    plant)' (vehicle is a plain key), and a vehicle given as --scenario 'unknown field 'plant''."""
    vehicle, scenario = tmp_path / "veh.toml", tmp_path / "scen.toml"
    vehicle.write_text('name = "v"\n[plant.battery]\ncapacity_ah = 8.0\n')
    scenario.write_text('name = "s"\nvehicle = "m365"\nprofile = "udds"\n')
    with pytest.raises(UserError) as refused:
        load_scenario(str(vehicle))
    assert str(refused.value).startswith(f"{vehicle}:2: a vehicle file, not a scenario (it has "
                                         "[plant]; ") and "give it as --vehicle" in str(refused.value)
    with pytest.raises(UserError) as refused:
        load_vehicle(str(scenario))
    assert str(refused.value).startswith(f"{scenario}:2: a scenario file, not a vehicle file "
                                         "(it has 'vehicle'; ")
    run = cli("sil", "--vehicle", str(scenario), "--out", str(tmp_path / "out"))
    assert run.returncode == 2 and "a scenario file, not a vehicle file" in run.stderr
    assert not (tmp_path / "out").exists()


def test_no_command_is_a_usage_error_with_the_help_on_stderr(capsys):
    """It printed the whole help to stdout and exited 2: a script piping regen-hil's output
    read the help as if it were a command's."""
    from hil.cli import main

    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith("usage: regen-hil") and "reproduce" in err and "split-report" in err


@pytest.mark.parametrize("text", ["3200,3460,4200", "(3200, 3460, 4200)", "[3200,3460,4200]",
                                  " 3200, 3460, 4200 "])
def test_a_table_is_set_as_params_prints_it_or_as_bare_commas(text):
    """``regen-hil params`` prints a table as ``(3200, 3460, ...)``: given back to --set in
    that form it was a wrong type (only the bare ``3200,3460,...`` was read)."""
    tree = load_scenario("m365-urban", (f"firmware.cell_ocv_mv={text}",)).tree
    assert tree.firmware.cell_ocv_mv == (3200, 3460, 4200)


@pytest.mark.parametrize("text", ["strong", "'strong'", '"strong"'])
def test_a_string_is_set_as_params_prints_it_quoted_or_bare(text):
    """``regen-hil params`` prints ``'medium'``: given back so, it was refused as "\"'strong'\"
    is not one of weak|medium|strong"."""
    tree = load_scenario("m365-urban", (f"firmware.kers_level={text}",)).tree
    assert tree.firmware.kers_level == "strong"


@pytest.mark.parametrize("text", ["'strong", "'strong\"", "strong'"])
def test_a_string_quoted_on_one_side_only_is_refused_as_given(text):
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", (f"firmware.kers_level={text}",))
    assert str(err.value).endswith(f"firmware.kers_level: {text!r} is not one of "
                                   "weak|medium|strong")


def test_a_table_of_the_wrong_type_says_how_a_table_is_written():
    with pytest.raises(UserError, match=r"^--set firmware.cell_ocv_mv=3200,3460.5: wrong type "
                                        r"for firmware.cell_ocv_mv: expected tuple\[int, \.\.\.\] "
                                        r"\(values separated by commas, e.g. 1,2,3\), got "):
        load_scenario("m365-urban", ("firmware.cell_ocv_mv=3200,3460.5",))


@pytest.mark.parametrize("command, vehicle, duration", [("sil", "m365", "60"),
                                                        ("run", "m365", "60"),
                                                        ("sil", "ev-speed-pi", "700")])
def test_a_not_empty_out_is_refused_before_the_profiles_note(tmp_path, command, vehicle,
                                                            duration):
    """The "profile us06 ... clipped" note came first, then the --out error: the input,
    --out included, is checked before any note (sil, run and a study ride)."""
    (tmp_path / "u.toml").write_text(f'name = "u"\nprofile = "us06"\nvehicle = "{vehicle}"\n')
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    done = cli(command, "--scenario", "u.toml", "--duration", duration, "--out", "full",
               "--no-progress", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.splitlines() == ["regen-hil: error: output folder full exists and is not "
                                        "empty; choose another --out"]


@pytest.mark.parametrize("command", ["sil", "sweep", "replay"])
def test_a_parameter_set_twice_with_two_values_is_refused_naming_both(tmp_path, command):
    """The last --set silently won (25 A asked, 5 A ridden), where [set] and --vary refuse a
    name given twice."""
    args = {"sil": ("sil", "--duration", "1"),
            "sweep": ("sweep", "--vary", "firmware.kers_level=weak,strong"),
            "replay": ("replay", str(tmp_path / "none.log"))}[command]
    done = cli(*args, "--set", "firmware.max_drive_current_a=25", "--set",
               "firmware.max_drive_current_a=5", "--out", str(tmp_path / "o"), "--no-progress")
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "regen-hil: error: --set firmware.max_drive_current_a is given twice, as 25 and as 5: "
        "give it once"]
    assert not (tmp_path / "o").exists()


def test_a_parameter_set_twice_to_one_value_rides(tmp_path):
    done = cli("sil", "--duration", "0.1", "--set", "firmware.max_drive_current_a=20",
               "--set", "firmware.max_drive_current_a=20.0", "--out", str(tmp_path / "o"),
               "--no-progress")
    assert done.returncode == 0, done.stderr
