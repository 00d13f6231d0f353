import math

import pytest

from plant import tyre
from plant.wheel import Wheel, slip_ratio

DRY = tyre.curve("burckhardt", "dry", (10, 1.9, 1, 0.97)).mu


def test_slip_is_regularised_at_standstill():
    assert slip_ratio(0.0, 0.0, 0.3, 0.5) == 0.0
    assert slip_ratio(0.0, 0.01, 0.3, 0.5) == pytest.approx(-0.02)
    assert slip_ratio(0.0, 10.0, 0.3, 0.5) == -1.0
    assert slip_ratio(10.0 / 0.3 * 1.1, 10.0, 0.3, 0.5) == pytest.approx(0.1 / 1.1)


def test_free_rolling_wheel_keeps_its_speed():
    w = Wheel(DRY, 0.3, 1.0, 450.0)
    s = w.step(20.0 / 0.3, 20.0, 0.0, 0.0, 4414.5, 0.0, 0.001)
    assert s.speed_mps == pytest.approx(20.0) and s.tyre_force_n == pytest.approx(0.0, abs=1e-9)


def test_locked_wheel_decelerates_at_mu_times_g():
    # Full brake far above the friction limit: the wheel locks and the car slides at mu(-1) g.
    w = Wheel(DRY, 0.3, 1.0, 450.0)
    wheel, v = 0.0, 20.0
    for _ in range(200):
        st = w.step(wheel, v, 0.0, 5000.0, 450 * 9.81, 0.0, 0.001)
        wheel, v = st.wheel_speed_radps, st.speed_mps
    assert -st.tyre_force_n / (450 * 9.81) == pytest.approx(-DRY(-1.0), rel=5e-3)


def test_stable_at_1ms_down_to_standstill_with_a_light_wheel():
    # A stiff case for explicit Euler (light wheel, heavy load, slow): no oscillation, no blow-up.
    w = Wheel(DRY, 0.3, 0.2, 450.0, eps_mps=0.1)
    wheel, v = 2.0 / 0.3, 2.0
    speeds = []
    for _ in range(5000):
        st = w.step(wheel, v, 0.0, 3000.0, 450 * 9.81, 0.0, 0.001)
        wheel, v = st.wheel_speed_radps, st.speed_mps
        speeds.append(v)
        assert math.isfinite(v) and abs(st.slip) <= 1.0
    assert all(b <= a + 1e-9 for a, b in zip(speeds, speeds[1:]))
    assert v < 0.01 and wheel >= -1e-6


def test_energy_of_a_step_closes_exactly():
    w = Wheel(DRY, 0.3, 1.0, 450.0)
    wheel, v = 15.0 / 0.3, 15.0
    ke0 = 0.5 * 450 * v * v + 0.5 * wheel * wheel
    work = 0.0
    for _ in range(1000):
        st = w.step(wheel, v, 30.0, 800.0, 4414.5, 50.0, 0.001)
        wheel, v = st.wheel_speed_radps, st.speed_mps
        work += st.drive_j - st.brake_j - st.resist_j - st.slip_loss_j
    ke1 = 0.5 * 450 * v * v + 0.5 * wheel * wheel
    assert ke1 - ke0 == pytest.approx(work, rel=1e-9)


@pytest.mark.parametrize("drive_nm,brake_nm", [(0.0, 800.0), (0.0, 5000.0), (400.0, 0.0)])
def test_the_forces_the_ledger_books_are_the_tyre_curve_and_the_brake_law(drive_nm, brake_nm):
    """The energy closure above is bookkeeping (the held forces' work equals the kinetic
    energy change by construction); what makes it physics is that those held forces are the
    tyre curve at the step's end, mu(s1) Fz, and the brake law, to first order in the step."""
    fz = 450 * 9.81
    w = Wheel(DRY, 0.3, 1.0, 450.0)
    wheel, v = 15.0 / 0.3, 15.0
    worst_force = worst_brake = 0.0
    for _ in range(1500):
        st = w.step(wheel, v, drive_nm, brake_nm, fz, 50.0, 0.001)
        wheel, v = st.wheel_speed_radps, st.speed_mps
        curve = DRY(slip_ratio(wheel, v, 0.3, 0.5)) * fz
        worst_force = max(worst_force, abs(st.tyre_force_n - curve) / fz)
        law = brake_nm * max(-1.0, min(1.0, wheel / 1.0))
        worst_brake = max(worst_brake, abs(st.brake_torque_nm - law) / max(brake_nm, 1.0))
    assert worst_force < 0.01  # within 1 % of the normal load at every step
    assert worst_brake < 0.01


def test_a_step_past_the_peak_books_the_curve_not_a_diverged_newton_force():
    """ev-speed-pi braking on snow under slip control at walking pace (5 ms step, 4 kg m^2
    wheel, eps 0.5 m/s): the wheel turns a little slower than the road and the brake holds
    449 N m. Newton's iterations jumped between the curve's two sides and the step booked
    +1599 N (the tyre pushing the braked car forward, a negative slip loss) where the curve at
    the step's end gave -1510 N; the car sped up under full pedal."""
    snow = tyre.curve("burckhardt", "snow", (0.0, 0.0, 0.0, 0.0)).mu
    fz = 1000.0 * 9.81
    w = Wheel(snow, 0.3, 4.0, 1000.0, 0.5, 1.0)
    st = w.step(1.4723, 0.47512, 0.0, 448.63, fz, 147.27, 0.005)
    curve = snow(slip_ratio(st.wheel_speed_radps, st.speed_mps, 0.3, 0.5)) * fz
    assert abs(st.tyre_force_n - curve) < 0.01 * fz
    assert st.tyre_force_n < 0.0 and st.speed_mps < 0.47512  # braking slows the car
    assert st.slip_loss_j >= 0.0  # the contact patch only takes energy
