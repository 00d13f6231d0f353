"""Who calls ``step`` and when: SIL (no bus), lock-step and real-time over a python-can bus."""

from __future__ import annotations

import math
import os
import time
from typing import Callable, Optional

import can

from . import codec as C
from .bus import SentMessage
from .interrupts import parent_gone
from .nodes import FIRMWARE_SENDS, FirmwareNode, Frame, PlantNode

ProgressFn = Callable[[int, int], None]
#: The longest a loop blocks on the bus before it looks again (and notices a stop request).
WAIT_SLICE_S = 0.5


class LinkTimeout(RuntimeError):
    """The other node went quiet (or never came); ``deadline_misses``: a real-time loop's
    count up to there, which its report keeps. ``other_side``: False where it was not the
    other node (the harness that started this one is gone)."""

    def __init__(self, message: str, deadline_misses: int = 0, other_side: bool = True) -> None:
        super().__init__(message)
        self.deadline_misses = deadline_misses
        self.other_side = other_side


HARNESS_GONE = "the harness that started this node is gone"


class StartRefused(RuntimeError):
    """A HIL_CTRL START the two sides disagree on (control period, mode): refused by this
    node, or by the firmware (its REFUSE)."""


def _refused(bus: can.BusABC, node: object) -> None:
    """Raise StartRefused once a node has a START it cannot ride (sending its REFUSE first)."""
    refusal = getattr(node, "refusal", None)
    if refusal is not None:
        _send(bus, getattr(node, "reply", []))
        raise StartRefused(refusal)


def _send(bus: can.BusABC, frames: list[Frame]) -> None:
    for frame_id, data in frames:
        bus.send(SentMessage(arbitration_id=frame_id, data=data, is_extended_id=False))


def send_control(bus: can.BusABC, codec: "C.Codec", command: int, counter: int,
                 **fields: object) -> Frame:
    """One HIL_CTRL frame (``codec.CMD_START``, ``CMD_STOP``, ...) with its alive counter and
    ``codec.hil_ctrl``'s fields (START: mode, period_s; STOP: outcome); returns it."""
    frame = codec.hil_ctrl(command, counter, **fields)  # type: ignore[arg-type]
    _send(bus, [frame])
    return frame


