"""The single_wheel car (EV/HEV presets): the machine's braking within its current limit with
the friction brake taking the rest, a nearly full battery taking no more than its room (a full
one no charge), normal load M g on the lumped wheel, low-speed rolling resistance, and the
ledger's electromechanical gap (the speed estimate it rests on)."""


import pytest

from hil.params import set_param
from hil.scenario import load_vehicle
from plant import tyre
from plant.single_wheel import SingleWheelCar
from plant.two_axle import TwoAxleCar


def _tree(preset, **params):
    tree = load_vehicle(preset)[1]
    for name, value in params.items():
        tree = set_param(tree, name.replace("__", "."), value)
    return tree


def _ev(speed_mps=20.0, **params):
    # SOC 60 %: the battery has room for regeneration.
    return SingleWheelCar(_tree("ev-iswara", plant__vehicle__initial_speed_mps=speed_mps,
                                plant__battery__initial_soc_pct=60.0, **params))


def test_braking_beyond_the_machine_limit_regenerates_at_the_limit():
    car = _ev()
    limit_nm = car.motor_max_wheel_nm
    for k in range(20):
        s = car.step(-3.0 * limit_nm)
        assert s.motor_wheel_torque_nm >= -limit_nm * (1.0 + 1e-9)
        if k > 0:  # after the first step's current rise (L / R = 60 us, 5 ms steps)
            assert s.motor_wheel_torque_nm == pytest.approx(-limit_nm, rel=1e-9)
        assert abs(s.motor_current_a) <= car.current_limit_a * (1.0 + 1e-9)
        assert s.battery_current_a < 0.0  # regenerating


def test_friction_brake_takes_only_what_the_machine_cannot():
    car = _ev()
    limit_nm = car.motor_max_wheel_nm
    for _ in range(int(0.5 / car.step_s)):  # ten pressure-lag time constants
        s = car.step(-(limit_nm + 100.0))
    assert s.motor_wheel_torque_nm == pytest.approx(-limit_nm, rel=1e-9)
    assert s.friction_torque_nm == pytest.approx(100.0, rel=1e-3)


def test_nearly_locked_wheel_decelerates_at_mu_times_g():
    # No road load; a friction torque far beyond the tyre's grip all but locks the wheel:
    # the car decelerates at mu(slip) g, its whole weight on the tyre.
    car = _ev(plant__vehicle__rolling_resistance=0.0, plant__axles__drag_coefficient=0.0)
    g = car.tree.plant.vehicle.gravity_mps2
    for _ in range(int(0.5 / car.step_s)):
        s = car.step(0.0, friction_demand_nm=20000.0)
    v0, n = car.v, 40
    for _ in range(n):
        s = car.step(0.0, friction_demand_nm=20000.0)
    assert s.slip < -0.98  # the brake's w / theta law leaves the wheel a slow creep
    mu = -tyre.burckhardt_mu(s.slip, *tyre.BURCKHARDT["dry"])
    assert (v0 - car.v) / (n * car.step_s) == pytest.approx(mu * g, rel=3e-3)


def test_rolling_resistance_acts_at_walking_speed():
    # Coasting at 0.5 m/s on the level with no drag: C_rr M g decelerates mass and wheel.
    car = _ev(0.5, plant__axles__drag_coefficient=0.0)
    vc = car.tree.plant.vehicle
    m, r, j = car.mass_kg, vc.wheel_radius_m, car.wheel.inertia_kgm2
    for _ in range(20):  # the free wheel's slip settles
        car.step(0.0)
    v0, n = car.v, 20
    for _ in range(n):
        car.step(0.0)
    decel = (v0 - car.v) / (n * car.step_s)
    assert decel == pytest.approx(vc.rolling_resistance * m * vc.gravity_mps2 / (m + j / r ** 2),
                                  rel=0.01)


@pytest.mark.parametrize("soc_pct", [100.0, 99.99])
@pytest.mark.parametrize("model", ["ecm", "constant_voltage"])
def test_a_nearly_full_battery_takes_only_its_room_and_a_full_one_no_charge(soc_pct, model):
    # hev-brake from 20 m/s, the machine's full braking torque held 0.1 s, released 0.1 s:
    # every release leaves a generating current in the winding (L / R = 25 ms, 1 ms steps).
    # The stiff 200 V supply (ecm: read as dc_machine.supply_v) holds the back-EMF; the 48 V
    # constant_voltage pack cannot (above the machine's base speed nothing stops it generating).
    car = SingleWheelCar(_tree("hev-brake", plant__vehicle__initial_speed_mps=20.0,
                               plant__battery__initial_soc_pct=soc_pct,
                               plant__battery__model=model))
    limit_nm = car.motor_max_wheel_nm
    for k in range(int(6.0 / car.step_s)):
        full = car.battery.soc_frac >= 1.0
        s = car.step(-limit_nm if (k // 100) % 2 == 0 else 0.0)
        assert car.battery.soc_frac <= 1.0
        if full:
            assert s.battery_current_a >= -1e-9  # never charging (to rounding)
    assert car.ledger.balance_error_pct() <= 0.1


def _gaps(led):
    return sum(v for k, v in led.terms.items() if k.startswith("gap_"))


def test_ledger_imbalance_is_exactly_its_reported_gaps_and_they_are_tiny():
    car = _ev(5.0)
    limit_nm = car.motor_max_wheel_nm
    drive_j = 0.0
    for k in range(800):  # hard drive, then hard regeneration
        demand = 0.5 * limit_nm if k < 400 else -0.5 * limit_nm
        s = car.step(demand)
        drive_j += abs(s.motor_wheel_torque_nm * s.distance_m / car.wheel.radius_m)
    led = car.ledger
    gap = led.terms["gap_electromechanical"]
    assert gap != 0.0
    # Not counted in the balance, so the balance shows them: sources - sinks = the gaps.
    assert led.sources_j() - led.sinks_j() == pytest.approx(_gaps(led), rel=1e-6, abs=1e-9)
    assert abs(gap) <= 1e-5 * drive_j


def test_two_axle_net_tyre_force_is_drive_less_regen():
    car = TwoAxleCar(_tree("awd-regen", plant__vehicle__initial_speed_mps=10.0,
                           plant__battery__initial_soc_pct=60.0))
    out = car.step(0.0, 500.0, 0.0, 0.0, rear_regen_n=200.0)
    assert out["drive_force_n"] == -700.0
    assert car.step(300.0, 0.0, 0.0, 0.0)["drive_force_n"] == 300.0


@pytest.mark.parametrize("k_max", [1.0, 0.6])
def test_controller_ratio_is_limited_against_the_sagging_terminal_voltage(k_max):
    # Full throttle up 30 % from rest on ev-speed-pi (2000 A limit, 0.05 ohm battery): the
    # terminal voltage sags far below the OCV, and the ratio K = VH / VL <= K_max holds
    # against it, so the battery never carries more than K_max times the machine's current
    # (limited against the OCV it carried up to 1.9 times it at K_max = 1).
    car = SingleWheelCar(_tree("ev-speed-pi", plant__drivetrain__boost_max_ratio=k_max))
    for _ in range(int(3.0 / car.step_s)):
        s = car.step(car.motor_max_wheel_nm, grade_pct=30.0)
        assert abs(s.battery_current_a) <= k_max * abs(s.motor_current_a) * (1.0 + 1e-9) + 1e-9
    assert s.motor_current_a > 0.0 and s.speed_mps > 5.0
    assert abs(car.ledger.balance_error_pct()) < 1e-2  # the wheel spinning up: ~1e-3 %
