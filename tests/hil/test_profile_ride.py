"""`regen-hil sil` with a speed profile on the study plants: the studies' own closed loops
(the EV's PI speed loop, the AWD's trace follower) ride it (hil/studies/profile_ride.py)."""

import csv
import math
import subprocess

import pytest

from hil.harness import plan_sil, ride_sil
from hil.scenario import load_scenario, load_vehicle
from hil.studies.ev_speed_pi import constant_reference, simulate


def run_cli(capsys, *args):
    """``regen-hil ARGS`` in this process (hil.cli.main: the same exit status and output, without
    a process's 0.8 s of imports): its status, stdout and stderr."""
    from hil.cli import main

    capsys.readouterr()
    status = main(list(args))
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, status, out, err)


def sil(toml, out, *overrides, plot=True):
    scenario = load_scenario(str(toml), tuple(overrides))
    out.mkdir()
    return scenario, ride_sil(scenario, plan_sil(scenario, None, plot=plot), out)


def signals(out):
    with (out / "signals.csv").open() as f:
        return [{k: float(v) if v != "" else None for k, v in r.items()} for r in csv.DictReader(f)]


def test_a_constant_60_kmh_profile_on_ev_speed_pi_covers_reproduces_60_kmh_distance(tmp_path):
    """The profile ride and `reproduce`'s 60 km/h run are the same loop on the same car: the
    trapezoid written as a CSV gives the same distance."""
    _, tree = load_vehicle("ev-speed-pi")
    v, ramp = 60.0 / 3.6, tree.plant.study.reference_ramp_s
    (tmp_path / "ev60.csv").write_text(f"t_s,speed_mps\n0,0\n{ramp!r},{v!r}\n15,{v!r}\n30,0\n")
    (tmp_path / "ev60.toml").write_text('name = "ev60"\nvehicle = "ev-speed-pi"\n'
                                        'profile = "ev60.csv"\n')
    _, summary = sil(tmp_path / "ev60.toml", tmp_path / "out")
    published = simulate(tree, constant_reference(v, ramp), 30.0)
    assert summary["distance_m"] == pytest.approx(published["distance_m"], rel=1e-12)
    assert summary["energy_balance_error_pct"] <= 0.1
    rows = signals(tmp_path / "out")
    assert max(r["target_speed_mps"] for r in rows) == pytest.approx(v, rel=1e-5)
    assert (tmp_path / "out" / "run.png").stat().st_size > 10_000
    # the phase ride's columns mean the same here: slip positive and the machine generating
    # (negative current) while the loop brakes at speed
    braking = [r for r in rows if r["brake"] > 0.05 and r["speed_mps"] > 5.0]
    assert braking and all(r["slip"] > 0.0 and r["machine_current_a"] < 0.0 for r in braking)


def _cycle_distance_m(profile, duration_s):
    t, v = profile.t_s, profile.speed_mps
    return sum(0.5 * (v[i] + v[i + 1]) * (t[i + 1] - t[i]) for i in range(len(t) - 1)
               if t[i + 1] <= duration_s)


#: UDDS's first 335 s: up to its 91 km/h (24 m/s from 226 s, 25.3 m/s at 240 s) and down to
#: the stop at 333 s.
UDDS_S = 335.0


@pytest.mark.parametrize("mode", ["LOW", "HIGH"])
def test_awd_regen_rides_udds_closing_its_balance_and_covering_the_cycle(tmp_path, mode):
    (tmp_path / "udds.toml").write_text('name = "awd-udds"\nvehicle = "awd-regen"\n'
                                        f'profile = "udds"\nduration_s = {UDDS_S!r}\n')
    scenario, summary = sil(tmp_path / "udds.toml", tmp_path / "out",
                            f"plant.study.coast_mode={mode}", plot=False)  # run.png unread
    assert summary["status"] == "completed" and summary["layout"] == "two_axle"
    assert summary["energy_balance_error_pct"] <= 0.1
    cycle = _cycle_distance_m(scenario.profile, UDDS_S)
    assert summary["distance_m"] == pytest.approx(cycle, rel=0.01)
    assert summary["max_speed_mps"] > 24.0  # UDDS's 91 km/h, not a firmware's 25 km/h
    assert summary["energy_flows_wh"]["battery"] > 0.0
    assert summary["energy_battery_in_wh"] > 0.0  # the coast mode regenerates on the way down


