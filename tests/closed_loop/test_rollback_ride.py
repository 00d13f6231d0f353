"""A scooter that rolls back down a hill (``allow_rollback``) with the throttle at 0: the
firmware sees the direction in WHEEL_SPEED's HallReverse and asks no regen, so the motor never
drives the roll and the battery gives it nothing (coast regen at -4 A pushed it backwards, the
battery discharging 2 A)."""

import csv
from pathlib import Path

from hil.harness import run_sil
from hil.scenario import load_scenario

# Throttle on the flat, then coasting up 20 %: the scooter stops and rolls back past the coast
# regen gate's 1.67 m/s.
SCENARIO = """name = "up20-rollback"
vehicle = "m365"
seed = 3
[[phase]]
duration_s = 0.6
[[phase]]
duration_s = 2
throttle = 1
[[phase]]
duration_s = 3.4
grade_pct = 20
[set]
"plant.vehicle.allow_rollback" = true
"""


def test_rolling_back_with_the_throttle_at_0_the_motor_never_motors(tmp_path: Path) -> None:
    path = tmp_path / "rollback.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    out.mkdir()
    summary = run_sil(load_scenario(str(path)), out, plot=False)
    with open(out / "signals.csv") as f:
        rows = [{k: float(v) for k, v in row.items() if v} for row in csv.DictReader(f)]
    back = [r for r in rows if r["speed_mps"] < 0.0]
    assert min(r["speed_mps"] for r in back) < -2.0  # rolled back past the coast regen gate
    assert all(r["throttle"] == 0.0 for r in back)
    for r in back:
        assert r["motor_torque_nm"] * r["speed_mps"] <= 0.0, r
        assert r["battery_current_a"] <= 0.0, r  # the motor draws nothing from the pack
    assert summary["energy_balance_error_pct"] <= 0.1
