"""An empty battery gives no more energy on every layout, still takes charge, and the ledger
closes: the single_wheel car's machine draws at most what the pack holds (the drive falls to
it, nothing at 0 %), the two_axle car's motors likewise, and the scooter layout's
constant-voltage pack (gokart-regen) has the ecm pack's BMS. Before, each rode below 0 %
(ev-speed-pi at full throttle from 0.001 %: -0.19 % in its phase ride)."""

import pytest

from hil.params import set_param
from hil.scenario import load_vehicle
from plant.battery import ConstantVoltageBattery
from plant.scooter import Scooter
from plant.single_wheel import SingleWheelCar
from plant.two_axle import TwoAxleCar


def _tree(preset, **params):
    tree = load_vehicle(preset)[1]
    for name, value in params.items():
        tree = set_param(tree, name.replace("__", "."), value)
    return tree


def test_the_power_for_a_chemical_draw_draws_just_that():
    # P = V I - R I^2 at I = E / (V h): the current the pack gives for P draws E from the chemistry
    b = ConstantVoltageBattery(48.0, 0.1, 5000.0, 50.0, 1e-3)
    for chemical_j in (0.0, 1e-3, 1.0, 5.0):
        p_w = b.power_for_chemical_w(chemical_j)
        assert b.current_for_power_a(p_w) * 48.0 * 1e-3 == pytest.approx(chemical_j, abs=1e-12)
    # beyond what the pack can deliver at all (V^2 / 4R), that maximum
    assert b.power_for_chemical_w(1e6) == pytest.approx(48.0 ** 2 / 0.4)
    empty = ConstantVoltageBattery(48.0, 0.1, 5000.0, 0.0, 1e-3)
    assert empty.discharge_headroom_j() == 0.0


CARS = [("ev-speed-pi", "ecm"), ("ev-iswara", "ecm"), ("hev-brake", "ecm"),
        ("hev-brake", "constant_voltage")]


@pytest.mark.parametrize("preset,model", CARS)
def test_a_single_wheel_car_at_empty_gets_no_drive_but_charges_and_from_nearly_empty_stops_at_empty(
        preset, model):
    # At 0 % full throttle from 25 m/s: the battery gives nothing (net; ev-iswara's back-EMF
    # there is above the controller's top voltage, so it charges it a little and may spend
    # that), the SOC never below 0; then the pedal still charges it.
    car = SingleWheelCar(_tree(preset, plant__vehicle__initial_speed_mps=25.0,
                               plant__battery__initial_soc_pct=0.0,
                               plant__battery__model=model))
    for _ in range(int(1.0 / car.step_s)):
        car.step(car.motor_max_wheel_nm)
        assert car.battery.soc_frac >= 0.0
    assert car.ledger.terms.get("battery", 0.0) <= 0.0
    soc = car.battery.soc_frac
    for _ in range(int(1.0 / car.step_s)):
        car.step(-0.5 * car.motor_max_wheel_nm)
        assert car.battery.soc_frac >= 0.0
    assert car.battery.soc_frac > soc + 1e-6
    assert car.ledger.balance_error_pct() <= 0.1
    # From 0.001 %: the drive takes what is left, never more (SOC >= 0 after every step). The
    # demand ramps up over 0.5 s: a full step of it from rest leaves the integration's own
    # electromechanical gap (0.7 % of the energy moved at 60 % SOC too).
    car = SingleWheelCar(_tree(preset, plant__battery__initial_soc_pct=0.001,
                               plant__battery__model=model))
    held_j = 0.001 / 100.0 * car.battery.capacity_j
    for k in range(int(3.0 / car.step_s)):
        car.step(car.motor_max_wheel_nm * min(1.0, k * car.step_s / 0.5))
        assert car.battery.soc_frac >= 0.0
    assert car.battery.soc_frac < 1e-8  # it did drive the pack down to empty
    assert 0.99 * held_j <= car.ledger.terms["battery"] <= held_j
    assert car.ledger.balance_error_pct() <= 0.1


def test_a_two_axle_car_at_empty_gets_no_drive_still_regenerates_and_stops_at_empty():
    car = TwoAxleCar(_tree("awd-regen", plant__vehicle__initial_speed_mps=5.0,
                           plant__battery__initial_soc_pct=0.0))
    for _ in range(int(1.0 / car.step_s)):
        s = car.step(2.0 * car.motor_capacity_n(), 0.0, 0.0, 0.0)
        assert s["battery_power_w"] <= 0.0 and car.soc_frac >= 0.0
    assert car.speed_mps < 5.0  # no drive: the road load slowed it
    for _ in range(int(1.0 / car.step_s)):  # the front motor's regeneration charges it
        car.step(0.0, 0.5 * car.motor_capacity_n(), 0.0, 0.0)
    assert car.soc_frac > 1e-6
    assert car.ledger.balance_error_pct() <= 0.1
    car = TwoAxleCar(_tree("awd-regen", plant__battery__initial_soc_pct=0.001))
    held_j = 0.001 / 100.0 * car.capacity_j
    for _ in range(int(5.0 / car.step_s)):
        car.step(2.0 * car.motor_capacity_n(), 0.0, 0.0, 0.0)
        assert car.soc_frac >= 0.0
    assert car.soc_frac < 1e-8
    assert 0.99 * held_j <= car.ledger.terms["battery"] <= held_j
    assert car.ledger.balance_error_pct() <= 0.1


def test_the_scooter_layouts_constant_voltage_pack_is_cut_off_empty_and_still_charges():
    # gokart-regen's 48 V pack from 0.001 % (0.18 kJ), 100 A of drive: it rode to -0.04 %
    s = Scooter(_tree("gokart-regen", plant__battery__initial_soc_pct=0.001,
                      plant__vehicle__initial_speed_mps=3.0).plant, seed=1)
    for _ in range(int(3.0 / s.step_s)):
        s.step(100.0, False, 0.0, 1.0, 0.0, 0.0)
        assert s.soc_pct >= 0.0
    assert s.bms.discharge_open and s.battery_current_a == 0.0
    assert s.energy.balance_error_pct() <= 0.1
    soc = s.soc_pct
    for _ in range(int(0.5 / s.step_s)):  # regeneration through the open FET's body diode
        s.step(-50.0, False, 0.0, 0.0, 0.0, 0.0)
    assert s.soc_pct > soc
    assert s.energy.balance_error_pct() <= 0.1
