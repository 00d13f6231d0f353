"""The regen laws' speed gate (regen.SpeedGate): its hysteresis and edge rules, by property."""

import math

from hypothesis import given
from hypothesis import strategies as st

from firmware import regen

SPEED = st.floats(0.0, 40.0)
STARTS_ON = st.booleans()


@st.composite
def thresholds(draw: st.DrawFn) -> tuple[float, float]:
    """(off, on) with off <= on, as config validation requires; equal ones too."""
    off = draw(SPEED)
    on = draw(st.one_of(st.just(off), st.floats(off, 40.0)))
    return off, on


def gate(off: float, on: float, starts_on: bool) -> regen.SpeedGate:
    g = regen.SpeedGate(off, on)
    if starts_on:
        g.rearm()
    return g


@given(thresholds(), STARTS_ON)
def test_the_edges_are_exact_off_at_the_off_speed_on_only_above_the_on_speed(
        band: tuple[float, float], starts_on: bool) -> None:
    off, on = band
    assert not gate(off, on, starts_on).update(off)  # off at the off speed exactly
    assert gate(off, on, starts_on).update(math.nextafter(on, math.inf))  # on just above on
    if off < on:
        assert not gate(off, on, False).update(on)  # the on speed itself does not switch it on
        assert gate(off, on, True).update(math.nextafter(off, math.inf))  # stays on above off


@given(SPEED, SPEED, STARTS_ON)
def test_equal_thresholds_are_a_bare_threshold(threshold: float, speed: float,
                                               starts_on: bool) -> None:
    assert gate(threshold, threshold, starts_on).update(speed) == (speed > threshold)


@given(thresholds(), STARTS_ON, st.lists(st.floats(0.0, 1.0), max_size=50))
def test_speeds_inside_the_band_toggle_it_at_most_once_and_only_off_at_the_off_speed(
        band: tuple[float, float], starts_on: bool, positions: list[float]) -> None:
    off, on = band
    g = gate(off, on, starts_on)
    states = [g.on]
    for p in positions:
        speed = min(on, max(off, off + p * (on - off)))  # off <= speed <= on
        states.append(g.update(speed))
        if states[-1] != states[-2]:
            assert not states[-1] and speed == off, (speed, off, on)
    assert sum(a != b for a, b in zip(states, states[1:])) <= 1


@given(thresholds(), STARTS_ON, st.lists(SPEED, max_size=50))
def test_the_gate_is_on_exactly_while_the_speed_is_above_its_current_threshold(
        band: tuple[float, float], starts_on: bool, speeds: list[float]) -> None:
    off, on = band
    g = gate(off, on, starts_on)
    for speed in speeds:
        was_on = g.on
        assert g.update(speed) == (speed > (off if was_on else on)), (speed, was_on, off, on)
        assert g.on == (speed > (off if was_on else on))


@given(thresholds(), st.lists(SPEED, max_size=20), SPEED)
def test_rearm_switches_it_on_until_the_off_speed_and_reset_switches_it_off(
        band: tuple[float, float], history: list[float], speed: float) -> None:
    off, on = band
    g = regen.SpeedGate(off, on)
    assert not g.on  # off at power-up
    for v in history:
        g.update(v)
    g.rearm()
    assert g.on  # whatever the speed before
    assert g.update(speed) == (speed > off)  # judged by the off speed, even inside the band
    g.reset()
    assert not g.on
    assert g.update(speed) == (speed > on)
