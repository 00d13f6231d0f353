"""Friction brake, DC machine, boost ratio, constant-voltage battery, longitudinal loads."""

import math

import pytest

from plant import boost, longitudinal
from plant.battery import ConstantVoltageBattery
from plant.dc_machine import DcMachine
from plant.friction_brake import FrictionBrake


def test_brake_pressure_is_a_first_order_lag_to_one_and_a_half_kc_ub():
    b = FrictionBrake(kc_pa=1e6, tau_s=0.1, kb_nm_per_pa=1e-3, theta_radps=2.0, step_s=0.001)
    for _ in range(100):
        b.step(0.5)
    assert b.pressure_pa == pytest.approx(1.5e6 * 0.5 * (1 - math.exp(-1.0)), rel=1e-9)


def test_brake_torque_fades_below_theta():
    b = FrictionBrake(1e6, 0.1, 1e-3, 2.0, 0.001)
    assert b.torque_nm(100.0, 10.0) == 100.0
    assert b.torque_nm(100.0, 1.0) == 50.0
    assert b.torque_nm(100.0, 0.0) == 0.0


def test_dc_machine_current_reaches_v_minus_kv_w_over_r():
    m = DcMachine(0.5, 12e-6, 0.2, 0.2, 0.001)
    s = m.step(10.0, 20.0)
    assert s.current_a == pytest.approx((10 - 4) / 0.5, rel=1e-9)  # tau = 24 us << 1 ms
    assert s.torque_nm == pytest.approx(0.2 * s.mean_current_a)


def test_dc_machine_step_conserves_energy():
    m = DcMachine(0.5, 0.01, 0.2, 0.2, 0.001)
    e0 = m.magnetic_energy_j()
    s = m.step(10.0, 20.0)
    assert s.terminal_j == pytest.approx(s.copper_loss_j + s.emf_j + m.magnetic_energy_j() - e0, rel=1e-9)


def test_dc_machine_voltage_for_current_hits_the_target():
    m = DcMachine(0.5, 0.01, 0.2, 0.2, 0.001)
    v = m.voltage_for_current(-5.0, 30.0)
    assert m.step(v, 30.0).current_a == pytest.approx(-5.0)


@pytest.mark.parametrize("resistance_ohm", [0.2, 1e-6])
def test_dc_machine_ramp_down_at_the_top_voltage_charges_at_most_its_bound(resistance_ohm):
    # A generating current brought back to zero by the highest voltage, the last step ending
    # exactly at zero: the supply gets at most q i^2 + l |i| (V_max L i^2 / (2 (V_max - Kv w))
    # plus the last step's share), and for R -> 0 the quadratic part is exact.
    h, v_max, w = 0.001, 200.0, 50.0
    m = DcMachine(resistance_ohm, 0.005, 2.0, 2.0, h)
    m.current_a = i0 = -150.0
    q, l = m.ramp_down_charge_terms(w, v_max)
    charge_j = 0.0
    while m.current_a < 0.0:
        v = min(v_max, m.voltage_for_current(0.0, w))
        charge_j -= m.step(v, w).terminal_j
    assert m.current_a == pytest.approx(0.0, abs=1e-9)
    assert 0.0 < charge_j <= q * i0 * i0 + l * abs(i0)
    if resistance_ohm < 1e-3:
        assert charge_j == pytest.approx(q * i0 * i0, rel=0.01)
    assert m.ramp_down_charge_terms(v_max / 2.0, v_max)[0] == math.inf  # back-EMF = V_max


def test_boost_is_lossless():
    vh, ih = boost.high_side(400.0, 10.0, 0.5)
    assert (vh, ih) == (200.0, 20.0)
    assert vh * ih == 400.0 * 10.0
    assert boost.low_side_current_a(ih, 0.5) == 10.0
    assert boost.ratio_for(600.0, 400.0, 1.0) == 1.0


def test_constant_voltage_battery_delivers_the_power_asked():
    b = ConstantVoltageBattery(48.0, 0.1, 5000.0, 95.0, 0.001)
    i = b.current_for_power_a(1000.0)
    assert i * 48.0 - i * i * 0.1 == pytest.approx(1000.0)
    i = b.current_for_power_a(-500.0)
    assert i < 0 and i * 48.0 - i * i * 0.1 == pytest.approx(-500.0)


def test_soc_by_energy_integrates_i_voc_over_capacity():
    b = ConstantVoltageBattery(48.0, 0.1, 5000.0, 95.0, 0.001)
    for _ in range(1000):
        b.step(20.0)
    assert b.soc_frac == pytest.approx(0.95 - 20 * 48 * 1.0 / (5000 * 3600), rel=1e-9)


def test_load_transfer_moves_weight_forward_when_braking():
    m, lf, lr, h = 1000.0, 1.2, 1.6, 0.5
    static = longitudinal.axle_loads(m, lf, lr, h, 0.0)
    assert static.front_n == pytest.approx(m * 9.81 * lr / (lf + lr))
    braking = longitudinal.axle_loads(m, lf, lr, h, 5.0)
    assert braking.front_n - static.front_n == pytest.approx(m * h * 5.0 / (lf + lr))
    assert braking.front_n + braking.rear_n == pytest.approx(m * 9.81)


def test_curve_i_split_follows_the_axle_loads():
    f, r = longitudinal.ideal_brake_split(4.905, 1.2, 1.6, 0.5)
    loads = longitudinal.axle_loads(1000, 1.2, 1.6, 0.5, 4.905)
    assert f / r == pytest.approx(loads.front_n / loads.rear_n)


def test_aero_and_rolling_closed_forms():
    assert longitudinal.aero_n(10.0, 1.225, 0.2, 0.66) == pytest.approx(0.5 * 1.225 * 0.2 * 0.66 * 100)
    assert longitudinal.rolling_n(150, 0.015, 9.81, 0.0) == pytest.approx(22.0725)
    assert longitudinal.grade_n(100, 9.81, 100.0) == pytest.approx(981 / math.sqrt(2))
