"""Speed-loop PI: anti-windup, bumpless engagement, output and rate limits, target mode."""

import pytest

from firmware import speed_loop as sl


@pytest.mark.parametrize("error, rate, expected", [
    (1.0, 0.0, 20.0),      # no rate limit: kp e + ki e dt = 20 + 0.08
    (1.0, 100.0, 0.2),     # 100 A/s x 2 ms from 0
    (-1.0, 100.0, -0.2),
    (1.0, 0.5, 0.001),     # a slow rate (below 1 A/s) limits too
    (10.0, 0.0, 25.0),     # output limit
    (-10.0, 0.0, -5.0),    # regen limit
])
def test_rate_limited_pi_first_step(error: float, rate: float, expected: float) -> None:
    state = sl.PiState()
    out = sl.rate_limited_pi_step(state, error, 20.0, 40.0, 0.002, -5.0, 25.0, rate)
    assert out == pytest.approx(expected, abs=0.1)


def test_integrator_does_not_wind_up_while_the_rate_limit_holds_the_output() -> None:
    state = sl.PiState()
    for _ in range(100):
        sl.rate_limited_pi_step(state, 1.0, 20.0, 40.0, 0.002, -5.0, 25.0, 10.0)
    assert state.integral_a <= state.output_a + 1e-9


def test_integrator_does_not_wind_up_at_the_output_limit() -> None:
    state = sl.PiState()
    for _ in range(10000):
        sl.rate_limited_pi_step(state, 5.0, 20.0, 40.0, 0.002, -5.0, 25.0, 0.0)
    assert state.integral_a <= 25.0
    # one step of negative error leaves saturation at once
    assert sl.rate_limited_pi_step(state, -0.5, 20.0, 40.0, 0.002, -5.0, 25.0, 0.0) < 25.0


@pytest.mark.parametrize("present_a, error", [(7.0, 0.3), (-3.0, -0.2), (0.0, 0.0)])
def test_target_engagement_is_bumpless(present_a: float, error: float) -> None:
    state = sl.TargetState()
    out = sl.target_current_a(state, True, 5.0 + error, 5.0, present_a, 60.0, 200.0, 0.002,
                              25.0, 10.0, 250.0, 6.944, 0.278)
    assert out == pytest.approx(present_a, abs=0.5 + 1e-9)  # within one rate step


def test_target_inactive_gives_zero_and_disengages() -> None:
    state = sl.TargetState()
    sl.target_current_a(state, True, 5.0, 4.0, 0.0, 60.0, 200.0, 0.002, 25.0, 10.0, 250.0,
                        6.944, 0.278)
    assert sl.target_current_a(state, False, 5.0, 4.0, 0.0, 60.0, 200.0, 0.002, 25.0, 10.0,
                               250.0, 6.944, 0.278) == 0.0
    assert not state.engaged


@pytest.mark.parametrize("target, expected", [(10.0, 6.944 - 0.05), (-1.0, 0.0), (3.0, 3.0)])
def test_target_is_clamped_a_margin_below_the_limit(target: float, expected: float) -> None:
    state = sl.TargetState()
    # at speed == expected the error is 0, so the output stays at the present command
    out = sl.target_current_a(state, True, target, expected, 2.0, 60.0, 200.0, 0.002, 25.0,
                              10.0, 0.0, 6.944, 0.05)
    assert out == pytest.approx(2.0)
