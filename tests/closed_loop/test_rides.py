"""Closed-loop rides through the harness (SIL: the real codec and plant, no bus)."""

import csv
from pathlib import Path

import pytest

from hil import codec as C
from hil import loops
from hil.harness import make_nodes
from hil.scenario import load_scenario, load_vehicle


def ride(tmp_path: Path, phases: list[tuple[float, float, float, float]],
         *overrides: str, name: str = "ride") -> list[dict[str, float]]:
    lines = [f'name = "{name}"', 'vehicle = "m365-bench"', "seed = 1"]
    for duration, throttle, brake, grade in phases:
        lines += ["[[phase]]", f"duration_s = {duration}", f"throttle = {throttle}",
                  f"brake = {brake}", f"grade_pct = {grade}"]
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / f"{name}-out"
    out.mkdir()
    # The harness's loop and recorder without its summary plot (run_sil would draw run.png).
    plant, firmware, _ = make_nodes(load_scenario(str(path), overrides=overrides),
                                    C.Codec(), out, 100.0)
    loops.run_sil(plant, firmware)
    plant.close_recording()
    assert firmware.fault_bits_seen == 0, firmware.fault_bits_seen
    with open(out / "signals.csv") as f:
        return [{k: float(v) if v else float("nan") for k, v in row.items()}
                for row in csv.DictReader(f)]


def between(rows: list[dict[str, float]], t0: float, t1: float) -> list[dict[str, float]]:
    return [r for r in rows if t0 <= r["t_s"] < t1]


def test_cruise_engages_once_throttle_and_speed_are_steady_and_holds_speed(
        tmp_path: Path) -> None:
    """Full throttle, then half from 5 s: at 0.5 the scooter still accelerates (5.8 m/s at 10 s,
    where a steady throttle alone engaged cruise) until its speed settles at 6.79 m/s by about
    14.5 s; cruise engages once the throttle and the speed have both been steady for 5 s, and
    after letting go of the throttle holds the speed."""
    rows = ride(tmp_path, [(1.0, 0.0, 0.0, 0.0), (4.0, 1.0, 0.0, 0.0), (20.0, 0.5, 0.0, 0.0),
                           (4.0, 0.0, 0.0, 0.0)], name="cruise")
    engaged = next(r for r in rows if r["state"] == 4)
    five_s_before = min(rows, key=lambda r: abs(r["t_s"] - (engaged["t_s"] - 5.0)))
    assert engaged["t_s"] > 15.0, engaged["t_s"]  # not 5 s after the throttle steadied
    assert abs(engaged["speed_mps"] - five_s_before["speed_mps"]) <= 0.01
    held = between(rows, 25.5, 29.0)
    assert all(r["state"] == 4 for r in held)  # CRUISE after letting go of the throttle
    speeds = [r["speed_mps"] for r in held]
    assert max(speeds) - min(speeds) < 0.1 and min(speeds) > 2.0


def test_limiter_holds_25_kmh_downhill_by_regenerating(tmp_path: Path) -> None:
    rows = ride(tmp_path, [(1.0, 0.0, 0.0, 0.0), (16.0, 1.0, 0.0, -5.0)],
                "firmware.cruise_enabled=false", name="downhill")
    late = between(rows, 9.0, 17.0)
    assert max(r["speed_mps"] for r in late) <= 25.0 / 3.6 + 0.15
    assert min(r["motor_current_a"] for r in late) < 0.0  # it regenerates to hold the limit


LEVELS = ("weak", "medium", "strong")


@pytest.fixture(scope="module")
def coast_rides(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[dict[str, float]]]:
    """Full throttle to the limit, then coast to a stop at each KERS level."""
    tmp = tmp_path_factory.mktemp("coast")
    return {level: ride(tmp, [(1.0, 0.0, 0.0, 0.0), (9.0, 1.0, 0.0, 0.0),
                              (24.0, 0.0, 0.0, 0.0)],
                        f"firmware.kers_level={level}", "firmware.cruise_enabled=false",
                        name=f"coast-{level}")
            for level in LEVELS}


@pytest.mark.parametrize("level", LEVELS)
def test_coast_regen_jerk_is_at_most_2_mps3_over_10_ms(
        coast_rides: dict[str, list[dict[str, float]]], level: str) -> None:
    # From after the throttle's own ramp-down, while rolling (at standstill the rolling
    # resistance vanishes at once: that step is the road's, not the regen's).
    coast = [r for r in between(coast_rides[level], 10.3, 34.0) if r["speed_mps"] > 0.05]
    for a, b in zip(coast, coast[1:]):
        assert abs(b["accel_mps2"] - a["accel_mps2"]) / (b["t_s"] - a["t_s"]) <= 2.0, a["t_s"]


@pytest.mark.parametrize("level", LEVELS)
def test_the_fade_stops_cleanly(coast_rides: dict[str, list[dict[str, float]]],
                                level: str) -> None:
    # While the speed crosses the fade band (fade start down to fade end) the coast regen
    # current decays monotonically from the full KERS level to exactly 0, never reversing
    # sign and never chattering back up; the coast gate switching off inside the band
    # (coast_regen_off_speed_mps) only takes it to 0 sooner.
    fw = load_vehicle("m365-bench")[1].firmware
    start, end = fw.regen_fade_start_speed_mps, fw.regen_fade_end_speed_mps
    full_a = getattr(fw, f"coast_regen_{level}_a")
    coast = between(coast_rides[level], 10.3, 34.0)
    first = next(i for i, r in enumerate(coast) if r["speed_mps"] <= start)
    last = next(i for i, r in enumerate(coast) if r["speed_mps"] <= end)
    band = coast[first - 1:last + 1]  # from the last row above the band to the first below
    currents = [r["motor_current_a"] for r in band]
    assert len(band) > 100, len(band)  # the band takes seconds to cross, not one sample
    assert currents[0] == pytest.approx(-full_a, abs=0.02)  # entering it at the full level
    assert max(currents) <= 0.0, max(currents)  # regen throughout: no sign flip
    for a, b in zip(band, band[1:]):
        assert b["motor_current_a"] >= a["motor_current_a"], (a, b)  # |I| only decreases
    assert currents[-1] == 0.0 and currents.index(0.0) < len(currents) - 10
    # a fade, not a cut at some threshold: halfway through the band about half the current
    mid = min(band, key=lambda r: abs(r["speed_mps"] - (start + end) / 2))
    assert -mid["motor_current_a"] == pytest.approx(full_a / 2, rel=0.1), mid


def test_kers_levels_give_increasing_deceleration(
        coast_rides: dict[str, list[dict[str, float]]]) -> None:
    decels = []
    for level in LEVELS:
        window = between(coast_rides[level], 12.0, 13.5)
        decels.append(-sum(r["accel_mps2"] for r in window) / len(window))
    assert decels[0] < decels[1] < decels[2], decels


def test_braking_on_a_full_battery_stops_within_bms_limits(tmp_path: Path) -> None:
    rows = ride(tmp_path, [(1.0, 0.0, 0.0, 0.0), (9.0, 1.0, 0.0, 0.0), (8.0, 0.0, 1.0, 0.0)],
                "plant.battery.initial_soc_pct=100", "firmware.cruise_enabled=false",
                name="full-battery")
    assert rows[-1]["speed_mps"] < 0.05
    assert max(r["battery_voltage_v"] for r in rows) <= 42.0
    assert max(-r["battery_current_a"] for r in rows) <= 6.0
