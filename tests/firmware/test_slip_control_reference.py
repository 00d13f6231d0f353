"""The vehicle-speed reference through the controller: one glitched Hall period must not hold
the regen fade (and the e-ABS) on a speed the vehicle never had."""

from typing import TYPE_CHECKING, Callable

import pytest

from firmware.io import WheelFrame

if TYPE_CHECKING:  # the bench fixture comes from conftest.py
    from conftest import Bench


def glitched_wheel_frame(b: "Bench") -> None:
    """One step whose WHEEL_SPEED frame, CRC good, carries a 20 us Hall period (~380 m/s)."""
    real = b.wheel_frame

    def glitched(crc_ok: bool = True, repeat: bool = False) -> WheelFrame:
        return real(crc_ok, repeat)._replace(hall_period_us=20)

    b.wheel_frame = glitched  # type: ignore[method-assign]
    try:
        b.step()
    finally:
        del b.wheel_frame


def riding_through_a_glitch(make_bench: Callable[..., "Bench"], abs_enabled: bool,
                            after_s: float) -> "Bench":
    """At 3 m/s, one glitched frame, then ``after_s`` of riding on."""
    b = make_bench(abs_enabled=abs_enabled)
    b.start()
    b.speed_mps = 3.0
    b.run_s(0.5)
    glitched_wheel_frame(b)
    b.run_s(after_s)
    return b


@pytest.mark.parametrize("abs_enabled", [False, True])
def test_one_glitched_hall_period_does_not_defeat_the_regen_fade(
        make_bench: Callable[..., "Bench"], abs_enabled: bool) -> None:
    b = riding_through_a_glitch(make_bench, abs_enabled, 1.0)
    # The rider coasts down to walking pace at 0.4 m/s^2 (without brakes the reference may
    # fall only at road + margin, 0.45 m/s^2).
    while b.speed_mps > 0.5:
        b.speed_mps = max(0.5, b.speed_mps - 0.4 * 0.002)
        b.step()
    b.run_s(0.5)
    b.brake(1.0)  # below regen_fade_end_speed_mps (1 m/s) regen is faded out
    commands = [b.step().motor_current_cmd_a for _ in range(300)]
    assert min(commands) == pytest.approx(0.0, abs=1e-9)


def test_after_a_glitched_hall_period_the_lever_still_brakes_at_speed(
        make_bench: Callable[..., "Bench"]) -> None:
    b = riding_through_a_glitch(make_bench, False, 0.5)
    b.brake(1.0)
    out = b.run_s(0.3)
    assert out.motor_current_cmd_a < -5.0
