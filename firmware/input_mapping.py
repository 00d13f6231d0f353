"""Throttle and brake mapping: moving-average filter, ramps and the safe-start interlock.

The Hall voltage window is :func:`firmware.adc.lever_fault`, the deadband and counts-to-travel
map :func:`firmware.adc.lever_counts_to_fraction`; this module adds what happens over time:

- :class:`MovingAverage`: a fixed-size ring buffer of raw counts (``MAX_FILTER_LENGTH`` slots,
  a settable number of them in use), averaged with integer arithmetic;
- :func:`ramp`: a rate limit on a 0..1 travel with separate times for a full rise and a full
  fall (0 s = no limit);
- :func:`throttle_engaged`: the drive/coast decision, with hysteresis on the deadband's edge;
- :class:`SafeStart`: after power-up (and after a fault that needs re-arming) the throttle must
  read zero continuously for a settable number of control periods before drive is allowed.
"""

from firmware.adc import div_round

MAX_FILTER_LENGTH = 16  # ring-buffer slots: static storage on the target


class MovingAverage:
    """Moving average of the last ``length`` samples (integer counts), 1..MAX_FILTER_LENGTH.

    Until ``length`` samples have arrived the average is over those seen, so the first reading
    after power-up is used as is rather than averaged with zeros.
    """

    __slots__ = ("length", "_buffer", "_index", "_count", "_sum")

    def __init__(self, length: int) -> None:
        if not 1 <= length <= MAX_FILTER_LENGTH:
            raise ValueError(f"MovingAverage: length must be 1..{MAX_FILTER_LENGTH}")
        self.length = length
        self._buffer = [0] * MAX_FILTER_LENGTH
        self._index = 0
        self._count = 0
        self._sum = 0

    def reset(self) -> None:
        """Empty the buffer."""
        for i in range(MAX_FILTER_LENGTH):
            self._buffer[i] = 0
        self._index = 0
        self._count = 0
        self._sum = 0

    def update(self, counts: int) -> int:
        """Add one sample; return the average (counts, rounded to nearest)."""
        if self._count == self.length:
            self._sum -= self._buffer[self._index]
        else:
            self._count += 1
        self._buffer[self._index] = counts
        self._sum += counts
        self._index = (self._index + 1) % self.length
        return div_round(self._sum, self._count)


def ramp(value: float, target: float, rise_time_s: float, fall_time_s: float,
         period_s: float) -> float:
    """Move a 0..1 ``value`` toward ``target`` no faster than 0 -> 1 in ``rise_time_s`` and
    1 -> 0 in ``fall_time_s`` (a time of 0 follows at once)."""
    if target > value:
        if rise_time_s <= 0.0:
            return target
        return min(target, value + period_s / rise_time_s)
    if fall_time_s <= 0.0:
        return target
    return max(target, value - period_s / fall_time_s)


def throttle_engaged(was_engaged: bool, counts: int, idle_counts: int, full_counts: int,
                     deadband: float, hysteresis_counts: int) -> bool:
    """Drive/coast decision on the filtered throttle reading (counts), with hysteresis.

    A released throttle engages drive once it reads more than ``hysteresis_counts`` past the
    deadband's edge; an engaged one stays engaged until it is back inside the deadband, where
    its travel maps to 0 and coast regen takes over.  On the edge itself a count or two of
    noise or a thumb's waver would otherwise switch between drive and coast regen every frame.
    """
    margin = 0 if was_engaged else hysteresis_counts
    span = full_counts - idle_counts
    travel = max(0, min(span, counts - idle_counts - margin))
    # The test lever_counts_to_fraction makes for a travel past its deadband.
    return travel / span > deadband


class SafeStart:
    """Throttle-zero interlock: armed once the throttle has read zero for ``zero_steps``
    control periods in a row (``safe_start_zero_s`` in whole periods, ``config.periods``)."""

    __slots__ = ("zero_steps", "armed")

    def __init__(self) -> None:
        self.zero_steps = 0  # consecutive zero readings, saturating at the steps needed
        self.armed = False

    def reset(self) -> None:
        """Disarm (power-up, or a fault that needs the rider to let go)."""
        self.zero_steps = 0
        self.armed = False

    def update(self, throttle_zero_and_valid: bool, zero_steps: int) -> bool:
        """Advance one period; return True once armed (stays armed until :meth:`reset`).
        ``zero_steps`` 0 arms on the first zero reading."""
        if self.armed:
            return True
        if not throttle_zero_and_valid:
            self.zero_steps = 0
        elif self.zero_steps < zero_steps:
            self.zero_steps += 1
        self.armed = throttle_zero_and_valid and self.zero_steps >= zero_steps
        return self.armed
