"""Per-message receive supervision: E2E verdict plus a missed-frame watchdog.

One monitor per CAN message.  A frame counts as *fresh* only if its CRC is good and its alive
counter is accepted.  A rejected frame is discarded and, for its data, treated exactly as a
missing one (AUTOSAR E2E practice: the receiver tolerates a few): the last fresh values stay
in use until the message's timeout, the same one a missing frame has, and a frozen sender
(a repeated counter) times out too.  ``e2e_error`` says that a frame arrived this step and
was rejected (the controller's leaky bucket counts these steps).

Several frames of one message may arrive in one step (a controller that stepped late finds
them queued in its CAN driver's RX FIFO): each gets its own check, in arrival order
(:meth:`check_frame`, one E2E check per frame as AUTOSAR's), and :meth:`end_step` then accounts
for the step as a whole: fresh if any was accepted, ``e2e_error`` if any was rejected.
:meth:`update` is the step of at most one frame.  A timeout is the link's
garbage rather than its silence (:meth:`timed_out_on_rejects`) while a frame it rejected
arrived within the timeout: had that frame been good, the message would not have timed out.

For the ride's report each monitor also keeps its timeout record (:meth:`record`): how often
the message timed out, in which step the first and the latest timeout came, and the longest
gap between two fresh frames, in control periods.  All of it counts from the first fresh
frame: the silence before it is power-up (the peer not started yet), not a lost message.
Plain saturating counters, as a target's uint32 would be; no names, no clock.
"""

from typing import NamedTuple

from firmware import e2e

#: Where the record's counters saturate (a target's uint32).
COUNT_MAX = 0xFFFF_FFFF
#: A step index that is none (no timeout yet).
NO_STEP = -1


class TimeoutRecord(NamedTuple):
    """One message's timeouts since reset, counted from its first fresh frame (steps are
    control periods since reset, 0 the first)."""

    timeouts: int  # how often it timed out (missed or rejected frames reaching the timeout)
    first_step: int  # the first timed-out step of the first timeout (NO_STEP: none)
    latest_step: int  # the first timed-out step of the latest timeout (NO_STEP: none)
    longest_gap_steps: int  # the most periods between two fresh frames, this one included
    gap_steps: int  # periods since the last fresh frame, now (0 before the first)
    closed_gap_steps: int  # the most periods between two fresh frames, the gap now left out


class MessageMonitor:
    """Tracks one message's freshness; read the flags after each :meth:`update`."""

    __slots__ = ("counters", "timeout_steps", "missed_steps", "has_data", "e2e_error",
                 "reject_steps", "timed_out", "_accepted", "_rejected", "_steps",
                 "_timeouts", "_first_timeout_step", "_latest_timeout_step", "_gap_steps",
                 "_longest_gap_steps")

    def __init__(self, timeout_steps: int, max_counter_delta: int) -> None:
        self.counters = e2e.CounterMonitor(max_counter_delta)
        self.timeout_steps = timeout_steps
        self.missed_steps = 0  # steps since the last fresh frame, saturating at the timeout
        self.has_data = False  # a fresh frame has been seen since reset
        self.e2e_error = False  # a frame arrived this step and was rejected
        # Steps left before the last rejected frame (since the last fresh one) is older than
        # the timeout, counting down.
        self.reject_steps = 0
        self.timed_out = False
        self._accepted = False  # a frame checked this step was accepted
        self._rejected = False  # a frame checked this step was rejected
        self._steps = 0  # steps since reset (the index of the next one), saturating
        self._timeouts = 0
        self._first_timeout_step = NO_STEP
        self._latest_timeout_step = NO_STEP
        self._gap_steps = 0  # periods since the last fresh frame (0 before the first)
        self._longest_gap_steps = 0  # of the gaps a fresh frame ended

    def reset(self) -> None:
        """Power-up state: nothing received yet."""
        self.counters.reset()
        self.missed_steps = 0
        self.has_data = False
        self.e2e_error = False
        self.reject_steps = 0
        self.timed_out = False
        self._accepted = False
        self._rejected = False
        self._steps = 0
        self._timeouts = 0
        self._first_timeout_step = NO_STEP
        self._latest_timeout_step = NO_STEP
        self._gap_steps = 0
        self._longest_gap_steps = 0

    def update(self, present: bool, crc_ok: bool, counter: int) -> bool:
        """Account for one step of at most one frame; return True when a fresh frame arrived
        and may be used.

        ``present`` says whether the message arrived this step; ``crc_ok`` and ``counter`` are
        ignored when it did not.
        """
        if present:
            self.check_frame(crc_ok, counter)
        return self.end_step()

    def check_frame(self, crc_ok: bool, counter: int) -> bool:
        """E2E check of one frame received this step (call once per frame, in arrival order,
        then :meth:`end_step`); True when it is accepted and its data may be used."""
        if crc_ok and e2e.status_accepted(self.counters.check(counter)):
            self._accepted = True
            return True
        self._rejected = True
        return False

    def end_step(self) -> bool:
        """Account for the step whose frames :meth:`check_frame` has checked (none: the
        message did not arrive); True when one of them was accepted."""
        fresh = self._accepted
        self.e2e_error = self._rejected
        self._accepted = False
        self._rejected = False
        heard = self.has_data  # a fresh frame came before this step
        if heard and self._gap_steps < COUNT_MAX:
            self._gap_steps += 1
        if fresh:
            if self._gap_steps > self._longest_gap_steps:
                self._longest_gap_steps = self._gap_steps
            self._gap_steps = 0
            self.missed_steps = 0
            self.has_data = True
            self.reject_steps = 0
        else:
            if self.missed_steps < self.timeout_steps:
                self.missed_steps += 1  # saturating: an embedded counter must not overflow
            if self.e2e_error:
                self.reject_steps = self.timeout_steps
            elif self.reject_steps > 0:
                self.reject_steps -= 1
        # Before the first frame, a timeout is what it is: the sender is not there.
        was_timed_out = self.timed_out
        self.timed_out = self.missed_steps >= self.timeout_steps
        if self.timed_out and not was_timed_out and heard:
            if self._timeouts < COUNT_MAX:
                self._timeouts += 1
            if self._first_timeout_step == NO_STEP:
                self._first_timeout_step = self._steps
            self._latest_timeout_step = self._steps
        if self._steps < COUNT_MAX:
            self._steps += 1
        return fresh

    def record(self) -> TimeoutRecord:
        """The timeout record so far (a copy: the report's, read between steps)."""
        return TimeoutRecord(self._timeouts, self._first_timeout_step,
                             self._latest_timeout_step,
                             max(self._longest_gap_steps, self._gap_steps), self._gap_steps,
                             self._longest_gap_steps)

    def timed_out_on_rejects(self) -> bool:
        """True while timed out and a frame rejected since the last fresh one arrived within
        the last ``timeout_steps`` steps (the link delivers garbage, not nothing)."""
        return self.timed_out and self.reject_steps > 0

    def data_valid(self) -> bool:
        """True while the last fresh frame's values may still be used (until the timeout,
        whether the frames since were missing or rejected)."""
        return self.has_data and not self.timed_out
