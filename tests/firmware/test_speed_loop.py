"""Speed loop: PI with clamping anti-windup, cruise engagement, top-speed limiter."""

import math
from typing import Any, Callable

import pytest

from firmware import speed_loop
from firmware.config import FirmwareConfig
from firmware.speed_loop import CruiseState, PiState, pi_step

DT = 0.002
SPEED_TOLERANCE_MPS = FirmwareConfig().cruise_speed_tolerance_mps


def test_pi_is_proportional_plus_integral_inside_the_limits() -> None:
    state = PiState()
    out = pi_step(state, 0.5, kp_a_per_mps=4.0, ki_a_per_m=10.0, period_s=DT, out_min_a=-5.0,
                  out_max_a=25.0)
    assert out == pytest.approx(4.0 * 0.5 + 10.0 * 0.5 * DT)
    assert state.integral_a == pytest.approx(10.0 * 0.5 * DT)


def test_pi_output_is_clamped() -> None:
    state = PiState()
    assert pi_step(state, 100.0, 4.0, 10.0, DT, -5.0, 25.0) == 25.0
    assert pi_step(state, -100.0, 4.0, 10.0, DT, -5.0, 25.0) == -5.0


def test_pi_integrator_does_not_grow_while_saturated() -> None:
    state = PiState()
    for _ in range(10_000):  # 20 s of a large positive error
        pi_step(state, 10.0, 4.0, 10.0, DT, -5.0, 25.0)
    assert state.integral_a == 0.0  # saturated from the first step: never integrated


def test_pi_leaves_saturation_as_soon_as_the_error_reverses() -> None:
    state = PiState()
    for _ in range(10_000):
        pi_step(state, 10.0, 4.0, 10.0, DT, -5.0, 25.0)
    assert pi_step(state, -0.1, 4.0, 10.0, DT, -5.0, 25.0) < 0.0  # no wound-up integral to undo


@pytest.mark.parametrize("integral_a, error, limit_a", [(-15.0, 0.1, -5.0), (40.0, -0.1, 25.0)])
def test_pi_beyond_a_limit_with_the_error_pulling_back_clamps_its_integrator_to_that_limit(
        integral_a: float, error: float, limit_a: float) -> None:
    """An integrator left beyond a limit (a bumpless engagement starts it at present current
    minus the proportional term) is taken to the nearer limit as soon as the error pulls back,
    the output held at that limit meanwhile."""
    state = PiState()
    state.integral_a = integral_a
    assert pi_step(state, error, 4.0, 10.0, DT, -5.0, 25.0) == limit_a
    assert state.integral_a == limit_a


def test_pi_integrates_toward_the_limit_then_stops() -> None:
    state = PiState()
    for _ in range(100_000):
        pi_step(state, 1.0, 0.0, 10.0, DT, -5.0, 25.0)
    assert state.integral_a <= 25.0 + 10.0 * DT


def engage_args(throttle: float = 0.4, braking: bool = False, button: bool = False,
                speed_mps: float = 5.0) -> dict[str, Any]:
    return dict(enabled=True, throttle=throttle, braking=braking, button_pressed=button,
                speed_mps=speed_mps, present_command_a=throttle * 25.0, engage_steps=2500,
                tolerance=0.03, speed_tolerance_mps=SPEED_TOLERANCE_MPS, min_speed_mps=1.667,
                speed_limit_mps=6.944)  # 5 s at DT


def run_cruise(state: CruiseState, seconds: float, **kwargs: Any) -> bool:
    engaged = False
    for _ in range(round(seconds / DT)):
        engaged = speed_loop.cruise_update(state, **engage_args(**kwargs))
    return engaged


def ride_cruise(state: CruiseState, seconds: float, speed_at: Callable[[float], float],
                throttle: float = 0.4) -> list[float]:
    """Steady throttle, the speed ``speed_at(t)``; the times (s) cruise was engaged."""
    engaged = []
    for k in range(round(seconds / DT)):
        if speed_loop.cruise_update(state, **engage_args(throttle=throttle,
                                                         speed_mps=speed_at(k * DT))):
            engaged.append(k * DT)
    return engaged


