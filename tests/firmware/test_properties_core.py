"""Properties of the core over random inputs: limits, stale input, regen on a full battery."""

import math
from typing import Optional

from hypothesis import given, settings
from hypothesis import strategies as st

from firmware import faults
from firmware.config import REGEN_LAWS, SPLIT_MODES, FirmwareConfig
from firmware.controller import Controller
from firmware.io import AdcFrame, Inputs, RiderFrame, TargetFrame, WheelFrame

# The strategies, built once: built inline on every draw they cost about a quarter of the time
# of the sequence test (a lookup in hypothesis's strategy cache each), for the same draws.
counts = st.integers(-10, 2100)
ONE_IN_10 = st.integers(0, 9)  # 0: the frame is dropped
ONE_IN_30 = st.integers(0, 29)  # 0: a CRC failure
ONE_IN_4 = st.integers(0, 3)  # 0: a SPEED_TARGET this step
HALL_PERIOD = st.integers(0, 65535)
LEVER = st.integers(0, 4095)
KERS = st.integers(0, 5)
BOOL = st.booleans()
TARGET = st.floats(-5.0, 50.0)
TEMPERATURE = st.one_of(st.none(), st.floats(-20.0, 130.0))
STEPS = st.integers(1, 200)


@st.composite
def any_inputs(draw: st.DrawFn, k: int) -> Inputs:
    adc = None if draw(ONE_IN_10) == 0 else AdcFrame(
        k % 15, draw(ONE_IN_30) != 0, draw(counts), draw(counts), draw(counts),
        draw(counts))
    wheel = None if draw(ONE_IN_10) == 0 else WheelFrame(
        k % 15, True, draw(HALL_PERIOD), k & 0xFF)
    rider = None if k % 5 else RiderFrame((k // 5) % 15, True, draw(LEVER), draw(LEVER),
                                          draw(BOOL), draw(KERS))
    target = None if draw(ONE_IN_4) else TargetFrame(
        k % 15, draw(BOOL), draw(TARGET), draw(BOOL))
    temperature: Optional[float] = draw(TEMPERATURE)
    return Inputs(adc, wheel, rider, target, temperature)


@st.composite
def sequences(draw: st.DrawFn) -> list[Inputs]:
    return [draw(any_inputs(k)) for k in range(draw(STEPS))]


@settings(max_examples=40, deadline=None)
@given(sequences(), st.sampled_from(SPLIT_MODES), st.sampled_from(REGEN_LAWS))
def test_any_sequence_never_raises_and_commands_stay_in_limits(
        sequence: list[Inputs], mode: str, law: str) -> None:
    c = FirmwareConfig(split_mode=mode, regen_law=law)
    controller = Controller(c)
    for inputs in sequence:
        out = controller.step(inputs)
        assert -c.max_regen_current_a <= out.motor_current_cmd_a <= c.max_drive_current_a
        assert abs(out.supercap_current_cmd_a) <= c.dcdc_current_limit_a
        assert math.isfinite(out.motor_current_cmd_a)
        assert 0 <= out.fault_bits < (1 << faults.FAULT_COUNT)


def good_frames(k: int, battery_counts: int, throttle_counts: int) -> Inputs:
    return Inputs(AdcFrame(k % 15, True, 1024, battery_counts, 1200, 1024),
                  WheelFrame(k % 15, True, 1000, k & 0xFF),
                  RiderFrame((k // 5) % 15, True, throttle_counts, 662, False, 0)
                  if k % 5 == 0 else None)


@settings(max_examples=30, deadline=None)
@given(st.integers(300, 2000), st.sampled_from(["adc", "wheel", "both"]))
def test_stale_input_gives_zero_torque_within_three_periods(start_steps: int,
                                                           which: str) -> None:
    controller = Controller(FirmwareConfig())
    k = 0
    for k in range(start_steps):
        throttle = 662 if k < 300 else 2000
        controller.step(good_frames(k, 1400, throttle))
    outs = []
    for j in range(3):
        f = good_frames(k + 1 + j, 1400, 2000)
        f = f._replace(adc=None if which in ("adc", "both") else f.adc,
                       wheel=None if which in ("wheel", "both") else f.wheel)
        outs.append(controller.step(f))
    assert outs[-1].motor_current_cmd_a == 0.0


@settings(max_examples=30, deadline=None)
@given(st.floats(42.0, 45.0), st.floats(0.0, 1.0), st.sampled_from(REGEN_LAWS))
def test_no_regen_at_or_above_the_battery_end_voltage(battery_v: float, brake: float,
                                                     law: str) -> None:
    # Worst case argument: at or above the fold-back end voltage the allowance is 0 whatever
    # the lever, the law or the speed, so regen cannot push the battery further up.
    c = FirmwareConfig(regen_law=law, split_mode="passive")
    counts_per_v = 256 / 2456 * 2048 / 6.144
    battery_counts = min(2046, math.ceil(battery_v * counts_per_v))
    controller = Controller(c)
    brake_counts = round(662 + brake * (3475 - 662))
    for k in range(600):
        f = good_frames(k, battery_counts, 662)
        if f.rider is not None:
            f = f._replace(rider=f.rider._replace(brake_counts=brake_counts))
        out = controller.step(f)
    assert out.motor_current_cmd_a >= 0.0
