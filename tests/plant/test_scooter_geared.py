"""The scooter plant with a geared drive (the go-kart / EV presets' path through Scooter): the
motor sees the wheel as radius r / gear (Hall period, back-EMF, power envelope), the
efficiency loss is booked both driving and generating, shaft damping is booked, and the energy
balance closes."""

import math

import pytest

from plant import vehicle as vehicle_model
from plant.config import (BankConfig, DrivetrainConfig, MotorConfig, PlantConfig, TyreSlipConfig,
                          VehicleConfig)
from plant.scooter import Scooter

GEAR, P_MAX, ETA = 4.0, 300.0, 0.9


def _config(slip=False, **drivetrain):
    dt = dict(gear_ratio=GEAR, max_power_w=P_MAX, motor_efficiency=ETA)
    dt.update(drivetrain)
    return PlantConfig(vehicle=VehicleConfig(initial_speed_mps=5.0, rolling_resistance=0.0,
                                             drag_area_m2=0.0),
                       # a geared motor's constants: its back-EMF at 5 m/s (18 V) is below the bus
                       motor=MotorConfig(back_emf_constant_vspr=0.1, torque_constant_nmpa=0.1),
                       bank=BankConfig(enabled=False), drivetrain=DrivetrainConfig(**dt),
                       tyre_slip=TyreSlipConfig(enabled=slip))


@pytest.mark.parametrize("slip", [False, True], ids=["rigid", "tyre_slip"])
def test_hall_period_follows_the_motor_shaft(slip):
    cfg = _config(slip)
    s = Scooter(cfg, 0)
    for _ in range(200):
        s.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
    assert s.speed_mps == pytest.approx(5.0, rel=1e-9)
    edges = cfg.motor.pole_pairs * cfg.sensors.hall_edges_per_electrical_rev
    period_us = 1e6 * 2.0 * math.pi * cfg.vehicle.wheel_radius_m / (GEAR * edges * 5.0)
    assert abs(s.sensors().hall_period_us - period_us) <= 1


@pytest.mark.parametrize("slip", [False, True], ids=["rigid", "tyre_slip"])
def test_power_envelope_holds_driving_and_regenerating_and_the_balance_closes(slip):
    cfg = _config(slip)
    s = Scooter(cfg, 0)
    rm = cfg.vehicle.wheel_radius_m / GEAR
    shaft_powers = []
    loss_after_drive = None
    for k in range(2000):
        u0 = s.wheel_speed_mps  # the envelope uses the shaft speed at the step's start
        s.step(32.0 if k < 1000 else -32.0, False, 0.0, 0.0, 0.0, 0.0)
        shaft_powers.append(s.motor_torque_nm * u0 / rm)
        if k == 999:
            loss_after_drive = s.energy.motor_loss_j
            assert loss_after_drive > 0.0
    # (the envelope caps the current the step ends at; the step mean lags it by a hair while
    # the speed, and so the cap, changes)
    assert max(shaft_powers) <= P_MAX * (1.0 + 2e-3)
    assert min(shaft_powers) >= -P_MAX * (1.0 + 2e-3)
    assert max(shaft_powers) > 0.95 * P_MAX and min(shaft_powers) < -0.95 * P_MAX
    # Generating books (1 - eta) of the converted power on top of the driving loss.
    assert s.energy.motor_loss_j > loss_after_drive * 1.2
    assert s.energy.balance_error_pct() <= 0.01


def test_generating_loss_is_1_minus_eta_of_the_regenerated_power():
    s = Scooter(_config(max_power_w=0.0), 0)
    for _ in range(500):
        s.step(-10.0, False, 0.0, 0.0, 0.0, 0.0)
    e = s.energy
    # Generating: bus power = converted power + (1 - eta) |converted|: the loss is
    # (1 - eta) of the motor's (negative) work, to the step's second-order EMF match.
    assert e.motor_work_j < 0.0
    assert e.motor_loss_j == pytest.approx(-(1.0 - ETA) * e.motor_work_j, rel=1e-3)
    assert e.balance_error_pct() <= 0.01


@pytest.mark.parametrize("slip", [False, True], ids=["rigid", "tyre_slip"])
def test_shaft_damping_decelerates_like_b_gear_squared_over_r_squared_and_is_booked(slip):
    b = 0.002  # N m per rad/s on the motor shaft
    cfg = _config(slip, damping_nm_per_radps=b, max_power_w=0.0)
    s = Scooter(cfg, 0)
    for _ in range(50):  # the free wheel's slip settles
        s.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
    v0, n = s.speed_mps, 200
    for _ in range(n):
        s.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
    vc = cfg.vehicle
    m_eq = vehicle_model.equivalent_mass_kg(vc)
    v_mid = 0.5 * (v0 + s.speed_mps)
    decel = (v0 - s.speed_mps) / (n * cfg.step_s)
    assert decel == pytest.approx(b * GEAR ** 2 * v_mid / (vc.wheel_radius_m ** 2 * m_eq),
                                  rel=5e-3)
    e = s.energy
    assert e.drivetrain_loss_j > 0.0
    assert e.drivetrain_loss_j == pytest.approx(e.initial_kinetic_j - e.kinetic_j, rel=5e-3)
    assert e.balance_error_pct() <= 0.01
