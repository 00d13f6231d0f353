"""The vehicle's top speed on flat ground (``plant.top_speed``) against its own plant ridden at
full throttle, and profiles fitted to the lower of it and the firmware's speed limit."""

import pytest

from hil.scenario import load_profile, load_scenario, load_vehicle
from plant.scooter import Scooter
from plant.top_speed import flat_top_speed_mps


@pytest.mark.parametrize("preset", ["gokart-regen", "m365"])
def test_the_scooter_plant_at_full_throttle_settles_at_the_computed_top_speed(preset):
    _, tree = load_vehicle(preset)
    top = flat_top_speed_mps(tree)
    plant = tree.plant._replace(step_s=0.005, vehicle=tree.plant.vehicle._replace(
        initial_speed_mps=0.95 * top))
    scooter = Scooter(plant, 1)
    for _ in range(int(60.0 / plant.step_s)):  # the firmware's full-throttle current, held
        scooter.step(tree.firmware.max_drive_current_a, False, 0.0, 1.0, 0.0, 0.0)
    assert scooter.speed_mps == pytest.approx(top, rel=2e-3)


def _udds_on(tmp_path, vehicle):
    path = tmp_path / f"{vehicle}.toml"
    path.write_text(f'name = "x"\nvehicle = "{vehicle}"\nprofile = "udds"\n')
    return load_scenario(str(path))


def test_udds_on_the_gokart_is_clipped_to_what_the_kart_can_do_not_to_its_firmware_limit(
        tmp_path):
    s = _udds_on(tmp_path, "gokart-regen")
    top = flat_top_speed_mps(s.tree)
    assert top < s.tree.firmware.speed_limit_mps - s.tree.firmware.target_limit_margin_mps
    assert max(s.profile.speed_mps) == pytest.approx(top)
    udds = load_profile("udds")
    rows = dict(zip(s.profile.t_s, s.profile.speed_mps))
    # every row clipped, and a point at the limit where a segment crosses it (clip, not scale)
    assert all(rows[t] == min(v, top) for t, v in zip(udds.t_s, udds.speed_mps))
    assert all(v == top for t, v in rows.items() if t not in set(udds.t_s))
    assert len(rows) > len(udds.t_s)
    assert "top speed on flat ground" in s.profile_fit and f"{top * 3.6:.1f} km/h" in s.profile_fit


def test_udds_on_the_m365_is_clipped_to_the_firmware_limit_below_its_top_speed(tmp_path):
    s = _udds_on(tmp_path, "m365")
    limit = s.tree.firmware.speed_limit_mps - s.tree.firmware.target_limit_margin_mps
    assert limit < flat_top_speed_mps(s.tree)
    assert max(s.profile.speed_mps) == pytest.approx(limit)
    assert "the firmware's speed limit" in s.profile_fit


@pytest.mark.parametrize("preset", ["ev-speed-pi", "ev-iswara"])
def test_the_single_wheel_car_at_full_throttle_settles_at_the_computed_top_speed(preset):
    # The battery's terminal voltage sags under the drive current (R_int K I), which the
    # controller's K_max applies to: ev-speed-pi settles at 116.1 km/h, not the 116.9 km/h of
    # K_max times the OCV. (The ride settles 0.2 % lower: its tyre slips, so its motor turns
    # faster than v G / r, which the computation leaves out.)
    from hil.params import set_param
    from plant.single_wheel import SingleWheelCar

    _, tree = load_vehicle(preset)
    top = flat_top_speed_mps(tree)
    car = SingleWheelCar(set_param(tree, "plant.vehicle.initial_speed_mps", 0.99 * top))
    for _ in range(int(30.0 / car.step_s)):
        car.step(car.motor_max_wheel_nm)
    assert car.v == pytest.approx(top, rel=3e-3)
