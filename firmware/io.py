"""The firmware's input and output records for one control step.

These are what the CAN driver and the generated unpack code hand the control core on a real
controller: raw ADC counts, Hall timer periods and flags, plus each frame's E2E status.  A field
is ``None`` when that message did not arrive during the step.

A controller that steps late (a stalled task) finds two or more frames of one message queued in
its CAN driver's RX FIFO.  The last to arrive goes in the message's field (``adc``), the ones
before it, oldest first, in its ``_earlier`` field (``adc_earlier``); the step runs the E2E check
(CRC, alive counter) on each of them in that order, then on the last, and the laws use the
newest frame it accepted.  A rejected one among them is this step's E2E error, as a lone
rejected frame is; counters consecutive across the queue are no jump.  ``Inputs(adc=frame)``
is the usual step of one frame per message.  Sensor readings stay integers
(ADC counts, timer periods, edge counts); the only floats are values a frame carries scaled
(SPEED_TARGET's speed, decoded as the generated unpack code does) and the temperature.
"""

from typing import NamedTuple, Optional

from firmware import faults, states

#: WHEEL_SPEED's HallPeriod is 16 bits: its largest value, which the sender gives for no edge in
#: this long or longer (standstill); a standstill period above it would never be reached.
HALL_PERIOD_MAX_US = 65535


def state_and_faults_text(state: int, fault_bits: int) -> str:
    """``state=states.FAULT, fault_bits=faults.CAN_TIMEOUT | faults.E2E_ERROR``: the two by
    name, as Python that gives them back (a value with no name as its number), for reprs."""
    state_text = (f"states.{states.NAMES[state]}"
                  if isinstance(state, int) and 0 <= state < len(states.NAMES) else repr(state))
    if isinstance(fault_bits, int) and 0 < fault_bits < 1 << faults.FAULT_COUNT:
        bits_text = " | ".join(f"faults.{name}" for bit, name in enumerate(faults.NAMES)
                               if fault_bits >> bit & 1)
    else:
        bits_text = repr(fault_bits)
    return f"state={state_text}, fault_bits={bits_text}"


class AdcFrame(NamedTuple):
    """SENSOR_ADC: the ADS1015's four single-ended results (0..2047 each)."""

    counter: int  # 4-bit alive counter, 0..14 (15 is reserved, AUTOSAR profile 1 style)
    crc_ok: bool  # CRC8 over data id + payload verified by the E2E library
    bus_current_counts: int  # AIN0: ACS712 on the controller's battery-side (bus) current
    battery_voltage_counts: int  # AIN1: battery voltage divider
    supercap_voltage_counts: int  # AIN2: ionistor bank voltage divider
    supercap_current_counts: int  # AIN3: ACS712 on the bank current


class WheelFrame(NamedTuple):
    """WHEEL_SPEED: what the hub motor's Hall sensors give the controller's timer."""

    counter: int
    crc_ok: bool
    hall_period_us: int  # time between the last two Hall edges, or since the last one if longer;
    # HALL_PERIOD_MAX_US (65535) means no edge for 65.535 ms or more (standstill)
    hall_edges: int  # rolling 8-bit count of Hall edges (6 per electrical revolution)
    hall_reverse: bool = False  # the last Hall edge ran backwards (the Hall states' order):
    # the wheel rolls back; False (forward) where the sender does not say


class RiderFrame(NamedTuple):
    """RIDER_INPUT: the handlebar, read by the ESP32's own 12-bit ADC."""

    counter: int
    crc_ok: bool
    throttle_counts: int  # 0..4095, Hall throttle voltage
    brake_counts: int  # 0..4095, Hall brake-lever voltage
    cruise_button: bool
    kers_level: int  # 0 = use the configured level, 1 weak, 2 medium, 3 strong


class TargetFrame(NamedTuple):
    """SPEED_TARGET: a target speed commanded over CAN (a dashboard, a test rig, a host)."""

    counter: int
    crc_ok: bool
    target_speed_mps: float  # wanted speed, m/s (clamped by the firmware to its speed limit)
    enable: bool  # True: the speed loop tracks target_speed_mps; False: rider control


class Inputs(NamedTuple):
    """Everything that arrived for one control step; ``None`` means the frame did not arrive.

    Each message's field holds its last frame; ``*_earlier`` the ones that arrived before it in
    the same step, oldest first (empty: at most one arrived), checked before it."""

    adc: Optional[AdcFrame] = None
    wheel: Optional[WheelFrame] = None
    rider: Optional[RiderFrame] = None
    target: Optional[TargetFrame] = None  # optional message: absent senders are no fault
    temperature_c: Optional[float] = None  # controller temperature, if a sensor reports one
    adc_earlier: tuple[AdcFrame, ...] = ()
    wheel_earlier: tuple[WheelFrame, ...] = ()
    rider_earlier: tuple[RiderFrame, ...] = ()
    target_earlier: tuple[TargetFrame, ...] = ()


class Outputs(NamedTuple):
    """The commands and status the core produces each step (ESC_CMD and FW_STATUS)."""

    motor_current_cmd_a: float  # positive drives, negative regenerates (DC-equivalent motor current)
    supercap_switch_closed: bool  # the bank's contactless switch (passive / switched strategies)
    supercap_current_cmd_a: float  # bank DC/DC current on the bus side, positive = bank discharging
    brake_light: bool
    state: int  # see firmware.states
    fault_bits: int  # see firmware.faults
    last_fault_code: int
    speed_est_mps: float
    soc_est_pct: float
    bank_soe_pct: float  # bank state of energy between half and full rated voltage, 0..100

    def __repr__(self) -> str:
        """The fields as keywords, the state and the fault bits first and by name
        (``state=states.FAULT, fault_bits=faults.CAN_TIMEOUT | faults.E2E_ERROR``): pytest cuts a
        long repr in its middle in an assertion's message, and it is these two that say why a
        command is what it is. The text still rebuilds the record (with
        ``from firmware import faults, states``); a value with no name is given as its number."""
        rest = ", ".join(f"{name}={getattr(self, name)!r}" for name in self._fields
                         if name not in ("state", "fault_bits"))
        return f"Outputs({state_and_faults_text(self.state, self.fault_bits)}, {rest})"