def run_sil(plant: PlantNode, firmware: FirmwareNode,
            progress: Optional[ProgressFn] = None,
            on_step: Optional[Callable[[PlantNode], None]] = None,
            on_frame: Optional[Callable[[int, bytes], None]] = None) -> None:
    """The closed loop in one process, frames encoded and decoded exactly as on the bus.

    ``on_step(plant)`` is called after every control period, for measurements at full rate;
    ``on_frame(id, payload)`` for every frame, in the order a lock-step bus carries them (the
    plant's, then the firmware's). It ends early, between two periods, once
    ``plant.stop_requested`` is set (a signal, via ``interrupts.StopRequest``).
    """
    every = max(1, plant.steps_total // 200)
    firmware_receive, plant_receive = firmware.receive, plant.receive
    while not plant.done and not plant.stop_requested:
        for frame_id, data in plant.frames():
            if on_frame is not None:
                on_frame(frame_id, data)
            firmware_receive(frame_id, data)
        for frame_id, data in firmware.step():
            if on_frame is not None:
                on_frame(frame_id, data)
            plant_receive(frame_id, data)
        plant.step()
        if on_step is not None:
            on_step(plant)
        if progress is not None and (plant.step_index % every == 0 or plant.done):
            progress(plant.step_index, plant.steps_total)


#: Set by the harness for the nodes it starts: its pid. Such a node in its own session hears
#: nothing when the harness is killed (no SIGHUP, and an idle firmware writes to no pipe); its
#: parent pid changing says so.
HARNESS_PID_ENV = "REGEN_HIL_HARNESS_PID"


def harness_gone() -> bool:
    """True in a node started by a harness that is no longer its parent (it died)."""
    pid = os.environ.get(HARNESS_PID_ENV)
    return pid is not None and pid.isdigit() and parent_gone(int(pid))


def _receive(node: PlantNode | FirmwareNode, msg: Optional[can.Message]) -> bool:
    """Hand ``msg`` to ``node`` if it is one of the DBC's frames (``Codec.not_taken``: another
    node's 29-bit or CAN FD traffic with the same id number is not), else count it by why not
    (``LinkStats.not_taken``); the node's answer."""
    if msg is None:
        return False
    reason = node.codec.not_taken(msg)
    if reason is not None:
        node.stats.not_taken[reason] = node.stats.not_taken.get(reason, 0) + 1
        return False
    return bool(node.receive(msg.arbitration_id, bytes(msg.data)))


def wait_for_start(bus: can.BusABC, node: PlantNode | FirmwareNode,
                   timeout_s: Optional[float] = None) -> None:
    """Block until a HIL_CTRL START frame arrives (the harness sends it once all nodes listen)."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not node.start_requested and not node.stop_requested:
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and left <= 0:
            raise LinkTimeout("no HIL_CTRL START frame arrived")
        msg = bus.recv(timeout=WAIT_SLICE_S if left is None else min(WAIT_SLICE_S, left))
        if msg is not None:
            _receive(node, msg)
            _refused(bus, node)


def plant_lockstep(bus: can.BusABC, plant: PlantNode, timeout_s: float = 10.0,
                   progress: Optional[ProgressFn] = None,
                   watch: Optional[Callable[[], None]] = None,
                   led_with: Optional[Frame] = None) -> None:
    """Advance one control period at a time: send sensor frames, wait for ESC_CMD, step.
    ``watch`` is called whenever a wait slice passes with nothing heard: it raises where the
    firmware can no longer answer (``NodeProcesses.check``: its process died).

    ``led_with``: the HIL_CTRL START of a plant that leads its ride (started by hand:
    ``cmd_node`` without --wait-start; one started by a harness's START has a firmware that
    listened before it, and resends nothing however late its first answer). Until it has
    heard the firmware (any of ``FIRMWARE_SENDS``), such a plant sends that START and its
    first period's frames again, byte for byte, whenever a wait slice passes in silence
    (``plant.resent`` counts them): a firmware started after it, which missed them, checks
    the START's control period and mode (and refuses one it cannot ride) and steps on the
    copy. After the firmware's first frame it never resends, so each later period goes out
    once, as the firmware's one step per SENSOR_ADC needs. The copies a firmware hears after
    its first step (its answer came after a slice: it found them waiting) it takes as heard
    and does not step on, nor restart on (``FirmwareNode.receive``)."""
    every = max(1, plant.steps_total // 200)
    heard_firmware = led_with is None
    while not plant.done and not plant.stop_requested:
        frames = plant.frames()
        _send(bus, frames)
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkTimeout(f"no ESC_CMD from the firmware within {timeout_s:g} s "
                                  f"at step {plant.step_index}")
            # In slices: a stop request is seen within one, and so is a signal the kernel
            # hands to another thread of this process (replay's progress bar or firmware).
            msg = bus.recv(timeout=min(WAIT_SLICE_S, left))
            if msg is None and watch is not None:
                watch()
            if msg is None and not heard_firmware and not plant.stop_requested:
                heard_firmware = any(plant.stats.by_message.get(n) for n in FIRMWARE_SENDS)
                if not heard_firmware and led_with is not None:
                    _send(bus, [led_with, *frames])
                    plant.resent(frames)
            answered = _receive(plant, msg)
            _refused(bus, plant)  # the firmware's REFUSE of this plant's START
            if answered:
                break
            if plant.stop_requested:  # HIL_CTRL STOP, or a signal to the node (cli.cmd_node)
                return
        plant.step()
        if progress is not None and (plant.step_index % every == 0 or plant.done):
            progress(plant.step_index, plant.steps_total)


#: How long a firmware goes without a frame from the plant before it gives up, in either mode.
PLANT_SILENCE_S = 60.0


class PlantSilence:
    """Whether a firmware has heard nothing from the plant (no frame it acts on) for
    ``limit_s``: ``check`` raises LinkTimeout then, naming the step after which it went
    silent. A real ECU would run on; a HIL node left running for ever is no use to anyone."""

    def __init__(self, firmware: FirmwareNode, limit_s: float) -> None:
        self.firmware = firmware
        self.limit_s = limit_s
        self._heard = firmware.stats.received
        self._since = time.monotonic()

    def check(self, deadline_misses: int = 0) -> None:
        heard = self.firmware.stats.received  # (reset by a restart: any change is a frame)
        now = time.monotonic()
        if heard != self._heard:
            self._heard, self._since = heard, now
        elif now - self._since > self.limit_s:
            raise LinkTimeout(self.message(), deadline_misses)

    def message(self) -> str:
        step = self.firmware.heard_step
        when = "" if step is None else (
            f" after step {step} ({step * self.firmware.config.control_period_s:g} s)")
        return f"no frame from the plant for {self.limit_s:g} s{when}"


def firmware_lockstep(bus: can.BusABC, firmware: FirmwareNode,
                      idle_timeout_s: float = PLANT_SILENCE_S) -> None:
    """Step once per SENSOR_ADC frame (the plant's last frame of a period) until HIL_CTRL STOP;
    give up after ``idle_timeout_s`` without a frame from the plant."""
    silence = PlantSilence(firmware, idle_timeout_s)
    while not firmware.stop_requested:
        msg = bus.recv(timeout=WAIT_SLICE_S)
        trigger = _receive(firmware, msg)
        silence.check()
        if msg is None:
            if harness_gone():
                raise LinkTimeout(HARNESS_GONE, other_side=False)
            continue
        _refused(bus, firmware)
        if trigger:
            _send(bus, firmware.step())


class Pacer:
    """Fixed-period wall-clock pacing; counts the periods missed (``tick``).

    ``catch_up`` (the plant): after a stall, run the missed periods back to back, so simulated
    time keeps up with the wall clock. Without it (the firmware): skip them, as a controller's
    periodic task does after an overrun; stepping several times in a burst would only see
    frames that have not been sent yet and time its inputs out.
    """

    def __init__(self, period_s: float, catch_up: bool = True) -> None:
        self.period_s = period_s
        self.catch_up = catch_up
        self.t0 = time.perf_counter()
        self.k = 0
        self.deadline_misses = 0
        self.ticks = 0  # periods worked (the firmware's skipped ones not among them)
        #: The latest a period's work ended past its deadline (0: never late).
        self.max_lateness_s = 0.0
        #: catch_up: the lateness its misses are counted from, the least since (a whole
        #: period above it is one more missed; less is jitter, not a period lost).
        self._late_base_s = 0.0
        self._check_every = max(1, round(WAIT_SLICE_S / period_s))
        self._next_check = self._check_every

    def check_due(self) -> bool:
        """Whether ``WAIT_SLICE_S`` or so of periods has gone by since the last time it said
        so: when a loop looks at its other side (``watch``, ``harness_gone``). By the period
        count reaching the next check, not by its being a multiple of it: ``tick`` jumps the
        count over the periods it skips, which could jump every multiple under load."""
        if self.k < self._next_check:
            return False
        self._next_check = self.k + self._check_every
        return True

    def deadline(self) -> float:
        return self.t0 + (self.k + 1) * self.period_s

    def receive_until_deadline(self, bus: can.BusABC, node: PlantNode | FirmwareNode) -> None:
        """Hand ``node`` what arrives until this period's deadline; with ``catch_up``, past
        it, what arrived meanwhile too (a plant catching up steps on the commands that came)."""
        deadline = self.deadline()
        while True:
            left = deadline - time.perf_counter()
            if left <= 0 and not self.catch_up:
                break
            msg = bus.recv(timeout=max(0.0, left))
            if msg is None and left <= 0:
                break
            if msg is not None:
                _receive(node, msg)

    def lag_s(self) -> float:
        """Wall time behind simulated time: the time since the start less the periods worked
        (a firmware's skipped periods are lag too: it stepped that much less)."""
        return time.perf_counter() - self.t0 - self.ticks * self.period_s

    def restart(self) -> None:
        """Count afresh from the next period, in the same phase: a firmware's new ride (a
        START mid-ride) gets its own deadline misses, lateness and lag, as its report."""
        self.t0 += self.k * self.period_s
        self.k = self.ticks = self.deadline_misses = 0
        self.max_lateness_s = self._late_base_s = 0.0
        self._next_check = self._check_every

    def tick(self) -> None:
        """End this period. A miss is a period gone by before its work could start: with
        ``catch_up`` each whole period it fell further behind than it had been at least
        since (a stall of n periods, then the burst that catches up: n; a node a quarter too
        slow: one in four periods; a lag that jitters across a period boundary: none),
        without it each skipped period, so a stall or a slow node counts alike in both
        (``deadline_misses``)."""
        now = time.perf_counter()
        lateness = now - self.deadline()
        self.max_lateness_s = max(self.max_lateness_s, lateness)
        self.k += 1
        self.ticks += 1
        if self.catch_up:
            self._late_base_s = min(self._late_base_s, max(0.0, lateness))
            behind = math.floor((lateness - self._late_base_s) / self.period_s)
            if behind > 0:
                self.deadline_misses += behind
                self._late_base_s += behind * self.period_s
            return
        behind = int((now - self.t0) / self.period_s)
        if behind > self.k:
            self.deadline_misses += behind - self.k
            self.k = behind


def pacer_timing(pacer: Optional[Pacer]) -> dict[str, float]:
    """A real-time node's report figures of its pacer: how late its latest period ended at
    most and how far behind the wall clock it ended (zero where it never started)."""
    if pacer is None:
        return {"max_lateness_s": 0.0, "end_lag_s": 0.0}
    return {"max_lateness_s": round(max(0.0, pacer.max_lateness_s), 6),
            "end_lag_s": round(max(0.0, pacer.lag_s()), 6)}


def plant_realtime(bus: can.BusABC, plant: PlantNode, timeout_s: float = 10.0,
                   progress: Optional[ProgressFn] = None,
                   watch: Optional[Callable[[], None]] = None,
                   pacer: Optional["Pacer"] = None) -> int:
    """Paced to the wall clock: cyclic sensor frames whatever arrives; returns deadline misses.
    Without an ESC_CMD for a few periods the plant applies zero current
    (``PlantNode.command_timeout_periods``); without one for ``timeout_s`` it gives up, as in
    lock-step. ``watch`` is called every ``WAIT_SLICE_S`` or so, as in lock-step. ``pacer``:
    one of the caller's, to read its lateness and lag after (a fresh one where None)."""
    pacer = pacer or Pacer(plant.period_s)
    every = max(1, plant.steps_total // 200)
    last_command = time.monotonic()
    while not plant.done and not plant.stop_requested:
        _send(bus, plant.frames())
        pacer.receive_until_deadline(bus, plant)
        _refused(bus, plant)
        if getattr(plant, "command_age_steps", 0) == 0:  # (a replay's node has no timeout)
            last_command = time.monotonic()
        elif time.monotonic() - last_command > timeout_s:
            raise LinkTimeout(f"no ESC_CMD from the firmware within {timeout_s:g} s "
                              f"at step {plant.step_index}", pacer.deadline_misses)
        plant.step()
        pacer.tick()
        if watch is not None and pacer.check_due():
            watch()
        if progress is not None and (plant.step_index % every == 0 or plant.done):
            progress(plant.step_index, plant.steps_total)
    return pacer.deadline_misses


def firmware_realtime(bus: can.BusABC, firmware: FirmwareNode,
                      idle_timeout_s: float = PLANT_SILENCE_S,
                      pacer: Optional["Pacer"] = None) -> int:
    """Steps every control period with whatever arrived (or nothing: safe outputs, fault
    bits); gives up, as in lock-step, after ``idle_timeout_s`` without a frame from the plant.
    ``pacer``: as ``plant_realtime``'s (``catch_up=False``)."""
    pacer = pacer or Pacer(firmware.config.control_period_s, catch_up=False)
    silence = PlantSilence(firmware, idle_timeout_s)
    restarts = firmware.restarts
    while not firmware.stop_requested:
        _send(bus, firmware.step())
        pacer.receive_until_deadline(bus, firmware)
        _refused(bus, firmware)
        pacer.tick()
        if firmware.restarts != restarts:  # a new ride, with a report of its own
            restarts = firmware.restarts
            pacer.restart()
        if pacer.check_due():
            if harness_gone():
                raise LinkTimeout(HARNESS_GONE, pacer.deadline_misses, other_side=False)
            silence.check(pacer.deadline_misses)
    return pacer.deadline_misses
