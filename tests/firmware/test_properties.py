"""Properties over random input sequences: determinism, no exceptions, bounded outputs."""

import math
from typing import Optional

from hypothesis import given, settings
from hypothesis import strategies as st

from firmware import faults, states
from firmware.config import SPLIT_MODES, FirmwareConfig
from firmware.controller import Controller
from firmware.io import AdcFrame, Inputs, Outputs, RiderFrame, WheelFrame


# The strategies, built once: building them inline on every draw cost about a quarter of the
# time of these tests (hypothesis looks each one up in its strategy cache), for the same draws.
STEPS = st.integers(1, 400)
ONE_IN_10 = st.integers(0, 9)  # 0: the frame is dropped
ONE_IN_20 = st.integers(0, 19)  # 0: the alive counter jumps
ONE_IN_30 = st.integers(0, 29)  # 0: a CRC failure
ONE_IN_5 = st.integers(0, 4)  # 0: a RIDER_INPUT this step
COUNTER = st.integers(0, 15)
COUNTS = st.integers(-10, 2100)
HALL_PERIOD = st.integers(0, 65535)
HALL_EDGES = st.integers(0, 255)
LEVER = st.integers(0, 4095)
KERS = st.integers(0, 5)
BOOL = st.booleans()


@st.composite
def input_sequences(draw: st.DrawFn) -> list[Inputs]:
    """Mostly well-sequenced frames with random contents, drops, CRC failures and jumps."""
    steps = draw(STEPS)
    counters = [0, 0, 0]
    sequence = []
    for _ in range(steps):
        frames: list[Optional[tuple[int, bool]]] = []
        for i in range(3):
            if draw(ONE_IN_10) == 0:
                frames.append(None)  # dropped
                continue
            if draw(ONE_IN_20) == 0:
                counters[i] = draw(COUNTER)  # jump, repeat or invalid
            else:
                counters[i] = (counters[i] + 1) % 15
            frames.append((counters[i], draw(ONE_IN_30) != 0))
        adc = None if frames[0] is None else AdcFrame(
            frames[0][0], frames[0][1], draw(COUNTS), draw(COUNTS), draw(COUNTS), draw(COUNTS))
        wheel = None if frames[1] is None else WheelFrame(
            frames[1][0], frames[1][1], draw(HALL_PERIOD), draw(HALL_EDGES))
        rider = None
        if frames[2] is not None and draw(ONE_IN_5) == 0:
            rider = RiderFrame(frames[2][0], frames[2][1], draw(LEVER), draw(LEVER),
                               draw(BOOL), draw(KERS))
        sequence.append(Inputs(adc, wheel, rider))
    return sequence


def run(config: FirmwareConfig, sequence: list[Inputs]) -> list[Outputs]:
    controller = Controller(config)
    return [controller.step(inputs) for inputs in sequence]


# One test for the three properties of a random sequence: drawing a sequence costs some twenty
# times as much as stepping the controller through it, so every drawn sequence is checked for
# all three (they were three tests of 150, 50 and 30 sequences, each drawing its own). 60
# sequences, not 150: nearly every one reaches FAULT (59 of CI's derandomized 60, 149 of 150) and
# most INIT (42 of 60, 92 of 150), so 150 checked the same states 2.5 times as long.
@settings(max_examples=60, deadline=None)
@given(input_sequences(), st.sampled_from(["passive", "dcdc"]))
def test_any_sequence_stays_in_bounds_commands_nothing_faulted_and_replays_identically(
        sequence: list[Inputs], mode: str) -> None:
    config = FirmwareConfig(split_mode=mode)  # passive is the default configuration
    outputs = run(config, sequence)
    # step never raises and its outputs stay in bounds
    for out in outputs:
        assert -config.max_regen_current_a <= out.motor_current_cmd_a <= config.max_drive_current_a
        assert abs(out.supercap_current_cmd_a) <= config.dcdc_current_limit_a
        assert 0 <= out.state < len(states.NAMES)
        assert 0 <= out.fault_bits < (1 << faults.FAULT_COUNT)
        for value in (out.motor_current_cmd_a, out.supercap_current_cmd_a, out.speed_est_mps,
                      out.soc_est_pct, out.bank_soe_pct):
            assert math.isfinite(value)
        assert out.speed_est_mps >= 0.0
        assert 0.0 <= out.soc_est_pct <= 100.0 and 0.0 <= out.bank_soe_pct <= 100.0
    # faulted (and not yet initialised) steps command no current
    for out in outputs:
        if out.state == states.FAULT:
            assert out.motor_current_cmd_a == 0.0
        if out.state == states.INIT:  # unarmed: never drives (the lever may still regenerate)
            assert out.motor_current_cmd_a <= 0.0
    # the same inputs give identical outputs (a fresh controller)
    assert run(config, sequence) == outputs


