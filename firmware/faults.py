"""Fault bits, fault codes and the fault manager.

A fault *bit* is set in ``Outputs.fault_bits`` while the fault is active; its *code* (bit index
plus one, 0 = none) is what ``Outputs.last_fault_code`` reports for the most recently raised
fault.  The masks say what each fault does to the outputs.  A non-link fault stays active
for a hold-off time after its own cause goes away, each bit on its own timer (link faults
excepted: their short blips resume at once, see ``comm_fault_resume_s``), and the faults in
``LATCHED_MASK`` stay until :meth:`FaultManager.clear` (a command) or :meth:`FaultManager.reset`
(power cycle).  Over-temperature derating (:func:`temperature_derate`) reduces the current
limits before the over-temperature fault itself is reached.

The link faults: CAN_TIMEOUT when a message has not arrived for its timeout; E2E_ERROR when
it timed out because the frames that did arrive were rejected (CRC, alive counter: the link
delivers garbage, see ``message_monitor``), or while rejected frames come too often for the
leaky bucket (``e2e_error_weight``, ``e2e_escalate_score``). A single rejected frame is no
fault: its data is discarded and the last good data held, as for a missing frame.

FW_STATUS carries the bits in its 12-bit FaultBits signal and the code in LastFaultCode, whose
value table in the DBC names each code as ``NAMES`` does (a test keeps the two in step).
"""

CAN_TIMEOUT = 1 << 0
E2E_ERROR = 1 << 1
THROTTLE_FAULT = 1 << 2
BRAKE_SENSOR_FAULT = 1 << 3
BATTERY_OVERVOLTAGE = 1 << 4
BATTERY_UNDERVOLTAGE = 1 << 5
BANK_OVERVOLTAGE = 1 << 6
OVERCURRENT = 1 << 7
BANK_UNDERVOLTAGE = 1 << 8
OVER_TEMPERATURE = 1 << 9
SENSOR_FAULT = 1 << 10  # an ADC channel at its rail, a current reading stuck, or Hall glitches
MOTOR_STALL = 1 << 11  # drive current held into a wheel that does not turn

FAULT_COUNT = 12
CODE_NONE = 0
NAMES = (
    "CAN_TIMEOUT",
    "E2E_ERROR",
    "THROTTLE_FAULT",
    "BRAKE_SENSOR_FAULT",
    "BATTERY_OVERVOLTAGE",
    "BATTERY_UNDERVOLTAGE",
    "BANK_OVERVOLTAGE",
    "OVERCURRENT",
    "BANK_UNDERVOLTAGE",
    "OVER_TEMPERATURE",
    "SENSOR_FAULT",
    "MOTOR_STALL",
)

# Stale inputs (timed out, or garbage past the timeout) and over-current leave nothing
# trustworthy to act on, and a brake
# sensor fault means the brake can no longer override the throttle: all force zero torque.
#: Faults of the link alone (the measurements themselves were fine when last seen).
COMM_MASK = CAN_TIMEOUT | E2E_ERROR
ZERO_TORQUE_MASK = (CAN_TIMEOUT | E2E_ERROR | BRAKE_SENSOR_FAULT | OVERCURRENT
                    | OVER_TEMPERATURE | SENSOR_FAULT)
# A bad throttle must not drive, but the lever can still brake electrically; an empty pack
# must not be drained further; a stalled motor must not be pushed on (its copper heats in one
# phase; whoever commanded the drive must let go first, see the controller).
NO_DRIVE_MASK = ZERO_TORQUE_MASK | THROTTLE_FAULT | BATTERY_UNDERVOLTAGE | MOTOR_STALL
#: Faults after which drive needs a new command: the throttle re-armed (and a CAN target
#: withdrawn, for a stall), not merely the fault gone.
REARM_MASK = THROTTLE_FAULT | MOTOR_STALL
# A full pack must not be charged further.
NO_REGEN_MASK = ZERO_TORQUE_MASK | BATTERY_OVERVOLTAGE
# An over-charged bank is disconnected (passive) and its DC/DC stopped.
# An empty bank is disconnected too, so that it is not driven below its working window.
OPEN_BANK_SWITCH_MASK = BANK_OVERVOLTAGE | BANK_UNDERVOLTAGE
# Without fresh measurements the DC/DC cannot be regulated; stop it.
ZERO_BANK_CURRENT_MASK = (CAN_TIMEOUT | E2E_ERROR | OVERCURRENT | BANK_OVERVOLTAGE
                          | BANK_UNDERVOLTAGE | SENSOR_FAULT)
# Hardware-damage faults stay until cleared by a command or a power cycle.
LATCHED_MASK = OVERCURRENT | SENSOR_FAULT


def code_of(bit: int) -> int:
    """Fault code (1..FAULT_COUNT) of a single fault bit; CODE_NONE for 0."""
    return bit.bit_length()


def temperature_derate(temperature_c: float, start_c: float, end_c: float) -> float:
    """Current-limit factor 0..1: 1 at/below ``start_c``, 0 at/above ``end_c``, linear between."""
    if temperature_c <= start_c:
        return 1.0
    if temperature_c >= end_c:
        return 0.0
    return (end_c - temperature_c) / (end_c - start_c)


def adc_range_fault(counts: int, full_scale_counts: int) -> bool:
    """True for a single-ended reading at either rail (0 or full scale - 1): open or shorted."""
    return counts <= 0 or counts >= full_scale_counts - 1


