"""Down a slope at the edge between drive and coast regen: the state must not switch to and fro.

On the default ride's 3 % downhill (95 to 105 s) coasting with KERS slows the scooter and
freewheeling speeds it up, so holding the speed takes a throttle at the deadband's edge: the
firmware switched DRIVE <-> REGEN about 9 times a second there, the motor current a 0 .. -1.5 A
saw tooth. A throttle wavering by a count or two must not switch (the firmware's hysteresis),
and a rider does not correct every mm/s (the rider's notice threshold).
"""

import csv
from pathlib import Path

from firmware import states
from hil.harness import run_sil
from hil.scenario import load_scenario


def ride(tmp_path: Path, scenario: str, t0_s: float, t1_s: float) -> list[dict[str, str]]:
    """The signals.csv rows from t0_s to t1_s of a SIL ride of ``scenario`` (TOML text)."""
    (tmp_path / "s.toml").write_text(scenario)
    summary = run_sil(load_scenario(str(tmp_path / "s.toml")), tmp_path, plot=False)  # no run.png
    assert summary["faults"] == 0
    with (tmp_path / "signals.csv").open() as f:
        return [r for r in csv.DictReader(f) if t0_s <= float(r["t_s"]) < t1_s]


def drive_regen_switches(rows: list[dict[str, str]]) -> int:
    pair = {states.DRIVE, states.REGEN}
    codes = [int(r["state"]) for r in rows]
    return sum(1 for a, b in zip(codes, codes[1:]) if a != b and {a, b} == pair)


EDGE = """name = "edge"
[[phase]]
duration_s = 1
[[phase]]
duration_s = 5
throttle = 1.0
grade_pct = -3
[[phase]]
duration_s = 10
throttle = 0.05
grade_pct = -3
[set]
"firmware.cruise_enabled" = false
"""


def test_a_throttle_held_on_the_deadband_edge_down_a_slope_stays_in_coast_regen(tmp_path):
    # The lever held still at the deadband's edge (5 % of the travel): only the handlebar's
    # sensor noise (plant.sensors.handlebar_noise_v, 2.5 counts) moves the reading.
    rows = ride(tmp_path, EDGE, 7.0, 16.0)
    assert drive_regen_switches(rows) == 0  # it was 180 in these 9 s
    assert all(int(r["state"]) == states.REGEN for r in rows)
    assert max(float(r["motor_current_cmd_a"]) for r in rows) < 0.0


# The default ride's approach to its downhill (m365-urban, 80 to 107 s) from a standstill.
PROFILE = """t_s,speed_mps,grade_pct
0,0,0
2,0,0
7,3.0,0
10,3.0,0
13,5.5,0
25,5.5,-3
35,5.5,-3
37,5.5,0
"""


def test_the_rider_following_the_profile_down_a_slope_switches_drive_and_regen_rarely(
        tmp_path):
    (tmp_path / "p.csv").write_text(PROFILE)
    # Cruise off: the rider alone holds the speed (cruise would take over after 5 s steady).
    rows = ride(tmp_path, 'name = "downhill"\nprofile = "p.csv"\n'
                          '[set]\n"firmware.cruise_enabled" = false\n', 25.0, 35.0)
    speeds = [float(r["speed_mps"]) for r in rows]
    assert max(abs(v - 5.5) for v in speeds) < 0.3  # still following the profile
    # A correction or two each way in the 10 s, not the rider hunting on the edge.
    assert drive_regen_switches(rows) <= 6
