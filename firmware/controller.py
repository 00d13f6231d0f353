"""The control step: composes the firmware's laws, and is the only place that knows their order.

One :meth:`Controller.step` call is one control period (``control_period_s``).  Order:
1. receive supervision (the E2E verdict of every frame that arrived, in arrival order, and the
   timeout per message; of several frames of one message the newest accepted one is used);
2. sensor conversion of fresh frames (held values otherwise, until the timeout);
3. input mapping (throttle, brake lever, cruise button, KERS level);
4. safety: fault detection and the fault manager, the INIT interlock, brake over throttle;
5. demand: lever regen, cruise speed loop, throttle (``drive_law``), coast regen; then the
   speed limiter; no regen while the wheel rolls back;
6. regen limits (speed fade, voltage fold-back, battery charge-current limit);
7. current split between battery and bank;
8. outputs (state, faults, brake light, speed, SOC, bank SOE).

Sign conventions (all currents in A):
- ``motor_current_cmd_a``: positive drives, negative regenerates.
- measured bus current: positive = the controller draws from the bus (discharging);
- measured bank current and ``supercap_current_cmd_a``: positive = the bank discharges;
- battery current = bus current - bank current, positive = the battery discharges; the battery
  charge current that the limiter bounds is ``max(0, -battery current)``.
"""

import math
from typing import NamedTuple, Optional, Protocol, TypeVar

from firmware import adc, faults, input_mapping, regen, slip_control, speed_loop, split, states
from firmware.config import FirmwareConfig, periods, validate
from firmware.io import (AdcFrame, Inputs, Outputs, RiderFrame, TargetFrame, WheelFrame,
                         state_and_faults_text)
from firmware.message_monitor import MessageMonitor, TimeoutRecord
from firmware.soc import SocFilter, soc_from_pack_pct


class _Protected(Protocol):
    """What the E2E check reads of a frame (every ``firmware.io`` frame has both)."""

    @property
    def counter(self) -> int: ...

    @property
    def crc_ok(self) -> bool: ...


_Frame = TypeVar("_Frame", bound=_Protected)

class _Received(NamedTuple):
    """What receive supervision hands the later phases: the newest accepted frame of each
    message (None: none accepted this step, the message is not fresh) and the link faults."""

    adc: Optional[AdcFrame]
    wheel: Optional[WheelFrame]
    rider: Optional[RiderFrame]
    detected: int  # fault bits of the link: timeouts, E2E errors
    target_lost: bool  # SPEED_TARGET timed out while it commanded


#: The input messages of :meth:`Controller.input_timeouts`, in its order, by their
#: ``firmware.io.Inputs`` field (the DBC's names are the harness's to give).
INPUT_FIELDS = ("adc", "wheel", "rider", "target")

#: A Hall reading faster than this many times the speed limit is no ride (a glitch).
HALL_PLAUSIBLE_SPEED_FACTOR = 3.0