def test_reset_replays_identically() -> None:
    sequence = [Inputs(AdcFrame(k % 15, True, 900, 1400, 1400, 830),
                       WheelFrame(k % 15, True, 1500, k & 0xFF),
                       RiderFrame((k // 5) % 15, True, 662 if k < 400 else 2000, 662, False, 0)
                       if k % 5 == 0 else None)
                for k in range(3000)]
    controller = Controller(FirmwareConfig())
    first = [controller.step(i) for i in sequence]
    controller.reset()
    second = [controller.step(i) for i in sequence]
    assert first == second
    assert any(o.motor_current_cmd_a != 0.0 for o in first)  # the run did something


# The random sequences above fault or stay unarmed at once (their ADC counts are anything from
# -10 to 2100): no step of theirs commands a current, so their bounds hold whatever the limits
# do. These start from a good, armed ride (the throttle released for 0.6 s) and then draw
# plausible readings (a battery near its 36 V, a bank below its 54 V, currents inside the ACS712's
# range), any lever positions and a rare drop or CRC failure: the controller drives, brakes and
# regenerates in them, and its commands must stay within its limits all the while.
PLAUSIBLE_BUS = st.integers(700, 1350)  # the ACS712 at 1024 counts for 0 A
PLAUSIBLE_BATTERY = st.integers(1320, 1460)  # ~34 to 37.5 V through the divider
PLAUSIBLE_BANK = st.integers(900, 1450)
PLAUSIBLE_LEVER = st.integers(600, 3500)  # idle 662, full 3475: inside the valid band
BRAKE_LEVER = st.one_of(st.just(662), PLAUSIBLE_LEVER)  # released half the time
PLAUSIBLE_PERIOD = st.integers(1500, 65535)  # Hall periods from standstill to ~25 km/h
ONE_IN_50 = st.integers(0, 49)
ARMING = [Inputs(AdcFrame(k % 15, True, 1024, 1400, 1200, 1024),
                 WheelFrame(k % 15, True, 65535, 0),
                 RiderFrame((k // 5) % 15, True, 662, 662, False, 0) if k % 5 == 0 else None)
          for k in range(300)]  # 0.6 s: safe_start_zero_s is 0.5 s


@st.composite
def armed_sequences(draw: st.DrawFn) -> list[Inputs]:
    sequence = list(ARMING)
    edges, period, since_edge_us = 0, 65535, 0
    for k in range(len(ARMING), len(ARMING) + draw(st.integers(50, 400))):
        adc = None if draw(ONE_IN_50) == 0 else AdcFrame(
            k % 15, draw(ONE_IN_50) != 0, draw(PLAUSIBLE_BUS), draw(PLAUSIBLE_BATTERY),
            draw(PLAUSIBLE_BANK), draw(PLAUSIBLE_BUS))
        if draw(ONE_IN_20) == 0:
            period = draw(PLAUSIBLE_PERIOD)  # the wheel speeds up or slows down
        since_edge_us += 2000  # a 2 ms control period
        edges = (edges + since_edge_us // period) & 0xFF
        since_edge_us %= period
        wheel = WheelFrame(k % 15, True, period, edges)
        rider = None if k % 5 else RiderFrame((k // 5) % 15, True, draw(PLAUSIBLE_LEVER),
                                              draw(BRAKE_LEVER), draw(BOOL), draw(KERS))
        sequence.append(Inputs(adc, wheel, rider))
    return sequence


@settings(max_examples=30, deadline=None)
@given(armed_sequences(), st.sampled_from(SPLIT_MODES))
def test_an_armed_ride_on_any_levers_keeps_its_commands_within_the_limits(
        sequence: list[Inputs], mode: str) -> None:
    config = FirmwareConfig(split_mode=mode)
    outputs = run(config, sequence)
    assert outputs[len(ARMING) - 1].state != states.INIT  # the interlock cleared: armed
    for out in outputs:
        assert -config.max_regen_current_a <= out.motor_current_cmd_a <= config.max_drive_current_a
        assert abs(out.supercap_current_cmd_a) <= config.dcdc_current_limit_a
        if out.state == states.FAULT:
            assert out.motor_current_cmd_a == 0.0
    assert run(config, sequence) == outputs