def _grade_ride(tmp_path, grade_pct):
    (tmp_path / "g.csv").write_text(f"t_s,speed_mps,grade_pct\n0,0,{grade_pct}\n3,10,{grade_pct}\n"
                                    f"20,10,{grade_pct}\n")
    (tmp_path / "g.toml").write_text('name = "g"\nvehicle = "ev-speed-pi"\nprofile = "g.csv"\n')
    scenario, summary = sil(tmp_path / "g.toml", tmp_path / "out")
    return scenario, summary


@pytest.mark.parametrize("grade_pct", [4.0, -4.0])
def test_a_csv_grade_reaches_the_ev_plant_as_potential_energy_of_its_sign(tmp_path, grade_pct):
    scenario, summary = _grade_ride(tmp_path, grade_pct)
    vc = scenario.tree.plant.vehicle
    rise = summary["distance_m"] * math.sin(math.atan(grade_pct / 100.0))
    expected_wh = (vc.mass_kg + vc.rider_mass_kg) * vc.gravity_mps2 * rise / 3600.0
    potential = summary["energy_flows_wh"]["potential"]
    assert math.copysign(1.0, potential) == math.copysign(1.0, grade_pct)
    assert potential == pytest.approx(expected_wh, rel=1e-6)
    assert summary["distance_m"] == pytest.approx(10.0 * (20.0 - 1.5), rel=0.01)
    assert summary["energy_balance_error_pct"] <= 0.1


def test_a_profile_on_hev_brake_exits_2_with_one_line_saying_why(tmp_path, capsys):
    toml = tmp_path / "cycle.toml"
    toml.write_text('name = "cycle"\nvehicle = "hev-brake"\n\nprofile = "udds"\n')
    out = tmp_path / "out"
    result = run_cli(capsys, "sil", "--scenario", str(toml), "--out", str(out), "--no-progress",
                     "--no-plot")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{toml}:4: field profile: vehicle 'hev-brake'" in lines[0]
    assert "no speed loop" in lines[0] and "[[phase]]" in lines[0]
    assert "or set plant.study.brake_slip_control = false" in lines[0]  # what would ride it
    assert not out.exists()
    # ... as it does: the EV study's PI loop follows the profile
    result = run_cli(capsys, "sil", "--scenario", str(toml), "--out", str(out), "--no-progress",
                     "--no-plot",
                     "--duration", "5", "--set", "plant.study.brake_slip_control=false")
    assert result.returncode == 0, result.stderr


def test_the_ev_speed_pi_udds_profile_is_not_clipped_to_a_firmware_limit(tmp_path):
    """The study plants have no firmware node: UDDS (91.3 km/h) fits ev-speed-pi's 117 km/h."""
    toml = tmp_path / "u.toml"
    toml.write_text('name = "u"\nvehicle = "ev-speed-pi"\nprofile = "udds"\n')
    s = load_scenario(str(toml))
    assert s.profile_fit == "" and max(s.profile.speed_mps) * 3.6 == pytest.approx(91.25, rel=1e-3)


@pytest.mark.parametrize("vehicle, peak_mps", [("ev-speed-pi", 45.0), ("awd-regen", 90.0)])
@pytest.mark.parametrize("fit", ["clip", "scale"])
def test_a_fitted_profile_on_a_study_plant_is_a_note_of_its_summary_and_summary_json(
        tmp_path, capsys, vehicle, peak_mps, fit):
    """The study rides said a clipped or scaled profile on stderr alone: the printed summary had
    no note and summary.json's notes were [] (as the scooter ride: its second line and notes)."""
    import json

    (tmp_path / "fast.csv").write_text(f"t_s,speed_mps\n0,0\n8,{peak_mps}\n10,0\n")
    toml = tmp_path / "fast.toml"
    toml.write_text(f'name = "fast"\nvehicle = "{vehicle}"\nprofile = "fast.csv"\n'
                    f'cycle_fit = "{fit}"\n')
    fitted = load_scenario(str(toml)).profile_fit
    assert fitted.startswith("profile fast peaks at") and ("scaled by" in fitted) == (fit == "scale")
    out = tmp_path / "out"
    result = run_cli(capsys, "sil", "--scenario", str(toml), "--out", str(out), "--no-progress",
                     "--no-plot")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[1] == f"  note      {fitted}"
    assert result.stdout.count(fitted) == 1
    assert result.stderr.splitlines() == [f"regen-hil: {fitted}"]  # said once before the ride
    summary = json.loads((out / "summary.json").read_text())
    assert summary["notes"][0] == fitted and summary["profile_fit"] == fitted
    assert summary["notes"][1:] == ([] if vehicle != "awd-regen" else [summary["braking_note"]])


