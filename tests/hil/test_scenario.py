"""Scenarios, vehicles, profiles and the parameter tree: loading, overrides and their errors."""

import re
from pathlib import Path

import pytest

from hil.errors import UserError
from hil.params import default_tree, iter_params, set_param
from hil.scenario import DATA, builtin_names, load_profile, load_scenario, load_vehicle


def test_default_scenario_loads_with_its_profile():
    s = load_scenario("m365-urban")
    assert s.vehicle == "m365-bench"
    assert s.profile is not None and s.duration_s == s.profile.duration_s
    assert 120 <= s.duration_s <= 300
    assert max(s.profile.speed_mps) <= 25 / 3.6


def test_every_parameter_has_a_unit_or_a_meaning():
    params = list(iter_params(default_tree()))
    assert len(params) > 50
    missing = [p.name for p in params if not p.doc]
    assert missing == []


@pytest.mark.parametrize("name", builtin_names("vehicles"))
def test_every_builtin_vehicle_loads(name):
    loaded, tree = load_vehicle(name)
    assert loaded == name


def test_bench_and_stock_scooter_differ_in_bank_and_battery():
    _, bench = load_vehicle("m365-bench")
    _, stock = load_vehicle("m365")
    assert bench.plant.bank.enabled and not stock.plant.bank.enabled
    assert bench.plant.battery.capacity_ah == 4.4 and stock.plant.battery.capacity_ah == 7.8


def test_set_parses_strings_by_the_parameter_type():
    tree = set_param(default_tree(), "plant.vehicle.rider_mass_kg", "80")
    tree = set_param(tree, "plant.bank.enabled", "false")
    tree = set_param(tree, "firmware.kers_level", "strong")
    assert tree.plant.vehicle.rider_mass_kg == 80.0
    assert tree.plant.bank.enabled is False
    assert tree.firmware.kers_level == "strong"


@pytest.mark.parametrize("name,value,fragment", [
    ("plant.vehicle.mass_kgg", "1", "unknown parameter 'plant.vehicle.mass_kgg'"),
    ("nothing.at_all", "1", "unknown parameter"),
    ("plant.vehicle", "1", "section"),
    ("plant.vehicle.mass_kg", "heavy", "wrong type for plant.vehicle.mass_kg"),
    ("plant.bank.enabled", "maybe", "wrong type for plant.bank.enabled"),
])
def test_bad_set_names_the_parameter(name, value, fragment):
    with pytest.raises(UserError, match=fragment):
        set_param(default_tree(), name, value)


@pytest.mark.parametrize("name,value,fragment", [
    # float("80_0") and int("1_0", 0) read another number; int("0x10", 0) reads 16
    ("plant.vehicle.rider_mass_kg", "80_0", "Python would read 80_0 as 800"),
    ("firmware.cell_count", "1_0", "Python would read 1_0 as 10"),
    ("firmware.cell_count", "0x10", "numbers are decimal (Python would read 0x10 as 16"),
    ("firmware.cell_ocv_mv", "3200,3_460,4200", "'3_460': an underscore in a number"),
])
def test_a_set_number_python_would_read_as_another_is_refused(name, value, fragment):
    with pytest.raises(UserError, match=re.escape(f"--set {name}={value}: ") + ".*"
                       + re.escape(fragment)):
        load_scenario("m365-urban", (f"{name}={value}",))


def test_a_scenario_set_keeps_tomls_own_number_syntax(tmp_path):
    """TOML reads ``1_0`` as 10 itself (and ``0x0a``): that is the file's syntax, not
    text the harness converts."""
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nprofile = "m365-urban"\n[set]\n"firmware.cell_count" = 1_0\n'
                    '"plant.vehicle.rider_mass_kg" = 8_0.0\n')
    tree = load_scenario(str(path)).tree
    assert tree.firmware.cell_count == 10 and tree.plant.vehicle.rider_mass_kg == 80.0


