"""The two bus nodes: firmware and plant, behind one small contract.

A node ``receive``s frames (id, payload), ``step``s one control period and hands back the frames
it sends. Lock-step, real-time and SIL differ only in who calls ``step`` and when
(``hil.loops``). Nodes never touch a bus themselves.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Optional

from firmware import e2e, faults, states
from firmware.controller import INPUT_FIELDS, Controller
from firmware.io import Inputs, Outputs
from plant.profile import SpeedProfile
from plant.rider import PhaseRider, SpeedFollower
from plant.scooter import Scooter

from . import codec as C
from . import schedule
from .recorder import SignalRecorder
from .scenario import Scenario
from .schedule import send_every

Frame = tuple[int, bytes]


#: The order a lock-step period's frames are sent in: the plant's sensor frames, SENSOR_ADC last
#: (the firmware's trigger), then the firmware's FW_STATUS and ESC_CMD (the plant's trigger).
SEND_ORDER = (C.WHEEL_SPEED, C.RIDER_INPUT, C.SPEED_TARGET, C.SENSOR_ADC, C.FW_STATUS, C.ESC_CMD)
#: What each node acts on (the DBC's receivers); anything else it hears is skipped undecoded.
FIRMWARE_RECEIVES = (C.SENSOR_ADC, C.WHEEL_SPEED, C.RIDER_INPUT, C.SPEED_TARGET, C.HIL_CTRL)
PLANT_RECEIVES = (C.ESC_CMD, C.FW_STATUS, C.HIL_CTRL)
#: The firmware's own frames: a plant that has heard none of them has heard no firmware.
FIRMWARE_SENDS = (C.FW_STATUS, C.ESC_CMD)
#: The firmware's input messages and the ``firmware.io.Inputs`` field each goes into.
RX_FIELDS = {C.SENSOR_ADC: "adc", C.WHEEL_SPEED: "wheel", C.RIDER_INPUT: "rider",
             C.SPEED_TARGET: "target"}
FIELD_MESSAGES = {field: name for name, field in RX_FIELDS.items()}
#: The input messages the firmware arms on: until a frame of each has arrived it never arms
#: (INIT, then FAULT once that message's timeout, CAN_TIMEOUT, has passed; the safe-start
#: interlock needs RIDER_INPUT's throttle read at zero), and this node counts no fault (in
#: real time the plant may simply not have started yet). SPEED_TARGET is not one: the
#: firmware arms and idles without it, but a ride on a CAN target (``target_speed``) then has
#: no speed to track.
ARMING_INPUTS = (C.SENSOR_ADC, C.WHEEL_SPEED, C.RIDER_INPUT)
# FirmwareNode.step builds its Inputs by position, in this order.
assert Inputs._fields == (*RX_FIELDS.values(), "temperature_c",
                          *(f"{field}_earlier" for field in RX_FIELDS.values()))


def _ids(codec: C.Codec, names: tuple[str, ...]) -> frozenset[int]:
    return frozenset(codec.ids[name] for name in names)


def send_schedule(codec: C.Codec, period_s: float) -> dict[int, int]:
    """Frame id -> periods between sends, for every frame the nodes send (from period 0)."""
    return schedule.send_schedule(codec, period_s, SEND_ORDER)


class LinkStats:
    """What a node saw of the frames it acts on: counts, CRC failures and counter jumps, each
    error counted once, at its frame, as ``dbc frames`` counts them: the alive counter may step
    over the frames since the last good one of its id that failed their CRC (they were there,
    not lost), so a corrupt frame is one CRC failure, not a jump at the next frame too."""

    def __init__(self) -> None:
        self.received = 0
        self.sent = 0
        self.crc_errors = 0
        self.counter_jumps = 0
        self.by_message: dict[str, int] = {}
        #: Frames heard that are none of the DBC's, by why not (``codec.NOT_TAKEN``).
        self.not_taken: dict[str, int] = {}
        self._monitors: dict[int, e2e.CounterMonitor] = {}
        self._bad_since_good: dict[int, int] = {}

    def seen(self, frame_id: int, name: str, record: Any, sequence: bool = True) -> None:
        """Count a frame; ``sequence=False`` for one whose alive counter is no one sender's
        sequence (HIL_CTRL: the harness, a plant and a firmware each send it)."""
        self.received += 1
        self.by_message[name] = self.by_message.get(name, 0) + 1
        if not record.crc_ok:
            self.crc_errors += 1
            self._bad_since_good[frame_id] = self._bad_since_good.get(frame_id, 0) + 1
            return
        if not sequence:
            return
        monitor = self._monitors.get(frame_id)
        if monitor is None:
            monitor = self._monitors[frame_id] = e2e.CounterMonitor()
        if self._bad_since_good:
            bad = self._bad_since_good.pop(frame_id, 0)
            monitor.max_delta = 1 + min(bad, e2e.COUNTER_MODULO - 2)
        else:  # (no CRC failure since the last good frame of any id)
            monitor.max_delta = 1
        if not e2e.status_accepted(monitor.check(record.counter)):
            self.counter_jumps += 1

    def repeated(self, name: str) -> None:
        """Count a frame heard again, byte for byte, that the node does not take (a plant's
        resent first period, ``FirmwareNode.receive``): received, as every frame on the bus
        is, so ``frames_lost`` (sent less received) does not count it lost; no E2E check,
        since it is the frame already checked, not a stale one."""
        self.received += 1
        self.by_message[name] = self.by_message.get(name, 0) + 1

    @property
    def e2e_errors(self) -> int:
        return self.crc_errors + self.counter_jumps

    def as_dict(self) -> dict[str, Any]:
        return {"sent": self.sent, "received": self.received, "crc_errors": self.crc_errors,
                "counter_jumps": self.counter_jumps, "received_by_message": self.by_message,
                "not_taken": {k: self.not_taken[k] for k in C.NOT_TAKEN if k in self.not_taken}}

    @property
    def malformed(self) -> int:
        """Frames of a DBC id that cannot be that message (a remote frame, another length)."""
        return sum(self.not_taken.get(reason, 0) for reason in C.MALFORMED)

    def not_taken_note(self) -> str:
        """The frames not taken, by why not (``3 frames not taken (2 unknown_id, 1 remote)``),
        or "" where there were none."""
        from .report import plural

        if not self.not_taken:
            return ""
        return (f"{plural(sum(self.not_taken.values()), 'frame')} not taken ("
                + ", ".join(f"{self.not_taken[k]} {k}" for k in C.NOT_TAKEN if k in self.not_taken)
                + ")")

    def lockstep_problem(self) -> Optional[str]:
        """Why this node's lock-step link was broken, or None: in lock-step no frame is ever
        lost or repeated on a healthy bus, so any CRC failure or alive-counter jump means
        frames that were not its peer's (another pair on the channel) or a failing bus; so
        does a frame of one of the DBC's ids that cannot be that message (no node here sends
        one). Frames of ids the DBC does not have are only counted (``not_taken``)."""
        from .report import plural

        found = []
        if self.e2e_errors:
            found.append(f"{plural(self.e2e_errors, 'E2E error')} "
                         f"({plural(self.crc_errors, 'CRC failure')}, "
                         f"{plural(self.counter_jumps, 'alive-counter jump')})")
        if self.malformed:
            found.append(f"{plural(self.malformed, 'malformed frame')} of the DBC's ids ("
                         + ", ".join(f"{self.not_taken[k]} {k}" for k in C.MALFORMED
                                     if k in self.not_taken) + ")")
        if not found:
            return None
        return f"{' and '.join(found)} in lock-step: {ANOTHER_SENDER}"


def foreign_stop(plant: "PlantNode", link_problem: Optional[str] = None) -> Optional[str]:
    """Why the ride of a plant that leads it (sends START and STOP itself) broke off, or None:
    a HIL_CTRL STOP it heard, since it sends its own only after its last step; with the
    broken link it had counted before (``LinkStats.lockstep_problem``) where there is one
    (two pairs on one channel: the pair that ends first stops the other)."""
    step = plant.stop_heard_step
    if step is None:
        return None
    stop = (f"a HIL_CTRL STOP this plant did not send came at step {step} "
            f"({step * plant.period_s:g} s)")
    if link_problem is not None:
        return f"{stop}, after {link_problem}"
    return f"{stop}: {ANOTHER_SENDER}"


#: What broken lock-step link counters most likely mean, and what to do about it.
ANOTHER_SENDER = ("another sender on this channel? each node pair needs its own PORT "
                  "(--channel GROUP@PORT; the group alone does not isolate)")


def start_disagreement(asked: C.HilCtrl, period_s: float,
                       mode: Optional[str]) -> list[tuple[str, str, str]]:
    """What a HIL_CTRL START (or REFUSE) states that this side does not do: (theirs, ours,
    the option both sides must give alike) per disagreement; an unstated field agrees."""
    ours_us = round(period_s * 1e6)
    out = []
    if asked.period_us and asked.period_us != ours_us:
        out.append((f"a {asked.period_us} us control period", f"{ours_us} us",
                    "--set firmware.control_period_s"))
    if asked.mode is not None and mode is not None and asked.mode != mode:
        out.append((f"{asked.mode} mode", mode, "--mode"))
    return out


def _refusal_line(asked: C.HilCtrl, period_s: float, mode: Optional[str],
                  me: str) -> Optional[str]:
    """A START this side cannot ride, in one line naming both values; None if it agrees."""
    found = _joined(start_disagreement(asked, period_s, mode))
    if found is None:
        return None
    return (f"HIL_CTRL START asks for {found[0]}, this {me} runs {found[1]}: start both sides "
            f"with the same {found[2]}")


def firmware_refusal(refuse: C.HilCtrl, period_s: float, mode: Optional[str], me: str) -> str:
    """The one line a plant-side node (``me``: the plant, a replay) gives the firmware's
    HIL_CTRL REFUSE of its START: what the firmware runs against what this side does."""
    found = _joined(start_disagreement(refuse, period_s, mode))
    if found is None:
        return "the firmware refused HIL_CTRL START (see its error line)"
    return (f"the firmware refused HIL_CTRL START: it runs {found[0]}, this {me} {found[1]} "
            f"(start both sides with the same {found[2]})")


def _joined(found: list[tuple[str, str, str]]) -> Optional[tuple[str, str, str]]:
    """Disagreements as three phrases (theirs, ours, options), each joined with "and"."""
    if not found:
        return None
    return tuple(" and ".join(part) for part in zip(*found))  # type: ignore[return-value]


class FirmwareNode:
    """The controller core on the bus: frames in, one control step, ESC_CMD (+ FW_STATUS) out."""

    trigger = C.SENSOR_ADC  # in lock-step, the firmware steps once this frame has arrived

    def __init__(self, scenario: Scenario, codec: C.Codec,
                 mode: Optional[str] = None) -> None:
        self.config = scenario.tree.firmware
        self.codec = codec
        #: How this firmware steps ("lockstep", "realtime"; None: not checked): a START stating
        #: another mode, or another control period, is refused (``refusal``, ``reply``).
        self.mode = mode
        self.refusal: Optional[str] = None
        self.reply: list[Frame] = []
        #: How the plant's ride ended, as its HIL_CTRL STOP states it (None: no STOP came).
        self.stop_outcome: Optional[str] = None
        #: Called with the steps ridden so far when a START comes mid-ride (a plant restarted)
        #: and the firmware starts afresh.
        self.on_restart: Optional[Callable[[int], None]] = None
        self.restarts = 0
        self.stop_requested = False
        self.start_requested = False
        self._listens = _ids(codec, FIRMWARE_RECEIVES)
        #: The input messages this ride needs (``inputs_never_heard``): the arming ones, and
        #: SPEED_TARGET where the scenario rides on a CAN target.
        self.needed_inputs = tuple(name for name in RX_FIELDS if name in ARMING_INPUTS
                                   or (name == C.SPEED_TARGET and scenario.target_speed
                                       and scenario.profile is not None))
        self._fresh()

    def _fresh(self) -> None:
        """The controller and the ride's counters as at power-up."""
        codec = self.codec
        self.controller = Controller(self.config)
        self.stats = LinkStats()
        self.step_index = 0
        #: Steps before the first HIL_CTRL START of a real-time firmware (``mode``), which
        #: runs from power-up, as an ECU does: safe outputs, fault bits once it has heard its
        #: inputs.
        self.steps_before_start = 0
        self.status_every = send_every(codec, C.FW_STATUS, self.config.control_period_s)
        # Frames received since the last step, per Inputs field, in arrival order: the
        # controller's RX FIFO (in real time a late step finds two or more of one message).
        self._rx: dict[str, list[Any]] = {name: [] for name in RX_FIELDS.values()}
        #: Steps that found two or more frames of one message waiting (real time: a burst
        #: from the plant, a late step, the two clocks sliding; each frame had its E2E check).
        self.queued_frame_steps = 0
        self._tx_counter = {C.ESC_CMD: 0, C.FW_STATUS: 0}
        self._bits_committed = 0  # fault bits seen, but for a run of timeouts still going on
        self.fault_steps = 0
        # Periods in INIT: before the first arm (the power-up interlock), and after it (a fault
        # such as MOTOR_STALL or THROTTLE_FAULT, or a long outage, asked for a re-arm: the
        # throttle released to zero), with the faults that led to those re-arms and when the
        # first of them came.
        self.init_steps = 0
        self.rearm_steps = 0
        self._armed_once = False
        self._cause_bits = 0  # fault bits since the scooter last was armed
        self._cause_t_s: Optional[float] = None
        self.rearm_bits = 0
        self.first_rearm_fault_t_s: Optional[float] = None
        self._trailing_comm_steps = 0
        self._trailing_bits = 0
        self.last_output: Optional[Outputs] = None
        #: The step at which the last frame from the plant (one this node acts on) arrived.
        self.heard_step: Optional[int] = None
        #: Every input message has been heard (ARMING_INPUTS): faults count from then on.
        self.inputs_seen = False
        self._heard: set[str] = set()  # the input messages a frame of has arrived (DBC names)
        # The input frames (and the HIL_CTRL START) this firmware took before its first step,
        # by id, and how many of them it heard again, byte for byte, after it (a lock-step
        # plant's resends: ``receive``).
        self._first_period: dict[int, bytes] = {}
        self.first_period_repeats = 0

    def receive(self, frame_id: int, data: bytes) -> bool:
        """Take one frame; True when it is this step's trigger.

        After its first step, a frame identical to one of its id taken before it is the
        plant's first period again: a lock-step plant that leads its ride and has heard no
        firmware resends its HIL_CTRL START and that period, byte for byte, every
        ``loops.WAIT_SLICE_S`` (``loops.plant_lockstep``), and a firmware whose answer came
        later than that (it joined late and found the copies waiting, or it was slow) hears
        them after its step. It counts them received (``first_period_repeats``) and neither
        steps on them (one step per period) nor restarts on the START. Nothing else can be
        such a frame: each of the plant's frames has the next alive counter of its id, so the
        next period's differ from the first's, and the plant resends nothing once it has
        heard the firmware."""
        if frame_id not in self._listens:
            return False  # its own frames heard back, or another node's traffic
        step = self.step_index
        if step == 1 and self._first_period.get(frame_id) == data:
            self.heard_step = step
            self.stats.repeated(self.codec.names[frame_id])
            self.first_period_repeats += 1
            return False
        record = self.codec.decode(frame_id, data)
        if record is None:
            return False  # malformed (a wrong length): no frame of the DBC's
        self.heard_step = step
        name = self.codec.names[frame_id]
        field = RX_FIELDS.get(name)
        if field is not None:
            if step == 0:
                self._first_period[frame_id] = data
            self.stats.seen(frame_id, name, record)
            self._rx[field].append(record)
            self._heard.add(name)
            return name == self.trigger
        if isinstance(record, C.HilCtrl):
            if record.crc_ok and record.command == C.CMD_START:
                self._start(record)
                if self.step_index == 0:  # (also a restart's: its plant may resend it too)
                    self._first_period[frame_id] = data
            self.stats.seen(frame_id, C.HIL_CTRL, record, sequence=False)
            if record.crc_ok:
                if record.command == C.CMD_STOP:
                    self.stop_requested = True
                    self.stop_outcome = record.outcome
                if record.command == C.CMD_CLEAR_FAULTS:
                    self.controller.clear_faults()
        return False

    def _start(self, record: C.HilCtrl) -> None:
        """A START: refused if it disagrees with this firmware (answered with REFUSE stating
        its own period and mode); mid-ride (a plant restarted), a fresh start as at power-up,
        so the new ride gets its safe-start interlock and a report of its own."""
        period = self.config.control_period_s
        self.refusal = _refusal_line(record, period, self.mode, "firmware")
        if self.refusal is not None:
            self.reply = [self.codec.hil_ctrl(C.CMD_REFUSE, 0, mode=self.mode, period_s=period)]
            return
        if self.start_requested and self.step_index > 0:  # (not a real-time firmware's first)
            ridden = self.step_index
            self.restarts += 1
            self._fresh()
            if self.on_restart is not None:
                self.on_restart(ridden)
        self.start_requested = True

    @property
    def start_heard(self) -> bool:
        """A good HIL_CTRL START came, so its control period and mode were checked against
        this firmware's: taken, or refused (``refusal``)."""
        return self.start_requested or self.refusal is not None

    def step(self) -> list[Frame]:
        """One control period with what arrived since the last one; FW_STATUS then ESC_CMD."""
        # Inputs' fields by position: each message's newest frame (None: none came), in
        # RX_FIELDS' order (Inputs' own), then the temperature, then those before it.
        newest: list[Any] = []
        earlier: list[tuple[Any, ...]] = []
        add_newest, add_earlier = newest.append, earlier.append
        queued = False
        for arrived in self._rx.values():
            if not arrived:
                add_newest(None)
                add_earlier(())
                continue
            add_newest(arrived[-1])
            if len(arrived) > 1:
                add_earlier(tuple(arrived[:-1]))
                queued = True
            else:
                add_earlier(())
            arrived.clear()
        if queued:
            self.queued_frame_steps += 1
        adc, wheel, rider, target = newest
        adc_earlier, wheel_earlier, rider_earlier, target_earlier = earlier
        inputs = Inputs(adc, wheel, rider, target, None,
                        adc_earlier, wheel_earlier, rider_earlier, target_earlier)
        if not self.inputs_seen:
            self.inputs_seen = self._heard.issuperset(ARMING_INPUTS)
        out = self.controller.step(inputs)
        self.last_output = out
        state, fault_bits = out.state, out.fault_bits
        # Faults count once every input has been heard: before that, in real time, the plant
        # may simply not have started yet.
        if state != states.INIT and state != states.FAULT:
            self._armed_once = True
            self._cause_bits = 0
            self._cause_t_s = None
        elif self._armed_once and fault_bits:
            if self._cause_t_s is None:  # (the t_s signals.csv gives this step)
                self._cause_t_s = round((self.step_index + 1) * self.config.control_period_s, 6)
            self._cause_bits |= fault_bits
        if state == states.INIT and self.inputs_seen:
            if not self._armed_once:
                self.init_steps += 1
            else:
                self.rearm_steps += 1
                self.rearm_bits |= self._cause_bits
                if self.first_rearm_fault_t_s is None:
                    self.first_rearm_fault_t_s = self._cause_t_s
        # A run of input timeouts still going on when STOP arrives is the plant having finished
        # first (in real time the firmware keeps stepping until told): counted apart.
        counted = bool(fault_bits) and self.inputs_seen
        if counted:
            self.fault_steps += 1
        if counted and not fault_bits & ~faults.COMM_MASK:
            self._trailing_comm_steps += 1
            self._trailing_bits |= fault_bits
        else:
            self._trailing_comm_steps = 0
            self._bits_committed |= self._trailing_bits | (fault_bits if counted else 0)
            self._trailing_bits = 0
        codec = self.codec
        step = self.step_index
        if step % self.status_every == 0:
            frames = [codec.fw_status(out, self._next(C.FW_STATUS)),
                      codec.esc_cmd(out, self._next(C.ESC_CMD))]  # always last: the token
        else:
            frames = [codec.esc_cmd(out, self._next(C.ESC_CMD))]
        self.step_index = step + 1
        # (only a real-time node runs before a START: SIL and lock-step step on frames)
        if self.mode == "realtime" and not self.start_requested:
            self.steps_before_start += 1
        self.stats.sent += len(frames)
        return frames

    def _next(self, name: str) -> int:
        value = self._tx_counter[name]
        self._tx_counter[name] = e2e.next_counter(value)
        return value

    @property
    def fault_bits_seen(self) -> int:
        return self._bits_committed | (0 if self._stopped_by_plant else self._trailing_bits)

    @property
    def _stopped_by_plant(self) -> bool:
        """A HIL_CTRL STOP reached this firmware: the run of input timeouts going on then is
        the plant having finished first. Stopped otherwise (a signal, the plant gone silent),
        it is an outage of the ride's."""
        return self.stop_outcome is not None

    def _shutdown_steps(self) -> int:
        return self._trailing_comm_steps if self._stopped_by_plant else 0

    def report(self) -> dict[str, Any]:
        return {"steps": self.step_index, "steps_before_start": self.steps_before_start,
                "start_heard": self.start_heard,
                "link": self.stats.as_dict(),
                "restarts": self.restarts, "stop_outcome": self.stop_outcome,
                "first_period_repeats": self.first_period_repeats,
                "fault_bits_seen": self.fault_bits_seen,
                "fault_steps": self.fault_steps - self._shutdown_steps(),
                "shutdown_timeout_steps": self._shutdown_steps(),
                "queued_frame_steps": self.queued_frame_steps,
                "interlock_s": round(self.init_steps * self.config.control_period_s, 6),
                "rearm_s": round(self.rearm_steps * self.config.control_period_s, 6),
                "rearm_fault_bits": self.rearm_bits,
                "first_rearm_fault_t_s": self.first_rearm_fault_t_s,
                "input_timeouts": self.input_timeouts(),
                "inputs_never_heard": self.inputs_never_heard()}

    def inputs_never_heard(self) -> list[str]:
        """The input messages this ride needs of which no frame arrived (a bad CRC's too: the
        message was there), by their DBC name, in the DBC's order: an arming one kept the
        firmware from ever arming and this node from counting faults; SPEED_TARGET, on a
        ride on a CAN target, left the speed loop nothing to track."""
        return [name for name in self.needed_inputs if name not in self._heard]

    def input_timeouts(self) -> dict[str, dict[str, Any]]:
        """The input messages that timed out, by their DBC name, in the DBC's order: how often
        (``count``), when the first was detected (``first_t_s``, the t_s signals.csv gives that
        step) and the most time between two fresh frames (``longest_gap_s``, the gap still
        open at the end included). As the fault steps, a timeout still going on at STOP that
        began in the run of timeouts that ended the ride (the plant having finished first) is
        the shutdown's, not the ride's."""
        period = self.config.control_period_s
        shutdown = self._shutdown_steps()
        shutdown_from = self.step_index - shutdown
        out: dict[str, dict[str, Any]] = {}
        for name, record in zip((FIELD_MESSAGES[f] for f in INPUT_FIELDS),
                                self.controller.input_timeouts()):
            count, longest = record.timeouts, record.longest_gap_steps
            if shutdown and count and record.latest_step >= shutdown_from:
                count -= 1
                if record.gap_steps:  # (still open: the gap since the plant's last frame)
                    longest = record.closed_gap_steps
            if count:
                out[name] = {"count": count,
                             "first_t_s": round((record.first_step + 1) * period, 6),
                             "longest_gap_s": round(longest * period, 6)}
        return out


