"""The whole plant: scooter, rider's handlebar, motor and inverter, battery, ionistor bank and the
controller's sensors, advanced one fixed step at a time.

Order inside a step: the battery and the bank become Thevenin sources for the step; the inverter
picks its terminal voltage for the commanded current within the phase, bus-current and bus-node
power limits; the bus node is solved for the inverter's power; battery and bank carry their
currents; the vehicle moves under the motor's mean torque; the Hall timer, the ADS1015 schedule
and the handlebar ADC sample the result. Every energy flow goes into ``energy``.

The same class rides any single-motor vehicle preset: ``plant.drivetrain`` adds a reduction
gear (Hall sensors on the motor shaft), a motor power envelope, an efficiency loss and shaft
damping; ``plant.battery.model`` picks the ECM pack or a constant voltage behind a resistance.
With their defaults (gear 1, no envelope, efficiency 1, no damping, ECM) every float is computed
as in the direct-drive scooter.

``plant.tyre_slip.enabled`` gives the front (driven, hub-motor) wheel its own angular speed:

    J_f dw/dt = T_motor - T_damping - r Fx,    M' dv/dt = Fx - F_grade - F_roll - F_aero - F_brake
    Fx = mu(s) Fz_front,  Fz_front = f W cos(grade) - m a h_cg / L

with the Burckhardt curve of ``tyre_slip.surface`` and J_f taken out of the lumped wheel inertia
(M' = m + (J - J_f) / r^2). The rear wheel and the rear mechanical brake stay lumped with the
vehicle. The pair is stepped by ``plant.wheel.Wheel`` (linearised implicit Euler, slip
regularised near standstill); rolling resistance and the brake stay Coulomb friction. The Hall
sensors, the back-EMF and the power envelope then follow the wheel (motor shaft), not the
vehicle, and the contact-patch heat Fx (w r - v) goes into ``energy.tyre_slip_j``. With it
disabled (the default) none of this runs and every float is as before.

Either pack, the ECM one or the constant-voltage one, has its BMS (``plant.bms``): a step whose
battery current would take the SOC below 0 % is ridden again with its discharge FET open, the
pack then only taking charge, through the FET's body diode (``_electrical``); with it blocked
the passive bank alone carries the bus, or nothing does and the inverter draws no power. The
pack's terminal voltage the sensors read is then the bus side of the FET. Regeneration is never
blocked (the stock BMS opens only the charger path): the firmware keeps a full pack from
overcharging. While the FET is closed every float is as without a BMS.

Sign conventions: motor current and torque positive when driving; battery and bank currents
positive when discharging; bus current (ADS1015 AIN0) positive when the controller draws from
the battery + bank node; grade positive uphill.
"""

from __future__ import annotations

import math
import random

from . import vehicle as vehicle_model
from .battery import make_battery
from .bms import Bms
from .dc_bus import solve_bus_voltage_v
from .config import PlantConfig, validate
from .energy import EnergyLedger
from .inverter import Inverter, InverterStep
from .tyre import BURCKHARDT, TyreCurve
from .wheel import Wheel, slip_ratio
from .sensors import (Ads1015, HallTimer, SensorReadings, acs712_front_end, divider_front_end,
                      handlebar_counts)
from .supercap import Bank, DcDc, bank_current_for_power_a

# The inverter keeps its draw below this fraction of what the bus node can deliver at all.
NODE_POWER_MARGIN = 0.9


