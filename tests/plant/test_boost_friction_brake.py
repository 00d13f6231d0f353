"""plant.boost.ratio_for (signed ratios, |K| limited) and plant.friction_brake.FrictionBrake
(command clamped to 0..1, step-mean ZOH capacity, torque saturating both ways)."""

import math

import pytest

from plant import boost
from plant.friction_brake import FrictionBrake


def test_ratio_keeps_the_sign_of_the_asked_voltage_and_limits_its_size():
    # A negative asked voltage (quadrant 4: driving against a backwards-turning machine)
    # keeps its sign; braking's "never plugged from the battery" is single_wheel's K >= 0 clamp.
    assert boost.ratio_for(-10.0, 20.0, 2.0) == -0.5
    assert boost.ratio_for(-100.0, 20.0, 2.0) == -2.0
    assert boost.ratio_for(10.0, 20.0, 2.0) == 0.5
    assert boost.ratio_for(100.0, 20.0, 2.0) == 2.0
    assert boost.ratio_for(10.0, 0.0, 2.0) == 0.0


KC, TAU, KB, THETA, H = 1.0e7, 0.05, 1.0e-4, 1.0, 0.001


def _brake():
    return FrictionBrake(KC, TAU, KB, THETA, H)


def test_first_step_capacity_is_the_zoh_step_mean():
    cap = _brake().step(1.0)
    full = 1.5 * KC * KB
    assert cap == pytest.approx(full * (1.0 - TAU / H * -math.expm1(-H / TAU)), rel=1e-12)


def test_command_above_one_brakes_like_full_command():
    over, full = _brake(), _brake()
    for _ in range(100):
        assert over.step(2.0) == full.step(1.0)
    assert over.pressure_pa == full.pressure_pa


def test_torque_saturates_at_capacity_in_both_directions():
    b = _brake()
    assert b.torque_nm(300.0, 10.0 * THETA) == 300.0
    assert b.torque_nm(300.0, -10.0 * THETA) == -300.0
    assert b.torque_nm(300.0, -0.5 * THETA) == -150.0
