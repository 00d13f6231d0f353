"""Frames queued in the RX FIFO: a late control step gets every frame since the last one.

Each gets its own E2E check, in arrival order (``Inputs.adc_earlier`` and the like, then
``Inputs.adc``), and the laws use the newest accepted one. Checking only the newest frame saw
an alive-counter jump the bus never had: a real-time firmware that stepped two periods late
(three frames of each message) rejected the newest and, doing so at every stall, reported
E2E_ERROR on a clean link.
"""

from typing import TYPE_CHECKING, Any, Optional

import pytest

from firmware import faults
from firmware.io import Inputs, Outputs

if TYPE_CHECKING:  # the bench fixture comes from conftest.py
    from conftest import Bench


def drive(bench: "Bench") -> None:
    bench.start()
    bench.speed_mps = 4.0
    bench.throttle(0.6)
    bench.run_s(1.0)


def late_step(bench: "Bench", periods: int, lost: tuple[int, ...] = (),
              corrupt: Optional[int] = None) -> Outputs:
    """One step on ``periods`` periods' SENSOR_ADC and WHEEL_SPEED frames (and a RIDER_INPUT
    if one fell due), as a firmware that stalled finds them; ``lost`` leaves those frames out
    (their counters skipped), ``corrupt`` spoils that one's CRC (0: the oldest)."""
    adc, wheel = [], []
    for i in range(periods):
        frames = bench.adc_frame(crc_ok=i != corrupt), bench.wheel_frame(crc_ok=i != corrupt)
        if i not in lost:
            adc.append(frames[0])
            wheel.append(frames[1])
    cycle = bench.config.rider_cycle_steps
    due = any((bench.k + i) % cycle == 0 for i in range(periods))
    bench.k += periods
    return bench.controller.step(Inputs(
        adc=adc[-1], wheel=wheel[-1], rider=bench.rider_frame() if due else None,
        adc_earlier=tuple(adc[:-1]), wheel_earlier=tuple(wheel[:-1])))


def stalls(bench: "Bench", seconds: float, periods: int, **kwargs: Any) -> list[Outputs]:
    """A step on time, then one ``periods - 1`` periods late, over and over."""
    outs = []
    for _ in range(round(seconds / bench.config.control_period_s / (periods + 1))):
        outs.append(bench.step())
        outs.append(late_step(bench, periods, **kwargs))
    return outs


@pytest.mark.parametrize("max_delta", [1, 2])
def test_consecutive_queued_frames_are_no_e2e_error(make_bench: Any, max_delta: int) -> None:
    """One frame more than the counter may skip, all in one step: the link stays clean and
    the motor drives on (the newest alone was a jump: rejected at every stall, the leaky
    bucket escalated to E2E_ERROR)."""
    bench = make_bench(e2e_max_counter_delta=max_delta)
    drive(bench)
    outs = stalls(bench, 2.0, periods=max_delta + 1)
    assert all(o.fault_bits == 0 and o.motor_current_cmd_a > 5.0 for o in outs)


def test_a_late_step_uses_the_newest_frames_data(make_bench: Any) -> None:
    """Three SENSOR_ADC frames, the newest reading an over-current: it is the one used, as a
    step given that frame alone; the older ones read nothing wrong."""
    bench, twin = make_bench(), make_bench()
    for b in (bench, twin):
        drive(b)
    assert bench.last == twin.last
    older = (bench.adc_frame(), bench.adc_frame())
    twin.adc_frame()
    bench.bus_a = twin.bus_a = bench.config.overcurrent_a + 5.0
    newest = bench.adc_frame()
    alone = twin.adc_frame()  # the twin's next frame: two periods apart, as far as may skip
    wheel, rider = bench.wheel_frame(), bench.rider_frame()
    out = bench.controller.step(Inputs(adc=newest, wheel=wheel, rider=rider,
                                       adc_earlier=older))
    assert out.fault_bits & faults.OVERCURRENT
    assert out == twin.controller.step(Inputs(adc=alone, wheel=wheel, rider=rider))


@pytest.mark.parametrize("older_ok, over_current", [(True, True), (False, False)])
def test_a_late_step_whose_newest_frame_is_corrupt_uses_the_newest_accepted_earlier_one(
        make_bench: Any, older_ok: bool, over_current: bool) -> None:
    """Two SENSOR_ADC frames, the older reading an over-current, the newest's CRC bad: a
    good older frame is the newest accepted and its over-current is seen; a corrupt one is
    not used either (the held reading stays)."""
    bench = make_bench()
    drive(bench)
    bench.bus_a = bench.config.overcurrent_a + 5.0
    older = bench.adc_frame(crc_ok=older_ok)
    bench.bus_a = 0.0
    newest = bench.adc_frame(crc_ok=False)
    out = bench.controller.step(Inputs(adc=newest, wheel=bench.wheel_frame(),
                                       adc_earlier=(older,)))
    assert bool(out.fault_bits & faults.OVERCURRENT) == over_current


@pytest.mark.parametrize("periods", [4, 5])
def test_a_jump_within_the_queued_frames_is_still_a_jump(bench: "Bench", periods: int) -> None:
    """Two frames lost (a counter jump of 3, one more than may skip) between two of those
    queued at each stall: each late step has a rejected frame, held over at first, and at one
    in two steps the leaky bucket escalates to E2E_ERROR."""
    drive(bench)
    outs = stalls(bench, 1.0, periods=periods, lost=(periods - 3, periods - 2))
    assert outs[1].fault_bits == 0 and outs[1].motor_current_cmd_a > 5.0
    assert all(o.fault_bits & faults.E2E_ERROR and o.motor_current_cmd_a == 0.0
               for o in outs[-50:])


@pytest.mark.parametrize("corrupt", [0, 1])
def test_a_bad_crc_among_the_queued_frames_is_still_an_e2e_error(bench: "Bench",
                                                                 corrupt: int) -> None:
    """One corrupt frame among those queued at each stall, the newest good: each is a
    rejected frame, as it would be alone, and they escalate to E2E_ERROR."""
    drive(bench)
    outs = stalls(bench, 1.0, periods=3, corrupt=corrupt)
    assert outs[1].fault_bits == 0 and outs[1].motor_current_cmd_a > 5.0
    assert all(o.fault_bits & faults.E2E_ERROR and o.motor_current_cmd_a == 0.0
               for o in outs[-50:])
