"""The scooter plant's documented limits and laws, step by step: the bus-side drive limit over
a whole acceleration, the node-power limit (0.9 of E^2 / 4R), lever and throttle clamps, the
v^2 drag law, rolling back with the ledger, a leaky bank's heat, the inductor's L i^2 / 2 and
the mid-step back-EMF's energy match at a coarse step."""

import pytest

from plant import vehicle as vehicle_model
from plant.config import BankConfig, BatteryConfig, InverterConfig, PlantConfig, VehicleConfig
from plant.scooter import NODE_POWER_MARGIN, Scooter

NO_BANK = BankConfig(enabled=False)


def test_bus_current_stays_within_the_battery_side_limit_over_the_whole_acceleration():
    s = Scooter(PlantConfig(bank=NO_BANK), 0)
    limit = s.config.inverter.battery_current_limit_a
    currents = []
    for _ in range(3000):
        s.step(32.0, False, 0.0, 1.0, 0.0, 0.0)
        currents.append(s.bus_current_a)
    assert max(currents) <= limit * 1.01
    assert max(currents) >= limit * 0.98


def test_drive_power_stays_within_the_node_power_margin_of_a_weak_battery():
    # 36 V behind 1 ohm can deliver E^2 / 4R = 324 W at most; the inverter keeps to 0.9 of it.
    e, r = 36.0, 1.0
    cfg = PlantConfig(bank=NO_BANK,
                      battery=BatteryConfig(model="constant_voltage", constant_ocv_v=e,
                                            internal_resistance_ohm=r),
                      inverter=InverterConfig(battery_current_limit_a=100.0),
                      vehicle=VehicleConfig(initial_speed_mps=5.0))
    s = Scooter(cfg, 0)
    cap_w = 0.9 * e * e / (4.0 * r)
    assert NODE_POWER_MARGIN == 0.9
    powers = []
    for _ in range(500):
        s.step(32.0, False, 0.0, 1.0, 0.0, 0.0)
        powers.append(s.bus_current_a * s.bus_voltage_v)
    assert max(powers) <= cap_w * (1.0 + 1e-9)
    assert max(powers) >= 0.99 * cap_w


def _lever_ride(brake, throttle):
    s = Scooter(PlantConfig(vehicle=VehicleConfig(initial_speed_mps=6.0)), 3)
    speeds, counts = [], []
    for _ in range(300):
        s.step(0.0, True, 0.0, throttle, brake, 0.0)
        speeds.append(s.speed_mps)
        counts.append(s.sensors()[6:8])
    return speeds, counts, s.energy.brake_j


def test_brake_lever_beyond_full_travel_brakes_like_full_travel():
    full = _lever_ride(1.0, 0.0)
    over = _lever_ride(2.0, 0.0)
    assert over[0] == full[0] and over[2] == full[2]


def test_throttle_beyond_full_travel_reads_like_full_travel():
    full = _lever_ride(0.0, 1.0)
    over = _lever_ride(0.0, 1.5)
    assert [c[0] for c in over[1]] == [c[0] for c in full[1]]


def test_coasting_drag_is_k_v_squared():
    # 6 m/s: the hub motor's back-EMF (27.5 V) stays below the bus, so it draws nothing.
    vc = VehicleConfig(initial_speed_mps=6.0, rolling_resistance=0.0)
    s = Scooter(PlantConfig(vehicle=vc), 0)
    s.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    k = 0.5 * vc.air_density_kgpm3 * vc.drag_area_m2
    assert vehicle_model.aero_coefficient(vc) == pytest.approx(k)
    assert s.accel_mps2 == pytest.approx(-k * 36.0 / vehicle_model.equivalent_mass_kg(vc),
                                         rel=1e-9)


def test_rolling_back_down_a_grade_books_rolling_heat_and_lost_height():
    s = Scooter(PlantConfig(vehicle=VehicleConfig(allow_rollback=True)), 0)
    for _ in range(2000):
        s.step(0.0, True, 0.0, 0.0, 0.0, 10.0)
    e = s.energy
    assert s.speed_mps < -0.5
    assert e.rolling_j > 0.0 and e.aero_j > 0.0
    assert e.potential_j < 0.0
    assert e.balance_error_pct() <= 0.1


def test_a_leaky_idle_bank_loses_its_stored_energy_as_heat():
    # 20 cells of 20 F behind 5 ohm leakage each: tau = 100 s; 10 s idle, switch open.
    cfg = PlantConfig(step_s=0.01, bank=BankConfig(cell_leakage_resistance_ohm=5.0))
    s = Scooter(cfg, 0)
    for _ in range(1000):
        s.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
    e = s.energy
    drop = e.initial_supercap_stored_j - e.supercap_stored_j
    assert drop > 0.05 * e.initial_supercap_stored_j
    assert e.supercap_loss_j == pytest.approx(drop, rel=1e-9)
    assert e.balance_error_pct() <= 0.1


def test_ledger_holds_the_inductor_energy_half_l_i_squared():
    s = Scooter(PlantConfig(), 0)
    for _ in range(5):
        s.step(20.0, True, 0.0, 0.0, 0.0, 0.0)
    i = s.motor_current_a
    assert i > 10.0
    assert s.energy.inductor_stored_j == pytest.approx(
        0.5 * s.config.motor.inductance_h * i * i, rel=1e-12)
    assert s.energy.initial_inductor_stored_j == 0.0


def test_hard_acceleration_at_a_coarse_step_still_balances_tightly():
    # The back-EMF at the mid-step speed matches the electrical and mechanical energy to
    # second order in the step: at 10 ms the balance still closes to 0.01 %.
    s = Scooter(PlantConfig(step_s=0.01, bank=NO_BANK), 0)
    for _ in range(300):
        s.step(32.0, False, 0.0, 1.0, 0.0, 0.0)
    assert s.speed_mps > 3.0
    assert s.energy.balance_error_pct() <= 0.01