def test_an_awd_profile_ride_says_it_brakes_by_the_coast_mode_not_the_series_strategy(tmp_path):
    """A profile ride on awd-regen is the AWD study's driver: the coast mode's regeneration
    first, friction beyond it, even where a motor could take far more (-20 % at 10 m/s:
    ~1650 N regenerated, ~1750 N friction, 7104 N per motor), unlike a [[phase]] ride's pedal. The
    summary's notes say so; the EV's PI loop, which regenerates first, has no such note."""
    (tmp_path / "alt.csv").write_text("t_s,speed_mps,grade_pct\n0,0,0\n10,10,0\n20,10,-20\n"
                                      "40,10,-20\n")
    (tmp_path / "a.toml").write_text('name = "a"\nvehicle = "awd-regen"\nprofile = "alt.csv"\n')
    _, summary = sil(tmp_path / "a.toml", tmp_path / "out", plot=False)  # run.png unread
    assert any("not the series strategy" in note for note in summary["notes"])
    rows = [r for r in signals(tmp_path / "out") if r["t_s"] > 25.0]
    # the HIGH mode's ~1650 N at 10 m/s, a quarter of one motor's 7104 N
    assert all(r["friction_force_n"] > -r["drive_force_n"] > 0.0 for r in rows)
    assert all(-r["drive_force_n"] < 0.25 * 7104.0 for r in rows)
    (tmp_path / "e.toml").write_text('name = "e"\nvehicle = "ev-speed-pi"\nprofile = "alt.csv"\n')
    _, summary = sil(tmp_path / "e.toml", tmp_path / "out_ev", plot=False)
    assert not any("series strategy" in note for note in summary["notes"])


@pytest.mark.parametrize("vehicle, kind", [("ev-speed-pi", "profile"), ("awd-regen", "profile"),
                                           ("ev-speed-pi", "phase"), ("hev-brake", "phase"),
                                           ("awd-regen", "phase")])
def test_the_t0_row_of_a_study_ride_holds_the_state_at_the_start(tmp_path, vehicle, kind):
    """The t = 0 row was blank past the levers: it is the starting SOC, no current or force,
    the wheel rolling with the car (slip 0); blank only where the layout has no such part."""
    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n5,5\n")
    ride = 'profile = "p.csv"\n[set]\n' if kind == "profile" else \
        '[[phase]]\nduration_s = 5\nbrake = 0.5\n[set]\n' \
        '"plant.vehicle.initial_speed_mps" = 10.0\n'
    toml = tmp_path / "s.toml"
    toml.write_text(f'name = "s"\nvehicle = "{vehicle}"\n{ride}'
                    '"plant.battery.initial_soc_pct" = 55.0\n')
    scenario, _ = sil(toml, tmp_path / "out")
    first = signals(tmp_path / "out")[0]
    assert first["t_s"] == 0.0 and first["soc_pct"] == 55.0
    assert first["speed_mps"] == (0.0 if kind == "profile" else 10.0)
    for column in ("battery_current_a", "battery_power_w", "drive_force_n", "friction_force_n"):
        assert first[column] == 0.0, column
    wheel = ("wheel_speed_radps", "slip", "machine_current_a")
    if vehicle == "awd-regen":  # the two_axle car has no wheel or DC machine
        assert all(first[c] is None for c in wheel)
    else:
        assert (first["slip"], first["machine_current_a"]) == (0.0, 0.0)
        radius_m = scenario.tree.plant.vehicle.wheel_radius_m
        assert first["wheel_speed_radps"] == pytest.approx(first["speed_mps"] / radius_m,
                                                           rel=1e-5)
        assert all(v is not None for v in first.values())


