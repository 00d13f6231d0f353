"""The scooter's optional front-tyre slip (plant.tyre_slip): the front wheel's own speed state."""

import pytest

from plant.config import PlantConfig, validate
from plant.scooter import Scooter

START_MPS = 20.0 / 3.6


def slipping_scooter(surface: str, speed_mps: float = START_MPS, **tyre_slip) -> Scooter:
    c = PlantConfig()
    return Scooter(c._replace(
        tyre_slip=c.tyre_slip._replace(enabled=True, surface=surface, **tyre_slip),
        vehicle=c.vehicle._replace(initial_speed_mps=speed_mps)), 1)


def run(s: Scooter, current_a: float, seconds: float, brake: float = 0.0) -> list[tuple]:
    out = []
    for _ in range(round(seconds / s.step_s)):
        s.step(current_a, False, 0.0, 0.0, brake, 0.0)
        out.append((s.t_s, s.speed_mps, s.wheel_speed_mps, s.slip))
    return out


def test_disabled_by_default_and_the_wheel_is_the_vehicle():
    s = Scooter(PlantConfig(vehicle=PlantConfig().vehicle._replace(initial_speed_mps=5.0)), 1)
    assert not s.config.tyre_slip.enabled
    run(s, -10.0, 0.5)
    assert s.wheel_speed_mps == s.speed_mps and s.slip == 0.0 and s.energy.tyre_slip_j == 0.0


@pytest.mark.parametrize("current_a", [-8.0, 8.0])
def test_moderate_regen_or_drive_on_dry_asphalt_keeps_the_wheel_within_2_pct(current_a):
    s = slipping_scooter("dry")
    for _, v, u, slip in run(s, current_a, 3.0):
        assert abs(u - v) <= 0.02 * v
        assert (slip < 0.0) == (current_a < 0.0) or slip == 0.0
    # Regen slows the vehicle by roughly the motor force, drive speeds it up.
    assert (s.speed_mps < START_MPS - 0.5) == (current_a < 0.0)


def test_a_big_regen_torque_on_ice_locks_the_wheel_without_control():
    s = slipping_scooter("ice")
    # 10 N m against ~0.05 x 0.4 x 873 N x 0.109 m ~ 2 N m of grip: the wheel decelerates at
    # ~ (10 - 2) / 0.05 rad/s^2 ~ 17 m/s^2 at its rim and reaches lock in about 0.33 s.
    rows = run(s, -20.0, 0.5)
    locked = [(t, v) for t, v, u, slip in rows if slip <= -0.99]
    assert locked and locked[0][0] < 0.4
    t_lock, v_lock = locked[0]
    assert v_lock > START_MPS - 0.2  # ... while the vehicle itself has barely slowed
    # Ice's grip (mu <= 0.05 of the front load) plus rolling and air: well under 0.1 g.
    assert (START_MPS - v_lock) / t_lock < 0.6
    # Locked, the tyre gives ice's mu(-1) = 0.05 of its load, no more (the curve's own value).
    assert abs(s.tyre_force_n) == pytest.approx(0.05 * s.front_normal_n, rel=1e-4)


def test_the_same_regen_on_dry_asphalt_does_not_lock():
    s = slipping_scooter("dry")
    assert max(abs(slip) for *_, slip in run(s, -20.0, 1.0)) < 0.05


def test_the_wheel_spins_back_up_once_the_torque_goes():
    s = slipping_scooter("ice")
    run(s, -20.0, 0.25)
    assert s.slip < -0.5
    run(s, 0.0, 1.0)
    assert abs(s.slip) < 0.01


def test_hall_sensors_follow_the_wheel_not_the_vehicle():
    s = slipping_scooter("ice")
    run(s, -20.0, 0.15)
    edges0, angle0, x0 = s.hall.edge_count(), s.wheel_angle_rad, s.distance_m
    run(s, -20.0, 0.15)
    turned = s.wheel_angle_rad - angle0
    assert turned < 0.5 * (s.distance_m - x0) / s.config.vehicle.wheel_radius_m
    pp, epr = s.config.motor.pole_pairs, s.config.sensors.hall_edges_per_electrical_rev
    expected = turned / (2 * 3.141592653589793) * pp * epr
    assert abs((s.hall.edge_count() - edges0) - expected) <= 2


def test_load_transfer_puts_weight_on_the_front_when_braking():
    s = slipping_scooter("dry")
    run(s, -20.0, 0.5)
    w = (s.config.vehicle.mass_kg + s.config.vehicle.rider_mass_kg) * 9.81
    assert s.front_normal_n > 0.4 * w + 5.0
    flat = slipping_scooter("dry", cg_height_m=0.0)
    run(flat, -20.0, 0.5)
    assert flat.front_normal_n == pytest.approx(0.4 * w)


@pytest.mark.parametrize("surface,current_a,brake", [
    ("dry", -15.0, 0.0), ("ice", -20.0, 0.0), ("wet", -20.0, 1.0), ("snow", 25.0, 0.0)])
def test_energy_balance_closes_with_the_slip_loss(surface, current_a, brake):
    s = slipping_scooter(surface, speed_mps=START_MPS if current_a < 0 else 0.0)
    run(s, current_a, 3.0, brake)  # through the stop when braking
    run(s, 0.0, 1.0)
    e = s.energy
    assert e.tyre_slip_j > 0.0
    assert e.balance_error_pct() <= 0.1


def test_stops_and_stays_stopped_under_the_brake():
    s = slipping_scooter("wet")
    run(s, 0.0, 5.0, brake=1.0)
    assert s.speed_mps == 0.0 and abs(s.wheel_speed_mps) < 1e-3
    x = s.distance_m
    run(s, 0.0, 1.0, brake=1.0)
    assert s.distance_m == x


def test_the_front_inertia_comes_out_of_the_lumped_one():
    c = PlantConfig()
    ok = c._replace(tyre_slip=c.tyre_slip._replace(enabled=True, front_wheel_inertia_kgm2=0.05))
    validate(ok)
    too_big = c._replace(tyre_slip=c.tyre_slip._replace(enabled=True, front_wheel_inertia_kgm2=0.06))
    with pytest.raises(ValueError, match="front_wheel_inertia"):
        validate(too_big)
    with pytest.raises(ValueError, match="surface"):
        validate(c._replace(tyre_slip=c.tyre_slip._replace(surface="gravel")))
