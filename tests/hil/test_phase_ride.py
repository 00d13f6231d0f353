"""`regen-hil sil` on the study plants: open-loop [[phase]] rides on the EV and HEV presets."""

import csv
import json
import math
import subprocess
import sys

import pytest

from hil.scenario import load_scenario
from hil.studies import phase_ride


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "hil.cli", *args], capture_output=True, text=True,
                          timeout=300)


def signals(out):
    with (out / "signals.csv").open() as f:
        return [{k: float(v) if v != "" else None for k, v in r.items()} for r in csv.DictReader(f)]


def test_sil_rides_an_ev_phase_scenario_and_writes_the_run_folder(tmp_path):
    out = tmp_path / "ev"
    result = run_cli("sil", "--scenario", "ev-throttle-brake", "--out", str(out), "--no-progress")
    assert result.returncode == 0, result.stderr
    assert "energy balance error" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["layout"] == "single_wheel"
    assert summary["energy_balance_error_pct"] <= 0.1
    assert (out / "run.png").stat().st_size > 10_000
    rows = signals(out)
    assert rows[-1]["t_s"] == pytest.approx(50.0)
    # throttle phase accelerates, the brake phase stops the car and a held pedal never reverses it
    assert max(r["speed_mps"] for r in rows if r["t_s"] <= 20.0) > 10.0
    assert all(r["speed_mps"] >= -1e-6 for r in rows)
    assert rows[-1]["speed_mps"] < 0.05
    # braking regenerates: the battery is charged during the brake phase
    assert min(r["battery_current_a"] for r in rows if r["t_s"] > 30.0) < -10.0
    assert summary["energy_recovered_wh"] > 0.0


def _ride(tmp_path, name, *overrides, duration_s=None):
    scenario = load_scenario(name, tuple(overrides), duration_s=duration_s)
    out = tmp_path / "_".join((name,) + tuple(o.split("=")[-1] for o in overrides))
    out.mkdir()
    return phase_ride.ride(scenario, out, 100.0), signals(out)


def test_hev_slip_control_holds_the_braking_slip_near_its_target(tmp_path):
    # 40 s of the preset's 50: the half pedal from 30 s has slowed the car below 1 m/s by 34.5 s
    # with the slip PI, by 37.2 s without it
    with_pi, rows = _ride(tmp_path, "hev-coast-brake", duration_s=40.0)
    without, rows_off = _ride(tmp_path, "hev-coast-brake", "plant.study.brake_slip_control=false",
                              duration_s=40.0)

    def braking_slip(rs):
        xs = [abs(r["slip"]) for r in rs if 31.0 <= r["t_s"] and r["speed_mps"] > 1.0]
        return sum(xs) / len(xs)

    assert braking_slip(rows) == pytest.approx(0.1, abs=0.03)  # hev-brake: target_slip 0.1
    assert braking_slip(rows_off) > 0.5  # a half pedal locks the wheel without it
    for s in (with_pi, without):
        assert s["energy_balance_error_pct"] <= 0.1


def test_a_grade_phase_books_potential_energy_and_the_balance_closes(tmp_path):
    toml = tmp_path / "hill.toml"
    toml.write_text('name = "hill"\nvehicle = "ev-speed-pi"\n'
                    '[[phase]]\nduration_s = 10\nthrottle = 0.1\ngrade_pct = 8\n')
    scenario = load_scenario(str(toml))
    out = tmp_path / "hill"
    out.mkdir()
    summary = phase_ride.ride(scenario, out, 50.0)
    flows = summary["energy_flows_wh"]
    rows = signals(out)
    climb = rows[-1]["distance_m"] * 1000.0 * 9.81 * 0.08 / (1.0 + 0.08 ** 2) ** 0.5
    assert flows["potential"] * 3600.0 == pytest.approx(climb, rel=0.01)
    assert summary["energy_balance_error_pct"] <= 0.1


@pytest.mark.parametrize("theta_radps", [1.0, 0.1])
def test_a_braked_single_wheel_car_creeps_down_a_steep_grade_as_the_study_law_says(tmp_path,
                                                                                 theta_radps):
    """The EV study's brake law Tb = Pb Kb min(1, w / theta) holds no standing wheel (the README
    says so): with the pedal full on -20 % the car settles where the law's torque balances the
    grade less the rolling resistance, w = theta r (M g sin a - Froll) / (Pb Kb)."""
    toml = tmp_path / "hill.toml"
    toml.write_text('name = "hill"\nvehicle = "ev-speed-pi"\n'
                    '[[phase]]\nduration_s = 10\nbrake = 1.0\ngrade_pct = -20\n')
    scenario = load_scenario(str(toml), (f"plant.friction_brake.theta_radps={theta_radps}",))
    p = scenario.tree.plant
    out = tmp_path / "hill"
    out.mkdir()
    summary = phase_ride.ride(scenario, out, 50.0)
    alpha = math.atan(0.2)
    weight_n = p.vehicle.mass_kg * p.vehicle.gravity_mps2
    net_n = weight_n * (math.sin(alpha)
                        - p.vehicle.rolling_resistance * math.cos(alpha))
    capacity_nm = 1.5 * p.friction_brake.kc_pa * p.friction_brake.kb_nm_per_pa
    r = p.vehicle.wheel_radius_m
    last = signals(out)[-1]
    assert last["wheel_speed_radps"] == pytest.approx(theta_radps * r * net_n / capacity_nm,
                                                      rel=1e-3)
    assert last["friction_force_n"] == pytest.approx(net_n, rel=1e-3)
    assert 0.0 < last["speed_mps"] < 0.1 and last["distance_m"] > 0.0  # creeps, never runs away
    assert summary["energy_balance_error_pct"] <= 0.1