def ride_steps(duration_s: float, period_s: float) -> int:
    """The control periods a ride of ``duration_s`` takes: the nearest whole number, one at
    least."""
    return max(1, round(duration_s / period_s))


class PlantNode:
    """The scooter, its bench and its rider on the bus: sensor frames out, ESC_CMD in."""

    trigger = C.ESC_CMD  # in lock-step, the plant steps once the firmware's command has arrived

    def __init__(self, scenario: Scenario, codec: C.Codec,
                 recorder: Optional[SignalRecorder] = None, record_hz: float = 100.0) -> None:
        self.scenario = scenario
        self.codec = codec
        cfg = scenario.tree.plant
        self.period_s = scenario.tree.firmware.control_period_s
        self.substeps = max(1, round(self.period_s / cfg.step_s))
        self.scooter = Scooter(cfg, scenario.seed)
        if scenario.profile is not None:
            self.profile: Optional[SpeedProfile] = scenario.profile.road()
            self.rider: Any = SpeedFollower(cfg.rider, self.profile)
        else:
            self.profile = None
            self.rider = PhaseRider(scenario.phases)
        self.steps_total = ride_steps(scenario.duration_s, self.period_s)
        self.step_index = 0
        self.stats = LinkStats()
        self.recorder = recorder
        self.record_every = max(1, round(1.0 / (record_hz * self.period_s)))
        self._recorded_step = -1  # the step index of signals.csv's last row (-1: none yet)
        self.rider_every = send_every(codec, C.RIDER_INPUT, self.period_s)
        self.target_every = send_every(codec, C.SPEED_TARGET, self.period_s)
        # With target_speed the bench sends the profile as SPEED_TARGET and the rider keeps
        # off the throttle: the firmware's speed loop does the tracking, and the rider's brake
        # lever only comes in where regen alone cannot slow down enough (the last metres).
        self.target_speed = scenario.target_speed and self.profile is not None
        self._tx_counter = {C.SENSOR_ADC: 0, C.WHEEL_SPEED: 0, C.RIDER_INPUT: 0,
                            C.SPEED_TARGET: 0}
        self.cmd = C.EscCmd(0, True, 0.0, True, 0.0, False)
        self.fw_state = 0
        self.fw_status_seen = False  # a good FW_STATUS has arrived (fw_state is its state)
        self.fw_faults = 0
        self.throttle = 0.0
        self.brake = 0.0
        self.grade_pct = 0.0
        self.start_requested = False
        self.stop_requested = False
        #: The step at which a HIL_CTRL STOP was first heard (None: none came). A plant that
        #: leads the ride sends the only STOP itself, after its last step: one heard before
        #: is another sender's (``foreign_stop``).
        self.stop_heard_step: Optional[int] = None
        #: How this plant steps (None: not checked); see ``FirmwareNode.mode``.
        self.mode: Optional[str] = None
        self.refusal: Optional[str] = None  # a START it cannot ride, or the firmware's REFUSE
        self.reply: list[Frame] = []
        self.invalid_commands = 0
        #: Times the first period's frames went out again: no firmware had answered yet
        #: (``loops.plant_lockstep``; a firmware started after the plant).
        self.first_period_resends = 0
        # An inverter's command timeout: with no fresh ESC_CMD for this many periods it applies
        # zero current until the next one (only in real time: lock-step and SIL step on one).
        self.command_timeout_periods = max(1, round(cfg.inverter.command_timeout_s
                                                    / self.period_s))
        self.command_age_steps = 0  # periods since the last good ESC_CMD arrived
        self.command_timeout_steps = 0
        self.longest_command_gap_steps = 0
        self._err_abs_sum = 0.0
        self._err_sq_sum = 0.0
        self._err_n = 0
        self.max_battery_voltage_v = self.scooter.battery_voltage_v
        self.max_battery_charge_current_a = 0.0
        self.max_supercap_voltage_v = self.scooter.supercap_voltage_v
        self.max_motor_current_a = 0.0
        self.max_speed_mps = 0.0
        self.min_soc_pct = self.max_soc_pct = self.scooter.soc_pct
        self._listens = _ids(codec, PLANT_RECEIVES)
        self._update_rider()

    @property
    def t_s(self) -> float:
        return self.step_index * self.period_s

    @property
    def done(self) -> bool:
        return self.step_index >= self.steps_total

    def _update_rider(self) -> None:
        s = self.scooter
        # The firmware's last FW_STATUS said INIT: its safe-start interlock waits for the
        # throttle to be let go (none heard yet, e.g. a firmware that sends none: no wait).
        interlock = self.fw_status_seen and self.fw_state == states.INIT
        # Cruise holding the speed: a rider held below the speed it wants lets go of the
        # throttle and twists again. Not on a target-speed ride: the rider is off the throttle
        # and the firmware's own speed loop (also reported as CRUISE) tracks the profile.
        cruise = (self.fw_status_seen and self.fw_state == states.CRUISE
                  and not self.target_speed)
        cmd = self.rider.command(self.t_s, s.speed_mps, self.period_s, s.distance_m, interlock,
                                 cruise)
        self.throttle, self.brake, self.grade_pct = cmd.throttle, cmd.brake, cmd.grade_pct
        if self.target_speed:
            self.throttle = 0.0  # the speed loop drives; the rider only brakes where regen can't

    def frames(self) -> list[Frame]:
        """This step's sensor frames: WHEEL_SPEED, RIDER_INPUT when due, SENSOR_ADC last."""
        (bus_counts, battery_counts, bank_v_counts, bank_i_counts, hall_period_us, hall_edges,
         throttle_counts, brake_counts, hall_reverse) = self.scooter.sensors()
        codec = self.codec
        step = self.step_index
        frames = [codec.wheel_speed(hall_period_us, hall_edges, self._next(C.WHEEL_SPEED),
                                    hall_reverse)]
        if step % self.rider_every == 0:
            frames.append(codec.rider_input(throttle_counts, brake_counts, False, 0,
                                            self._next(C.RIDER_INPUT)))
        if self.target_speed and step % self.target_every == 0:
            assert self.profile is not None
            frames.append(codec.speed_target(self.profile.speed_at(self.t_s), True,
                                             self._next(C.SPEED_TARGET)))
        frames.append(codec.sensor_adc((bus_counts, battery_counts, bank_v_counts, bank_i_counts),
                                       self._next(C.SENSOR_ADC)))
        self.stats.sent += len(frames)
        return frames

    def resent(self, frames: list[Frame]) -> None:
        """``frames`` (this period's, as ``frames`` gave them) went out again: sent frames,
        counted as such (``link.sent``), and one more ``first_period_resends``."""
        self.stats.sent += len(frames)
        self.first_period_resends += 1

    def receive(self, frame_id: int, data: bytes) -> bool:
        if frame_id not in self._listens:
            return False  # its own frames heard back, or another node's traffic
        record = self.codec.decode(frame_id, data)
        if isinstance(record, C.EscCmd):
            self.stats.seen(frame_id, C.ESC_CMD, record)
            if record.crc_ok:
                self.cmd = record
                self.command_age_steps = 0
            else:  # an inverter ignores a corrupt command and falls back to zero torque
                self.invalid_commands += 1
                self.cmd = self.cmd._replace(motor_current_cmd_a=0.0, supercap_current_cmd_a=0.0)
            return True
        if isinstance(record, C.FwStatus):
            self.stats.seen(frame_id, C.FW_STATUS, record)
            if record.crc_ok:
                self.fw_state = record.state
                self.fw_status_seen = True
                self.fw_faults = record.fault_bits
        elif isinstance(record, C.HilCtrl):
            self.stats.seen(frame_id, C.HIL_CTRL, record, sequence=False)
            if record.crc_ok:
                if record.command == C.CMD_START:
                    self.refusal = _refusal_line(record, self.period_s, self.mode, "plant")
                    self.start_requested |= self.refusal is None
                if record.command == C.CMD_STOP:
                    self.stop_requested = True
                    if self.stop_heard_step is None:
                        self.stop_heard_step = self.step_index
                if record.command == C.CMD_REFUSE and self.refusal is None:
                    self.refusal = firmware_refusal(record, self.period_s, self.mode, "plant")
        return False

    def step(self) -> None:
        """Record this instant, then advance one control period under the held command (zero
        current once it is ``command_timeout_periods`` old, as an inverter's command timeout)."""
        s = self.scooter
        age = self.command_age_steps
        if age > self.longest_command_gap_steps:
            self.longest_command_gap_steps = age
        if age >= self.command_timeout_periods:
            self.command_timeout_steps += 1
            self.cmd = self.cmd._replace(motor_current_cmd_a=0.0, supercap_current_cmd_a=0.0)
        self.command_age_steps = age + 1
        if self.recorder is not None and self.step_index % self.record_every == 0:
            self._record()
        self._track()
        cmd = self.cmd
        motor_a, switch, bank_a = (cmd.motor_current_cmd_a, cmd.supercap_switch_closed,
                                   cmd.supercap_current_cmd_a)
        throttle, brake, grade_pct = self.throttle, self.brake, self.grade_pct
        for _ in range(self.substeps):
            s.step(motor_a, switch, bank_a, throttle, brake, grade_pct)
        self.step_index += 1
        self._update_rider()

    def _record(self) -> None:
        assert self.recorder is not None
        self._recorded_step = self.step_index
        self.recorder.write(self.row())

    def close_recording(self) -> None:
        """signals.csv's last row, the ride's end (where the steps stopped, completed or
        interrupted: the state the report's distance, final speed and SOC give), then the file
        closed; no row for a ride that took no step, nor one its row already holds."""
        if self.recorder is None:
            return
        try:
            if self.step_index > max(0, self._recorded_step) \
                    and self.recorder.error is None:
                self._record()
        finally:
            self.recorder.close()

    def _track(self) -> None:
        s = self.scooter
        speed_mps = s.speed_mps
        if self.profile is not None:
            err = speed_mps - self.profile.speed_at(self.t_s)
            self._err_abs_sum += abs(err)
            self._err_sq_sum += err * err
            self._err_n += 1
        # Each as max() / min() of the two (the held value unless the new one is past it),
        # without the calls: this runs every control period.
        battery_v = s.battery_voltage_v
        if battery_v > self.max_battery_voltage_v:
            self.max_battery_voltage_v = battery_v
        charge_a = -s.battery_current_a
        if charge_a > self.max_battery_charge_current_a:
            self.max_battery_charge_current_a = charge_a
        bank_v = s.supercap_voltage_v
        if bank_v > self.max_supercap_voltage_v:
            self.max_supercap_voltage_v = bank_v
        motor_a = abs(s.motor_current_a)
        if motor_a > self.max_motor_current_a:
            self.max_motor_current_a = motor_a
        if speed_mps > self.max_speed_mps:
            self.max_speed_mps = speed_mps
        soc_pct = s.soc_pct
        if soc_pct < self.min_soc_pct:
            self.min_soc_pct = soc_pct
        if soc_pct > self.max_soc_pct:
            self.max_soc_pct = soc_pct

    def row(self) -> list[Any]:
        s = self.scooter
        return [self.t_s, s.speed_mps, s.distance_m, s.accel_mps2, self.throttle, self.brake,
                s.motor_current_a, s.motor_torque_nm, s.battery_current_a, s.supercap_current_a,
                s.battery_voltage_v, s.supercap_voltage_v, s.soc_pct, self.fw_state,
                self.fw_faults, self.cmd.motor_current_cmd_a, int(self.cmd.supercap_switch_closed),
                self.cmd.supercap_current_cmd_a,
                self.profile.speed_at(self.t_s) if self.profile is not None else math.nan,
                self.grade_pct, s.bus_current_a, s.friction_brake_force_n]

    def _next(self, name: str) -> int:
        value = self._tx_counter[name]
        self._tx_counter[name] = e2e.next_counter(value)
        return value

    def report(self) -> dict[str, Any]:
        s = self.scooter
        e = s.energy
        wh = 1.0 / 3600.0
        n = max(1, self._err_n)
        return {
            "steps": self.step_index,
            "duration_s": self.t_s,
            "distance_m": s.distance_m,
            "energy_battery_out_wh": e.battery_out_j * wh,
            "energy_battery_in_wh": e.battery_in_j * wh,
            "energy_supercap_in_wh": e.supercap_in_j * wh,
            "energy_supercap_out_wh": e.supercap_out_j * wh,
            "energy_recovered_wh": e.regen_bus_j * wh,
            "energy_balance_error_pct": e.balance_error_pct(),
            "energy_flows_wh": {k: v * wh for k, v in e.flows_j().items()},
            "speed_mean_abs_err_mps": self._err_abs_sum / n if self._err_n else None,
            "speed_rmse_mps": math.sqrt(self._err_sq_sum / n) if self._err_n else None,
            "max_battery_voltage_v": self.max_battery_voltage_v,
            "max_battery_charge_current_a": self.max_battery_charge_current_a,
            "max_supercap_voltage_v": self.max_supercap_voltage_v,
            "max_motor_current_a": self.max_motor_current_a,
            "max_speed_mps": max(self.max_speed_mps, s.speed_mps),
            "final_speed_mps": s.speed_mps,
            "final_soc_pct": s.soc_pct,
            "min_soc_pct": min(self.min_soc_pct, s.soc_pct),
            "max_soc_pct": max(self.max_soc_pct, s.soc_pct),
            **s.bms.report(),
            "invalid_commands": self.invalid_commands,
            "command_timeout_steps": self.command_timeout_steps,
            "longest_command_gap_s": round(self.longest_command_gap_steps * self.period_s, 6),
            "first_period_resends": self.first_period_resends,
            "link": self.stats.as_dict(),
        }


COLUMNS = ["t_s", "speed_mps", "distance_m", "accel_mps2", "throttle", "brake",
           "motor_current_a", "motor_torque_nm", "battery_current_a", "supercap_current_a",
           "battery_voltage_v", "supercap_voltage_v", "soc_pct", "state", "fault_bits",
           "motor_current_cmd_a", "supercap_switch", "supercap_current_cmd_a", "target_speed_mps",
           "grade_pct", "bus_current_a", "friction_brake_force_n"]
