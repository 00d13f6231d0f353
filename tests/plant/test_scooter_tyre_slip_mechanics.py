"""The scooter's front-tyre slip mode (plant.tyre_slip.enabled): the equivalent mass M' with the
front wheel's inertia taken out, the front normal load (static share on a grade, load transfer
clipped to the weight), the stop inside a step, and the standstill hold without rollback."""

import math

import pytest

from plant import vehicle as vehicle_model
from plant.config import BrakeConfig, PlantConfig, TyreSlipConfig, VehicleConfig
from plant.scooter import Scooter

SLIP = TyreSlipConfig(enabled=True)


def _coast_decel(slip):
    vc = VehicleConfig(initial_speed_mps=5.0, drag_area_m2=0.0)
    s = Scooter(PlantConfig(vehicle=vc, tyre_slip=TyreSlipConfig(enabled=slip)), 0)
    for _ in range(100):  # the free front wheel's slip settles
        s.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    v0, n = s.speed_mps, 500
    for _ in range(n):
        s.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    return (v0 - s.speed_mps) / (n * s.step_s), s


def test_coast_down_decelerates_alike_with_and_without_tyre_slip():
    rigid, _ = _coast_decel(False)
    slipping, s = _coast_decel(True)
    vc = s.config.vehicle
    expected = vc.rolling_resistance * vehicle_model.total_mass_kg(vc) * vc.gravity_mps2 / \
        vehicle_model.equivalent_mass_kg(vc)
    assert rigid == pytest.approx(expected, rel=1e-9)
    assert slipping == pytest.approx(rigid, rel=1e-3)
    assert s.energy.balance_error_pct() <= 0.1


def test_front_normal_load_on_a_grade_is_the_static_share_of_the_weight_times_cos():
    vc = VehicleConfig(initial_speed_mps=3.0)
    s = Scooter(PlantConfig(vehicle=vc, tyre_slip=SLIP), 0)
    s.step(0.0, True, 0.0, 0.0, 0.0, 20.0)  # first step: no previous deceleration to transfer
    weight = vehicle_model.total_mass_kg(vc) * vc.gravity_mps2
    assert s.front_normal_n == pytest.approx(SLIP.front_load_fraction * weight / math.sqrt(1.04),
                                             rel=1e-12)


def test_hard_braking_transfers_load_forward_but_never_more_than_the_weight():
    vc = VehicleConfig(initial_speed_mps=8.0)
    s = Scooter(PlantConfig(vehicle=vc, tyre_slip=SLIP, brake=BrakeConfig(max_force_n=1200.0)), 0)
    weight = vehicle_model.total_mass_kg(vc) * vc.gravity_mps2
    loads = []
    for _ in range(400):
        s.step(0.0, True, 0.0, 0.0, 1.0, 0.0)
        loads.append(s.front_normal_n)
    assert max(loads) <= weight
    assert max(loads) == weight  # 12 m/s^2 would put more than the weight on the front


def _stopping_step():
    """Brake to a stop with tyre slip: (the stopping step's sources - sinks, its kinetic drop)."""
    s = Scooter(PlantConfig(vehicle=VehicleConfig(initial_speed_mps=3.0), tyre_slip=SLIP), 0)
    e = s.energy
    for _ in range(5000):
        gap0, kinetic0 = e.sources_j() - e.sinks_j(), e.kinetic_j
        s.step(0.0, True, 0.0, 0.0, 1.0, 0.0)
        if s.speed_mps == 0.0:
            return e.sources_j() - e.sinks_j() - gap0, kinetic0 - e.kinetic_j, s
        assert abs(e.sources_j() - e.sinks_j() - gap0) <= 1e-9  # every moving step closes
    raise AssertionError("never stopped")


def test_braking_to_a_stop_with_tyre_slip_stops_within_the_step_it_crosses_zero():
    # The stop step books the held forces over 0.5 v0 h: its imbalance stays a small part of
    # the kinetic energy it removes (booking v0 h would double it).
    gap, kinetic_drop, s = _stopping_step()
    assert kinetic_drop > 0.0
    assert abs(gap) <= 0.2 * kinetic_drop
    assert s.energy.balance_error_pct() <= 1e-3


def test_braking_to_a_stop_with_tyre_slip_closes_to_rounding_on_the_stopping_step():
    """The stop-in-step books the contact patch's heat with the distance the vehicle then
    covers, fx (r dth - dx), as single_wheel does (it used the wheel step's own distance and
    left fx v1 h / 2, about 10 % of the stopping step's kinetic drop, unbooked)."""
    gap, kinetic_drop, _ = _stopping_step()
    assert abs(gap) <= 1e-6 * kinetic_drop


def test_parked_on_a_steep_grade_without_rollback_it_stays_put():
    s = Scooter(PlantConfig(tyre_slip=SLIP), 0)
    for _ in range(1000):
        s.step(0.0, True, 0.0, 0.0, 0.0, 20.0)
    assert s.speed_mps == 0.0 and s.distance_m == 0.0
