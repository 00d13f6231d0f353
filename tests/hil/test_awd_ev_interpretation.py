"""The readings of the AWD and EV figures that hil/studies document (module notes there)."""

import json
import math

import pytest

from hil.scenario import load_profile, load_vehicle
from hil.studies import awd, ev_speed_pi


def test_awd_coast_figures_imply_one_vehicle():
    m, r, c = awd.implied_vehicle()
    assert m == pytest.approx(1884.9) and r == pytest.approx(383.54)
    assert 558.91 / c == pytest.approx(0.08, abs=0.005)  # both shares within their rounding
    assert 1501.36 / c == pytest.approx(0.21, abs=0.005)
    tree = load_vehicle("awd-regen")[1]
    assert tree.plant.vehicle.mass_kg == pytest.approx(m, abs=0.1)


def _regen(tree, cycle, mode):
    prof = load_profile(cycle)
    return awd.drive_cycle(tree, prof.t_s, prof.speed_mps, mode)


def test_awd_shares_are_of_the_rated_capacity_that_fixes_the_gear():
    tree = load_vehicle("awd-regen")[1]
    c = awd.rated_capacity_n(tree)
    assert c == pytest.approx(awd.implied_vehicle()[2], rel=0.005)
    assert c == pytest.approx(awd.motor_force_capacity_n(tree, 1.0))  # constant-torque region
    assert 558.91 / c == pytest.approx(0.08, abs=0.005)
    assert 1501.36 / c == pytest.approx(0.21, abs=0.005)


def test_awd_high_mode_regenerates_more_than_low_on_udds():
    tree = load_vehicle("awd-regen")[1]
    low, high = (_regen(tree, "udds", m) for m in ("LOW", "HIGH"))
    assert high["regen_j"] > 1.2 * low["regen_j"]
    assert high["ledger"].balance_error_pct() <= 0.1 and low["ledger"].balance_error_pct() <= 0.1


@pytest.mark.parametrize("mode", ["LOW", "HIGH"])
def test_awd_regeneration_never_exceeds_the_mode_budget(mode):
    tree = load_vehicle("awd-regen")[1]
    res = _regen(tree, "us06", mode)
    braking = [s for s in res["segments"] if s[1] > 0.0]
    assert braking and any(s[3] > 0.0 for s in braking)  # some braking goes beyond the budget
    for v, brake_n, regen_n, friction_n, budget_n in braking:
        own = min(awd.coast_force_n(tree, mode, v), awd.motor_force_capacity_n(tree, v))
        assert regen_n <= own * (1.0 + 1e-9) + 1e-9
        assert regen_n == pytest.approx(min(brake_n, own), rel=1e-9, abs=1e-9)  # gentle: all regen
        assert regen_n + friction_n == pytest.approx(brake_n, rel=1e-9)


def test_awd_without_a_budget_both_modes_regenerate_the_same():
    """With decelerations no trace reaches, the motor's capacity bounds both modes alike: the
    difference between LOW and HIGH comes from the mode's budget alone."""
    tree = load_vehicle("awd-regen")[1]
    st = tree.plant.study._replace(coast_low_decel_mps2=100.0, coast_high_decel_mps2=200.0)
    unbounded = tree._replace(plant=tree.plant._replace(study=st))
    low, high = (_regen(unbounded, "udds", m) for m in ("LOW", "HIGH"))
    assert low["regen_j"] == pytest.approx(high["regen_j"], rel=1e-12)
    assert low["regen_j"] > _regen(tree, "udds", "HIGH")["regen_j"]


def test_awd_range_gain_of_high_over_low_is_positive_on_wltc_class3():
    tree = load_vehicle("awd-regen")[1]
    low, high = (_regen(tree, "wltc-class3", m) for m in ("LOW", "HIGH"))
    assert high["range_km"] > low["range_km"]
    assert high["net_j"] < low["net_j"] and high["traction_j"] == pytest.approx(low["traction_j"])


def test_a_derived_row_prints_derived_and_is_recorded_as_derived(tmp_path):
    from hil.reproduce import format_tables, reproduce
    from hil.studies.common import Row

    ok = Row("awd", "c", "q", 1.0, 1.01, "1", 0.03, derived=True)
    off = Row("awd", "c", "q2", 1.0, 1.5, "1", 0.03, derived=True)
    assert ok.ok and not off.ok
    lines = format_tables([ok, off]).splitlines()
    assert lines[-2].endswith("derived") and lines[-1].endswith("FAIL")
    rows = reproduce("awd", tmp_path, progress=False, echo=False)
    data = json.loads((tmp_path / "reproduce.json").read_text())["rows"]
    marked = [d for d in data if d["derived"]]
    assert len(marked) == sum(r.derived for r in rows) == 4
    assert {d["quantity"] for d in marked} == {"front-axle coast force",
                                               "share of the front motor's rated capacity"}
    assert all(d["ok"] for d in marked)
    assert not any(d["derived"] for d in data if d["case"].startswith("WLTP"))
    assert "derived" in (tmp_path / "reproduce.csv").read_text().splitlines()[0].split(",")


def test_ev_reference_is_a_trapezoid_whose_distance_scales_with_speed():
    ref = ev_speed_pi.constant_reference(40.0 / 3.6, 3.0)
    assert ref(1.5) == pytest.approx(20.0 / 3.6) and ref(10.0) == pytest.approx(40.0 / 3.6)
    assert ref(22.5) == pytest.approx(20.0 / 3.6) and ref(30.0) == 0.0
    # Ideal tracking covers V (22.5 s - T_r / 2): 233 m and 349 m give T_r = 3.06 s and 3.12 s.
    for published, kmh in ((233.0, 40.0), (349.0, 60.0)):
        t_r = 2.0 * (22.5 - published / (kmh / 3.6))
        assert t_r == pytest.approx(3.0, abs=0.15)
    tree = load_vehicle("ev-speed-pi")[1]
    res = ev_speed_pi.simulate(tree, ev_speed_pi.constant_reference(60.0 / 3.6, 3.0), 30.0)
    assert res["distance_m"] == pytest.approx(349.0, rel=0.03)
    assert math.isfinite(ev_speed_pi.crossing_lag_s(
        res["trace"], ev_speed_pi.constant_reference(60.0 / 3.6, 3.0), 40.0 / 3.6, 0.005))