def test_awd_high_coast_mode_slows_harder_and_recovers_more_than_low(tmp_path):
    toml = tmp_path / "coast.toml"
    toml.write_text('name = "coast"\nvehicle = "awd-regen"\n'
                    '[[phase]]\nduration_s = 15\nthrottle = 0.3\n'
                    '[[phase]]\nduration_s = 60\nthrottle = 0.0\n')
    runs = {}
    for mode in ("LOW", "HIGH"):
        scenario = load_scenario(str(toml), (f"plant.study.coast_mode={mode}",))
        out = tmp_path / mode
        out.mkdir()
        runs[mode] = (phase_ride.ride(scenario, out, 10.0), signals(out))
    for summary, rows in runs.values():
        assert summary["energy_balance_error_pct"] <= 0.1
        assert all(r["friction_force_n"] in (None, 0.0) for r in rows)  # coasting: regen only
    low, high = runs["LOW"], runs["HIGH"]
    assert high[0]["energy_recovered_wh"] > low[0]["energy_recovered_wh"]
    # the released throttle decelerates at the mode's rate (plus a little: the budget is
    # M a - R, and R adds back on top of it)
    for (summary, rows), decel in ((low, 0.5), (high, 1.0)):
        coast = [r for r in rows if 16.0 <= r["t_s"] <= 18.0]
        a = (coast[0]["speed_mps"] - coast[-1]["speed_mps"]) / (coast[-1]["t_s"] - coast[0]["t_s"])
        assert a == pytest.approx(decel, rel=0.02)



@pytest.mark.parametrize("vehicle", ["ev-speed-pi", "awd-regen"])
def test_the_brake_overrides_the_throttle_on_a_study_plant(tmp_path, vehicle):
    """As in the scooter firmware, a pressed brake means the throttle is not applied: with both
    levers at half from speed the car brakes (regeneration or friction) exactly as with the brake
    alone, and never drives."""
    runs = {}
    for name, throttle in (("both", 0.5), ("brake", 0.0)):
        toml = tmp_path / f"{name}.toml"
        toml.write_text(f'name = "{name}"\nvehicle = "{vehicle}"\n'
                        '[[phase]]\nduration_s = 10\nthrottle = 1.0\n'
                        f'[[phase]]\nduration_s = 5\nthrottle = {throttle}\nbrake = 0.5\n')
        out = tmp_path / name
        out.mkdir()
        runs[name] = (phase_ride.ride(load_scenario(str(toml)), out, 10.0), signals(out))
    summary, rows = runs["both"]
    at_10 = next(r for r in rows if r["t_s"] == pytest.approx(10.0))
    both = [r for r in rows if r["t_s"] > 10.05]
    assert at_10["speed_mps"] > 5.0
    assert all(b["speed_mps"] < a["speed_mps"] for a, b in zip([at_10] + both, both))
    for r in both:
        assert r["drive_force_n"] <= 0.0  # never driving
        assert r["friction_force_n"] > 0.0 or r["drive_force_n"] < 0.0
    for r, alone in zip(rows, runs["brake"][1]):
        assert {k: v for k, v in r.items() if k != "throttle"} == \
            {k: v for k, v in alone.items() if k != "throttle"}
    assert summary["energy_balance_error_pct"] <= 0.1


def test_a_study_ride_where_nothing_moves_prints_no_empty_flows_line(tmp_path):
    """Throttle and brake at half from rest on the AWD car: nothing moves, no energy flows, and
    the printed summary had a 'flows' line with no entries ('flows      Wh')."""
    toml = tmp_path / "still.toml"
    toml.write_text('name = "still"\nvehicle = "awd-regen"\n'
                    '[[phase]]\nduration_s = 5\nthrottle = 0.5\nbrake = 0.5\n')
    out = tmp_path / "still"
    out.mkdir()
    summary = phase_ride.ride(load_scenario(str(toml)), out, 10.0)
    assert summary["distance_m"] == 0.0
    text = phase_ride.format_study_summary(summary, out)
    assert "flows" not in text, text
    moving = phase_ride.ride(load_scenario("awd-throttle-coast", duration_s=5.0), None, 10.0)
    assert "  flows     " in phase_ride.format_study_summary(moving, out)  # a ride's own flows


