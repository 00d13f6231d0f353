"""When each cyclic frame goes out at a control period, and the bus load that gives.

In lock-step the firmware steps on SENSOR_ADC and the plant on ESC_CMD, so those two and
WHEEL_SPEED go every control period whatever their DBC ``GenMsgCycleTime`` says; the other
cyclic frames go every whole number of periods that makes their DBC cycle time (so the period
must divide it: ``params`` refuses one that does not).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Iterable, TypeVar

from . import codec as C
from .recorder import BITRATE_BPS, bus_load_pct, frame_bits

#: The frames sent every control period, at whatever rate that is.
EVERY_PERIOD = (C.WHEEL_SPEED, C.SENSOR_ADC, C.ESC_CMD)


def send_every(codec: C.Codec, name: str, period_s: float) -> int:
    """Control periods between sends of a cyclic frame (its DBC cycle time), at least 1."""
    if name in EVERY_PERIOD:
        return 1
    return max(1, round(codec.cycle_s[name] / period_s))


def send_schedule(codec: C.Codec, period_s: float, names: Iterable[str]) -> dict[int, int]:
    """Frame id -> periods between sends of each of ``names`` (from period 0)."""
    return {codec.ids[name]: send_every(codec, name, period_s) for name in names}


def divides(period_s: float, cycle_s: float) -> bool:
    """Whether a whole number of control periods makes ``cycle_s`` (to 1e-6 of it)."""
    n = cycle_s / period_s
    return round(n) >= 1 and abs(n - round(n)) <= 1e-6 * n


_T = TypeVar("_T")


def fitting_periods_s(cycles_s: Iterable[float], near_s: float,
                      works: Callable[[float], _T]) -> list[_T]:
    """What ``works`` makes of the control periods nearest ``near_s`` either side (whole
    microseconds) that divide every one of ``cycles_s`` and for which ``works`` gives
    something (not empty: the settings that period rides with, say)."""
    common_us = 0
    for cycle in cycles_s:
        common_us = math.gcd(common_us, round(cycle * 1e6))
    divisors = sorted(d for d in range(1, common_us + 1) if common_us % d == 0)
    near_us = near_s * 1e6
    found = []
    for side in ([d for d in reversed(divisors) if d < near_us],
                 [d for d in divisors if d > near_us]):
        for d in side:
            result = works(d / 1e6)
            if result:
                found.append(result)
                break
    return found


def sent_cycle_s(name: str, cycle_s: float, period_s: float) -> float:
    """The time between two sends of a frame whose DBC cycle is ``cycle_s`` (0: on event)."""
    if name in EVERY_PERIOD:
        return period_s
    if cycle_s <= 0.0:
        return 0.0
    return max(1, round(cycle_s / period_s)) * period_s


def load_pct(messages: Iterable[Any], period_s: float, bitrate_bps: int = BITRATE_BPS) -> float:
    """Worst-case bus load (55 + 10 n bits a standard frame, as ``dbc check`` counts) of the
    cantools ``messages`` sent on this schedule at ``period_s``."""
    total = 0.0
    for m in messages:
        every_s = sent_cycle_s(m.name, (m.cycle_time or 0) / 1000.0, period_s)
        if every_s > 0.0:
            total += bus_load_pct(frame_bits(m.length, m.is_extended_frame), every_s,
                                  bitrate_bps)
    return total


def rate_note(codec: C.Codec, period_s: float) -> str:
    """Say so when the every-period frames leave at another rate than their DBC cycle time:
    another node that supervises them by the DBC would count them late (or the bus fuller)."""
    off = [name for name in EVERY_PERIOD if not math.isclose(codec.cycle_s[name], period_s,
                                                             rel_tol=1e-6)]
    if not off:
        return ""
    cycles = sorted({codec.cycle_s[name] for name in off})
    dbc = " and ".join(f"{c * 1000:g} ms" for c in cycles)
    # Every schedule starts at period 0, so one period in each longest cycle carries them all.
    busiest_s = sum(frame_bits(m.length, m.is_extended_frame) for m in codec.db.messages
                    if m.cycle_time) / BITRATE_BPS
    spill = (f"; a period that carries every cyclic frame needs {busiest_s * 1000:.2f} ms of "
             "the bus, so its last frames are logged in the next period, as a real bus would "
             "deliver them" if busiest_s > period_s else "")
    return (f"{', '.join(off[:-1])} and {off[-1]} went every {period_s * 1000:g} ms control "
            f"period, not at their DBC GenMsgCycleTime of {dbc} (worst-case bus load "
            f"{load_pct(codec.db.messages, period_s):.1f} % of {BITRATE_BPS // 1000} kbit/s"
            f"{spill}; `regen-hil dbc check --control-period {period_s:g}`)")
