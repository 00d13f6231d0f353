"""The ``single_wheel`` plant layout, stepped: the EV and HEV presets' car (REFERENCE 2 and 3).

All wheels lumped into one (Fz = M g, their inertia), on the preset's tyre curve; rolling, aero
and grade forces oppose the motion. A DC machine (``plant.dc_machine``) drives the wheel through
the gear, fed by the ideal ratio-K controller (``plant.boost``: VH = K VL, IH = IL / K, no loss)
from a constant-voltage battery (``plant.battery`` with ``model = "constant_voltage"``; any
other battery model is read as a stiff supply at ``dc_machine.supply_v``). A wheel-torque
demand drives when positive; negative regenerates first, within the machine's current limit,
and the friction brake (``plant.friction_brake``, pressure lag) takes what the machine cannot.

One ``step`` books every joule in a ``Ledger``: the balance closes to rounding.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from . import boost, longitudinal, tyre
from .battery import ConstantVoltageBattery
from .dc_machine import DcMachine
from .friction_brake import FrictionBrake
from .ledger import Ledger
from .wheel import Wheel


class CarStep(NamedTuple):
    speed_mps: float  # end of step
    wheel_speed_radps: float
    distance_m: float  # over the step
    slip: float  # at the start of the step
    motor_current_a: float  # step mean, positive driving
    motor_wheel_torque_nm: float  # the machine's torque at the wheel, positive driving
    friction_torque_nm: float  # held friction brake torque at the wheel (>= 0)
    battery_current_a: float  # positive discharging
    battery_power_w: float  # at the terminals, positive discharging
    soc_pct: float


class SingleWheelCar:
    def __init__(self, tree: Any):
        p = tree.plant
        vc, tc, dc, bc, fb = p.vehicle, p.tyre, p.dc_machine, p.battery, p.friction_brake
        h = self.step_s = p.step_s
        self.tree = tree
        self.mass_kg = vc.mass_kg + vc.rider_mass_kg
        self.gear = p.drivetrain.gear_ratio
        self.boost_max_ratio = p.drivetrain.boost_max_ratio
        self.k_nm_per_a = dc.k_nm_per_a
        self.current_limit_a = dc.current_limit_a
        mu = tyre.curve(tc.model, tc.surface,
                        (tc.pacejka_b, tc.pacejka_c, tc.pacejka_d, tc.pacejka_e)).mu
        self.wheel = Wheel(mu, vc.wheel_radius_m, vc.wheel_inertia_kgm2, self.mass_kg,
                           tc.slip_eps_mps, fb.theta_radps)
        self.brake = FrictionBrake(fb.kc_pa, fb.tau_s, fb.kb_nm_per_pa, fb.theta_radps, h)
        self.brake_full_nm = 1.5 * fb.kc_pa * fb.kb_nm_per_pa
        self.machine = DcMachine(dc.resistance_ohm, dc.inductance_h, dc.kv_vs_per_rad,
                                 dc.k_nm_per_a, h)
        if bc.model == "constant_voltage":
            self.battery = ConstantVoltageBattery(bc.constant_ocv_v, bc.internal_resistance_ohm,
                                                  bc.energy_capacity_wh, bc.initial_soc_pct, h,
                                                  bc.soc_by)
        else:
            self.battery = ConstantVoltageBattery(dc.supply_v, 0.0, bc.energy_capacity_wh,
                                                  bc.initial_soc_pct, h, "energy")
        self.motor_max_wheel_nm = dc.current_limit_a * dc.k_nm_per_a * self.gear
        self.v = vc.initial_speed_mps
        self.w = self.v / vc.wheel_radius_m
        self.w_prev = self.w
        self.ledger = Ledger()
        self.ledger.start(self.kinetic_j())

    def kinetic_j(self) -> float:
        return 0.5 * self.mass_kg * self.v ** 2 + 0.5 * self.wheel.inertia_kgm2 * self.w ** 2

    def step(self, wheel_demand_nm: float, grade_pct: float = 0.0,
             friction_demand_nm: float = -1.0) -> CarStep:
        """Hold a wheel-torque demand for one step: positive drives, negative brakes (the
        machine first, within its limit; the friction brake gets the rest unless
        ``friction_demand_nm`` >= 0 says what it gets)."""
        p = self.tree.plant
        vc, ax = p.vehicle, p.axles
        h, m, gear, led = self.step_s, self.mass_kg, self.gear, self.ledger
        motor_wheel_nm = max(-self.motor_max_wheel_nm, min(self.motor_max_wheel_nm, wheel_demand_nm))
        if friction_demand_nm < 0.0:
            friction_demand_nm = max(0.0, -wheel_demand_nm - self.motor_max_wheel_nm)
        w_m = gear * (self.w + 0.5 * (self.w - self.w_prev))
        volts = self.machine.voltage_for_current(motor_wheel_nm / (gear * self.k_nm_per_a), w_m)
        k_ratio = boost.ratio_for(volts, self.battery.ocv_v, self.boost_max_ratio)
        volts = k_ratio * self.battery.ocv_v
        e0 = self.machine.magnetic_energy_j()
        mot = self.machine.step(volts, w_m)
        capacity = self.brake.step(friction_demand_nm / self.brake_full_nm)
        g = vc.gravity_mps2
        climb_n = longitudinal.grade_n(m, g, grade_pct)
        resist = ((longitudinal.rolling_n(m, vc.rolling_resistance, g, grade_pct)
                   if self.v > 0.01 else 0.0)
                  + longitudinal.aero_n(self.v, vc.air_density_kgpm3, ax.drag_coefficient,
                                        ax.frontal_area_m2)
                  + climb_n)
        st = self.wheel.step(self.w, self.v, mot.torque_nm * gear, capacity, m * g, resist, h)
        self.w_prev = self.w
        self.w, self.v = st.wheel_speed_radps, st.speed_mps
        power_w = mot.terminal_j / h  # the ideal controller passes it to the battery unchanged
        bat = self.battery.step(self.battery.current_for_power_a(power_w))
        led.add("battery", bat.chemical_j)
        led.add("battery_loss", bat.loss_j)
        led.add("stored", self.machine.magnetic_energy_j() - e0)
        led.add("motor_copper", mot.copper_loss_j)
        led.add("gap_electromechanical", mot.emf_j - mot.torque_nm * gear * st.angle_rad)
        led.add("gap_battery_terminal", bat.terminal_j - mot.terminal_j)
        led.add("friction_brake", st.brake_j)
        led.add("tyre_slip", st.slip_loss_j)
        led.add("potential", climb_n * st.distance_m)
        led.add("rolling_and_aero", st.resist_j - climb_n * st.distance_m)
        led.kinetic_j = self.kinetic_j()
        return CarStep(self.v, self.w, st.distance_m, st.slip, mot.mean_current_a,
                       mot.torque_nm * gear, st.brake_torque_nm, bat.current_a, bat.terminal_j / h,
                       self.battery.soc_frac * 100.0)
