"""signals.csv's ``friction_brake_force_n``: the scooter's friction brake over time, beside the
motor's regeneration (a full-lever stop showed only its total, the flows' friction brake)."""

import csv

import pytest

from hil.harness import plan_sil, ride_sil
from hil.scenario import load_scenario


@pytest.mark.parametrize("overrides", [(), ("plant.tyre_slip.enabled=true",)])
def test_a_full_lever_stop_records_the_friction_brakes_force_whose_work_is_its_flow(
        tmp_path, overrides):
    toml = tmp_path / "stop.toml"
    toml.write_text('name = "stop"\nvehicle = "m365-bench"\nseed = 1\n'
                    "[[phase]]\nduration_s = 1\n"
                    "[[phase]]\nduration_s = 8\nthrottle = 1.0\n"
                    "[[phase]]\nduration_s = 9\nbrake = 1.0\n")
    scenario = load_scenario(str(toml), overrides)
    out = tmp_path / "out"
    out.mkdir()
    summary = ride_sil(scenario, plan_sil(scenario, None), out)
    with (out / "signals.csv").open() as f:
        rows = [{k: float(v) if v else float("nan") for k, v in r.items()}
                for r in csv.DictReader(f)]
    full_n = scenario.tree.plant.brake.max_force_n
    braking = [b for a, b in zip(rows, rows[1:]) if a["brake"] == 1.0 and b["speed_mps"] > 0.0]
    assert len(braking) > 100
    assert all(r["friction_brake_force_n"] == pytest.approx(full_n, rel=1e-9) for r in braking)
    # the motor regenerates beside it for part of the stop (negative current)
    assert any(r["motor_current_a"] < -1.0 for r in braking)
    # nothing before the lever, nothing once stopped (held, no work)
    assert all(r["friction_brake_force_n"] == 0.0 for r in rows if r["t_s"] <= 9.0)
    assert rows[-1]["speed_mps"] == 0.0 and rows[-1]["friction_brake_force_n"] == 0.0
    # its work over the distance ridden is the summary's friction brake flow
    work_wh = sum(b["friction_brake_force_n"] * (b["distance_m"] - a["distance_m"])
                  for a, b in zip(rows, rows[1:])) / 3600.0
    assert work_wh == pytest.approx(summary["energy_flows_wh"]["friction_brake"], rel=1e-3)
    assert work_wh > 0.1
