"""Cruise and the speed-following rider at full throttle.

Cruise engages once the throttle and the speed have stayed steady for 5 s, full throttle
included, and releases only when the throttle opens above the lowest it has been since: a rider
held wide open by cruise below the speed it wants lets go of the throttle and twists it again,
as a rider of the stock scooter does. Accelerating, the speed is not steady, so that happens
only where full throttle holds a steady speed below the target: on a climb."""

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

# Up to 6 m/s, then 258 m of road at 8 % (20.64 m up) and flat: on the climb full throttle slows
# to about 5.2 m/s, steady enough for cruise from 53.92 s (5.25 m/s); the road flattens at 61 s.
CLIMB = """t_s,speed_mps,altitude_m
0,0,10
3,0,10
13,6,10
56,6,30.64
82,6,30.64
"""


def _rows(out: Path) -> list[dict[str, float]]:
    with (out / "signals.csv").open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _errors(rows: list[dict[str, float]], t0_s: float, t1_s: float) -> list[float]:
    return [r["target_speed_mps"] - r["speed_mps"] for r in rows if t0_s <= r["t_s"] < t1_s]


def test_a_heavy_rider_at_full_throttle_is_not_held_by_cruise_below_its_target(
        tmp_path: Path) -> None:
    """README's m365-heavy, its rider never letting go of the throttle (the re-twist off): cruise
    waits for a steady speed, so full throttle held while still accelerating latches nothing on
    the way (with a steady throttle alone it latched 5.07 m/s at 38 s against the 6.67 m/s
    target, and held it until 67 s); it engages only from 52.84 s, at 6.73 m/s, above the
    target."""
    (tmp_path / "m365-heavy.toml").write_text(HEAVY)
    out = tmp_path / "run"
    out.mkdir()
    summary = run_sil(load_scenario("m365-urban", ("plant.rider.cruise_reaction_s=1000",),
                                    duration_s=56.0, vehicle=str(tmp_path / "m365-heavy.toml")),
                      out, plot=False)  # no run.png: the rows are checked, not the plot
    assert summary["faults"] == 0
    errors = _errors(_rows(out), 46.0, 56.0)  # the profile holds 6.67 m/s here
    assert max(abs(e) for e in errors) < 0.2, max(errors)


def _climb(tmp_path: Path, *overrides: str) -> list[dict[str, float]]:
    (tmp_path / "climb.csv").write_text(CLIMB)
    (tmp_path / "climb.toml").write_text(
        'name = "climb"\nvehicle = "m365"\nseed = 1\nprofile = "climb.csv"\n')
    out = tmp_path / "run"
    out.mkdir()
    summary = run_sil(load_scenario(str(tmp_path / "climb.toml"), overrides), out, plot=False)
    assert summary["faults"] == 0
    return _rows(out)


def test_a_rider_held_by_cruise_on_a_climb_twists_again_and_reaches_its_target(
        tmp_path: Path) -> None:
    """On the 8 % climb full throttle settles at about 5.2 m/s against 6 m/s and cruise takes
    it with the throttle wide open (53.92 s); the rider lets go and twists again (1.3 s
    later), so on the flat after the climb it reaches its target (0.14 m/s at most from 72 s,
    its overshoot over by 67 s). Holding on (the re-twist off, cruise_reaction_s = 1000 s), cruise
    kept 5.25 m/s from 53.92 s, 0.75 m/s short on the flat."""
    rows = _climb(tmp_path)
    assert [r for r in rows if r["t_s"] < 60.0 and r["state"] == 4]  # cruise took the climb
    errors = _errors(rows, 72.0, 82.0)  # on the flat after the climb
    assert max(abs(e) for e in errors) < 0.2, max(errors)