def test_cli_override_and_set_table_apply(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nprofile = "m365-urban"\n[set]\n"firmware.kers_level" = "weak"\n')
    s = load_scenario(str(path), ("plant.vehicle.rider_mass_kg=60",))
    assert s.tree.firmware.kers_level == "weak"
    assert s.tree.plant.vehicle.rider_mass_kg == 60.0


def test_invalid_enum_value_is_an_error_naming_the_field():
    with pytest.raises(UserError, match="kers_level"):
        load_scenario("m365-urban", ("firmware.kers_level=turbo",))


def test_malformed_toml_names_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\nprofile = "m365-urban"\nseed = = 3\n')
    with pytest.raises(UserError, match=r"bad.toml:3: field seed: malformed TOML"):
        load_scenario(str(path))


@pytest.mark.parametrize("kind, text, where", [
    ("scenario", 'name = "x"\nseed = 1\nseed = 2\n',
     "s.toml:3: field seed: malformed TOML: Cannot overwrite a value"),
    ("scenario", 'name = "x"\n\n[set]\n"firmware.max_regen_current_a" = \n',
     "s.toml:4: field set.firmware.max_regen_current_a: malformed TOML: Invalid value"),
    ("vehicle", '[firmware]\n# the brake\nbrake_hysteresis_counts = \n',
     "s.toml:3: field firmware.brake_hysteresis_counts: malformed TOML: Invalid value"),
    ("vehicle", '[firmware\nx = 1\n', "s.toml:1: malformed TOML: "),  # no key on the line
], ids=["key-twice", "no-value-in-set", "vehicle-no-value", "header"])
def test_a_toml_syntax_error_names_the_key_its_line_sets(tmp_path, kind, text, where):
    """tomllib names the line only (`syntax.toml:8: malformed TOML: Invalid value`): the key
    that line sets is read from its text, under the table a header above it opens."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(UserError) as raised:
        (load_scenario if kind == "scenario" else load_vehicle)(str(path))
    assert str(raised.value).startswith(str(tmp_path / where)), raised.value


def test_unknown_set_name_in_a_file_names_its_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nprofile = "m365-urban"\n[set]\n"plant.vehicle.wings" = 2\n')
    with pytest.raises(UserError, match=r"s.toml:4: unknown parameter 'plant.vehicle.wings'"):
        load_scenario(str(path))


def test_unknown_scenario_lists_the_builtins():
    with pytest.raises(UserError, match="unknown scenario 'nope'.*m365-urban"):
        load_scenario("nope")


def test_unknown_vehicle_names_the_scenario_line(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nvehicle = "tricycle"\nprofile = "m365-urban"\n')
    with pytest.raises(UserError, match=r"s.toml:2: field vehicle: unknown vehicle 'tricycle'"):
        load_scenario(str(path))


def test_phase_fields_are_checked(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('name = "p"\n[[phase]]\nduration_s = 5\nthrottle = 1.5\n')
    with pytest.raises(UserError, match=r"p.toml:4: \[\[phase\]\] 1: field throttle"):
        load_scenario(str(path))


def test_profile_csv_errors_name_line_and_field(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("t_s,speed_mps\n0,0\n1,fast\n")
    with pytest.raises(UserError, match=r"p.csv:3: field speed_mps: not a number"):
        load_profile(str(path))
    path.write_text("t_s,speed_mps\n0,0\n0,1\n")
    with pytest.raises(UserError, match=r"p.csv:3: field t_s: time must increase"):
        load_profile(str(path))


@pytest.mark.parametrize("row, field", [('2,"1,0', "speed_mps"), ('"2,1,0', "t_s"),
                                        ('2,1,"0', "grade_pct")])
def test_a_profile_row_with_an_unclosed_quote_is_named_with_its_field_and_the_quote(
        tmp_path, row, field):
    """`2,"1,0` was `expected 3 fields ..., got 2: no field grade_pct`: the quote that ran its
    field to the line's end is the cause, and the field it opened is named."""
    path = tmp_path / "p.csv"
    path.write_text(f"t_s,speed_mps,grade_pct\n0,0,0\n1,1,0\n{row}\n3,1,0\n")
    with pytest.raises(UserError) as raised:
        load_profile(str(path))
    assert str(raised.value).startswith(f"{path}:4: field {field}: a quote opened and not "
                                        f"closed ({row!r})"), raised.value
    path.write_text('t_s,speed_mps,grade_pct\n0,"0",0\n1,"1""",0\n')  # balanced: read
    with pytest.raises(UserError, match=r"p.csv:3: field speed_mps: not a number: '1\"'"):
        load_profile(str(path))


def test_a_profile_number_with_an_underscore_is_refused_as_recordings_refuse_it(tmp_path):
    # float() reads 1_0 as 10; no program writes it, and a recording refuses it
    path = tmp_path / "p.csv"
    path.write_text("t_s,speed_mps\n0,0\n20,1_0\n")
    with pytest.raises(UserError, match=r"p.csv:3: field speed_mps: not a number: '1_0'"):
        load_profile(str(path))


def test_profile_csv_with_grade_loads(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("# comment\nt_s,speed_mps,grade_pct\n0,0,0\n10,5,2.5\n")
    p = load_profile(str(path))
    assert p.t_s == (0.0, 10.0) and p.grade_pct == (0.0, 2.5)


def test_relative_profile_and_vehicle_paths_are_read_beside_the_scenario(tmp_path):
    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n5,2\n")
    (tmp_path / "v.toml").write_text('name = "heavy"\n[plant.vehicle]\nrider_mass_kg = 100.0\n')
    (tmp_path / "s.toml").write_text('name = "x"\nvehicle = "v.toml"\nprofile = "p.csv"\n')
    s = load_scenario(str(tmp_path / "s.toml"))
    assert s.profile.speed_mps == (0.0, 2.0)
    assert s.tree.plant.vehicle.rider_mass_kg == 100.0


def test_a_relative_path_missing_beside_the_scenario_is_not_taken_from_the_working_folder(
        tmp_path, monkeypatch):
    """The same scenario must mean the same ride wherever it is run from (and when a replay
    loads it again by its path)."""
    (tmp_path / "only_here.csv").write_text("t_s,speed_mps\n0,0\n5,2\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.toml").write_text('name = "x"\nprofile = "only_here.csv"\n')
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError) as err:
        load_scenario("sub/s.toml")
    assert str(Path("sub") / "only_here.csv") in str(err.value)


@pytest.mark.parametrize("name,duration_s,length_km,top_kmh", [  # the regulations' figures
    ("udds", 1369, 11.99, 91.25), ("hwfet", 765, 16.51, 96.4), ("us06", 600, 12.89, 129.2),
    ("wltc-class1", 1022, 8.091, 64.4), ("wltc-class2", 1800, 22.649, 123.1),
    ("wltc-class3", 1800, 23.266, 131.3), ("kick-scooter", 1799, 0.79, 10.0)])
def test_shipped_drive_cycles_have_their_published_duration_length_and_top_speed(
        name, duration_s, length_km, top_kmh):
    p = load_profile(name)
    dt = [b - a for a, b in zip(p.t_s, p.t_s[1:])]
    assert set(dt) == {1.0} and p.t_s[0] == 0.0
    assert p.duration_s == duration_s  # standstills included: a lost second shows here
    distance_km = sum(v * 1.0 for v in p.speed_mps[:-1]) / 1000.0
    assert distance_km == pytest.approx(length_km, rel=0.002)
    assert max(p.speed_mps) * 3.6 == pytest.approx(top_kmh, rel=0.001)


def test_a_cycle_faster_than_the_vehicle_is_clipped_and_the_scenario_says_so(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nprofile = "udds"\n')
    s = load_scenario(str(path))
    top = s.tree.firmware.speed_limit_mps - s.tree.firmware.target_limit_margin_mps
    assert max(s.profile.speed_mps) == pytest.approx(top)
    assert "udds peaks at 91.3 km/h" in s.profile_fit and "clipped" in s.profile_fit
    raw = load_profile("udds")
    rows = dict(zip(s.profile.t_s, s.profile.speed_mps))
    assert all(rows[t] == min(v, top) for t, v in zip(raw.t_s, raw.speed_mps))


def test_a_sparse_profile_is_clipped_between_its_rows_not_only_at_them(tmp_path):
    """Rows 0 -> 15 m/s -> 0 over 40 s on the scooter (24.8 km/h limit): clipped, the ride
    holds the limit for the ~20 s the note says (the rows alone clipped gave the same
    scaled-down ramp as cycle_fit = "scale", at the limit for no time at all)."""
    from plant.profile import SpeedProfile

    (tmp_path / "p.csv").write_text("t_s,speed_mps,grade_pct\n0,0,0\n3,0,0\n20,15,4\n40,0,0\n")
    (tmp_path / "p.toml").write_text('name = "p"\nprofile = "p.csv"\n')
    s = load_scenario(str(tmp_path / "p.toml"))
    top = s.tree.firmware.speed_limit_mps - s.tree.firmware.target_limit_margin_mps
    raw = SpeedProfile(*load_profile(str(tmp_path / "p.csv"))[1:])
    ride = SpeedProfile(s.profile.t_s, s.profile.speed_mps, s.profile.grade_pct)
    for k in range(401):
        t = k * 0.1
        assert ride.speed_at(t) == pytest.approx(min(raw.speed_at(t), top), abs=1e-9), t
    for t, g in zip(raw.t_s, raw.grade_pct):  # each row's grade where the clipped ride has it
        assert ride.grade_at(ride.distance_m[ride.t_s.index(t)]) == pytest.approx(g), t
    held = sum(0.1 for k in range(400) if ride.speed_at(k * 0.1) >= top - 1e-9)
    assert f"for about {held:.0f} s of 40 s" in s.profile_fit, s.profile_fit


def test_a_cycle_can_be_scaled_instead(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nprofile = "udds"\ncycle_fit = "scale"\n')
    s = load_scenario(str(path))
    raw = load_profile("udds")
    factor = max(s.profile.speed_mps) / max(raw.speed_mps)
    assert all(v == pytest.approx(r * factor) for v, r in zip(s.profile.speed_mps, raw.speed_mps))
    assert "scaled by" in s.profile_fit


def test_a_profile_within_the_vehicle_is_left_alone():
    s = load_scenario("m365-urban")
    assert s.profile_fit == "" and s.profile == load_profile("m365-urban")


def _hill_csv(tmp_path, rise_m=20.0, climb_s=100, name="hill.csv"):
    # 3 s standing (the firmware's throttle interlock), then 5 m/s for climb_s over 5 m each
    # second, rising rise_m on an even slope, with a start and a stop ramp on the flat.
    lines = ["t_s,speed_mps,altitude_m", "0,0,0"]
    z = 0.0
    end = climb_s + 23
    for t in range(3, end + 1):
        v = min(5.0, (t - 3) * 0.5, max(0.0, (end - t) * 0.5))
        if 13 < t <= 13 + climb_s:
            z = rise_m * (t - 13) / climb_s
        lines.append(f"{t},{v:g},{z:.6f}")
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_profile_csv_with_altitude_becomes_the_grade_of_the_road_it_covers(tmp_path):
    import math

    prof = load_profile(str(_hill_csv(tmp_path)))
    assert max(prof.grade_pct) == pytest.approx(4.0, rel=0.01)  # 20 m over 500 m
    assert prof.grade_pct[0] == 0.0 and prof.grade_pct[-1] == 0.0
    # climbing the profile's road (grade interpolated linearly between points, as the plant
    # does; an altitude profile's grade is held over each segment) rises 20 m
    rise = 0.0
    for i in range(len(prof.t_s) - 1):
        ds = 0.5 * (prof.speed_mps[i] + prof.speed_mps[i + 1]) * (prof.t_s[i + 1] - prof.t_s[i])
        g = 0.5 * (prof.grade_pct[i] + prof.grade_pct[i + 1]) / 100.0
        rise += ds * math.sin(math.atan(g))
    assert rise == pytest.approx(20.0, rel=0.01)


@pytest.mark.parametrize("rows,fragment", [
    (["0,0,0", "1,0,1"], "climbs while standing still"),
    (["0,1,0", "1,1,5"], "climbs by 5 m over 1 m"),
])
def test_impossible_altitude_names_line_and_field(tmp_path, rows, fragment):
    path = tmp_path / "bad.csv"
    path.write_text("t_s,speed_mps,altitude_m\n" + "\n".join(rows) + "\n")
    with pytest.raises(UserError) as err:
        load_profile(str(path))
    assert f"{path}:3" in str(err.value) and "altitude_m" in str(err.value)
    assert fragment in str(err.value)


def test_a_ride_on_an_altitude_profile_books_the_climb_as_potential_energy(descent_ride):
    # The descent ride below (up 2 m at the profile test's 4 % grade, down 1 m): its own 43 s
    # ride of one 4 m climb is not needed, the booking is per metre climbed either way.
    summary, printed = descent_ride
    mass = 14.0 + 75.0  # m365-bench with its rider
    climbed_wh = mass * 9.81 * 1.0 / 3600.0
    assert summary["energy_flows_wh"]["potential_gain"] == pytest.approx(climbed_wh, rel=0.05)
    assert summary["energy_balance_error_pct"] <= 0.1
    assert "potential gain" in printed


def _road_altitudes(prof, start_m):
    """The road's altitude at each of ``prof``'s times: the plant's grade (``SpeedProfile``,
    looked up by distance as the plant does) climbed along the road up to the distance the
    profile travels to that time."""
    import math

    from plant.profile import SpeedProfile

    road = SpeedProfile(prof.t_s, prof.speed_mps, prof.grade_pct)
    z, x, dx, heights = start_m, 0.0, 1e-3, [start_m]
    for end in road.distance_m[1:]:
        while x < end - 1e-9:
            step = min(dx, end - x)
            z += step * math.sin(math.atan(road.grade_at(x + 0.5 * step) / 100.0))
            x += step
        heights.append(z)
    return dict(zip(road.t_s, heights))


# A user's ride: flat until 14 s, then up 2 m and down 1 m; the climb came out 1.2 m, the road
# rising from 8 s (each point had the grade of both its segments, interpolated between points).
_ALTITUDES = "t_s,speed_mps,altitude_m\n0,0,100\n2,0,100\n8,5,100\n14,5,100\n24,5,102\n30,0,101\n"


def test_an_altitude_profile_reproduces_its_altitudes_at_every_row(tmp_path):
    path = tmp_path / "alt.csv"
    path.write_text(_ALTITUDES)
    road = _road_altitudes(load_profile(str(path)), 100.0)
    for row in _ALTITUDES.splitlines()[1:]:
        t, _, z = (float(x) for x in row.split(","))
        assert road[t] == pytest.approx(z, abs=1e-6), t


def _ride_profile(tmp_path, rows, *sets, vehicle="m365-bench"):
    """The summary of a sil ride on ``vehicle`` (no run.png) along a profile CSV of ``rows``,
    with ``sets`` (``NAME=VALUE``) as --set."""
    import json

    from hil.cli import main

    (tmp_path / "alt.csv").write_text(rows)
    (tmp_path / "alt.toml").write_text(f'name = "alt"\nvehicle = "{vehicle}"\n'
                                       'profile = "alt.csv"\n')
    out = tmp_path / "out"
    args = ["sil", "--scenario", str(tmp_path / "alt.toml"), "--out", str(out), "--no-progress",
            "--no-plot"]
    for assignment in sets:
        args += ["--set", assignment]
    assert main(args) == 0
    return json.loads((out / "summary.json").read_text())


# Down 1 m while slowing from 5 m/s to a stop over 20 s, after 2 m up at 4 %.
_DESCENT = "t_s,speed_mps,altitude_m\n0,0,100\n3,0,100\n13,5,100\n23,5,100\n33,5,102\n53,0,101\n"


@pytest.fixture(scope="module")
def descent_ride(tmp_path_factory):
    """(summary, printed): the sil ride along ``_DESCENT`` (a rider that follows it closely) and
    what ``regen-hil sil`` printed; shared by the tests that book its potential energy."""
    import contextlib
    import io

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        summary = _ride_profile(tmp_path_factory.mktemp("descent"), _DESCENT)
    return summary, printed.getvalue()


def test_a_rider_lagging_an_altitude_profile_still_ends_at_its_altitude(tmp_path):
    # Up 1 m over 100 m at 5 m/s, flat before and after; a slack rider (low gains) trails the
    # target by metres. Looked up by time, the grade put the climb where the target was: 9 %
    # too much potential energy.
    summary = _ride_profile(tmp_path, "t_s,speed_mps,altitude_m\n0,0,100\n3,0,100\n13,5,100\n"
                                      "23,5,100\n43,5,101\n53,5,101\n63,0,101\n",
                            "plant.rider.kp_per_mps=0.1", "plant.rider.ki_per_m=0.02")
    assert summary["speed_mean_abs_err_mps"] > 0.5  # it did lag
    assert summary["distance_m"] > 175.0  # past the climb's end
    mass = 14.0 + 75.0  # m365-bench with its rider
    assert summary["energy_flows_wh"]["potential_gain"] == pytest.approx(
        mass * 9.81 * 1.0 / 3600.0, rel=0.01)


def test_a_profile_too_fast_for_the_vehicle_keeps_its_road_clipped(tmp_path):
    # Up 5 m over 100 m at 10 m/s, then flat: the m365 clips it to its 6.67 m/s limit. The road
    # was laid out by the clipped target, a 66.7 m climb of 3.3 m: the hill shrank with the
    # vehicle's top speed. The rider passes the climb's end (120 m) and should stand 5 m up.
    summary = _ride_profile(tmp_path, "t_s,speed_mps,altitude_m\n0,0,100\n3,0,100\n"
                                      "5,10,100\n15,10,105\n30,10,105\n", vehicle="m365")
    assert summary["profile_fit"]  # it was clipped
    assert summary["distance_m"] > 125.0
    mass = 14.0 + 75.0  # m365 with its rider
    assert summary["energy_flows_wh"]["potential_gain"] == pytest.approx(
        mass * 9.81 * 5.0 / 3600.0, rel=0.01)


def test_a_profile_scaled_to_the_vehicle_keeps_its_road(tmp_path):
    # Up 20 m over 400 m at 40 m/s, then flat, on ev-speed-pi (116 km/h): scaled by 0.806 the
    # road shrank with the speeds, a 16.1 m climb. The car passes the climb's end (600 m).
    import json

    from hil.cli import main

    (tmp_path / "fast.csv").write_text("t_s,speed_mps,altitude_m\n0,0,0\n10,40,0\n20,40,20\n"
                                       "30,40,20\n40,0,20\n")
    (tmp_path / "fast.toml").write_text('name = "fast"\nvehicle = "ev-speed-pi"\n'
                                        'profile = "fast.csv"\ncycle_fit = "scale"\n')
    out = tmp_path / "out"
    assert main(["sil", "--scenario", str(tmp_path / "fast.toml"), "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert "scaled" in summary["profile_fit"] and summary["distance_m"] > 700.0
    assert summary["energy_flows_wh"]["potential"] == pytest.approx(
        1000.0 * 9.81 * 20.0 / 3600.0, rel=0.01)


def test_a_ride_on_an_altitude_profile_gains_m_g_delta_h(descent_ride):
    # Down 1 m while slowing from 5 m/s to a stop over 20 s (a rider that follows it closely):
    # the climb came out 1.25 m, 25 % too much potential energy.
    summary, _ = descent_ride
    mass = 14.0 + 75.0  # m365-bench with its rider
    assert summary["energy_flows_wh"]["potential_gain"] == pytest.approx(
        mass * 9.81 * 1.0 / 3600.0, rel=0.05)


def test_the_readme_scenario_example_loads_as_documented(tmp_path):
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme.split("## Scenarios and vehicles", 1)[1]
    example = re.search(r"```toml\n(.*?)```", section, flags=re.S).group(1)
    path = tmp_path / "example.toml"
    path.write_text(example)
    s = load_scenario(str(path))
    assert s.name == "m365-urban-strong" and s.vehicle == "m365-bench" and s.seed == 1
    assert s.profile is not None and s.tree.firmware.kers_level == "strong"
    # the commented alternatives load too: the target-speed options, then phases for the profile
    lines = example.splitlines()
    options = [ln[2:] if ln.startswith(("# target_speed", "# cycle_fit")) else ln for ln in lines]
    path.write_text("\n".join(options) + "\n")
    s = load_scenario(str(path))
    assert s.target_speed and s.profile is not None
    start = next(i for i, ln in enumerate(lines) if ln.startswith("# [[phase]]"))
    end = next(i for i, ln in enumerate(lines) if ln.startswith("[set]"))
    phased = [ln for ln in lines[:start] if not ln.startswith(("profile", " "))]
    phased += [ln[2:] for ln in lines[start:end]] + lines[end:]
    path.write_text("\n".join(phased) + "\n")
    s = load_scenario(str(path))
    assert s.profile is None and len(s.phases) == 1 and s.phases[0].throttle == 1.0
    assert s.duration_s == 50.0


def test_set_takes_quoted_dotted_names_bare_dotted_keys_and_subtables(tmp_path):
    """TOML's own ways of writing a dotted name all work in [set], as in a vehicle file; an
    error names the line of the value, whichever way it was written."""
    forms = {
        "quoted": '[set]\n"firmware.kers_level" = "strong"\n"plant.battery.initial_soc_pct" = 50.0\n',
        "bare": '[set]\nfirmware.kers_level = "strong"\nplant.battery.initial_soc_pct = 50.0\n',
        "tables": '[set.firmware]\nkers_level = "strong"\n[set.plant.battery]\n'
                  'initial_soc_pct = 50.0\n',
    }
    for form, body in forms.items():
        path = tmp_path / f"{form}.toml"
        path.write_text('name = "x"\nprofile = "m365-urban"\n' + body)
        tree = load_scenario(str(path)).tree
        assert (tree.firmware.kers_level, tree.plant.battery.initial_soc_pct) == ("strong", 50.0)
        bad = tmp_path / f"{form}-bad.toml"
        text = 'name = "x"\nprofile = "m365-urban"\n' + body.replace("50.0", "500.0")
        bad.write_text(text)
        line = next(n for n, t in enumerate(text.splitlines(), 1) if "500.0" in t)
        with pytest.raises(UserError, match=rf"{form}-bad.toml:{line}: plant.battery."
                                            "initial_soc_pct must be within 0..100"):
            load_scenario(str(bad))


@pytest.mark.parametrize("body, line, fragment", [
    # A commented-out [[phase]] (as the README's examples have) is not a phase.
    ('# Each [[phase]] holds the levers:\n# [[phase]]\n[[phase]]\nduration_s = 2\n'
     '[[phase]]\nduration_s = 2\nthrottle = 1.5\n', 8, "[[phase]] 2: field throttle"),
    ('phase = [{duration_s = 2, throttle = 1.5}]\n', 2, "[[phase]] 1: field throttle"),
    ('phase = [1, 2]\n', 2, "[[phase]] 1: must be a table"),
    # A misspelt key is named at its own line, not at its [[phase]] header's.
    ('[[phase]]\nduration_s = 2\n\n[[phase]]\nduration_s = 3\nthrotle = 1.0\n', 7,
     "[[phase]] 2: unknown field 'throtle'"),
    ('[[phase]]\nduration_s = 3\n"thr(ottle" = 1.0\n', 4, "unknown field 'thr(ottle'"),
])
def test_phase_errors_name_the_line_of_the_phase(tmp_path, body, line, fragment):
    path = tmp_path / "p.toml"
    path.write_text('name = "p"\n' + body)
    with pytest.raises(UserError) as err:
        load_scenario(str(path))
    assert str(err.value).startswith(f"{path}:{line}: ") and fragment in str(err.value)


@pytest.mark.parametrize("key, fragment", [
    ("throttel = 0.5", "unknown field 'throttel' (did you mean throttle? a phase has "
     "duration_s, throttle, brake and grade_pct)"),
    ("start_s = 0", "unknown field 'start_s' (phases run one after another, each for its "
     "duration_s"),
    # TOML puts a key written below a [[phase]] header in that phase's table
    ('vehicle = "m365"', "unknown field 'vehicle' (vehicle is the scenario's: move it above "
     "the first [[phase]]"),
])
def test_an_unknown_phase_field_says_what_it_likely_meant(tmp_path, key, fragment):
    path = tmp_path / "p.toml"
    path.write_text(f'name = "p"\n[[phase]]\nduration_s = 5\n{key}\n')
    with pytest.raises(UserError) as err:
        load_scenario(str(path))
    assert err.value.where == f"{path}:4" and fragment in str(err.value)


@pytest.mark.parametrize("name", [
    "plant.vehicle.rolling_resistance", "plant.vehicle.drag_area_m2",
    "plant.vehicle.air_density_kgpm3", "plant.vehicle.gravity_mps2",
    "plant.inverter.phase_current_limit_a", "plant.bank.dcdc_current_limit_a",
    "plant.sensors.acs712_sensitivity_vpa", "plant.friction_brake.tau_s"])
def test_a_negative_physical_magnitude_is_refused_naming_it(name):
    with pytest.raises(UserError, match=rf"--set {name}=-1: {name} must be >= 0"):
        load_scenario("m365-urban", (f"{name}=-1",))


def test_every_plant_number_of_every_preset_is_checked_and_only_pacejka_e_may_be_negative():
    from plant.config import SIGNED, _numbers

    for vehicle in builtin_names("vehicles"):
        _, tree = load_vehicle(vehicle)
        names = {n for n, _ in _numbers(tree.plant)}
        assert SIGNED <= names and len(names) > 100
    # (on the Pacejka tyre, the only model that reads E)
    pacejka = ("plant.tyre.model=pacejka", "plant.tyre.pacejka_e=-0.5")
    assert load_scenario("ev-throttle-brake", pacejka).tree.plant.tyre.pacejka_e == -0.5


def test_a_study_plant_is_not_held_to_the_control_period_but_the_scooter_plant_is():
    with pytest.raises(UserError, match="plant.step_s 0.0015 s does not divide "
                                        "firmware.control_period_s 0.002 s"):
        load_scenario("m365-urban", ("plant.step_s=0.0015",))
    assert load_scenario("m365-urban", ("plant.step_s=0.0005",)).tree.plant.step_s == 0.0005
    assert load_scenario("ev-throttle-brake").tree.plant.step_s == 0.005  # its laws per step


def test_params_refuses_a_vehicle_no_ride_would_accept(tmp_path, capsys):
    from hil.cli import main

    bad = tmp_path / "v.toml"
    bad.write_text('name = "v"\n[plant.battery]\ncapacity_ah = -6.0\n')
    assert main(["params", str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip() == (f"regen-hil: error: {bad}:3: plant.battery.capacity_ah "
                                    "must be > 0, got -6.0")


@pytest.mark.parametrize("where, body, header", [
    ("vehicle", "[plant.batery]\n", "plant.batery"),
    ("scenario", 'profile = "m365-urban"\n[set.plant.batery]\n', "set.plant.batery"),
])
def test_an_empty_misspelled_section_is_an_error_not_silently_nothing(tmp_path, where, body,
                                                                      header):
    path = tmp_path / "x.toml"
    path.write_text('name = "x"\n' + body)
    load = load_vehicle if where == "vehicle" else load_scenario
    with pytest.raises(UserError, match=rf"x.toml:\d: unknown section \[{header}\]"):
        load(str(path))
    path.write_text('name = "x"\n' + body.replace("batery", "battery"))
    load(str(path))  # an empty section of a real name sets nothing, and that is fine


@pytest.mark.parametrize("name,overrides", [
    ("m365-urban", ("plant.tyre_slip.enabled=true",)), ("gokart-coast-regen", ())])
def test_a_scooter_ride_reads_none_of_the_sections_its_overrides_refuse(monkeypatch, name,
                                                                       overrides):
    """plant.config.SCOOTER_UNUSED is what `--set` refuses for a scooter-layout ride: a ride
    (with tyre slip on, too) must never read any of those sections."""
    import plant.scooter
    from hil import sweep
    from plant.config import SCOOTER_UNUSED, PlantConfig

    read: set[str] = set()

    class Traced(PlantConfig):
        __slots__ = ()

        def __getattribute__(self, attr):  # type: ignore[no-untyped-def]
            if attr in PlantConfig._fields:
                read.add(attr)
            return super().__getattribute__(attr)

    checked = plant.scooter.validate
    monkeypatch.setattr(plant.scooter, "validate", lambda c: checked(PlantConfig(*c)))
    build = plant.scooter.Scooter.__init__
    monkeypatch.setattr(plant.scooter.Scooter, "__init__",
                        lambda self, config, seed: build(self, Traced(*config), seed))
    sweep.ride_scenario(load_scenario(name, overrides, duration_s=5.0))
    assert {"battery", "motor", "vehicle"} <= read  # the tracing sees what is read
    assert not read & set(SCOOTER_UNUSED)


# A profile a study car can follow within seconds: up a grade to 12 m/s, down one, braking
# to a stop (so the speed loop drives, holds and regenerates, and the friction brake works).
SHORT_PROFILE = "t_s,speed_mps,grade_pct\n0,0,0\n8,12,2\n14,12,-1\n22,0,0\n24,0,0\n"
SW_ALWAYS = {"plant.axles.cg_to_front_m", "plant.axles.cg_to_rear_m", "plant.axles.cg_height_m",
             "plant.axles.track_m", "plant.drivetrain.damping_nm_per_radps",
             "plant.drivetrain.max_torque_nm", "plant.drivetrain.max_power_w",
             "plant.drivetrain.motor_efficiency",
             "plant.study.coast_mode", "plant.study.coast_low_decel_mps2",
             "plant.study.coast_high_decel_mps2", "plant.study.hydraulic_front_ratio"}
SLIP = {"plant.study.target_slip", "plant.study.slip_kp_nm", "plant.study.slip_ki_nm_per_s"}
SPEED_LOOP = {"plant.study.speed_kp_nm_per_mps", "plant.study.speed_ki_nm_per_m"}
CV = {"plant.battery.constant_ocv_v", "plant.battery.internal_resistance_ohm",
      "plant.battery.soc_by"}
AWD_ALWAYS = {"plant.vehicle.wheel_inertia_kgm2", "plant.axles.track_m", "plant.battery.model",
              "plant.battery.internal_resistance_ohm", "plant.battery.soc_by",
              "plant.drivetrain.damping_nm_per_radps", "plant.drivetrain.boost_max_ratio",
              "plant.study.brake_slip_control"} | SLIP | SPEED_LOOP

SCOOTER_ALWAYS = {"plant.drivetrain.max_torque_nm", "plant.drivetrain.boost_max_ratio"}
RIDER = {f"plant.rider.{f}" for f in ("kp_per_mps", "ki_per_m", "dead_zone",
                                      "notice_speed_error_mps", "settle_speed_error_mps")}
SPLIT_OWN = {f"firmware.{f}" for f in (
    "dcdc_current_limit_a", "dcdc_charge_taper_v", "dcdc_discharge_taper_v",
    "dcdc_assist_threshold_a", "lowpass_tau_s", "soe_gain_a_per_v", "soe_regen_efficiency",
    "soe_recharge_a", "bank_capacitance_f", "bank_undervoltage_v")}  # the passive split's none


@pytest.mark.parametrize("ref,overrides,duration_s,refused_too,read_too", [
    # [[phase]] rides: the slip controller off (ev) and on (hev, and ev switched on)
    ("ev-throttle-brake", (), 12.0, SW_ALWAYS | SLIP | SPEED_LOOP | {"plant.dc_machine.supply_v"},
     CV),
    ("ev-throttle-brake", ("plant.study.brake_slip_control=true",), 12.0,
     SW_ALWAYS | SPEED_LOOP, SLIP),
    ("ev-throttle-brake", ("plant.tyre.model=pacejka",), 4.0, {"plant.tyre.surface"},
     {"plant.tyre.pacejka_b", "plant.tyre.pacejka_e"}),
    ("ev-iswara-throttle-brake", (), 12.0, SW_ALWAYS | {"plant.tyre.pacejka_b"},
     {"plant.tyre.surface"}),
    ("hev-coast-brake", (), 6.0, SW_ALWAYS | SPEED_LOOP | CV, SLIP | {"plant.dc_machine.supply_v"}),
    ("hev-coast-brake", ("plant.study.brake_slip_control=false",), 6.0, SLIP, set()),
    ("hev-coast-brake", ("plant.battery.model=constant_voltage",), 6.0,
     {"plant.dc_machine.supply_v"}, CV),
    ("awd-throttle-coast", (), 32.0, AWD_ALWAYS | {"plant.study.coast_low_decel_mps2"},
     {"plant.study.coast_high_decel_mps2", "plant.axles.cg_height_m",
      "plant.study.hydraulic_front_ratio", "plant.drivetrain.motor_efficiency"}),
    ("awd-throttle-coast", ("plant.study.coast_mode=LOW",), 32.0,
     {"plant.study.coast_high_decel_mps2"}, {"plant.study.coast_low_decel_mps2"}),
    # profile rides (the slip controller off: a profile on a slip-controlled preset is refused)
    ("profile:ev-speed-pi", (), 24.0, SW_ALWAYS | SLIP | {"plant.dc_machine.supply_v"},
     SPEED_LOOP | CV),
    ("profile:ev-speed-pi", ("plant.battery.model=ecm",), 24.0, SW_ALWAYS | SLIP | CV,
     SPEED_LOOP | {"plant.dc_machine.supply_v"}),
    ("profile:awd-regen", (), 24.0, AWD_ALWAYS | {"plant.study.coast_low_decel_mps2"},
     {"plant.study.coast_high_decel_mps2", "plant.axles.cg_to_front_m"}),
    ("gokart-coast-brake", (), 4.0, SCOOTER_ALWAYS | RIDER | {"firmware.kers_level"},
     {"plant.drivetrain.max_power_w", "firmware.coast_fraction_min_speed_mps"}),
    ("m365-coast", (), 4.0, SCOOTER_ALWAYS | RIDER, set()),
    ("m365-coast", ("plant.bank.enabled=false",), 4.0, {"plant.bank.cell_capacitance_f"}, set()),
    ("m365-urban", (), 4.0, SCOOTER_ALWAYS | {"firmware.coast_fraction",
                                              "firmware.coast_decel_level"} | SPLIT_OWN,
     {"plant.drivetrain.gear_ratio", "firmware.kers_level"} | RIDER),
    # each split strategy reads its own parameters alone (firmware.split.READS)
    ("m365-urban", ("firmware.split_mode=switched",), 4.0,
     SPLIT_OWN - {"firmware.dcdc_assist_threshold_a", "firmware.bank_undervoltage_v"},
     {"firmware.dcdc_assist_threshold_a", "firmware.bank_undervoltage_v"}),
    ("m365-urban", ("firmware.split_mode=lowpass", "plant.bank.coupling=dcdc"), 4.0,
     {"firmware.dcdc_assist_threshold_a", "firmware.soe_recharge_a",
      "firmware.bank_capacitance_f"},
     {"firmware.lowpass_tau_s", "firmware.dcdc_current_limit_a",
      "firmware.dcdc_discharge_taper_v"}),
    ("m365-urban", ("firmware.split_mode=soe_target", "plant.bank.coupling=dcdc"), 4.0,
     {"firmware.lowpass_tau_s"}, SPLIT_OWN - {"firmware.lowpass_tau_s"}),
    ("m365-target-speed", (), 4.0, SCOOTER_ALWAYS, RIDER)])
def test_no_ride_reads_a_parameter_its_overrides_refuse(monkeypatch, tmp_path, ref, overrides,
                                                        duration_s, refused_too, read_too):
    """What `--set` refuses as unread (hil.scenario._unread: firmware.* and the scooter's parts
    on a study layout, the other layout's and the other battery or tyre model's parameters, the
    slip controller without study.brake_slip_control, the speed loop on a [[phase]] ride, ...)
    is never read by a ride: every config record's fields are traced while the scenario loads
    (a profile is fitted to the car's top speed) and rides, the checks and _unread's own look
    at the tree aside. ``refused_too`` must be among the refused (the rules this case proves),
    ``read_too`` among what the ride reads (the conditions under which they are accepted)."""
    import sys

    import firmware.config as fc
    import plant.config as pc
    from hil import harness
    from hil.scenario import _unread

    if ref.startswith("profile:"):
        (tmp_path / "p.csv").write_text(SHORT_PROFILE)
        (tmp_path / "p.toml").write_text(f'name = "p"\nvehicle = "{ref[8:]}"\n'
                                         'profile = "p.csv"\n')
        ref = str(tmp_path / "p.toml")
    records = {fc.FirmwareConfig: "firmware"}
    plant = pc.PlantConfig()
    records.update({type(getattr(plant, f)): f"plant.{f}" for f in pc.PlantConfig._fields
                    if hasattr(getattr(plant, f), "_fields")})
    read: set[str] = set()
    judges = ("_unread", "_single_wheel_unread", "_refuse_unread")
    for cls, prefix in records.items():
        for i, field in enumerate(cls._fields):
            def getter(self, i=i, name=f"{prefix}.{field}"):  # type: ignore[no-untyped-def]
                code = sys._getframe(1).f_code
                if not code.co_filename.endswith(("config.py", "params.py")) and \
                        code.co_name not in judges:  # the checks read all
                    read.add(name)
                return tuple.__getitem__(self, i)
            monkeypatch.setattr(cls, field, property(getter))
    scenario = load_scenario(ref, overrides, duration_s=duration_s)
    out = tmp_path / "out"
    out.mkdir()
    harness.ride_sil(scenario, harness.plan_sil(scenario, None), out)
    assert len(read) > 15  # the tracing sees the ride's reads
    profile = scenario.profile is not None
    refused = {p.name for p in iter_params(scenario.tree)
               if _unread(scenario.tree, p.name.split("."), profile) is not None}
    assert not refused & read, sorted(refused & read)
    assert refused_too <= refused
    assert read_too <= read


SW = "a single_wheel-layout ride does not read it"
AWD = "a two_axle-layout ride does not read it"
SLIP_OFF = "read only with plant.study.brake_slip_control = true"
ON_PROFILE = "read only on a profile ride (the EV study's PI speed loop follows the profile)"


@pytest.mark.parametrize("ref,assignment,message", [
    # ev-speed-pi, [[phase]] levers: the AWD study's switches, the HEV slip controller (off),
    # the speed loop (a profile ride's), the two_axle car's geometry and motor efficiency
    ("ev-throttle-brake", "plant.study.coast_mode=LOW",
     f"{SW} (the two_axle AWD study's coast regeneration)"),
    ("ev-throttle-brake", "plant.study.target_slip=0.2", SLIP_OFF),
    ("ev-throttle-brake", "plant.study.slip_kp_nm=500", SLIP_OFF),
    ("ev-throttle-brake", "plant.study.speed_kp_nm_per_mps=100", ON_PROFILE),
    ("ev-throttle-brake", "plant.study.hydraulic_front_ratio=0.5",
     f"{SW} (the two_axle AWD study's front/rear friction split)"),
    ("ev-throttle-brake", "plant.study.coast_high_decel_mps2=2",
     f"{SW} (the two_axle AWD study's coast regeneration)"),
    ("ev-throttle-brake", "plant.axles.cg_height_m=1", f"{SW} (the two_axle car's axle geometry "
     "for curve I"),
    ("ev-throttle-brake", "plant.drivetrain.motor_efficiency=0.8", f"{SW} (the two_axle car's "
     "and the scooter's motor loss"),
    ("ev-throttle-brake", "plant.dc_machine.supply_v=300", "read only with a plant.battery.model "
     "other than 'constant_voltage'"),
    ("ev-throttle-brake", "plant.tyre.pacejka_d=0.8", "read only with plant.tyre.model = "
     "'pacejka': the tyre is 'burckhardt'"),
    # ev-speed-pi on a profile: its constant-voltage battery, no slip controller
    ("profile:ev-speed-pi", "plant.dc_machine.supply_v=300", "read only with a "
     "plant.battery.model other than 'constant_voltage' (a stiff supply at this voltage)"),
    ("profile:ev-speed-pi", "plant.study.target_slip=0.2", "read only on a [[phase]] ride with "
     "plant.study.brake_slip_control = true"),
    # hev-brake: its battery is a stiff supply at dc_machine.supply_v (model ecm)
    ("hev-coast-brake", "plant.battery.constant_ocv_v=300", "read only with plant.battery.model "
     "= 'constant_voltage': with 'ecm' a single_wheel-layout ride's battery is a stiff supply at "
     "plant.dc_machine.supply_v"),
    ("hev-coast-brake", "plant.battery.internal_resistance_ohm=0.2", "read only with "
     "plant.battery.model = 'constant_voltage'"),
    ("hev-coast-brake", "plant.study.coast_mode=LOW", SW),
    ("hev-coast-brake", "plant.study.speed_kp_nm_per_mps=100", ON_PROFILE),
    # awd-regen: rigid wheels, no slip controller or speed loop, one coast mode at a time
    ("awd-throttle-coast", "plant.study.target_slip=0.2", f"{AWD} (the single_wheel HEV study's "
     "slip control"),
    ("awd-throttle-coast", "plant.study.speed_kp_nm_per_mps=100", f"{AWD} (the single_wheel EV "
     "study's PI speed loop"),
    ("awd-throttle-coast", "plant.vehicle.wheel_inertia_kgm2=2", f"{AWD} (the single_wheel "
     "layout's: the two_axle car's wheels are rigid"),
    ("awd-throttle-coast", "plant.drivetrain.damping_nm_per_radps=0.1", f"{AWD} (the scooter "
     "layout's motor-shaft damping)"),
    ("awd-throttle-coast", "plant.battery.model=ecm", f"{AWD} (its battery is always a stiff "
     "constant-voltage source"),
    ("awd-throttle-coast", "plant.study.coast_low_decel_mps2=0.3", "read only with "
     "plant.study.coast_mode = 'LOW' (this ride's mode is 'HIGH'"),
    ("profile:awd-regen", "plant.study.speed_ki_nm_per_m=10", AWD),
])
def test_a_study_parameter_its_ride_never_reads_is_a_one_line_error(tmp_path, ref, assignment,
                                                                    message):
    """Each of these was accepted and changed nothing (a sweep over it gave identical rows)."""
    if ref.startswith("profile:"):
        (tmp_path / "p.toml").write_text(f'name = "p"\nvehicle = "{ref[8:]}"\nprofile = "udds"\n')
        ref = str(tmp_path / "p.toml")
    name = assignment.split("=")[0]
    with pytest.raises(UserError) as err:
        load_scenario(ref, (assignment,))
    text = str(err.value)
    assert text.startswith(f"--set {assignment}: {name}: {message}") and "\n" not in text, text


RIDER_OFF = ("read only on a profile ride (the rider who follows the profile, on a target_speed "
             "ride too): a [[phase]] ride's levers are open-loop")


def test_a_scooter_phase_ride_refuses_the_profile_riders_parameters(tmp_path):
    """A [[phase]] ride plays its levers (PhaseRider); plant.rider is the profile follower's
    (SpeedFollower): set on a phase ride it rode with exit 0, as if applied."""
    path = tmp_path / "s.toml"
    path.write_text('[[phase]]\nduration_s = 2\n[set]\n"plant.rider.notice_speed_error_mps" = 0.2\n')
    with pytest.raises(UserError) as err:
        load_scenario(str(path))
    assert str(err.value) == f"{path}:4: plant.rider.notice_speed_error_mps: {RIDER_OFF}"
    with pytest.raises(UserError) as err:
        load_scenario("m365-coast", ("plant.rider.kp_per_mps=2",))
    assert str(err.value) == f"--set plant.rider.kp_per_mps=2: plant.rider.kp_per_mps: {RIDER_OFF}"
    # a profile ride reads them, a target_speed one too (its rider brakes where regen cannot)
    for ref in ("m365-urban", "m365-target-speed", "m365-kick-scooter"):
        assert load_scenario(ref, ("plant.rider.kp_per_mps=2",)).tree.plant.rider.kp_per_mps == 2


@pytest.mark.parametrize("ref,overrides", [
    ("ev-throttle-brake", ("plant.study.brake_slip_control=true", "plant.study.target_slip=0.2")),
    ("profile:ev-speed-pi", ("plant.study.speed_kp_nm_per_mps=500",)),
    ("hev-coast-brake", ("plant.battery.model=constant_voltage",
                         "plant.battery.constant_ocv_v=300")),
    ("hev-coast-brake", ("plant.dc_machine.supply_v=250", "plant.study.target_slip=0.05")),
    ("ev-throttle-brake", ("plant.tyre.model=pacejka", "plant.tyre.pacejka_d=0.8")),
    ("awd-throttle-coast", ("plant.study.coast_mode=LOW", "plant.study.coast_low_decel_mps2=0.3")),
    ("awd-throttle-coast", ("plant.axles.cg_height_m=0.5",
                            "plant.drivetrain.motor_efficiency=0.8")),
])
def test_a_conditional_study_parameter_is_accepted_where_its_ride_reads_it(tmp_path, ref,
                                                                           overrides):
    if ref.startswith("profile:"):
        (tmp_path / "p.toml").write_text(f'name = "p"\nvehicle = "{ref[8:]}"\nprofile = "udds"\n')
        ref = str(tmp_path / "p.toml")
    values = {p.name: p.value for p in iter_params(load_scenario(ref, overrides).tree)}
    for item in overrides:
        name, value = item.split("=")
        got = values[name]
        if isinstance(got, bool):
            got = str(got).lower()
        assert got == (value if isinstance(got, str) else float(value))


def test_a_presets_own_unread_values_are_never_refused_only_a_users(tmp_path):
    """ev-iswara sets its car's CG and track, awd-regen both coast decelerations, hev-brake its
    slip gains: the preset's own (and a vehicle file's) values load; the same set by [set] or
    --set is refused, at its line."""
    for scenario in builtin_names("scenarios"):
        load_scenario(scenario)
    (tmp_path / "v.toml").write_text('name = "v"\n[plant]\nlayout = "single_wheel"\n'
                                     '[plant.axles]\ncg_height_m = 0.7\n'
                                     '[plant.study]\ncoast_mode = "LOW"\n')
    (tmp_path / "s.toml").write_text('vehicle = "v.toml"\n[[phase]]\nduration_s = 1\n')
    assert load_scenario(str(tmp_path / "s.toml")).tree.plant.axles.cg_height_m == 0.7
    (tmp_path / "s.toml").write_text('vehicle = "ev-iswara"\n[[phase]]\nduration_s = 1\n'
                                     '[set]\n"plant.axles.cg_height_m" = 0.7\n')
    with pytest.raises(UserError) as err:
        load_scenario(str(tmp_path / "s.toml"))
    assert str(err.value).startswith(f"{tmp_path / 's.toml'}:5: plant.axles.cg_height_m: {SW}")


def test_sil_refuses_a_study_parameter_its_ride_never_reads_in_one_line(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "o"
    done = subprocess.run([sys.executable, "-m", "hil", "sil", "--scenario", "ev-throttle-brake",
                           "--set", "plant.study.coast_mode=LOW", "--out", str(out),
                           "--no-progress",
                           "--no-plot"], capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0] == ("regen-hil: error: --set plant.study.coast_mode=LOW: "
                        f"plant.study.coast_mode: {SW} (the two_axle AWD study's coast "
                        "regeneration)")
    assert done.stdout == "" and not out.exists() and list(tmp_path.iterdir()) == []


def test_a_clip_note_counts_the_time_above_the_top_speed_not_whole_segments(tmp_path):
    """A coarse CSV (3 rows) above ev-speed-pi's 116.9 km/h top speed only around its peak:
    linear between rows, 0 -> 40 m/s -> 0 over 40 s is above 32.48 m/s for 2 x 20 x
    (40 - 32.48) / 40 = 7.5 s (the note said 40 s of 40 s, every segment that touched it)."""
    from plant.top_speed import flat_top_speed_mps

    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n20,40\n40,0\n")
    (tmp_path / "p.toml").write_text('name = "p"\nvehicle = "ev-speed-pi"\nprofile = "p.csv"\n')
    s = load_scenario(str(tmp_path / "p.toml"))
    top = flat_top_speed_mps(s.tree)
    above = 2 * 20.0 * (40.0 - top) / 40.0
    assert f"clipped to it for about {above:.0f} s of 40 s" in s.profile_fit, s.profile_fit


def test_a_clip_note_counts_the_time_above_within_the_ride(tmp_path):
    """The same profile ridden for 20 s is above the top speed from 20 x 32.48 / 40 = 16.2 s
    to 20 s: about 4 s of 20 s (the note said the whole profile's 8 s of 40 s); ridden 60 s,
    the last speed (0) held adds nothing; ridden 10 s it is never clipped."""
    from plant.top_speed import flat_top_speed_mps

    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n20,40\n40,0\n")
    (tmp_path / "p.toml").write_text('name = "p"\nvehicle = "ev-speed-pi"\nprofile = "p.csv"\n')
    s = load_scenario(str(tmp_path / "p.toml"), duration_s=20.0)
    above = 20.0 * (40.0 - flat_top_speed_mps(s.tree)) / 40.0
    assert f"clipped to it for about {above:.0f} s of 20 s ridden" in s.profile_fit, s.profile_fit
    s = load_scenario(str(tmp_path / "p.toml"), duration_s=60.0)
    assert f"for about {2 * above:.0f} s of 60 s ridden" in s.profile_fit, s.profile_fit
    assert load_scenario(str(tmp_path / "p.toml"), duration_s=10.0).profile_fit == ""


@pytest.mark.parametrize("scenario, assignment, fragment", [
    ("hev-coast-brake", "plant.study.target_slip=2", "plant.study.target_slip must be in (0, 1)"),
    ("hev-coast-brake", "plant.study.target_slip=0", "plant.study.target_slip must be in (0, 1)"),
    ("hev-coast-brake", "plant.friction_brake.theta_radps=0", "theta_radps must be > 0"),
    ("hev-coast-brake", "plant.tyre.slip_eps_mps=0", "plant.tyre.slip_eps_mps must be > 0"),
    ("ev-throttle-brake", "plant.dc_machine.k_nm_per_a=0", "k_nm_per_a must be > 0"),
    ("ev-throttle-brake", "plant.dc_machine.kv_vs_per_rad=0.3", "must equal "
                                                               "plant.dc_machine.kv_vs_per_rad"),
    ("ev-throttle-brake", "plant.battery.energy_capacity_wh=0", "energy_capacity_wh must be > 0"),
    ("awd-throttle-coast", "plant.drivetrain.motor_efficiency=0", "motor_efficiency must be > 0"),
    ("awd-throttle-coast", "plant.drivetrain.motor_efficiency=1.5", "motor_efficiency must be <= 1"),
    ("awd-throttle-coast", "plant.battery.constant_ocv_v=0", "constant_ocv_v must be > 0"),
    ("gokart-coast-regen", "plant.battery.internal_resistance_ohm=0", "must be > 0 on the "
                                                                       "scooter layout"),
    ("m365-coast", "plant.sensors.adc_full_scale_v=0", "adc_full_scale_v must be > 0"),
    ("m365-coast", "plant.sensors.esp32_reference_v=0", "esp32_reference_v must be > 0"),
    ("m365-coast", "plant.bank.cell_leakage_resistance_ohm=0", "leakage_resistance_ohm must be > 0"),
    ("m365-coast", "plant.motor.torque_constant_nmpa=0.8", "must equal "
                                                           "plant.motor.back_emf_constant_vspr"),
    ("gokart-coast-regen", "plant.motor.back_emf_constant_vspr=0.1", "(0.1 V s/rad): in SI"),
    ("ev-throttle-brake", "plant.vehicle.wheel_inertia_kgm2=0", "plant.vehicle.wheel_inertia_kgm2 "
                                                                "must be > 0 on the single_wheel"),
    ("hev-coast-brake", "plant.vehicle.wheel_inertia_kgm2=0", "wheel_inertia_kgm2 must be > 0"),
    ("ev-throttle-brake", "plant.drivetrain.gear_ratio=100", "plant.step_s 0.005 s is too long "
                                                             "for this single_wheel car's wheel"),
])
def test_a_part_value_that_would_fail_mid_ride_is_refused_naming_the_set(
        scenario, assignment, fragment):
    """Each of these divided by zero (or failed the slip controller's check, or, a shorted
    bank, broke the energy balance) once the ride had started: a traceback from sil, a failed
    sweep case after the others had ridden."""
    with pytest.raises(UserError) as info:
        load_scenario(scenario, (assignment,))
    assert str(info.value).startswith(f"--set {assignment}: ") and fragment in str(info.value)


def test_a_pair_check_blames_the_value_set_last_even_when_it_was_set_before():
    """k = kv checked as a pair: the --set that broke it is named, not the preset's line of
    the other one (a key set again kept its first place in the record of where it was set)."""
    with pytest.raises(UserError) as info:
        load_scenario("hev-coast-brake", ("plant.dc_machine.kv_vs_per_rad=2.1",))
    assert str(info.value).startswith("--set plant.dc_machine.kv_vs_per_rad=2.1: ")


@pytest.mark.parametrize("scenario, duration, step", [("ev-throttle-brake", 0.001, "0.005 s"),
                                                      ("m365-urban", 0.001, "0.002 s")])
def test_a_duration_shorter_than_one_step_is_refused(scenario, duration, step):
    """It rode no step and called itself completed, with an empty summary."""
    with pytest.raises(UserError, match=f"--duration {duration}: shorter than one step of this "
                                        rf"ride \({step}"):
        load_scenario(scenario, duration_s=duration)


def test_a_files_duration_longer_than_its_phases_is_said_as_the_options_is(tmp_path):
    """README: duration_s rides "only the first" seconds; a longer one rode on past the phases
    (levers released) with no word, where --duration's says so."""
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nduration_s = 30\n[[phase]]\nduration_s = 2\n')
    s = load_scenario(str(path))
    assert s.duration_s == 30.0
    assert s.profile_fit == ("duration_s 30 s is longer than the phases' 2 s: after its end "
                             "the rider releases both levers"), s.profile_fit
    assert load_scenario(str(path), duration_s=1.0).profile_fit == ""


def test_a_reference_not_spelt_as_a_file_is_still_read_beside_the_scenario(tmp_path,
                                                                          monkeypatch):
    """`profile = "ride.CSV"` and `vehicle = "bike.cfg"` (neither ending in .csv or .toml
    exactly) were read from the working folder: a file there rode in place of the one beside
    the scenario. Its scenario_ref loads the same ride again from anywhere (replay)."""
    from hil.scenario import scenario_ref

    for folder, speed, mass in (("sc", 5, 110.0), ("cwd", 9, 60.0), ("other", 7, 70.0)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "ride.CSV").write_text(f"t_s,speed_mps\n0,0\n2,0\n8,{speed}\n20,0\n")
        (tmp_path / folder / "bike.cfg").write_text(f"[plant.vehicle]\nrider_mass_kg = {mass}\n")
    (tmp_path / "sc" / "c.toml").write_text('name = "c"\nvehicle = "bike.cfg"\n'
                                            'profile = "ride.CSV"\n')
    monkeypatch.chdir(tmp_path / "cwd")
    s = load_scenario("../sc/c.toml")
    assert max(s.profile.speed_mps) == 5.0 and s.tree.plant.vehicle.rider_mass_kg == 110.0
    assert s.vehicle == "bike" and s.vehicle_ref == str(tmp_path / "sc" / "bike.cfg")
    monkeypatch.chdir(tmp_path / "other")
    again = load_scenario(scenario_ref(s))
    assert again.profile == s.profile and again.tree == s.tree


def test_a_missing_reference_names_what_the_scenario_says_and_where_it_was_looked_for(tmp_path,
                                                                                      monkeypatch):
    (tmp_path / "sc").mkdir()
    (tmp_path / "ride.CSV").write_text("t_s,speed_mps\n0,0\n5,2\n")  # in the working folder
    (tmp_path / "sc" / "c.toml").write_text('name = "c"\nprofile = "ride.CSV"\n')
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match=r"c.toml:2: field profile: unknown profile 'ride.CSV': "
                                        r"no file sc/ride.CSV \(the built-ins"):
        load_scenario("sc/c.toml")


@pytest.mark.parametrize("field,file,text,says", [
    ("vehicle", "prof.csv", "t_s,speed_mps\n0,0\n5,2\n",
     "prof.csv is a CSV file (a speed profile goes in a scenario's profile field): a vehicle "
     "is a TOML file"),
    ("profile", "my.toml", 'name = "v"\n', "my.toml is a TOML file (a vehicle or a scenario, "
                                          "not a profile): a profile is a CSV file")])
def test_a_file_of_the_wrong_kind_is_refused_as_such_not_as_missing(tmp_path, field, file,
                                                                    text, says):
    (tmp_path / file).write_text(text)
    other = 'profile = "m365-urban"' if field == "vehicle" else 'vehicle = "m365"'
    (tmp_path / "s.toml").write_text(f'name = "s"\n{field} = "{file}"\n{other}\n')
    with pytest.raises(UserError, match=r"s.toml:2: field %s: " % field) as err:
        load_scenario(str(tmp_path / "s.toml"))
    assert says in str(err.value) and "not a file" not in str(err.value)


@pytest.mark.parametrize("where,setting,near", [
    ("--set", "firmware.kers_levle=strong", "firmware.kers_level"),
    ("--set", "firmwre.kers_level=strong", "firmware.kers_level"),
    ("[set]", '"plant.battery.capacity_a" = 3.0', "plant.battery.capacity_ah")])
def test_a_misspelt_parameter_is_refused_with_the_nearest_name(tmp_path, where, setting, near):
    path = tmp_path / "s.toml"
    body = 'name = "s"\nprofile = "m365-urban"\n'
    path.write_text(body + (f"[set]\n{setting}\n" if where == "[set]" else ""))
    overrides = (setting,) if where == "--set" else ()
    with pytest.raises(UserError, match=r"unknown parameter .*\(did you mean %s\? "
                                        % re.escape(near)):
        load_scenario(str(path), overrides)


def test_a_parameter_like_no_other_gets_no_suggestion():
    with pytest.raises(UserError) as err:
        load_scenario("m365-urban", ("plant.zzz=1",))
    assert "did you mean" not in str(err.value)


@pytest.mark.parametrize("vehicle,ride", [
    ("m365-bench", 'profile = "m365-urban"'),
    ("ev-speed-pi", "[[phase]]\nduration_s = 1\nthrottle = 0.5")])
def test_summary_json_records_the_scenarios_own_set_beside_the_command_lines(tmp_path, capsys,
                                                                            vehicle, ride):
    """`overrides` held --set's values alone: the parameters a scenario's [set] gave the ride
    were in no summary. `scenario_set` has them, NAME=VALUE in file order (a bare dotted key
    between two quoted ones, a [set.a] table last), on the scooter and the study layouts."""
    import json

    from hil.cli import main

    first, dotted = (("firmware.kers_level", '"strong"') if vehicle == "m365-bench" else
                     ("plant.tyre.surface", '"wet"'))
    (tmp_path / "s.toml").write_text(
        f'vehicle = "{vehicle}"\n{ride}\n[set]\n"plant.vehicle.rider_mass_kg" = 90\n'
        f'{first} = {dotted}\n"plant.vehicle.initial_speed_mps" = 1.5\n'
        '[set.plant.battery]\ninitial_soc_pct = 70\n')
    out = tmp_path / "out"
    assert main(["sil", "--scenario", str(tmp_path / "s.toml"), "--duration", "0.5",
                 "--set", "plant.vehicle.mass_kg=80", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overrides"] == ["plant.vehicle.mass_kg=80"]
    assert summary["scenario_set"] == ["plant.vehicle.rider_mass_kg=90",
                                       f"{first}={dotted.strip(chr(34))}",
                                       "plant.vehicle.initial_speed_mps=1.5",
                                       "plant.battery.initial_soc_pct=70"]


VEHICLE_HAS = "a vehicle file has name, description, [firmware] and [plant]"
SCENARIO_HAS = ("a scenario has name, description, vehicle, seed, duration_s, profile, "
                "target_speed, cycle_fit, [[phase]] and [set]")


@pytest.mark.parametrize("kind,body,says", [
    ("vehicle", 'nmae = "x"\n[firmware]\nkers_level = "strong"\n',
     f"1: unknown key 'nmae' (did you mean name? {VEHICLE_HAS})"),
    ("vehicle", 'name = "x"\n[firmwar]\nkers_level = "strong"\n',
     f"2: unknown section [firmwar] (did you mean [firmware]? {VEHICLE_HAS})"),
    ("vehicle", 'colour = "red"\n', f"1: unknown key 'colour' ({VEHICLE_HAS})"),
    ("scenario", 'profle = "m365-urban"\n',
     f"1: unknown field 'profle' (did you mean profile? {SCENARIO_HAS})"),
    ("scenario", 'profile = "m365-urban"\n[sett]\n"firmware.kers_level" = "strong"\n',
     f"2: unknown section [sett] (did you mean [set]? {SCENARIO_HAS})"),
    ("scenario", '[[phses]]\nduration_s = 1\n',
     f"1: unknown section [[phses]] (did you mean [[phase]]? {SCENARIO_HAS})")])
def test_a_misspelt_top_level_key_is_named_as_a_key_or_a_table_with_the_nearest(
        tmp_path, kind, body, says):
    """`nmae = "x"` in a vehicle file was "unknown section 'nmae' (expected firmware, plant)":
    no section, and name and description, which it may give too, unlisted."""
    path = tmp_path / "x.toml"
    path.write_text(body)
    with pytest.raises(UserError) as err:
        load_vehicle(str(path)) if kind == "vehicle" else load_scenario(str(path))
    assert str(err.value) == f"{path}:{says}"


@pytest.mark.parametrize("value", ["-5", '"10"', "0", "true", "nan"])
def test_a_bad_duration_in_a_scenario_names_the_field_duration_s(tmp_path, value):
    """Every other field's error reads `field NAME ...`; this one said 'duration must be ...'.
    The value is shown as the file wrote it (`true`, not Python's `True`)."""
    path = tmp_path / "x.toml"
    path.write_text(f'profile = "m365-urban"\nduration_s = {value}\n')
    with pytest.raises(UserError) as err:
        load_scenario(str(path))
    assert str(err.value) == (f"{path}:2: field duration_s must be a positive number of "
                              f"seconds, got {value}")


@pytest.mark.parametrize("line, says", [
    ("duration_s = -5", "duration_s must be a positive number of seconds, got -5"),
    ('duration_s = "2"', 'duration_s must be a number, got "2"'),
    ("throttle = true", "throttle must be a number, got true"),
    ("brake = nan", "brake must be a finite number, got nan"),
    ("throttle = 1.5", "throttle must be within 0..1, got 1.5")])
def test_a_bad_phase_field_is_said_as_the_scenarios_own_fields_are(tmp_path, line, says):
    """A phase's duration_s said 'must be positive' (no value), a quoted one 'must be a finite
    number' (it was no number at all), a lever out of range gave no value."""
    path = tmp_path / "x.toml"
    body = "duration_s = 2\n" if line.startswith("duration_s") is False else ""
    path.write_text(f"[[phase]]\n{body}{line}\n")
    with pytest.raises(UserError) as err:
        load_scenario(str(path))
    at = 3 if body else 2
    assert str(err.value) == f"{path}:{at}: [[phase]] 1: field {says}"


def test_profile_comment_lines_are_skipped_anywhere_but_not_after_a_value(tmp_path):
    """As README says: the shipped profiles open with `#` lines; a comment or blank line
    between rows is skipped too (errors keep the file's line numbers); `5,2 # x` is no row."""
    path = tmp_path / "p.csv"
    path.write_text("# from somewhere\n  # licence\n\nt_s,speed_mps\n0,0\n  # a pause\n\n5,2\n")
    assert load_profile(str(path)).speed_mps == (0.0, 2.0)
    path.write_text("# from somewhere\nt_s,speed_mps\n0,0\n# a pause\n5,2 # x\n")
    with pytest.raises(UserError) as err:
        load_profile(str(path))
    assert str(err.value) == f"{path}:5: field speed_mps: not a number: '2 # x'"
    for name in builtin_names("profiles"):
        assert (DATA / "profiles" / f"{name}.csv").read_text().startswith("# ")


def test_a_phase_or_ride_length_that_is_no_whole_number_of_steps_is_refused(tmp_path):
    """A ride goes in whole steps and ended a phase at the step after its end:
    awd-throttle-coast at 0.3 s plant steps rode 50.1 s for its 50 s (20.1 s for
    --duration 20). The phase's field is named at its line; the scooter's step is its control
    period (2 ms: a 1.001 s phase is refused, a 1.002 s one rides)."""
    with pytest.raises(UserError, match=r"\[\[phase\]\] 1: field duration_s 20 s is not a whole "
                                        r"number of this ride's steps \(0\.3 s.* 19\.8 or 20\.1 s"
                       ) as err:
        load_scenario("awd-throttle-coast", ("plant.step_s=0.3",))
    assert err.value.where.endswith("awd-throttle-coast.toml:6")
    with pytest.raises(UserError, match=r"--duration 20\.1: .* not a whole number.* 20 or "
                                        r"20\.25 s"):
        load_scenario("awd-throttle-coast", ("plant.step_s=0.25",), duration_s=20.1)
    # a phase the ride never reaches the end of is not refused
    assert load_scenario("awd-throttle-coast", ("plant.step_s=0.3",), duration_s=15.0)
    assert load_scenario("awd-throttle-coast", ("plant.step_s=0.25",)).duration_s == 50.0
    path = tmp_path / "s.toml"
    path.write_text('vehicle = "m365"\n[[phase]]\nduration_s = 1\n[[phase]]\nthrottle = 0.5\n'
                    'duration_s = 1.001\n')
    with pytest.raises(UserError, match=r"\[\[phase\]\] 2: field duration_s 1\.001 s .*0\.002 s, "
                                        r"the firmware's control_period_s") as err:
        load_scenario(str(path))
    assert err.value.where == f"{path}:6"
    path.write_text(path.read_text().replace("1.001", "1.002"))
    assert load_scenario(str(path)).duration_s == pytest.approx(2.002)
    # a scooter ride's own length rides its whole periods with a note (hil.report), as before
    assert load_scenario(str(path), duration_s=1.5005).duration_s == 1.5005


def test_a_ride_of_an_absurd_number_of_plant_steps_is_refused():
    """plant.step_s = 1e-9 s made awd-throttle-coast 5e10 steps, run until killed."""
    with pytest.raises(UserError, match=r"--set plant\.step_s=1e-9: plant\.step_s 1e-09 s makes "
                                        r"this 50 s ride 5e\+10 plant steps"):
        load_scenario("awd-throttle-coast", ("plant.step_s=1e-9",))
    with pytest.raises(UserError, match=r"plant\.step_s .* plant steps"):
        load_scenario("m365-coast", ("plant.step_s=1e-9",))


def test_a_ride_too_long_for_any_step_names_its_length_not_the_step(tmp_path):
    """--duration 1e9 said "plant.step_s 0.001 s ... use a longer step", though the step was
    the vehicle's own and the length was what no ride reaches."""
    with pytest.raises(UserError, match=r"^--duration 1e\+09: at plant\.step_s 0\.001 s this "
                                        r"ride is 1e\+12 plant steps.*give a shorter --duration"):
        load_scenario("m365-urban", duration_s=1e9)
    path = tmp_path / "long.toml"
    path.write_text('name = "long"\nprofile = "m365-urban"\nduration_s = 1e9\n')
    with pytest.raises(UserError, match=r"field duration_s 1e\+09 s: at plant\.step_s") as err:
        load_scenario(str(path))
    assert err.value.where == f"{path}:3" and "plant.step_s 0.001 s makes" not in str(err.value)
