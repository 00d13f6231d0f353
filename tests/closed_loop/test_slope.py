"""Coasting down a gentle slope near the regen cutoff: regen must not chatter on and off."""

import csv

from hil.harness import run_sil
from hil.scenario import load_scenario

SCENARIO = """name = "slope"
[[phase]]
duration_s = 1
[[phase]]
duration_s = 3
throttle = 0.6
[[phase]]
duration_s = 40
grade_pct = -2.5
[set]
"firmware.cruise_enabled" = false
"""


def test_coast_regen_does_not_chatter_rolling_down_a_slope_near_the_cutoff(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO)
    summary = run_sil(load_scenario(str(tmp_path / "s.toml")), tmp_path, plot=False)  # no run.png
    assert summary["faults"] == 0
    with (tmp_path / "signals.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if float(r["t_s"]) > 8.0]
    speeds = [float(r["speed_mps"]) for r in rows]
    assert 1.0 < min(speeds) and max(speeds) < 2.5  # gravity and regen balance near the cutoff
    regen = [float(r["motor_current_cmd_a"]) < -0.05 for r in rows]
    toggles = sum(1 for a, b in zip(regen, regen[1:]) if a != b)
    assert toggles <= 2  # on/off at most once in 36 s: hysteresis, no chatter
    jerks = [abs(float(b["accel_mps2"]) - float(a["accel_mps2"])) / 0.01
             for a, b in zip(rows, rows[1:])]
    assert max(jerks) <= 2.0


def test_a_stall_on_a_steep_hill_is_reported_as_the_stall_and_its_re_arm(tmp_path):
    """Full throttle up 20 % on the bench scooter stalls the motor; the throttle held open
    then keeps the firmware in INIT. The summary blamed the power-up interlock ("start the
    profile with a standstill") for all of it, though the ride did start standing; now the
    power-up wait is the INIT time before the first arm, and the rest is the stall's re-arm."""
    (tmp_path / "hill.toml").write_text(
        'name = "hill"\nvehicle = "m365-bench"\n[[phase]]\nduration_s = 1\n'
        '[[phase]]\nduration_s = 8\nthrottle = 1.0\ngrade_pct = 20\n')
    summary = run_sil(load_scenario(str(tmp_path / "hill.toml")), tmp_path, plot=False)
    assert abs(summary["interlock_s"] - summary["safe_start_zero_s"]) < 0.01  # armed at once
    assert summary["rearm_faults"] == ["MOTOR_STALL"]
    assert 1.0 < summary["first_rearm_fault_t_s"] < 9.0 - 1.5
    assert summary["rearm_s"] > 1.5
    note = [n for n in summary["notes"] if "INIT" in n]
    assert note == [f"the firmware waited {summary['rearm_s']:.1f} s in INIT after MOTOR_STALL at "
                    f"{summary['first_rearm_fault_t_s']:.2f} s: once it clears, the firmware "
                    "drives again only after the throttle is released to zero for 0.5 s "
                    "(re-arm)"]
