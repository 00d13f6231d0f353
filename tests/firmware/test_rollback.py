"""Rolling backwards (WHEEL_SPEED's HallReverse): no braking request may drive the wheel.

The Hall period gives the speed's magnitude only, so a regen current while the wheel turns
backwards is a torque adding to the roll (coast regen at -4 A rolling back at 4.3 m/s pushed the
scooter downhill, the battery discharging). Rolling back every law's regen is 0 A; drive
current (the throttle, which brakes the roll) stays as it is.
"""

from typing import TYPE_CHECKING

import pytest

from firmware import states

if TYPE_CHECKING:  # the bench fixture comes from conftest.py
    from conftest import Bench


def _rolling(bench: "Bench", speed_mps: float, reverse: bool) -> "Bench":
    bench.start()
    bench.speed_mps = speed_mps
    bench.hall_reverse = reverse
    bench.run(50)
    return bench


def _commands(bench: "Bench", seconds: float) -> list[float]:
    return [bench.step().motor_current_cmd_a
            for _ in range(round(seconds / bench.config.control_period_s))]


@pytest.mark.parametrize("speed_mps", [4.3, 8.0])  # 8 m/s: past the limiter's 6.94 m/s too
def test_coasting_backwards_asks_no_regen(bench: "Bench", make_bench: "type[Bench]",
                                          speed_mps: float) -> None:
    bench.kers_level = 3
    backwards = _commands(_rolling(bench, speed_mps, reverse=True), 1.0)
    assert min(backwards) == 0.0 and max(backwards) == 0.0
    forward = make_bench()
    forward.kers_level = 3
    assert _commands(_rolling(forward, speed_mps, reverse=False), 1.0)[-1] < -4.0  # regen


def test_the_lever_rolling_backwards_asks_no_regen_and_still_lights_the_brake(
        bench: "Bench") -> None:
    _rolling(bench, 4.3, reverse=True)
    bench.brake(1.0)
    assert all(a == 0.0 for a in _commands(bench, 0.5))
    out = bench.last
    assert out is not None and out.state == states.REGEN and out.brake_light


def test_the_lever_before_the_safe_start_clears_asks_no_regen_rolling_backwards(
        make_bench: "type[Bench]") -> None:
    """INIT's lever regen (no throttle interlock for braking) obeys the same rule."""
    for reverse in (False, True):
        bench = make_bench()
        bench.speed_mps, bench.hall_reverse = 4.3, reverse
        bench.brake(1.0)
        low = min(_commands(bench, 0.3))
        assert bench.last is not None and bench.last.state == states.INIT
        assert (low == 0.0) if reverse else (low < -4.0)


def test_coast_regen_comes_back_once_the_wheel_turns_forward(bench: "Bench") -> None:
    bench.kers_level = 3
    _rolling(bench, 4.3, reverse=True)
    assert _commands(bench, 0.5)[-1] == 0.0
    bench.hall_reverse = False
    assert _commands(bench, 1.5)[-1] == pytest.approx(-7.0)


def test_rolling_backwards_the_throttle_drives_as_forwards_and_coasting_asks_nothing(
        make_bench: "type[Bench]") -> None:
    """The rule cuts regen only: drive current brakes the roll and stays as it is."""
    runs = []
    for reverse in (False, True):
        bench = _rolling(make_bench(kers_level="strong"), 2.0, reverse)
        bench.throttle(0.6)
        driving = _commands(bench, 1.0)
        bench.throttle(0.0)
        runs.append((driving, _commands(bench, 1.5)[-1]))
    (forward, forward_coast), (backward, backward_coast) = runs
    assert forward == backward and backward[-1] > 5.0
    assert forward_coast == pytest.approx(-7.0) and backward_coast == 0.0