def test_cruise_does_not_engage_while_the_steady_throttle_still_accelerates() -> None:
    """Full throttle held for 10 s while the speed climbs at 0.2 m/s^2 (2 to 4 m/s): the
    throttle is steady but the speed is not, so cruise latches no speed passed through."""
    assert ride_cruise(CruiseState(), 10.0, lambda t: 2.0 + 0.2 * t, throttle=1.0) == []


def test_cruise_engages_the_delay_after_the_speed_steadies() -> None:
    """The throttle held from 0 s, the speed climbing at 0.5 m/s^2 until 3 s and steady at
    4 m/s after: cruise engages 5 s after the speed came within the tolerance of its steady
    value (not 5 s after the throttle), at 4 m/s."""
    state = CruiseState()
    engaged = ride_cruise(state, 9.0, lambda t: min(4.0, 2.5 + 0.5 * t))
    came_within_s = 3.0 - SPEED_TOLERANCE_MPS / 0.5
    assert engaged and came_within_s + 5.0 <= engaged[0] <= 8.0 + 2 * DT, engaged[:1]
    assert state.target_speed_mps == 4.0


def test_cruise_speed_wandering_beyond_the_tolerance_restarts_the_count() -> None:
    """Steady at 5 m/s, then 1.1 tolerances above it from 3 s: the count restarts there; the
    speed wandering by 0.9 tolerances about its new value after does not restart it again."""
    def speed_at(t: float) -> float:
        if t < 3.0:
            return 5.0
        wander = 0.9 * SPEED_TOLERANCE_MPS * math.sin(4.0 * (t - 3.0))
        return 5.0 + 1.1 * SPEED_TOLERANCE_MPS + wander

    engaged = ride_cruise(CruiseState(), 8.5, speed_at)
    assert engaged and engaged[0] == pytest.approx(8.0, abs=2 * DT)


def test_cruise_update_says_engaged_on_the_step_it_engages() -> None:
    """A steady throttle and speed: cruise_update returns True from the very step that
    engages (its return value and the state agree on every step)."""
    state = CruiseState()
    args = dict(engage_args(), engage_steps=3)
    returned = [speed_loop.cruise_update(state, **args) for _ in range(5)]
    assert returned == [False, False, False, True, True] and state.engaged


@pytest.mark.parametrize("reset, speed_mps, returned", [
    (False, 1.0 + SPEED_TOLERANCE_MPS / 2, [False, False, False, True, True]),  # (restart)
    (True, SPEED_TOLERANCE_MPS / 2, [False, False, True, True, True]),  # (within: counts)
])
def test_a_fresh_or_reset_cruise_state_counts_steadiness_from_no_throttle_at_standstill(
        reset: bool, speed_mps: float, returned: list[bool]) -> None:
    """A fresh or reset CruiseState's reference is no throttle at 0 m/s, its count 0: a light
    throttle (min speed a quarter tolerance) at a speed off that reference restarts the count
    on the first update and engages on the 4th of engage_steps 3; within the tolerance of it
    the first update counts and it engages on the 3rd."""
    state = CruiseState()
    if reset:
        run_cruise(state, 0.1)
        state.reset()
    args = dict(engage_args(throttle=0.02, speed_mps=speed_mps), engage_steps=3,
                min_speed_mps=SPEED_TOLERANCE_MPS / 4)
    assert [speed_loop.cruise_update(state, **args) for _ in range(5)] == returned


def test_cruise_engages_after_five_seconds_of_steady_throttle() -> None:
    state = CruiseState()
    assert not run_cruise(state, 4.9)
    assert run_cruise(state, 0.11)
    assert state.target_speed_mps == 5.0


def test_cruise_integrator_starts_at_the_throttle_current() -> None:
    state = CruiseState()
    run_cruise(state, 5.1, throttle=0.4)
    assert state.pi.integral_a == pytest.approx(10.0)


