"""plant.wheel: slip clamped to +-1, brake torque never above its capacity (either direction,
and in the implicit linear zone when the wheel crosses theta), tyre force on the curve."""

import functools

import pytest

from plant import tyre
from plant.wheel import Wheel, slip_ratio

H = 0.001
DRY = functools.partial(tyre.burckhardt_mu, c1=1.2801, c2=23.99, c3=0.52)


def test_slip_is_clamped_to_plus_minus_one():
    assert slip_ratio(-10.0, 5.0, 0.3, 0.5) == -1.0  # wheel turning against the vehicle
    assert slip_ratio(10.0, -5.0, 0.3, 0.5) == 1.0
    assert slip_ratio(0.0, 5.0, 0.3, 0.5) == -1.0  # locked


def _lifted_wheel():
    """No load on the tyre (a lifted wheel): the brake alone acts on J = 1 kg m^2, theta = 1."""
    return Wheel(DRY, 0.3, 1.0, 400.0, 0.5, 1.0)


def test_brake_on_a_wheel_spinning_backwards_gives_its_capacity_not_more():
    st = _lifted_wheel().step(-5.0, 0.0, 0.0, 10.0, 0.0, 0.0, H)
    assert st.brake_torque_nm == pytest.approx(-10.0, rel=1e-9)
    assert st.wheel_speed_radps == pytest.approx(-5.0 + 10.0 * H, rel=1e-12)


def test_brake_crossing_theta_in_a_step_books_the_linear_zone_torque():
    # Saturated, 500 N m would take w from 1.2 to 0.7 < theta: the step is redone in the
    # linear zone, T = 500 w1 / theta (implicit): w1 = 1.2 / 1.5 = 0.8, T = 400 N m.
    st = _lifted_wheel().step(1.2, 5.0, 0.0, 500.0, 0.0, 0.0, H)
    assert st.wheel_speed_radps == pytest.approx(0.8, rel=1e-12)
    assert st.brake_torque_nm == pytest.approx(500.0 * st.wheel_speed_radps, rel=1e-9)


@pytest.mark.parametrize("brake_nm", [800.0, 3000.0])
def test_tyre_force_after_a_sudden_brake_is_on_the_curve(brake_nm):
    m, r, fz = 400.0, 0.3, 400.0 * 9.81
    wheel = Wheel(DRY, r, 1.0, m, 0.5, 1.0)
    w, v = 20.0 / r, 20.0
    for _ in range(5):
        st = wheel.step(w, v, 0.0, brake_nm, fz, 0.0, H)
        w, v = st.wheel_speed_radps, st.speed_mps
        assert abs(st.tyre_force_n - wheel.force_n(w, v, fz)) <= 1e-6 * fz
