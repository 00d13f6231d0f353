"""The studies' cars (plant/two_axle.py, plant/single_wheel.py) against closed forms."""

import pytest

from hil.params import set_param
from hil.scenario import load_vehicle
from plant.single_wheel import SingleWheelCar
from plant.two_axle import TwoAxleCar, motor_force_capacity_n, road_load_n


def _tree(preset, **params):
    tree = load_vehicle(preset)[1]
    for name, value in params.items():
        tree = set_param(tree, name.replace("__", "."), value)
    return tree


def _no_road_load(preset, **params):
    return _tree(preset, plant__vehicle__rolling_resistance=0.0,
                 plant__axles__drag_coefficient=0.0, **params)


def test_two_axle_friction_stop_matches_constant_deceleration():
    tree = _no_road_load("awd-regen", plant__vehicle__initial_speed_mps=20.0)
    car = TwoAxleCar(tree)
    m, force = car.mass_kg, 6000.0
    t = x = 0.0
    while car.speed_mps > 1e-9:  # the stopping step leaves rounding at most
        x += car.step(0.0, 0.0, 0.6 * force, 0.4 * force)["distance_m"]
        t += car.step_s
    assert t - car.step_s < m * 20.0 / force <= t  # it stops within the last step
    # Exact while v is linear in the step; the stopping step books its mean speed times h.
    assert x == pytest.approx(m * 20.0 ** 2 / (2 * force), abs=force / m * car.step_s ** 2)
    flows = car.ledger.as_dict()
    assert flows["friction_brake"] == pytest.approx(0.5 * m * 20.0 ** 2, rel=1e-9)
    assert car.step(0.0, 0.0, force, 0.0)["speed_mps"] == 0.0  # at rest a held brake holds it
    assert car.ledger.balance_error_pct() < 1e-9


def test_two_axle_drive_and_regen_book_the_motor_efficiency_both_ways():
    tree = _no_road_load("awd-regen")
    eta = tree.plant.drivetrain.motor_efficiency
    car = TwoAxleCar(tree)
    m, force, n = car.mass_kg, 3000.0, 500
    x = sum(car.step(force, 0.0, 0.0, 0.0)["distance_m"] for _ in range(n))
    assert car.speed_mps == pytest.approx(force * n * car.step_s / m, rel=1e-12)
    assert car.ledger.as_dict()["battery"] == pytest.approx(force * x / eta, rel=1e-12)
    soc_after_drive = car.soc_frac
    y = sum(car.step(0.0, force, 0.0, 0.0)["distance_m"] for _ in range(n))
    assert car.speed_mps == pytest.approx(0.0, abs=1e-9)
    assert y == pytest.approx(x, rel=1e-9)
    assert car.ledger.as_dict()["battery"] == pytest.approx(force * x * (1 / eta - eta), rel=1e-9)
    assert car.soc_frac > soc_after_drive
    assert car.ledger.balance_error_pct() < 1e-9


def test_two_axle_motor_capacity_is_constant_torque_then_constant_power():
    tree = _tree("awd-regen")
    dt, r = tree.plant.drivetrain, tree.plant.vehicle.wheel_radius_m
    assert motor_force_capacity_n(tree, 1.0) == pytest.approx(dt.max_torque_nm * dt.gear_ratio / r)
    assert motor_force_capacity_n(tree, 40.0) == pytest.approx(dt.max_power_w / 40.0)
    assert road_load_n(tree, 0.0) == pytest.approx(
        tree.plant.vehicle.mass_kg * tree.plant.vehicle.gravity_mps2
        * tree.plant.vehicle.rolling_resistance)


def test_single_wheel_friction_brake_decelerates_mass_and_wheel_inertia():
    """Below the tyre's peak, a held brake torque T decelerates the car by
    T r / (m r^2 + J) once the brake pressure has risen and the slip has settled."""
    tree = _no_road_load("ev-speed-pi", plant__vehicle__initial_speed_mps=15.0)
    car = SingleWheelCar(tree)
    r, m, j = tree.plant.vehicle.wheel_radius_m, car.mass_kg, car.wheel.inertia_kgm2
    torque = 0.2 * m * tree.plant.vehicle.gravity_mps2 * r  # 0.2 g: well inside dry grip
    for _ in range(int(1.0 / car.step_s)):  # pressure lag and slip settle
        car.step(0.0, friction_demand_nm=torque)
    v0, n = car.v, int(1.0 / car.step_s)
    for _ in range(n):
        s = car.step(0.0, friction_demand_nm=torque)
    decel = (v0 - car.v) / (n * car.step_s)
    assert decel == pytest.approx(torque * r / (m * r * r + j), rel=0.01)
    assert -0.05 < s.slip < 0.0  # traction sign convention: braking slip is negative
    assert car.ledger.balance_error_pct() < 0.1