def test_cruise_needs_a_steady_throttle() -> None:
    state = CruiseState()
    run_cruise(state, 3.0, throttle=0.4)
    run_cruise(state, 0.01, throttle=0.5)  # moved by more than the tolerance: timer restarts
    assert not run_cruise(state, 4.9, throttle=0.5)
    assert run_cruise(state, 0.2, throttle=0.5)


def test_cruise_does_not_engage_below_the_minimum_speed() -> None:
    assert not run_cruise(CruiseState(), 10.0, speed_mps=1.0)


def test_cruise_engages_on_the_button() -> None:
    state = CruiseState()
    assert speed_loop.cruise_update(state, **engage_args(button=True))


@pytest.mark.parametrize(("speed_mps", "engaged"), [(1.667, False), (1.668, True)])
def test_the_cruise_button_engages_only_above_the_minimum_speed_not_at_it(
        speed_mps: float, engaged: bool) -> None:
    assert speed_loop.cruise_update(CruiseState(),
                                    **engage_args(button=True, speed_mps=speed_mps)) is engaged


def test_cruise_releases_on_the_brake() -> None:
    state = CruiseState()
    run_cruise(state, 5.1)
    assert not run_cruise(state, DT, braking=True)
    assert not state.engaged


def test_cruise_stays_engaged_when_the_throttle_is_let_go() -> None:
    state = CruiseState()
    run_cruise(state, 5.1)
    assert run_cruise(state, 2.0, throttle=0.0)


def test_cruise_releases_when_the_throttle_is_opened_again() -> None:
    state = CruiseState()
    run_cruise(state, 5.1)
    run_cruise(state, 1.0, throttle=0.0)
    assert not run_cruise(state, DT, throttle=0.1)


def test_cruise_releases_on_a_second_button_press() -> None:
    state = CruiseState()
    run_cruise(state, DT, button=True)
    run_cruise(state, 0.1, button=False)
    assert not run_cruise(state, DT, button=True)


def test_cruise_target_never_exceeds_the_speed_limit() -> None:
    state = CruiseState()
    run_cruise(state, DT, button=True, speed_mps=8.0)
    assert state.target_speed_mps == 6.944


LIMIT = dict(limit_mps=6.944, taper_mps=0.278, regen_gain_a_per_mps=10.0, regen_max_a=10.0)


@pytest.mark.parametrize(
    ("speed_mps", "expected_a"),
    [
        (0.0, 20.0),
        (6.666, 20.0),  # the taper starts 1 km/h below the limit
        (6.805, 10.0),  # half-way down the taper
        (6.944, 0.0),  # no drive at the limit
        (7.044, -1.0),  # 0.1 m/s over: regen holds the speed downhill
        (9.0, -10.0),  # bounded
    ],
)
def test_limiter_tapers_drive_and_regenerates_above_the_limit(speed_mps: float,
                                                              expected_a: float) -> None:
    assert speed_loop.speed_limit_current_a(20.0, speed_mps, **LIMIT) == pytest.approx(
        expected_a, abs=1e-9)


@pytest.mark.parametrize(("speed_mps", "expected_a"), [(6.943, 20.0), (6.944, 0.0)])
def test_limiter_without_a_taper_drives_fully_up_to_the_limit_and_not_at_it(
        speed_mps: float, expected_a: float) -> None:
    assert speed_loop.speed_limit_current_a(20.0, speed_mps, **{**LIMIT, "taper_mps": 0.0}) \
        == expected_a


def test_limiter_keeps_stronger_braking() -> None:
    assert speed_loop.speed_limit_current_a(-15.0, 7.5, **LIMIT) == -15.0


def test_limiter_leaves_regen_alone_below_the_limit() -> None:
    assert speed_loop.speed_limit_current_a(-4.0, 5.0, **LIMIT) == -4.0


def test_limiter_is_monotone_in_speed() -> None:
    currents = [speed_loop.speed_limit_current_a(20.0, 6.0 + 0.001 * i, **LIMIT)
                for i in range(3000)]
    assert all(b <= a for a, b in zip(currents, currents[1:]))