def stall_steps(steps: int, command_a: float, speed_mps: float, stall_current_a: float,
                stall_speed_mps: float, limit_steps: int) -> int:
    """Advance the stall count (control periods): it counts while the drive current commanded
    last period (A) is at least ``stall_current_a`` and the wheel reads below
    ``stall_speed_mps``, saturating at ``limit_steps``, and restarts from 0 otherwise.  The
    caller raises MOTOR_STALL when it reaches ``limit_steps``."""
    if command_a >= stall_current_a and speed_mps < stall_speed_mps:
        return min(steps + 1, limit_steps)
    return 0


def measurement_faults(
    battery_voltage_v: float,
    bank_voltage_v: float,
    bus_current_a: float,
    bank_current_a: float,
    battery_overvoltage_v: float,
    battery_undervoltage_v: float,
    bank_overvoltage_v: float,
    overcurrent_a: float,
    battery_sag_v: float = 0.0,
    battery_low: bool = False,
    battery_undervoltage_recover_v: float = 0.0,
) -> int:
    """Fault bits raised by the measured voltages (V) and currents (A) of one step.

    ``battery_sag_v`` is what the pack's internal resistance drops at its present current
    (I R, positive discharging): under-voltage is judged on the terminal voltage plus the
    discharge sag, the pack's open-circuit voltage, so a pack sagging under full throttle does
    not trip, stop, recover and trip again (it limit-cycled 0 <-> full current every hold-off),
    while an empty one still trips. Under-voltage has hysteresis: a pack found low last step
    (``battery_low``) stays low until terminal voltage + I R, of either sign (a charging pack's
    I R rise is no charge), reaches ``battery_undervoltage_recover_v`` (at least the trip
    voltage), so drive does not come and go as the sag does. Over-voltage stays on the
    terminal voltage, which is what the cells see."""
    bits = 0
    if battery_voltage_v > battery_overvoltage_v:
        bits |= BATTERY_OVERVOLTAGE
    if battery_low:
        if battery_voltage_v + battery_sag_v < max(battery_undervoltage_v,
                                                   battery_undervoltage_recover_v):
            bits |= BATTERY_UNDERVOLTAGE
    elif battery_voltage_v + max(0.0, battery_sag_v) < battery_undervoltage_v:
        bits |= BATTERY_UNDERVOLTAGE
    if bank_voltage_v > bank_overvoltage_v:
        bits |= BANK_OVERVOLTAGE
    if abs(bus_current_a) > overcurrent_a or abs(bank_current_a) > overcurrent_a:
        bits |= OVERCURRENT
    return bits


class FaultManager:
    """Holds the active fault bits, the latched and held-off ones, and the last fault code.

    Each non-link fault bit has its own hold-off count (``hold_steps[i]`` for bit ``1 << i``, a
    fixed array of ``FAULT_COUNT`` on the target): a bit is held ``holdoff_steps`` control
    periods after *its own* last detection, whatever the other faults do.
    """

    __slots__ = ("active_bits", "last_code", "latched_bits", "held_bits", "hold_steps")

    def __init__(self) -> None:
        self.active_bits = 0
        self.last_code = CODE_NONE
        self.latched_bits = 0
        self.held_bits = 0
        self.hold_steps = [0] * FAULT_COUNT

    def reset(self) -> None:
        """Forget all faults (power-up)."""
        self.active_bits = 0
        self.last_code = CODE_NONE
        self.clear()

    def clear(self) -> None:
        """The clear-faults command: release latched and held faults (causes still present
        come back at the next update)."""
        self.latched_bits = 0
        self.held_bits = 0
        for i in range(FAULT_COUNT):
            self.hold_steps[i] = 0

    def update(self, detected_bits: int, holdoff_steps: int = 0) -> int:
        """Take this step's detected faults; return the active bits.

        Active = detected | latched | held: a non-link fault stays active for
        ``holdoff_steps`` updates (``fault_holdoff_s`` in whole periods) after its own last
        detection (one timer per bit, so a persistent fault does not keep another,
        long gone, alive).  The last code names the highest newly raised bit, so a new fault
        is reported even while older ones stay active.
        """
        non_comm = detected_bits & ~COMM_MASK
        held = 0
        for i in range(FAULT_COUNT):
            bit = 1 << i
            if non_comm & bit:
                self.hold_steps[i] = holdoff_steps
                held |= bit
            elif self.held_bits & bit:
                if self.hold_steps[i] > 0:
                    self.hold_steps[i] -= 1
                    held |= bit
        self.held_bits = held
        self.latched_bits |= detected_bits & LATCHED_MASK
        active = detected_bits | self.latched_bits | self.held_bits
        raised = active & ~self.active_bits
        if raised:
            self.last_code = code_of(raised)
        self.active_bits = active
        return self.active_bits

    def zero_torque(self) -> bool:
        """True while an active fault forbids any motor current."""
        return (self.active_bits & ZERO_TORQUE_MASK) != 0

    def drive_allowed(self) -> bool:
        """True while positive (driving) motor current is allowed."""
        return (self.active_bits & NO_DRIVE_MASK) == 0

    def regen_allowed(self) -> bool:
        """True while negative (regenerating) motor current is allowed."""
        return (self.active_bits & NO_REGEN_MASK) == 0

    def bank_switch_allowed(self) -> bool:
        """True while the bank's switch may be closed."""
        return (self.active_bits & OPEN_BANK_SWITCH_MASK) == 0

    def bank_current_allowed(self) -> bool:
        """True while the bank DC/DC may carry current."""
        return (self.active_bits & ZERO_BANK_CURRENT_MASK) == 0