@pytest.mark.parametrize("given", ["--duration", "duration_s"])
def test_a_study_phase_ride_past_its_phases_says_so_in_its_summary(tmp_path, capsys, given):
    """A ride longer than its phases (--duration, or the file's own duration_s) notes that the
    rider releases both levers: a scooter ride's summary (printout, notes, profile_fit) says so,
    a study ride's only printed it on stderr before the ride and kept it nowhere."""
    from hil.cli import main

    toml = tmp_path / "short.toml"
    head = "duration_s = 0.5\n" if given == "duration_s" else ""
    toml.write_text(f'vehicle = "ev-iswara"\n{head}[[phase]]\nduration_s = 0.2\n'
                    "throttle = 0.3\n")
    extra = ["--duration", "0.5"] if given == "--duration" else []
    assert main(["sil", "--scenario", str(toml), *extra, "--out", str(tmp_path / "o"),
                 "--no-progress", "--no-plot"]) == 0
    whose = "scenario's" if extra else "phases'"
    note = (f"{given} 0.5 s is longer than the {whose} 0.2 s: "
            "after its end the rider releases both levers")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["notes"] == [note] and summary["profile_fit"] == note
    assert f"  note      {note}\n" in capsys.readouterr().out


def test_a_study_rides_time_and_distance_columns_keep_the_microsecond_as_they_grow(tmp_path):
    """signals.csv's t_s and distance_m grow with the ride: written to 6 significant digits, a
    1.1 km coast's last row said 1083.87 m for the summary's 1083.867.. m, and past 1000 s two
    rows 5 ms apart (the single_wheel control rate) had one time (1000.005 s written 1000)."""
    toml = tmp_path / "coast.toml"
    toml.write_text('name = "coast"\nvehicle = "ev-speed-pi"\n'
                    '[set]\n"plant.vehicle.initial_speed_mps" = 50.0\n'
                    '[[phase]]\nduration_s = 31.005\nthrottle = 0.0\n')
    out = tmp_path / "coast"
    out.mkdir()
    summary = phase_ride.ride(load_scenario(str(toml)), out, 200.0, plot=False)
    rows = signals(out)
    assert summary["distance_m"] > 1000.0
    assert rows[-1]["t_s"] == 31.005
    assert rows[-1]["distance_m"] == pytest.approx(summary["distance_m"], abs=1e-6)
    late = [phase_ride._row(("t_s", "distance_m"), {"t_s": k * 0.005, "distance_m": k * 0.1})
            for k in (200000, 200001)]
    assert late == [["1000", "20000"], ["1000.005", "20000.1"]]


@pytest.mark.parametrize("vehicle", ["ev-speed-pi", "hev-brake"])
def test_a_study_rows_slip_is_that_of_its_own_speed_and_wheel_speed(tmp_path, vehicle):
    """signals.csv's speed_mps and wheel_speed_radps are the car's at the row's time (the end of
    the step before it), and so is its slip: it was the slip at the step's start, so a full
    throttle from rest wrote slip 0 beside a wheel spinning at 4.1 rad/s under a car at
    0.037 m/s (-0.97), and a brake applied from speed lagged the wheel by a step."""
    from plant.wheel import slip_ratio

    toml = tmp_path / "go.toml"
    toml.write_text(f'name = "go"\nvehicle = "{vehicle}"\n'
                    '[[phase]]\nduration_s = 0.1\nthrottle = 1.0\n'
                    '[[phase]]\nduration_s = 0.1\nbrake = 1.0\n')
    scenario = load_scenario(str(toml))
    out = tmp_path / "go"
    out.mkdir()
    phase_ride.ride(scenario, out, 1.0 / scenario.tree.plant.step_s, plot=False)
    rows = signals(out)
    r, eps = scenario.tree.plant.vehicle.wheel_radius_m, scenario.tree.plant.tyre.slip_eps_mps
    assert len(rows) == round(0.2 / scenario.tree.plant.step_s) + 1  # every step a row
    assert max(abs(row["slip"]) for row in rows) > 0.02  # the levers make the tyre slip
    for row in rows:
        own = -slip_ratio(row["wheel_speed_radps"], row["speed_mps"], r, eps)
        assert row["slip"] == pytest.approx(own, abs=1e-4), row


def test_a_study_phase_rides_t0_row_has_the_grade_it_starts_on(tmp_path):
    """The t = 0 row's grade_pct is the road's under the car at the start, as a profile ride's
    and a scooter ride's t = 0 rows give it: a phase ride starting on an 8 % hill wrote 0 there,
    then 8 from the first step on."""
    toml = tmp_path / "hill.toml"
    toml.write_text('name = "hill"\nvehicle = "ev-speed-pi"\n'
                    '[[phase]]\nduration_s = 0.1\nthrottle = 0.3\ngrade_pct = 8\n')
    out = tmp_path / "hill"
    out.mkdir()
    phase_ride.ride(load_scenario(str(toml)), out, 100.0, plot=False)
    rows = signals(out)
    assert [r["grade_pct"] for r in rows] == [8.0] * len(rows)
    assert (rows[0]["throttle"], rows[0]["brake"]) == (0.0, 0.0)  # the levers still at rest