class Controller:
    """The firmware core: owns all state that survives from one step to the next."""

    def __init__(self, config: FirmwareConfig) -> None:
        validate(config)
        c = config
        self._config = config
        # Derived constants, computed once (they would be const on the target).
        # The Hall sensors sit on the motor shaft: one shaft revolution (pole pairs x edges per
        # electrical revolution) is the wheel circumference over the gear ratio of travel.
        self._circumference_um = adc.hall_circumference_um(c.wheel_radius_m, c.gear_ratio)
        self._edges_per_wheel_rev = c.motor_pole_pairs * c.hall_edges_per_erev
        self._bemf_v_per_mps = c.motor_bemf_v_per_mps * c.gear_ratio  # exact for gear 1
        # The laws chosen by name, decided once (a C port compares no strings per step).
        self._envelope_drive = c.drive_law == "torque_envelope"
        self._fraction_coast = c.regen_law == "constant_fraction"
        # The laws' speed gates (hysteresis): coast regen as a whole, and the constant_fraction
        # law's resume band above its threshold. Each law's own parameters are read only where
        # it is the law (the others' are no setting of this ride: hil refuses them as unread).
        self._coast_gate = regen.SpeedGate(c.coast_regen_off_speed_mps,
                                           c.coast_regen_on_speed_mps)
        fraction_off_mps = c.coast_fraction_min_speed_mps if self._fraction_coast else 0.0
        fraction_band_mps = c.coast_fraction_resume_band_mps if self._fraction_coast else 0.0
        self._fraction_gate = regen.SpeedGate(fraction_off_mps,
                                              fraction_off_mps + fraction_band_mps)
        self._decel_coast = c.regen_law == "target_decel"
        self._coast_decel_mps2 = (
            0.0 if not self._decel_coast else c.coast_decel_high_mps2
            if c.coast_decel_level == "high" else c.coast_decel_low_mps2)
        # BANK_UNDERVOLTAGE: not on the passive bench (split.READS), which commands nothing
        self._bank_faults_apply = "bank_undervoltage_v" in split.READS[c.split_mode]
        self._bank_dcdc = c.split_mode in split.DCDC_MODES  # the bank's DC/DC is commanded
        tau_s = c.speed_filter_tau_s
        period_s = c.control_period_s
        self._speed_alpha = 1.0 if tau_s <= 0.0 else period_s / (tau_s + period_s)
        self._split = split.STRATEGIES[c.split_mode]
        self._split_state = split.SplitState()
        # The strategy's own parameters alone (the others' are no setting of this ride: hil
        # refuses them as unread), the low-pass's as its per-step factor.
        self._split_params = split.own_inputs(c.split_mode, c, period_s)
        self._default_kers = (regen.kers_level_code(c.kers_level) if c.regen_law == "kers"
                              else 0)  # (the KERS law's alone)
        self._adc_monitor = MessageMonitor(c.adc_timeout_steps, c.e2e_max_counter_delta)
        self._wheel_monitor = MessageMonitor(c.wheel_timeout_steps, c.e2e_max_counter_delta)
        self._rider_monitor = MessageMonitor(
            c.rider_cycle_steps + periods(c.rider_timeout_margin_s, period_s),
            c.e2e_max_counter_delta)
        self._target_monitor = MessageMonitor(periods(c.target_timeout_s, period_s),
                                              c.e2e_max_counter_delta)
        self._link_monitors = (self._adc_monitor, self._wheel_monitor, self._rider_monitor)
        # The times in whole control periods (config.periods, as the message timeouts).
        self._safe_start_steps = periods(c.safe_start_zero_s, period_s)
        self._cruise_engage_steps = periods(c.cruise_engage_delay_s, period_s)
        self._stall_check = c.stall_time_s > 0.0  # 0 s: no stall check
        self._stall_limit_steps = periods(c.stall_time_s, period_s)
        self._holdoff_steps = periods(c.fault_holdoff_s, period_s)
        # Outages up to this many periods are a blip that resumes without a re-arm.
        self._resume_steps = periods(c.comm_fault_resume_s, period_s)
        self._faults = faults.FaultManager()
        self._cruise = speed_loop.CruiseState()
        self._target = speed_loop.TargetState()
        self._slip = slip_control.ReleaseReapply(c.abs_target_slip, c.abs_reapply_fraction,
                                                 c.abs_reapply_rate_a_per_s,
                                                 c.abs_release_settle_s, c.abs_release_max_s,
                                                 min_speed_mps=c.regen_fade_end_speed_mps)
        self._vehicle_speed = slip_control.VehicleSpeedEstimator(c.vehicle_max_decel_mps2)
        self._charge_limiter = regen.ChargeLimiter()
        self._soc = SocFilter()
        self._throttle_filter = input_mapping.MovingAverage(c.throttle_filter_length)
        self._brake_filter = input_mapping.MovingAverage(c.brake_filter_length)
        self._safe_start = input_mapping.SafeStart()
        self.reset()

    def reset(self) -> None:
        """Power-up state: nothing received, INIT, all integrators and filters cleared."""
        self._adc_monitor.reset()
        self._wheel_monitor.reset()
        self._rider_monitor.reset()
        self._target_monitor.reset()
        self._target.reset()
        self._slip.reset()
        self._vehicle_speed.reset()
        self._coast_gate.reset()
        self._fraction_gate.rearm()  # on at the start: nothing has faded out
        self._target_enable = False
        self._target_withheld = False  # a stall dropped the target: wait for enable = 0
        self._target_speed_mps = 0.0
        self._stall_steps = 0  # periods drive current has pushed a wheel that does not turn
        self._last_command_a = 0.0
        self._regen_torque_nm = 0.0  # regen torque at the wheel last period (N m)
        self._sensor_range_fault = False
        self._last_bus_counts = -1
        self._stuck_steps = 0
        self._faults.reset()
        self._cruise.reset()
        self._cruise.button_was_pressed = False
        self._charge_limiter.reset()
        self._soc.reset()
        self._split_state.reset()
        self._throttle_filter.reset()
        self._brake_filter.reset()
        self._safe_start.reset()
        self._state = states.INIT
        self._was_armed = False  # the throttle interlock has been cleared since power-up
        self._fault_steps = 0  # periods of the current zero-torque fault or outage, saturating
        # Leaky bucket of rejected frames: + e2e_error_weight per step with one, - 1 per clean
        # step, saturating at e2e_escalate_score; there the errors are no blip (AUTOSAR's E2E
        # state machine judges a window of frames the same way) and E2E_ERROR stays until the
        # bucket is empty again (a link that proved clean for as long).
        self._e2e_score = 0
        self._e2e_escalated = False
        # Last fresh measurements (held until their message times out).
        self._battery_voltage_v = 0.0
        self._bank_voltage_v = 0.0
        self._bus_current_a = 0.0
        self._bank_current_a = 0.0
        # The pack read empty at its last measurement: it stays so until it reads
        # battery_undervoltage_recover_v (hysteresis), not merely the trip voltage.
        self._battery_low = False
        self._raw_speed_mps = 0.0
        self._implausible_wheel_steps = 0  # consecutive Hall readings too fast to be real
        self._speed_mps = 0.0  # a magnitude: the Hall period has no sign
        self._reverse = False  # the last Hall edge ran backwards: the wheel rolls back
        self._throttle = 0.0  # after the ramp
        self._throttle_target = 0.0  # mapped and filtered, before the ramp
        self._throttle_engaged = False  # past the drive hysteresis: throttle, not coast regen
        self._throttle_fault = False
        self._brake = 0.0
        self._brake_fault = False
        self._cruise_button = False
        self._kers_level = self._default_kers
        # Law state.
        self._coast_regen_a = 0.0
        self._brake_light = False

    def clear_faults(self) -> None:
        """The clear-faults command: release latched faults (their causes must be gone)."""
        self._faults.clear()

    def input_timeouts(self) -> tuple[TimeoutRecord, ...]:
        """Each input message's timeout record since reset (``MessageMonitor.record``), in
        the order of ``INPUT_FIELDS``: diagnostics, read between steps."""
        return (self._adc_monitor.record(), self._wheel_monitor.record(),
                self._rider_monitor.record(), self._target_monitor.record())

    @property
    def config(self) -> FirmwareConfig:
        """The configuration (read-only: the constants derived from it are computed once, in
        ``__init__``; a new configuration needs a new ``Controller``)."""
        return self._config

    @property
    def state(self) -> int:
        """Current state code (firmware.states)."""
        return self._state

    def __repr__(self) -> str:
        """``<Controller state=states.IDLE, fault_bits=0>``: what a failed assertion on
        ``controller.state`` names it by."""
        return f"<Controller {state_and_faults_text(self._state, self._faults.active_bits)}>"

    def step(self, inputs: Inputs) -> Outputs:
        """Run one control period on the frames that arrived during it: the phases in order."""
        received = self._supervise(inputs)                                    # 1.
        vehicle_speed_mps = self._convert(received.adc, received.wheel)       # 2.
        self._map_inputs(received.rider)                                      # 3.
        derate = self._safety(received.detected, received.target_lost,        # 4.
                              inputs.temperature_c)
        braking = self._brake > 0.0
        demand_a, cruising = self._demand(braking)                            # 5.
        command_a, battery_allow_a = self._limits(demand_a, vehicle_speed_mps)  # 6.
        switch_closed, bank_command_a = self._split_currents(command_a,       # 7.
                                                             battery_allow_a)
        return self._outputs(command_a, braking, cruising, derate,            # 8.
                             received.adc is not None, switch_closed, bank_command_a)

    # 1. Receive supervision.

    def _supervise(self, inputs: Inputs) -> _Received:
        """Every frame that arrived gets its E2E check, in arrival order; the laws use the
        newest accepted one's data (None: none was accepted, the message is not fresh)."""
        a = self._receive(self._adc_monitor, inputs.adc_earlier, inputs.adc)
        w = self._receive(self._wheel_monitor, inputs.wheel_earlier, inputs.wheel)
        r = self._receive(self._rider_monitor, inputs.rider_earlier, inputs.rider)
        t = None
        for frame in (*inputs.target_earlier, inputs.target):
            # A target that is no number (only an API caller can send one: the DBC's is a
            # 16-bit raw value) fails its check like a corrupt frame.
            if frame is not None and self._target_monitor.check_frame(
                    frame.crc_ok and math.isfinite(frame.target_speed_mps), frame.counter):
                t = frame
        self._adc_monitor.end_step()
        self._wheel_monitor.end_step()
        self._rider_monitor.end_step()
        self._target_monitor.end_step()
        detected = 0
        rejected = self._target_monitor.e2e_error
        for monitor in self._link_monitors:
            if monitor.timed_out:
                detected |= self._timeout_fault(monitor)
            rejected = rejected or monitor.e2e_error
        if self._e2e_bucket(rejected):
            detected |= faults.E2E_ERROR
        target_lost = self._take_target(t)
        if target_lost:
            detected |= self._timeout_fault(self._target_monitor)
        return _Received(a, w, r, detected, target_lost)

    def _e2e_bucket(self, rejected: bool) -> bool:
        """The leaky bucket of rejected frames; True while escalated (the E2E_ERROR fault).

        A rejected frame is discarded as a missing one is (its data held until the timeout,
        which then reports E2E_ERROR): one alone chopped the current to 0 for its step, so
        one CRC error in ten frames cut the motor every 20 ms for ever. The bucket judges their
        rate instead: + e2e_error_weight per step with a rejected frame (the optional
        SPEED_TARGET's too), - 1 per clean step; escalated at e2e_escalate_score, it is the
        E2E_ERROR fault until it has drained empty."""
        c = self._config
        if rejected:
            self._e2e_score = min(c.e2e_escalate_score, self._e2e_score + c.e2e_error_weight)
        elif self._e2e_score > 0:
            self._e2e_score -= 1
        if 0 < c.e2e_escalate_score <= self._e2e_score:
            self._e2e_escalated = True
        elif self._e2e_score == 0:
            self._e2e_escalated = False
        return self._e2e_escalated

    def _take_target(self, t: Optional[TargetFrame]) -> bool:
        """Take a fresh SPEED_TARGET frame ``t`` (None: none); True when the commanding source
        was lost this step (its timeout while enabled)."""
        if t is not None:
            if not t.enable:
                self._target_withheld = False  # the source let go: it may command again
            self._target_enable = t.enable and not self._target_withheld
            self._target_speed_mps = t.target_speed_mps
        target_lost = self._target_monitor.timed_out and self._target_enable
        if target_lost:
            # The commanding source is gone: a fault, once, and then the rider's levers again,
            # after the safe-start re-arm (the last frame's enable must not hold for ever: it
            # was a CAN timeout every step, zero torque that CLEAR FAULTS could not lift).
            self._target_enable = False
        return target_lost

    # 2. Sensor conversion.

    def _convert(self, a: Optional[AdcFrame], w: Optional[WheelFrame]) -> float:
        """Convert the fresh frames (held values otherwise); return the vehicle speed (m/s)."""
        if a is not None:
            self._convert_adc(a)
        if w is not None:
            self._convert_wheel(w)
        c = self._config
        self._speed_mps += (self._raw_speed_mps - self._speed_mps) * self._speed_alpha
        # The reference may fall only as fast as the brakes applied in the last period can
        # slow the vehicle (regen torque at the wheel, the rear brake at the lever's travel, or
        # only the road's grip once e-ABS limits); a wheel slowing faster is slipping.
        decel_bound_mps2 = slip_control.plausible_decel_mps2(
            regen_torque_nm=self._regen_torque_nm, wheel_radius_m=c.wheel_radius_m,
            mass_kg=c.vehicle_mass_kg,
            rear_brake_decel_mps2=c.abs_rear_brake_decel_mps2 * self._brake,
            road_decel_mps2=c.abs_road_decel_mps2, margin_mps2=c.abs_decel_margin_mps2,
            front_load_fraction=c.abs_front_load_fraction,
            slip_control_active=c.abs_enabled and self._slip.limiting,
            max_decel_mps2=c.vehicle_max_decel_mps2)
        return self._vehicle_speed.update(self._raw_speed_mps, c.control_period_s,
                                          decel_bound_mps2)

    def _convert_adc(self, a: AdcFrame) -> None:
        """Integer mV / mA, then V / A for the laws; the range and stuck-sensor checks."""
        c = self._config
        fs_mv, fs_counts = c.ads1015_full_scale_mv, c.ads1015_full_scale_counts
        bus_ma = adc.acs712_mv_to_ma(
            adc.ads1015_counts_to_mv(a.bus_current_counts, fs_mv, fs_counts),
            c.bus_current_zero_mv, c.bus_current_sensitivity_mv_per_a, c.bus_current_polarity)
        bank_ma = adc.acs712_mv_to_ma(
            adc.ads1015_counts_to_mv(a.supercap_current_counts, fs_mv, fs_counts),
            c.bank_current_zero_mv, c.bank_current_sensitivity_mv_per_a, c.bank_current_polarity)
        battery_mv = adc.divider_mv_to_bus_mv(
            adc.ads1015_counts_to_mv(a.battery_voltage_counts, fs_mv, fs_counts),
            c.battery_divider_top_ohm, c.battery_divider_bottom_ohm)
        bank_mv = adc.divider_mv_to_bus_mv(
            adc.ads1015_counts_to_mv(a.supercap_voltage_counts, fs_mv, fs_counts),
            c.bank_divider_top_ohm, c.bank_divider_bottom_ohm)
        self._bus_current_a = bus_ma / 1000.0
        self._bank_current_a = bank_ma / 1000.0
        self._battery_voltage_v = battery_mv / 1000.0
        self._bank_voltage_v = bank_mv / 1000.0
        self._sensor_range_fault = (faults.adc_range_fault(a.bus_current_counts, fs_counts)
                                    or faults.adc_range_fault(a.supercap_current_counts, fs_counts)
                                    or faults.adc_range_fault(a.battery_voltage_counts, fs_counts))
        if (a.bus_current_counts == self._last_bus_counts
                and abs(self._last_command_a) > c.sensor_stuck_min_current_a):
            if self._stuck_steps < c.sensor_stuck_steps:
                self._stuck_steps += 1
        else:
            self._stuck_steps = 0
        self._last_bus_counts = a.bus_current_counts

    def _convert_wheel(self, w: WheelFrame) -> None:
        """The Hall period to the raw wheel speed and the direction of the last edge, glitches
        held."""
        c = self._config
        speed_mmps = adc.hall_period_to_speed_mmps(
            w.hall_period_us, self._circumference_um, self._edges_per_wheel_rev,
            c.hall_standstill_period_us)
        # A period too short for any real ride (a 20 us glitch read 380 m/s and took the
        # filtered speed to 66 m/s, the limiter then braking) is held at the last reading;
        # a run of them is a sensor fault.
        if speed_mmps <= HALL_PLAUSIBLE_SPEED_FACTOR * c.speed_limit_mps * 1000.0:
            self._raw_speed_mps = speed_mmps / 1000.0
            self._reverse = w.hall_reverse
            self._implausible_wheel_steps = 0
        elif self._implausible_wheel_steps < c.wheel_timeout_steps:
            self._implausible_wheel_steps += 1

    # 3. Input mapping.

    def _map_inputs(self, r: Optional[RiderFrame]) -> None:
        """Map a fresh RIDER_INPUT frame (None: none); the throttle ramps every step."""
        c = self._config
        if r is not None:
            self._map_rider(r.throttle_counts, r.brake_counts, r.cruise_button, r.kers_level)
        self._throttle = input_mapping.ramp(self._throttle, self._throttle_target,
                                            c.throttle_ramp_up_s, c.throttle_ramp_down_s,
                                            c.control_period_s)

    # 4. Safety: detect, manage, interlock.

    def _safety(self, detected: int, target_lost: bool,
                temperature_c: Optional[float]) -> float:
        """Detect this step's faults (``detected``: the link's), update the fault manager and
        the state machine; return the temperature derating factor 0..1."""
        c = self._config
        detected |= self._sensor_faults()
        detected |= self._stall_fault()
        temperature_c = temperature_c if temperature_c is not None else c.ambient_temperature_c
        if math.isfinite(temperature_c):
            derate = faults.temperature_derate(temperature_c, c.temperature_derate_start_c,
                                               c.temperature_derate_end_c)
            if derate <= 0.0:
                detected |= faults.OVER_TEMPERATURE
        else:  # a NaN reading compares false with everything: it went out as a NaN command
            derate = 0.0
            detected |= faults.SENSOR_FAULT
        self._faults.update(detected, self._holdoff_steps)
        self._update_state(target_lost)
        return derate

    def _battery_current_a(self) -> float:
        """Battery current (A), positive = the battery discharges."""
        return self._bus_current_a - self._bank_current_a

    def _sensor_faults(self) -> int:
        """Fault bits of the levers, the measurements and the Hall sensor."""
        c = self._config
        detected = 0
        if self._rider_monitor.has_data:
            if self._throttle_fault:
                detected |= faults.THROTTLE_FAULT
            if self._brake_fault:
                detected |= faults.BRAKE_SENSOR_FAULT
        if self._adc_monitor.has_data:
            measured = faults.measurement_faults(
                self._battery_voltage_v, self._bank_voltage_v, self._bus_current_a,
                self._bank_current_a, c.battery_overvoltage_v, c.battery_undervoltage_v,
                c.bank_overvoltage_v, c.overcurrent_a,
                battery_sag_v=self._battery_current_a() * c.battery_internal_resistance_ohm,
                battery_low=self._battery_low,
                battery_undervoltage_recover_v=c.battery_undervoltage_recover_v)
            self._battery_low = (measured & faults.BATTERY_UNDERVOLTAGE) != 0
            detected |= measured
            if self._sensor_range_fault or (
                    c.sensor_stuck_steps > 0 and self._stuck_steps >= c.sensor_stuck_steps):
                detected |= faults.SENSOR_FAULT
            if self._bank_faults_apply and self._bank_voltage_v < c.bank_undervoltage_v:
                detected |= faults.BANK_UNDERVOLTAGE
        if self._implausible_wheel_steps >= c.wheel_timeout_steps:
            detected |= faults.SENSOR_FAULT
        return detected

    def _stall_fault(self) -> int:
        """MOTOR_STALL while full drive pushes a wheel that does not turn (a kerb, a locked
        wheel, a hill too steep, or a speed reading lost to zero) and goes nowhere: cruise
        lets go by itself below its minimum speed, the throttle and a CAN target need this."""
        c = self._config
        if not self._stall_check:
            return 0
        self._stall_steps = faults.stall_steps(self._stall_steps, self._last_command_a,
                                               self._speed_mps, c.stall_current_a,
                                               c.stall_speed_mps, self._stall_limit_steps)
        if self._stall_steps < self._stall_limit_steps:
            return 0
        if self._target_enable:
            self._target_withheld = True  # until SPEED_TARGET reads disabled
            self._target_enable = False
        return faults.MOTOR_STALL

    def _update_state(self, target_lost: bool) -> None:
        """The state machine: FAULT while torque must be zero, INIT until the throttle
        interlock clears (again after a re-arming fault), a short link blip resumed at once."""
        fm = self._faults
        if fm.zero_torque():
            self._state = states.FAULT
            self._drop_speed_loops()
            # The outage counts from the last good frame, not from the timeout that raised the
            # fault: 11 missing SENSOR_ADC frames (22 ms) resumed at once, as the fault only
            # starts on the 2nd.
            outage_steps = self._fault_steps + 1
            for monitor in self._link_monitors:
                if monitor.timed_out:
                    outage_steps = max(outage_steps, monitor.missed_steps)
            self._fault_steps = min(outage_steps, self._resume_steps + 1)  # saturating
            if fm.active_bits & ~faults.COMM_MASK or target_lost or self._e2e_escalated:
                self._fault_steps = self._resume_steps + 1  # not a comm blip: re-arm
            # The safe-start count pauses through a blip short enough to resume by itself (it
            # restarted on every one: blips every 0.03-0.6 s on a loaded machine kept real-time
            # rides in INIT for good); an outage past the resume window, another fault, or a
            # throttle read open (or unreadable) meanwhile starts it over.
            if self._fault_steps > self._resume_steps or not self._throttle_at_rest():
                self._safe_start.reset()
        elif fm.active_bits & faults.REARM_MASK:
            # A bad throttle (or a stall) must not drive, and once it clears the rider must
            # show zero throttle before anything drives (the interlock below); the lever still
            # brakes. A stalled CAN target also stays off until its source withdraws it.
            self._state = states.INIT
            self._drop_speed_loops()
            self._safe_start.reset()
            self._was_armed = False
            self._fault_steps = 0
        elif (self._state == states.FAULT and self._was_armed
              and self._fault_steps <= self._resume_steps):
            # A communication blip of a few periods (torque was zero throughout) resumes at once:
            # the rider never noticed it, so asking them to release the throttle would only
            # make the scooter stutter. Longer outages and other faults re-arm below.
            self._state = states.IDLE
            self._fault_steps = 0
        elif self._state in (states.INIT, states.FAULT):
            # Throttle must read zero (and be readable) before anything may move the motor.
            interlock_clear = self._safe_start.update(self._throttle_at_rest(),
                                                      self._safe_start_steps)
            self._state = states.IDLE if interlock_clear else states.INIT
            self._was_armed = interlock_clear
            self._fault_steps = 0

    # 5. Demand.

    def _demand(self, braking: bool) -> tuple[float, bool]:
        """The motor current demand (A; < 0 regenerates) and whether a speed loop holds the
        speed (reported as CRUISE). Rolling back (the Hall edges run backwards) no regen is
        asked, of any law: ``regen.no_regen_in_reverse_a``."""
        c = self._config
        self._coast_gate.update(self._speed_mps)
        if self._state == states.INIT and braking and c.lever_regen:
            # Not armed for drive (safe start pending, or a throttle fault), but braking needs no
            # throttle interlock: the lever regenerates as in any other state.
            return regen.no_regen_in_reverse_a(
                -regen.lever_regen_a(self._brake, c.min_regen_current_a,
                                     c.max_regen_current_a), self._reverse), False
        if self._state == states.FAULT or self._state == states.INIT:
            return 0.0, False
        speed_mps = self._speed_mps
        fm = self._faults
        dt_s = c.control_period_s
        throttle_current_a = 0.0
        if fm.drive_allowed():
            throttle_current_a = self._throttle_current_a(speed_mps)
        tracking, cruising, target_demand_a = self._speed_loops(braking)
        if braking:  # brake overrides throttle, cruise and the CAN target
            demand_a = self._lever_demand_a()
        elif tracking:
            demand_a = target_demand_a
            cruising = True  # reported as CRUISE: the speed loop holds the speed
        elif cruising:
            demand_a = speed_loop.cruise_current_a(
                self._cruise, speed_mps, c.cruise_kp_a_per_mps, c.cruise_ki_a_per_m, dt_s,
                c.max_drive_current_a, c.cruise_max_regen_a, c.speed_loop_rate_a_per_s)
        elif throttle_current_a > 0.0:
            demand_a = throttle_current_a
            self._fraction_gate.rearm()  # the next release is judged by the law's threshold
        elif self._throttle_target > 0.0 and not fm.drive_allowed():
            # Drive blocked (an empty pack) with the throttle held open: freewheel; coast
            # regen would brake a rider who is asking to go.
            demand_a = 0.0
        else:
            target_a = 0.0
            if self._coast_gate.on:
                target_a = self._coast_target_a(speed_mps)
            self._coast_regen_a = regen.ramp_toward(
                self._coast_regen_a, target_a, c.coast_regen_attack_a_per_s,
                c.coast_regen_release_a_per_s, dt_s)
            demand_a = -self._coast_regen_a
        # The taper softens a throttle's approach to the limit; the speed loops (CAN target,
        # cruise) approach their clamped target smoothly by themselves.
        taper_mps = 0.0 if (tracking or cruising) and not braking else c.speed_limit_taper_mps
        demand_a = speed_loop.speed_limit_current_a(
            demand_a, speed_mps, c.speed_limit_mps, taper_mps,
            c.speed_limit_regen_gain_a_per_mps, c.speed_limit_regen_max_a)
        return regen.no_regen_in_reverse_a(demand_a, self._reverse), cruising

    def _speed_loops(self, braking: bool) -> tuple[bool, bool, float]:
        """Advance the speed loops: whether the CAN target is tracked, whether cruise is
        engaged, and the target loop's demand (A; 0 when not tracking)."""
        c = self._config
        drive_allowed = self._faults.drive_allowed()
        tracking = (self._target_enable and self._target_monitor.data_valid()
                    and drive_allowed and not braking)
        # Cruise starts from the current last commanded (after the limiter's taper), so
        # engaging it never steps the current.
        cruising = speed_loop.cruise_update(
            self._cruise, c.cruise_enabled and drive_allowed and not tracking,
            self._throttle_target, braking, self._cruise_button, self._speed_mps,
            self._last_command_a, self._cruise_engage_steps,
            c.cruise_throttle_tolerance, c.cruise_speed_tolerance_mps, c.cruise_min_speed_mps,
            c.speed_limit_mps)
        target_demand_a = speed_loop.target_current_a(
            self._target, tracking, self._target_speed_mps, self._speed_mps,
            self._last_command_a, c.target_kp_a_per_mps, c.target_ki_a_per_m,
            c.control_period_s, c.max_drive_current_a, c.target_max_regen_a,
            c.speed_loop_rate_a_per_s, c.speed_limit_mps, c.target_limit_margin_mps)
        return tracking, cruising, target_demand_a

    def _lever_demand_a(self) -> float:
        """The braking demand (A, <= 0) of the lever in an armed state.

        The lever never regenerates less than letting it go would: a coast law stronger than a
        light lever (the go-kart's half torque, KERS strong) stays, reached at its own attack
        rate."""
        c = self._config
        coast_a = 0.0
        if self._coast_gate.on:
            target_a = self._coast_target_a(self._speed_mps)
            coast_a = regen.ramp_toward(
                min(self._coast_regen_a, target_a), target_a,
                c.coast_regen_attack_a_per_s, c.coast_regen_release_a_per_s,
                c.control_period_s)
        lever_a = 0.0
        if c.lever_regen:
            lever_a = regen.lever_regen_a(self._brake, c.min_regen_current_a,
                                          c.max_regen_current_a)
        return -max(coast_a, lever_a)

    # 6. Limits.

    def _limits(self, demand_a: float, vehicle_speed_mps: float) -> tuple[float, float]:
        """The motor current command (A) within the drive and regen limits, and the charge
        current (A) the battery may take now (after its voltage fold-back)."""
        c = self._config
        fm = self._faults
        battery_allow_a = c.battery_charge_current_limit_a * regen.voltage_foldback(
            self._battery_voltage_v, c.battery_regen_cut_start_v, c.battery_regen_cut_end_v)
        bank_allow_a = 0.0
        if fm.bank_current_allowed():
            own = self._split_params  # the DC/DC's limits: the DC/DC strategies' alone
            bank_allow_a = split.bank_regen_allowance_a(
                self._bank_dcdc, self._bank_voltage_v, c.bank_rated_voltage_v,
                own["dcdc_limit_a"], own["charge_taper_v"])
        # The limiter integrates every step so that it unwinds while there is no regen.
        allowed_bus_a = self._charge_limiter.update(
            max(0.0, -self._battery_current_a()), battery_allow_a,
            battery_allow_a + bank_allow_a, c.charge_limiter_gain_per_s, c.control_period_s)
        command_a = 0.0
        regen_unfaded_a = 0.0
        regenerating = demand_a < 0.0 and fm.regen_allowed()
        if demand_a > 0.0 and fm.drive_allowed():
            command_a = min(demand_a, c.max_drive_current_a)
        elif regenerating:
            allowed_motor_a = regen.bus_to_motor_current_a(
                allowed_bus_a, self._battery_voltage_v, self._bemf_v_per_mps * self._speed_mps,
                c.max_regen_current_a)
            regen_unfaded_a = min(-demand_a, allowed_motor_a)
            if c.abs_enabled:
                regen_unfaded_a = self._slip.update(self._raw_speed_mps, vehicle_speed_mps,
                                                    regen_unfaded_a, c.control_period_s)
                if self._slip.anchor_mps >= 0.0:  # the wheel rolls with the vehicle again
                    self._vehicle_speed.anchor(self._slip.anchor_mps)
            # The fade acts on the vehicle speed: a locked wheel must not fade its own regen.
            # 0.0 - x, not -x: a faded-out command is 0.0, not the -0.0 a C port's printf or a
            # caller's sign test (math.copysign) would tell from it.
            command_a = 0.0 - regen_unfaded_a * regen.fade_factor(
                vehicle_speed_mps, c.regen_fade_start_speed_mps, c.regen_fade_end_speed_mps)
        if not regenerating and self._slip.limiting:  # no regen asked (the brake released,
            self._slip.reset()  # driving): an e-ABS cycle under way ends, a pull starts afresh
        # Coast regen ramps on from the regen applied now (before the speed fade, which is
        # continuous by itself), so releasing the lever, a lifted allowance or the end of a
        # cruise/limiter regen never steps the current; driving leaves it at 0.
        self._coast_regen_a = regen_unfaded_a
        return command_a, battery_allow_a

    # 7. Split.

    def _split_currents(self, command_a: float, battery_allow_a: float) -> tuple[bool, float]:
        """The bank's switch and DC/DC current (A, bus side, + = the bank discharges)."""
        c = self._config
        bemf_v = self._bemf_v_per_mps * self._speed_mps
        estimate_bus_a = regen.motor_to_bus_current_a(command_a, self._battery_voltage_v, bemf_v)
        if command_a < 0.0:
            bus_a = min(self._bus_current_a, estimate_bus_a)
        else:
            bus_a = max(self._bus_current_a, estimate_bus_a)
        split_command = self._split(split.SplitInputs(
            bus_current_a=bus_a, battery_charge_allow_a=battery_allow_a,
            bank_voltage_v=self._bank_voltage_v, rated_voltage_v=c.bank_rated_voltage_v,
            speed_mps=self._speed_mps, mass_kg=c.vehicle_mass_kg,
            measured_bus_current_a=self._bus_current_a, **self._split_params),
            self._split_state)
        switch_closed = split_command.switch_closed and self._faults.bank_switch_allowed()
        bank_command_a = (split_command.bank_current_a if self._faults.bank_current_allowed()
                          else 0.0)
        return switch_closed, bank_command_a

    # 8. Outputs.

    def _outputs(self, command_a: float, braking: bool, cruising: bool, derate: float,
                 adc_fresh: bool, switch_closed: bool, bank_command_a: float) -> Outputs:
        """State, brake light, SOC; the command derated and remembered for the next step."""
        c = self._config
        if self._state != states.FAULT and self._state != states.INIT:
            if cruising:
                self._state = states.CRUISE
            elif braking or command_a < 0.0:
                self._state = states.REGEN
            elif command_a > 0.0:
                self._state = states.DRIVE
            else:
                self._state = states.IDLE
        regen_now_a = max(0.0, -command_a)
        if self._brake_light:
            self._brake_light = braking or regen_now_a > c.brake_light_regen_off_a
        else:
            self._brake_light = braking or regen_now_a > c.brake_light_regen_on_a
        if adc_fresh:
            self._soc.update(soc_from_pack_pct(self._battery_voltage_v, self._battery_current_a(),
                                               c.cell_count, c.battery_internal_resistance_ohm,
                                               c.cell_ocv_mv),
                             c.soc_filter_tau_s, c.control_period_s)
        command_a = max(-c.max_regen_current_a, min(c.max_drive_current_a, command_a)) * derate
        self._last_command_a = command_a
        self._regen_torque_nm = (max(0.0, -command_a) * c.motor_torque_constant_nm_per_a
                                 * c.gear_ratio)
        return Outputs(
            motor_current_cmd_a=command_a,
            supercap_switch_closed=switch_closed,
            supercap_current_cmd_a=bank_command_a,
            brake_light=self._brake_light,
            state=self._state,
            fault_bits=self._faults.active_bits,
            last_fault_code=self._faults.last_code,
            speed_est_mps=self._speed_mps,
            soc_est_pct=self._soc.soc_pct,
            bank_soe_pct=split.bank_soe_pct(self._bank_voltage_v, c.bank_rated_voltage_v),
        )

    @staticmethod
    def _receive(monitor: MessageMonitor, earlier: tuple[_Frame, ...],
                 newest: Optional[_Frame]) -> Optional[_Frame]:
        """E2E-check ``earlier`` then ``newest`` (None: none arrived last); the newest frame
        accepted, or None (close the step with ``monitor.end_step()``)."""
        accepted = None
        for frame in earlier:
            if monitor.check_frame(frame.crc_ok, frame.counter):
                accepted = frame
        if newest is not None and monitor.check_frame(newest.crc_ok, newest.counter):
            accepted = newest
        return accepted

    @staticmethod
    def _timeout_fault(monitor: MessageMonitor) -> int:
        """The fault of a timed-out message: E2E_ERROR when frames arrived but were rejected
        (the link delivers garbage), CAN_TIMEOUT when nothing arrived."""
        return faults.E2E_ERROR if monitor.timed_out_on_rejects() else faults.CAN_TIMEOUT

    def _throttle_at_rest(self) -> bool:
        """What the safe-start interlock counts: the throttle readable (RIDER_INPUT within its
        timeout, no throttle fault) and at zero."""
        return (self._rider_monitor.data_valid() and self._throttle_target <= 0.0
                and not self._throttle_fault)

    def _drop_speed_loops(self) -> None:
        """Out of the armed states (FAULT, or INIT on a throttle fault or stall): cruise and target
        tracking let go."""
        self._cruise.reset()
        self._target.reset()
        # Track the button so that one held through the fault is not a press afterwards.
        self._cruise.button_was_pressed = self._cruise_button

    def _throttle_current_a(self, speed_mps: float) -> float:
        """Drive demand (A) of the configured throttle law, at most ``max_drive_current_a``."""
        c = self.config
        if self._envelope_drive:
            return min(c.max_drive_current_a, regen.torque_envelope_drive_a(
                self._throttle, speed_mps, c.wheel_radius_m, c.gear_ratio, c.motor_max_torque_nm,
                c.motor_max_power_w, c.motor_torque_constant_nm_per_a))
        return self._throttle * c.max_drive_current_a

    def _coast_target_a(self, speed_mps: float) -> float:
        """Coast-regen demand (A) of the configured law, at most the lever's maximum."""
        c = self.config
        if self._fraction_coast:
            target_a = regen.constant_fraction_regen_a(
                speed_mps, c.coast_fraction, c.coast_fraction_min_speed_mps, c.wheel_radius_m,
                c.motor_max_torque_nm, c.motor_max_power_w, c.motor_torque_constant_nm_per_a,
                c.gear_ratio) if self._fraction_gate.update(speed_mps) else 0.0
        elif self._decel_coast:
            decel = self._coast_decel_mps2
            target_a = regen.target_decel_regen_a(decel, c.vehicle_mass_kg, c.wheel_radius_m,
                                                  c.motor_torque_constant_nm_per_a, c.gear_ratio)
        else:
            target_a = regen.coast_regen_target_a(
                self._kers_level, c.coast_regen_weak_a, c.coast_regen_medium_a,
                c.coast_regen_strong_a)
        return min(target_a, c.max_regen_current_a)

    def _map_rider(self, throttle_counts: int, brake_counts: int, cruise_button: bool,
                   kers_level: int) -> None:
        c = self.config
        # The window check sees the raw reading (a fault is never averaged away); the travel
        # comes from the filtered counts.  A faulty reading restarts its filter.
        self._throttle_fault = adc.lever_fault(throttle_counts, c.throttle_valid_min_counts,
                                               c.throttle_valid_max_counts)
        if self._throttle_fault:
            self._throttle_filter.reset()
            self._throttle_engaged = False
            self._throttle_target = 0.0
            self._throttle = 0.0
        else:
            filtered_counts = self._throttle_filter.update(throttle_counts)
            self._throttle_engaged = input_mapping.throttle_engaged(
                self._throttle_engaged, filtered_counts, c.throttle_idle_counts,
                c.throttle_full_counts, c.throttle_deadband, c.throttle_drive_hysteresis_counts)
            self._throttle_target = 0.0
            if self._throttle_engaged:
                self._throttle_target = adc.lever_counts_to_fraction(
                    filtered_counts, c.throttle_idle_counts, c.throttle_full_counts,
                    c.throttle_deadband)
        self._brake_fault = adc.lever_fault(brake_counts, c.brake_valid_min_counts,
                                            c.brake_valid_max_counts)
        if self._brake_fault:
            self._brake_filter.reset()
            self._brake = 0.0
        else:
            self._brake = adc.lever_counts_to_fraction(
                self._brake_filter.update(brake_counts), c.brake_idle_counts,
                c.brake_full_counts, c.brake_deadband)
        self._cruise_button = cruise_button
        # 0 (or anything unknown) means "use the configured level".
        self._kers_level = kers_level if 1 <= kers_level <= 3 else self._default_kers
