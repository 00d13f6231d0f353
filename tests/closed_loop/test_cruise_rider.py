"""A profile's rider held by cruise control below the speed it wants lets go of the throttle
and twists it again, as a rider of the stock scooter does, and reaches its target.

Cruise engages after 5 s of steady throttle, full throttle included, and releases only when
the throttle opens above the lowest it has been since: a rider who held it wide open stayed
at the speed cruise took, for good."""

import csv
from pathlib import Path

from hil.harness import run_sil
from hil.scenario import load_scenario

HEAVY = """name = "m365-heavy"
[firmware]
kers_level = "strong"
[plant.vehicle]
rider_mass_kg = 110.0
[plant.battery]
capacity_ah = 7.8
[plant.bank]
enabled = false
"""

# Up to 6 m/s, climbing 8 m, then down 5 m: full throttle for over 5 s while still accelerating.
HILLS = """t_s,speed_mps,altitude_m
0,0,10
3,0,10
13,6,12
40,6,20
60,6,15
70,0,15
75,0,15
"""


def _rows(out: Path) -> list[dict[str, float]]:
    with (out / "signals.csv").open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _errors(rows: list[dict[str, float]], t0_s: float, t1_s: float) -> list[float]:
    return [r["target_speed_mps"] - r["speed_mps"] for r in rows if t0_s <= r["t_s"] < t1_s]


def test_the_heavy_rider_leaves_cruise_and_reaches_its_target(tmp_path: Path) -> None:
    """README's m365-heavy: cruise took over at 38 s at 5.07 m/s, still accelerating at full
    throttle, and held it against the 6.67 m/s target until 67 s."""
    (tmp_path / "m365-heavy.toml").write_text(HEAVY)
    out = tmp_path / "run"
    out.mkdir()
    summary = run_sil(load_scenario("m365-urban", duration_s=66.0,
                                    vehicle=str(tmp_path / "m365-heavy.toml")), out)
    assert summary["faults"] == 0
    errors = _errors(_rows(out), 46.0, 66.0)  # the profile holds 6.67 m/s here
    assert max(abs(e) for e in errors) < 0.2, max(errors)


def test_a_rider_climbing_at_full_throttle_leaves_cruise_and_reaches_its_target(
        tmp_path: Path) -> None:
    """On the m365 cruise took over at 3.8 m/s against 6 m/s and held it for 45 s with the
    throttle wide open (13.4 A of 25 A), regenerating 5 A on the descent."""
    (tmp_path / "hills.csv").write_text(HILLS)
    (tmp_path / "hills.toml").write_text(
        'name = "hills"\nvehicle = "m365"\nseed = 1\nprofile = "hills.csv"\n')
    out = tmp_path / "run"
    out.mkdir()
    summary = run_sil(load_scenario(str(tmp_path / "hills.toml"), duration_s=60.0), out)
    assert summary["faults"] == 0
    rows = _rows(out)
    errors = _errors(rows, 26.0, 60.0)  # the profile holds 6 m/s here
    assert max(abs(e) for e in errors) < 0.2, max(errors)
    assert not [r["t_s"] for r in rows if r["throttle"] >= 0.99 and r["motor_current_a"] < 0.0]