def test_the_readmes_awd_steep_descent_forces_are_the_rides(tmp_path):
    """README's awd-regen profile row quotes a -20 % descent at 5 m/s: the regenerated and the
    friction force it gives are the ones such a ride records (they had the friction at 3702 N,
    more than the 3433 N the descent needs beyond rolling and drag, where the ride gives 1745)."""
    import re
    from pathlib import Path

    readme = (Path(__file__).parents[2] / "README.md").read_text()
    found = re.search(r"-20 % at 5 m/s: (\d+) N regenerated, (\d+) N friction", readme)
    assert found, "README's steep-descent example is gone"
    regen_n, friction_n = (float(x) for x in found.groups())
    (tmp_path / "steep.csv").write_text("t_s,speed_mps,grade_pct\n0,5,-20\n20,5,-20\n")
    (tmp_path / "a.toml").write_text('name = "a"\nvehicle = "awd-regen"\nprofile = "steep.csv"\n'
                                     '[set]\n"plant.vehicle.initial_speed_mps" = 5.0\n')
    sil(tmp_path / "a.toml", tmp_path / "out", plot=False)
    last = signals(tmp_path / "out")[-1]
    assert last["speed_mps"] == pytest.approx(5.0)
    assert -last["drive_force_n"] == pytest.approx(regen_n, abs=0.5)
    assert last["friction_force_n"] == pytest.approx(friction_n, abs=0.5)


def test_the_readmes_creep_speeds_on_a_braked_descent_are_the_rides(tmp_path):
    """README: ev-speed-pi, pedal full on -20 %, creeps at 0.06 m/s, and with
    plant.friction_brake.theta_radps 0.1 at the speed it names (it said 0.006 m/s, "in
    proportion", where the ride gives 0.0086: the tyre's slip at its floor does not scale)."""
    import re
    from pathlib import Path

    readme = (Path(__file__).parents[2] / "README.md").read_text()
    found = re.search(r"0\.1 rad/s: ([0-9.]+) m/s\)", readme)
    assert found, "README's creep example is gone"
    (tmp_path / "c.toml").write_text('name = "c"\nvehicle = "ev-speed-pi"\n[[phase]]\n'
                                     'duration_s = 20\nbrake = 1.0\ngrade_pct = -20\n')
    sil(tmp_path / "c.toml", tmp_path / "out", plot=False)
    assert signals(tmp_path / "out")[-1]["speed_mps"] == pytest.approx(0.06, abs=0.005)
    sil(tmp_path / "c.toml", tmp_path / "out2", "plant.friction_brake.theta_radps=0.1", plot=False)
    creep = signals(tmp_path / "out2")[-1]["speed_mps"]
    assert creep == pytest.approx(float(found.group(1)), rel=0.02)


@pytest.mark.parametrize("vehicle, rate_hz", [("ev-speed-pi", 200.0), ("awd-regen", 100.0)])
def test_signals_target_column_gives_the_summarys_speed_error(tmp_path, vehicle, rate_hz):
    """A row's target_speed_mps is the profile's speed at the row's time, the speed its
    speed_mps is judged against, so the rows at the control rate give the summary's tracking
    error. On ev-speed-pi it was the profile one step earlier (the PI's aim over the step
    before the row): the rows gave a mean error 1.7 % off the summary's on a ramp."""
    from hil.studies import profile_ride

    (tmp_path / "p.csv").write_text("t_s,speed_mps\n0,0\n3,10\n6,10\n9,0\n")
    (tmp_path / "p.toml").write_text(f'name = "p"\nvehicle = "{vehicle}"\nprofile = "p.csv"\n')
    out = tmp_path / "out"
    out.mkdir()
    summary = profile_ride.ride(load_scenario(str(tmp_path / "p.toml")), out, rate_hz, plot=False)
    rows = signals(out)[1:]  # the steps' ends (the t = 0 row is the start)
    assert len(rows) == round(9.0 * rate_hz)
    errors = [r["speed_mps"] - r["target_speed_mps"] for r in rows]
    assert sum(abs(e) for e in errors) / len(errors) == pytest.approx(
        summary["speed_mean_abs_err_mps"], rel=1e-4, abs=1e-5)  # abs: the rows' 6 digits
    assert math.sqrt(sum(e * e for e in errors) / len(errors)) == pytest.approx(
        summary["speed_rmse_mps"], rel=1e-4, abs=1e-5)