class Scooter:
    """The plant. Read the state from the attributes; ``sensors()`` gives what the controller sees."""

    def __init__(self, config: PlantConfig, seed: int):
        validate(config)
        self.config = config
        self.seed = seed
        h = self.step_s = config.step_s
        vc = config.vehicle
        self._radius_m = vc.wheel_radius_m
        self._mass_eq_kg = vehicle_model.equivalent_mass_kg(vc)
        self._aero_k = vehicle_model.aero_coefficient(vc)
        self._rollback = vc.allow_rollback
        self._brake_max_n = config.brake.max_force_n
        self._ke = config.motor.back_emf_constant_vspr
        self._kt = config.motor.torque_constant_nmpa
        self._inductance_h = config.motor.inductance_h
        self._battery_limit_a = config.inverter.battery_current_limit_a
        self._grade_pct = math.nan
        self._load = vehicle_model.road_load(vc, 0.0)
        # Drivetrain: a reduction gear between motor and wheel (motor speed = gear x wheel
        # speed, wheel torque = gear x motor torque), so the motor sees the wheel as a wheel of
        # radius r / gear. With gear 1 that is r itself (exact in floating point), the scooter's
        # direct-drive hub motor.
        dt = config.drivetrain
        self._geared = dt.gear_ratio != 1.0
        self._motor_radius_m = self._radius_m / dt.gear_ratio
        # Optional parts of a geared drive (all off by default): the motor's power envelope
        # |T| <= P_max / w, the study's efficiency loss (P_loss = T w / eta - T w driving,
        # (1 - eta) |T w| generating) and viscous damping T_loss = b w on the motor shaft.
        self._max_power_w = dt.max_power_w
        self._eta = dt.motor_efficiency
        self._eta_loss = dt.motor_efficiency < 1.0
        self._damping_n_per_mps = dt.damping_nm_per_radps / (
            self._motor_radius_m * self._motor_radius_m)

        self.inverter = Inverter(config.motor, config.inverter, h)
        self.battery = make_battery(config.battery, h)
        # Either pack has its BMS (plant.bms): its discharge FET cuts the pack off empty.
        self.bms = Bms(config.battery.bms_diode_drop_v, config.battery.bms_release_pct)
        if self.battery.soc_frac <= 0.0:  # an empty pack powers up with its FET open
            self.bms.trip(0.0)
        ocv = self.battery.open_circuit_v()
        self.bank: Bank | None = None
        self.dcdc: DcDc | None = None
        if config.bank.enabled:
            v0 = config.bank.initial_voltage_v if config.bank.initial_voltage_v > 0.0 else ocv
            self.bank = Bank(config.bank, h, v0)
            if config.bank.coupling == "dcdc":
                self.dcdc = DcDc(config.bank, self.bank.rated_voltage_v)

        # State, read as attributes.
        self.steps = 0
        self.t_s = 0.0
        self.speed_mps = vc.initial_speed_mps
        self.distance_m = 0.0
        self.accel_mps2 = 0.0
        self.wheel_angle_rad = 0.0
        self.motor_angle_rad = 0.0  # the Hall sensors' shaft (the wheel's when gear is 1)
        self.motor_current_a = 0.0
        self.motor_mean_current_a = 0.0
        self.motor_torque_nm = 0.0
        self.motor_voltage_v = 0.0
        self.bus_current_a = 0.0
        self.battery_current_a = 0.0
        self.battery_voltage_v = ocv
        self.bus_voltage_v = ocv
        self.supercap_current_a = 0.0
        self.supercap_voltage_v = self.bank.voltage_v if self.bank else 0.0
        self.supercap_internal_voltage_v = self.supercap_voltage_v
        self.throttle = 0.0
        self.brake = 0.0
        # The rear friction brake's force on the vehicle over the last step (N, >= 0, opposing
        # the motion): its work there (``energy.brake_j``) over the distance covered, so the
        # lever's brake * plant.brake.max_force_n while moving (less in the slip model's step
        # that stops the vehicle: the friction scaled to what that took); 0 at rest, where it
        # holds with the rolling resistance and does no work.
        self.friction_brake_force_n = 0.0

        # Optional front tyre slip: the front wheel's own state (see the module docstring).
        ts = config.tyre_slip
        self._wheel: Wheel | None = None
        self.front_wheel_speed_radps = self.speed_mps / self._radius_m
        self.front_wheel_accel_radps2 = 0.0
        self.tyre_force_n = 0.0  # Fx on the vehicle, effective over the last step
        self.front_normal_n = 0.0
        kinetic_j = 0.5 * self._mass_eq_kg * self.speed_mps * self.speed_mps
        if ts.enabled:
            self._mass_eq_kg = vehicle_model.total_mass_kg(vc) + (
                vc.wheel_inertia_kgm2 - ts.front_wheel_inertia_kgm2) / (self._radius_m * self._radius_m)
            self._wheel = Wheel(TyreCurve("burckhardt", BURCKHARDT[ts.surface]).mu, self._radius_m,
                                ts.front_wheel_inertia_kgm2, self._mass_eq_kg, ts.slip_eps_mps)
            self._front_fraction = ts.front_load_fraction
            self._transfer_kg = (vehicle_model.total_mass_kg(vc) * ts.cg_height_m / ts.wheelbase_m)
            self._normal_grade = math.nan
            self._normal_n = 0.0
            self._wheel_damping_nm_per_radps = dt.damping_nm_per_radps * dt.gear_ratio ** 2
            w = self.front_wheel_speed_radps
            kinetic_j = (0.5 * self._mass_eq_kg * self.speed_mps * self.speed_mps
                         + 0.5 * ts.front_wheel_inertia_kgm2 * w * w)

        self.energy = EnergyLedger(
            kinetic_j=kinetic_j,
            supercap_stored_j=self.bank.stored_energy_j() if self.bank else 0.0,
        )

        sc = config.sensors
        self._sensor_config = sc
        acs = acs712_front_end(sc)
        self.adc = Ads1015(
            sc,
            (acs,
             divider_front_end(sc.battery_divider_top_ohm, sc.battery_divider_bottom_ohm),
             divider_front_end(sc.bank_divider_top_ohm, sc.bank_divider_bottom_ohm),
             acs),
            (sc.acs712_noise_v, 0.0, 0.0, sc.acs712_noise_v),
            random.Random(seed),
            (0.0, ocv, self.supercap_voltage_v, 0.0),
        )
        self.hall = HallTimer(config.motor.pole_pairs, sc.hall_edges_per_electrical_rev)
        self._handlebar_rng = random.Random(f"handlebar/{seed}")
        self._handlebar_step = -1  # the step the handlebar counts were last sampled at
        ratio = sc.handlebar_divider_ratio
        self._handlebar_constants = (
            sc.handlebar_idle_v * ratio, (sc.handlebar_full_v - sc.handlebar_idle_v) * ratio,
            sc.esp32_full_counts / sc.esp32_reference_v, sc.esp32_full_counts, sc.handlebar_noise_v)
        self._handlebar_counts = (handlebar_counts(0.0, sc), handlebar_counts(0.0, sc))

    @property
    def wheel_speed_mps(self) -> float:
        """Front wheel surface speed w r (the vehicle's speed without tyre slip)."""
        if self._wheel is None:
            return self.speed_mps
        return self.front_wheel_speed_radps * self._radius_m

    @property
    def slip(self) -> float:
        """Front tyre's signed slip (w r - v) / max(|v|, |w r|, eps): negative braking, -1 locked."""
        if self._wheel is None:
            return 0.0
        return slip_ratio(self.front_wheel_speed_radps, self.speed_mps, self._radius_m,
                          self._wheel.eps_mps)

    @property
    def soc_pct(self) -> float:
        return self.battery.soc_frac * 100.0

    def sensors(self) -> SensorReadings:
        """What the controller reads now (the ADS1015 channels as of their last conversions)."""
        c = self.adc.counts
        throttle_counts, brake_counts = self._handlebar()
        return SensorReadings(c[0], c[1], c[2], c[3], self.hall.period_us(self.t_s),
                              self.hall.edge_count(), throttle_counts, brake_counts,
                              self.hall.reverse)

    def _handlebar(self) -> tuple[int, int]:
        """The ESP32's throttle and brake readings, sampled once per step on first request.

        Same transfer as ``sensors.handlebar_counts``, with its constants folded for speed.
        """
        if self._handlebar_step != self.steps:
            self._handlebar_step = self.steps
            idle, span, scale, full, noise = self._handlebar_constants
            t = self.throttle
            b = self.brake
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            pin_t = idle + span * t
            pin_b = idle + span * b
            if noise > 0.0:
                gauss = self._handlebar_rng.gauss
                pin_t += gauss(0.0, noise)
                pin_b += gauss(0.0, noise)
            ct = int(round(pin_t * scale))
            cb = int(round(pin_b * scale))
            self._handlebar_counts = (0 if ct < 0 else (full if ct > full else ct),
                                      0 if cb < 0 else (full if cb > full else cb))
        return self._handlebar_counts

    def step(self, motor_current_cmd_a: float, supercap_switch_closed: bool,
             supercap_current_cmd_a: float, throttle: float, brake: float,
             grade_pct: float) -> None:
        """Advance one ``config.step_s`` under the controller's commands and the rider's inputs.

        In ``dcdc`` coupling the switch is not used: the converter's current command alone
        couples the bank. In ``passive`` coupling the current command is not used.
        """
        h = self.step_s
        r = self._radius_m
        rm = self._motor_radius_m
        v0 = self.speed_mps
        t0 = self.t_s
        ledger = self.energy

        # Back-EMF at the estimated mid-step speed: the electrical and mechanical sides then
        # exchange the same energy to second order in the step.
        slipping = self._wheel is not None
        if slipping:  # the motor turns with the front wheel, not with the vehicle
            u0 = self.front_wheel_speed_radps * r
            v_mid = u0 + 0.5 * self.front_wheel_accel_radps2 * r * h
        else:
            u0 = v0
            v_mid = v0 + 0.5 * self.accel_mps2 * h
            if v_mid < 0.0 and not self._rollback:
                v_mid = 0.0
        emf_v = self._ke * v_mid / rm
        if self._max_power_w > 0.0:
            # The motor's power envelope, at the step's start speed.
            w0 = (u0 if u0 >= 0.0 else -u0) / rm
            if w0 > 0.0:
                i_max = self._max_power_w / (self._kt * w0)
                if motor_current_cmd_a > i_max:
                    motor_current_cmd_a = i_max
                elif motor_current_cmd_a < -i_max:
                    motor_current_cmd_a = -i_max

        # Sources on the bus for this step.
        battery = self.battery
        bank = self.bank
        e_b, r_b = battery.thevenin()
        dcdc = self.dcdc
        passive_on = False
        e_s = r_s = 0.0
        dcdc_a = 0.0
        if bank is not None:
            if dcdc is not None:
                dcdc_a = dcdc.bus_current_a(supercap_current_cmd_a, bank, self.bus_voltage_v)
            elif supercap_switch_closed:
                passive_on = True
                e_s, r_s = bank.thevenin()

        # Inverter and bus node, with the pack's discharge FET as the BMS holds it; a step that
        # would take the SOC below empty is ridden again with the FET open.
        bms = self.bms
        cut_off = bms.discharge_open
        inv, loss_w, bus_v, battery_a, diode_v, bus_dcdc_a = self._electrical(
            motor_current_cmd_a, emf_v, e_b, r_b, passive_on, e_s, r_s, dcdc_a, cut_off)
        if not cut_off and battery.soc_after_frac(battery_a) < 0.0:
            bms.trip(t0)
            inv, loss_w, bus_v, battery_a, diode_v, bus_dcdc_a = self._electrical(
                motor_current_cmd_a, emf_v, e_b, r_b, passive_on, e_s, r_s, dcdc_a, True)
        dcdc_a = bus_dcdc_a
        bus_power_w = inv.bus_power_w + loss_w
        if loss_w != 0.0:
            ledger.motor_loss_j += loss_w * h
        if bus_power_w < 0.0:
            ledger.regen_bus_j -= bus_power_w * h

        # Battery and bank carry their shares.
        bat = battery.step(battery_a)
        pack_v = bat.terminal_voltage_v
        terminal_j = bat.terminal_j
        if bms.discharge_open:
            pack_v = bus_v  # the pack's terminals are the bus side of its FET
            if diode_v != 0.0:  # charging through the open FET's body diode: its forward drop
                diode_j = -diode_v * battery_a * h
                ledger.battery_loss_j += diode_j
                terminal_j -= diode_j  # the bus gave the cells' share and the diode's heat
        if terminal_j > 0.0:
            ledger.battery_out_j += terminal_j
        else:
            ledger.battery_in_j -= terminal_j
        ledger.battery_chemical_j += bat.chemical_j
        ledger.battery_loss_j += bat.loss_j
        bms.after_step(battery.soc_frac, h)
        if bank is not None:
            if passive_on:
                cap = bank.step((e_s - bus_v) / r_s)
            elif dcdc is not None:
                bus_j = bus_v * dcdc_a * h
                e_s, r_s = bank.thevenin()
                cap = bank.step(bank_current_for_power_a(e_s, r_s, dcdc.bank_power_w(bus_j / h)))
                ledger.dcdc_loss_j += cap.terminal_j - bus_j
            else:
                cap = bank.step(0.0)
            if cap.terminal_j > 0.0:
                ledger.supercap_out_j += cap.terminal_j
            else:
                ledger.supercap_in_j -= cap.terminal_j
            ledger.supercap_loss_j += cap.esr_loss_j + cap.leakage_loss_j
            ledger.supercap_stored_j = bank.stored_energy_j()
            self.supercap_current_a = cap.current_a
            self.supercap_voltage_v = cap.terminal_voltage_v
            self.supercap_internal_voltage_v = bank.voltage_v
        ledger.battery_rc_stored_j = battery.rc_energy_j()
        ledger.copper_loss_j += inv.copper_loss_j
        ledger.inverter_loss_j += inv.conduction_loss_j
        i1 = inv.current_a
        ledger.inductor_stored_j = 0.5 * self._inductance_h * i1 * i1

        # Vehicle.
        if grade_pct != self._grade_pct:
            self._grade_pct = grade_pct
            self._load = vehicle_model.road_load(self.config.vehicle, grade_pct)
        load = self._load
        brake = 0.0 if brake < 0.0 else (1.0 if brake > 1.0 else brake)
        brake_n = brake * self._brake_max_n
        drive_n = self._kt * inv.mean_current_a / rm
        aero_n = self._aero_k * v0 * v0
        if slipping:
            angle0, angle1 = self._step_tyre_slip(v0, drive_n * r, load, brake_n, aero_n,
                                                  grade_pct, h)
            t1 = self.t_s
        else:
            damping_n = 0.0
            if self._damping_n_per_mps > 0.0:
                damping_n = self._damping_n_per_mps * (v0 if v0 >= 0.0 else -v0)
                vs = vehicle_model.advance(v0, drive_n, load.grade_n, load.rolling_n + brake_n,
                                           aero_n + damping_n, self._mass_eq_kg, h,
                                           self._rollback)
            else:
                vs = vehicle_model.advance(v0, drive_n, load.grade_n, load.rolling_n + brake_n,
                                           aero_n, self._mass_eq_kg, h, self._rollback)
            dx = vs.distance_m
            adx = dx if dx >= 0.0 else -dx
            v1 = vs.speed_mps
            if damping_n > 0.0:
                ledger.drivetrain_loss_j += damping_n * adx
            ledger.rolling_j += load.rolling_n * adx
            ledger.brake_j += brake_n * adx
            self.friction_brake_force_n = brake_n if adx > 0.0 else 0.0
            ledger.aero_j += aero_n * adx
            ledger.potential_j += load.grade_n * dx
            ledger.motor_work_j += drive_n * dx
            ledger.kinetic_j = 0.5 * self._mass_eq_kg * v1 * v1

            # State.
            self.steps += 1
            t1 = self.t_s = self.steps * h
            self.speed_mps = v1
            self.distance_m += dx
            self.accel_mps2 = vs.accel_mps2
            angle0 = self.wheel_angle_rad
            angle1 = self.wheel_angle_rad = angle0 + dx / r
            if self._geared:  # the Hall sensors sit on the motor shaft
                angle0 = self.motor_angle_rad
                angle1 = self.motor_angle_rad = angle0 + dx / rm
            else:
                self.motor_angle_rad = angle1
        self.motor_current_a = i1
        self.motor_mean_current_a = inv.mean_current_a
        self.motor_torque_nm = self._kt * inv.mean_current_a  # on the motor shaft
        self.motor_voltage_v = inv.voltage_v
        self.bus_voltage_v = bus_v
        self.battery_voltage_v = pack_v
        self.battery_current_a = bat.current_a
        bus_a = self.bus_current_a = bus_power_w / bus_v if bus_v > 0.0 else 0.0
        self.throttle = throttle
        self.brake = brake

        # Sensors.
        if angle1 != angle0:
            self.hall.advance(t0, h, angle0, angle1)
        self.adc.advance(t0, t1, (bus_a, pack_v, self.supercap_voltage_v,
                                  self.supercap_current_a))

    def _electrical(self, command_a: float, emf_v: float, e_b: float, r_b: float,
                    passive_on: bool, e_s: float, r_s: float, dcdc_a: float, cut_off: bool
                    ) -> tuple[InverterStep, float, float, float, float, float]:
        """The inverter's step and the bus node's solution for one step, the pack's discharge
        FET open (``cut_off``) or closed: (inverter step, efficiency-model loss in W, bus
        voltage, battery current, the forward drop of the body diode that current flows
        through (0 through the closed FET), the DC/DC's bus current).

        With the FET closed the battery is a Thevenin source either way. Open, the pack only
        takes charge, through the FET's body diode (E + drop); the inverter then draws at most
        what the bank can deliver (0 with no bank: no division by a zero conductance), and a
        DC/DC, which regulates against the pack's bus, stops. With nothing else on the bus it
        cannot drive at all: a drive command becomes 0, so the winding's current is brought
        down into the bus (and through the diode into the pack) rather than freewheeling
        on, which the efficiency model's loss would draw on with nothing to supply it.
        """
        if cut_off and not passive_on and command_a > 0.0:
            command_a = 0.0
        if not cut_off:
            conductance = 1.0 / r_b
            source_a = e_b / r_b
            if self.dcdc is not None:
                source_a += dcdc_a
            elif passive_on:
                conductance += 1.0 / r_s
                source_a += e_s / r_s
            node_w = NODE_POWER_MARGIN * source_a * source_a / (4.0 * conductance)
        else:
            dcdc_a = 0.0
            rest_g = 1.0 / r_s if passive_on else 0.0
            rest_a = e_s / r_s if passive_on else 0.0
            node_w = NODE_POWER_MARGIN * rest_a * rest_a / (4.0 * rest_g) if passive_on else 0.0
        limit_w = self._battery_limit_a * self.bus_voltage_v
        if node_w < limit_w:
            limit_w = node_w
        inv = self.inverter.step(self.motor_current_a, command_a, emf_v, self.bus_voltage_v,
                                 limit_w)
        bus_power_w = inv.bus_power_w
        loss_w = 0.0
        if self._eta_loss:
            converted_w = emf_v * inv.mean_current_a  # electrical power turned into torque
            eta = self._eta
            loss_w = converted_w * (1.0 / eta - 1.0) if converted_w > 0.0 else \
                -converted_w * (1.0 - eta)
            bus_power_w += loss_w
        if not cut_off:
            if bus_power_w == 0.0 and not passive_on and dcdc_a == 0.0:
                # no load and the battery alone on the bus: the node sits at its source voltage
                # exactly (the root I_src / G rounds E / R x R off E by an ulp, which drew a
                # 1e-14 A current from nowhere: an idle ride's 100 % balance error)
                bus_v = e_b
            else:
                bus_v = solve_bus_voltage_v(conductance, source_a, bus_power_w)
            return inv, loss_w, bus_v, (e_b - bus_v) / r_b, 0.0, dcdc_a
        if bus_power_w == 0.0 and not passive_on:  # idle: no current, not an ulp's worth
            return inv, loss_w, e_b, 0.0, 0.0, dcdc_a
        e_diode = e_b + self.bms.diode_drop_v  # the bus voltage above which the diode conducts
        bus_v = solve_bus_voltage_v(rest_g + 1.0 / r_b, rest_a + e_diode / r_b, bus_power_w)
        battery_a = (e_diode - bus_v) / r_b
        if battery_a <= 0.0:
            return inv, loss_w, bus_v, battery_a, self.bms.diode_drop_v, dcdc_a
        # The diode blocks: the bank alone carries the bus, or nothing does (the limit held the
        # inverter at zero bus power) and the bus sits at the pack's voltage.
        bus_v = solve_bus_voltage_v(rest_g, rest_a, bus_power_w) if passive_on else e_b
        return inv, loss_w, bus_v, 0.0, 0.0, dcdc_a

    def _step_tyre_slip(self, v0: float, motor_nm: float, load: vehicle_model.RoadLoad,
                        brake_n: float, aero_n: float, grade_pct: float,
                        h: float) -> tuple[float, float]:
        """Front wheel + vehicle over one step under the held motor torque at the wheel.

        Updates the mechanical state and its ledger terms; returns the Hall shaft's angles
        (start, end of the step).
        """
        wheel = self._wheel
        assert wheel is not None
        ledger = self.energy
        r = self._radius_m
        m = self._mass_eq_kg
        w0 = self.front_wheel_speed_radps
        if grade_pct != self._normal_grade:
            self._normal_grade = grade_pct
            vc = self.config.vehicle
            self._normal_n = (vehicle_model.total_mass_kg(vc) * vc.gravity_mps2
                              * math.cos(math.atan(grade_pct / 100.0)))
        weight_n = self._normal_n
        # Static share plus the load transfer of the last step's deceleration.
        fz = self._front_fraction * weight_n - self._transfer_kg * self.accel_mps2
        fz = 0.0 if fz < 0.0 else (weight_n if fz > weight_n else fz)
        damping_nm = self._wheel_damping_nm_per_radps * w0
        drive_nm = motor_nm - damping_nm
        grade_n = load.grade_n
        coulomb_n = load.rolling_n + brake_n + aero_n  # magnitudes opposing the motion

        if v0 > 0.0:
            direction = 1.0
        elif v0 < 0.0:
            direction = -1.0
        else:
            # At rest: the wheel turns against the held vehicle (linearised implicit Euler in
            # w alone) unless its tyre force overcomes the static friction.
            f0 = wheel.force_n(w0, 0.0, fz)
            dw_eps = 1e-6 * max(1.0, abs(w0))
            a = (wheel.force_n(w0 + dw_eps, 0.0, fz) - f0) / dw_eps
            dw = h * (drive_nm - r * f0) / (wheel.inertia_kgm2 + h * r * a)
            fx = (drive_nm - wheel.inertia_kgm2 * dw / h) / r
            active = fx - grade_n
            if active > coulomb_n:
                direction = 1.0
            elif active < -coulomb_n and self._rollback:
                direction = -1.0
            else:
                direction = 0.0
                w1 = w0 + dw
                v1 = dx = 0.0
                dth = 0.5 * (w0 + w1) * h
                scale = 0.0
                slip_j = fx * r * dth
        if direction != 0.0:
            ws = wheel.step(w0, v0, drive_nm, 0.0, fz, grade_n + direction * coulomb_n, h)
            w1 = ws.wheel_speed_radps
            v1 = ws.speed_mps
            fx = ws.tyre_force_n
            dth = ws.angle_rad
            dx = ws.distance_m
            scale = 1.0
            slip_j = ws.slip_loss_j + ws.brake_j  # brake_j: the held residual, ~ rounding
            if v1 * direction < 0.0 and coulomb_n > 0.0:
                # Coulomb friction stops the vehicle inside the step (it never reverses it):
                # end at rest, with the friction force scaled to what that took, so the
                # kinetic-energy change still equals the work done.
                v1 = 0.0
                dx = 0.5 * v0 * h
                resist_n = fx + m * v0 / h  # M (0 - v0) / h = Fx - resist
                scale = (resist_n - grade_n) / (direction * coulomb_n)
                # the contact patch's heat with the distance the vehicle now covers
                slip_j = fx * (r * dth - dx) + ws.brake_j
        adx = dx if dx >= 0.0 else -dx
        ledger.rolling_j += scale * load.rolling_n * adx
        ledger.brake_j += scale * brake_n * adx
        self.friction_brake_force_n = scale * brake_n if adx > 0.0 else 0.0
        ledger.aero_j += scale * aero_n * adx
        ledger.potential_j += grade_n * dx
        ledger.motor_work_j += motor_nm * dth
        ledger.drivetrain_loss_j += damping_nm * dth
        ledger.tyre_slip_j += slip_j
        jw = wheel.inertia_kgm2
        ledger.kinetic_j = 0.5 * m * v1 * v1 + 0.5 * jw * w1 * w1

        self.steps += 1
        self.t_s = self.steps * h
        self.accel_mps2 = (v1 - v0) / h
        self.front_wheel_accel_radps2 = (w1 - w0) / h
        self.speed_mps = v1
        self.front_wheel_speed_radps = w1
        self.distance_m += dx
        self.tyre_force_n = fx
        self.front_normal_n = fz
        angle0 = self.wheel_angle_rad
        angle1 = self.wheel_angle_rad = angle0 + dth
        if self._geared:  # the Hall sensors sit on the motor shaft
            angle0 = self.motor_angle_rad
            angle1 = self.motor_angle_rad = angle0 + dth * (r / self._motor_radius_m)
        else:
            self.motor_angle_rad = angle1
        return angle0, angle1
