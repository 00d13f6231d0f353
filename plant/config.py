"""The plant's parameter tree: nested records with the `m365-bench` defaults, and their docs.

Every leaf is an int, float, bool or str (tables are tuples of floats), so the harness can set any
of them by dotted name (``plant.vehicle.mass_kg=90``) and type-check it against the annotation.
``DOCS`` maps each dotted path relative to ``PlantConfig`` to (unit, meaning).
"""

from __future__ import annotations

import math
from typing import Any, Iterator, NamedTuple


class VehicleConfig(NamedTuple):
    mass_kg: float = 14.0
    rider_mass_kg: float = 75.0
    wheel_radius_m: float = 0.109
    wheel_inertia_kgm2: float = 0.05
    rolling_resistance: float = 0.015
    drag_area_m2: float = 0.6
    air_density_kgpm3: float = 1.2
    gravity_mps2: float = 9.81
    initial_speed_mps: float = 0.0
    allow_rollback: bool = False


class MotorConfig(NamedTuple):
    back_emf_constant_vspr: float = 0.5
    torque_constant_nmpa: float = 0.5
    resistance_ohm: float = 0.3
    inductance_h: float = 0.25e-3
    pole_pairs: int = 15


class InverterConfig(NamedTuple):
    phase_current_limit_a: float = 32.0
    battery_current_limit_a: float = 17.0
    conduction_resistance_ohm: float = 0.02
    command_timeout_s: float = 0.01


# 10S Li-ion cell open-circuit voltage at SOC 0, 10, ..., 100 %: 3.20 V (32 V pack) .. 4.20 V (42 V).
CELL_OCV_V = (3.20, 3.46, 3.55, 3.62, 3.68, 3.74, 3.81, 3.89, 3.97, 4.07, 4.20)


class BatteryConfig(NamedTuple):
    series_cells: int = 10
    cell_ocv_v: tuple[float, ...] = CELL_OCV_V
    capacity_ah: float = 4.4
    r0_ohm: float = 0.15
    r1_ohm: float = 0.05
    tau1_s: float = 30.0
    initial_soc_pct: float = 80.0
    model: str = "ecm"
    constant_ocv_v: float = 48.0
    internal_resistance_ohm: float = 0.1
    energy_capacity_wh: float = 5000.0
    soc_by: str = "charge"
    bms_diode_drop_v: float = 0.7
    bms_release_pct: float = 2.0


class BankConfig(NamedTuple):
    enabled: bool = True
    coupling: str = "passive"
    series_cells: int = 20
    cell_capacitance_f: float = 20.0
    cell_rated_voltage_v: float = 2.7
    cell_esr_ohm: float = 0.02
    cell_leakage_resistance_ohm: float = 27000.0
    initial_voltage_v: float = 0.0
    dcdc_efficiency: float = 0.95
    dcdc_current_limit_a: float = 20.0
    dcdc_min_voltage_fraction: float = 0.5


class BrakeConfig(NamedTuple):
    max_force_n: float = 250.0


class SensorConfig(NamedTuple):
    supply_v: float = 5.0
    acs712_zero_v: float = 2.5
    acs712_sensitivity_vpa: float = 0.066
    acs712_noise_v: float = 0.003
    battery_divider_top_ohm: float = 2200.0
    battery_divider_bottom_ohm: float = 256.0
    bank_divider_top_ohm: float = 2200.0
    bank_divider_bottom_ohm: float = 200.0
    adc_full_scale_v: float = 6.144
    adc_full_scale_counts: int = 2048
    adc_data_rate_sps: float = 3300.0
    adc_noise_v: float = 0.0
    hall_edges_per_electrical_rev: int = 6
    esp32_reference_v: float = 3.3
    esp32_full_counts: int = 4095
    handlebar_idle_v: float = 0.8
    handlebar_full_v: float = 4.2
    handlebar_divider_ratio: float = 2.0 / 3.0
    handlebar_noise_v: float = 0.002


class RiderConfig(NamedTuple):
    kp_per_mps: float = 1.0
    ki_per_m: float = 0.5
    dead_zone: float = 0.03
    notice_speed_error_mps: float = 0.139
    settle_speed_error_mps: float = 0.069
    cruise_reaction_s: float = 1.0
    cruise_let_go_s: float = 0.3


class TyreConfig(NamedTuple):
    model: str = "burckhardt"
    surface: str = "dry"
    pacejka_b: float = 10.0
    pacejka_c: float = 1.9
    pacejka_d: float = 1.0
    pacejka_e: float = 0.97
    slip_eps_mps: float = 0.5


class TyreSlipConfig(NamedTuple):
    enabled: bool = False
    surface: str = "dry"
    front_load_fraction: float = 0.4
    cg_height_m: float = 1.0
    wheelbase_m: float = 0.9
    front_wheel_inertia_kgm2: float = 0.05
    slip_eps_mps: float = 0.5


class FrictionBrakeConfig(NamedTuple):
    kc_pa: float = 1.0e7
    tau_s: float = 0.05
    kb_nm_per_pa: float = 1.0e-4
    theta_radps: float = 1.0


class DcMachineConfig(NamedTuple):
    resistance_ohm: float = 0.5
    inductance_h: float = 12e-6
    kv_vs_per_rad: float = 0.2
    k_nm_per_a: float = 0.2
    supply_v: float = 400.0
    current_limit_a: float = 200.0


class DrivetrainConfig(NamedTuple):
    gear_ratio: float = 1.0
    damping_nm_per_radps: float = 0.0
    max_torque_nm: float = 0.0
    max_power_w: float = 0.0
    motor_efficiency: float = 1.0
    boost_max_ratio: float = 1.0


class AxlesConfig(NamedTuple):
    cg_to_front_m: float = 1.34
    cg_to_rear_m: float = 1.04
    cg_height_m: float = 0.6
    track_m: float = 1.34
    drag_coefficient: float = 0.3
    frontal_area_m2: float = 2.0


class StudyConfig(NamedTuple):
    speed_kp_nm_per_mps: float = 400.0
    speed_ki_nm_per_m: float = 40.0
    brake_delay_s: float = 0.2
    target_slip: float = 0.1
    slip_kp_nm: float = 2000.0
    slip_ki_nm_per_s: float = 20000.0
    brake_torque_max_nm: float = 3000.0
    coast_mode: str = "HIGH"
    coast_low_decel_mps2: float = 0.5
    coast_high_decel_mps2: float = 1.0
    hydraulic_front_ratio: float = 0.692
    cycle_speed_scale: float = 1.0
    reference_ramp_s: float = 3.0
    brake_slip_control: bool = False


class PlantConfig(NamedTuple):
    step_s: float = 0.001
    layout: str = "scooter"
    vehicle: VehicleConfig = VehicleConfig()
    motor: MotorConfig = MotorConfig()
    inverter: InverterConfig = InverterConfig()
    battery: BatteryConfig = BatteryConfig()
    bank: BankConfig = BankConfig()
    brake: BrakeConfig = BrakeConfig()
    sensors: SensorConfig = SensorConfig()
    rider: RiderConfig = RiderConfig()
    tyre: TyreConfig = TyreConfig()
    friction_brake: FrictionBrakeConfig = FrictionBrakeConfig()
    dc_machine: DcMachineConfig = DcMachineConfig()
    drivetrain: DrivetrainConfig = DrivetrainConfig()
    axles: AxlesConfig = AxlesConfig()
    study: StudyConfig = StudyConfig()
    tyre_slip: TyreSlipConfig = TyreSlipConfig()


COUPLINGS = ("passive", "dcdc")
LAYOUTS = ("scooter", "single_wheel", "two_axle")
#: Sections no scooter-layout ride or study reads: the study layouts' parts (the go-kart's
#: study equations read the same parameters as its CAN path: firmware.coast_fraction, ...).
SCOOTER_UNUSED = ("tyre", "friction_brake", "dc_machine", "axles", "study")
#: Single parameters of sections a scooter-layout ride reads that it still never reads (dotted
#: below ``plant.`` -> whose they are): its motor's torque comes from the firmware's current
#: command through the motor model, never from a plant-side envelope.
SCOOTER_UNUSED_FIELDS = {
    "drivetrain.max_torque_nm": "the two_axle car's motor envelope and the go-kart study "
                                "equations' T_max in `regen-hil reproduce`; a scooter-layout "
                                "ride's torque envelope is the firmware's "
                                "firmware.motor_max_torque_nm",
    "drivetrain.boost_max_ratio": "the single_wheel layout's DC-machine controller ratio K",
}
#: Sections a study-layout ride never reads: the scooter's parts (its motor, inverter, bank,
#: sensors and rider), and for the rigid-wheeled two_axle also the wheel, tyre and DC machine.
STUDY_UNUSED = {
    "single_wheel": ("motor", "inverter", "bank", "brake", "sensors", "rider", "tyre_slip"),
    "two_axle": ("motor", "inverter", "bank", "brake", "sensors", "rider", "tyre_slip", "tyre",
                 "friction_brake", "dc_machine"),
}
_CURVE_I = ("the two_axle car's axle geometry for curve I: the single_wheel car lumps its wheels "
            "into one, Fz = M g")
_NO_RIDE = "the track width: no layout's ride reads it"
_TWO_AXLE_BATTERY = ("its battery is always a stiff constant-voltage source: plant.battery."
                     "constant_ocv_v, SOC by energy over energy_capacity_wh, whatever the model")
_BMS = ("the scooter layout's BMS: a study car keeps its battery within 0..100 % itself, with no "
        "FET or diode")
_SLIP_CONTROL = "the single_wheel HEV study's slip control: the two_axle car's wheels are rigid"
_SPEED_LOOP = ("the single_wheel EV study's PI speed loop: the two_axle car's driver follows a "
               "profile by the force its trace needs")
#: Single parameters inside sections a study layout reads that its ride still never reads,
#: whatever else is set (dotted below ``plant.`` -> whose they are). What a ride reads only
#: under a condition (the battery or tyre model, study.brake_slip_control, study.coast_mode,
#: a profile or a [[phase]] ride) is ``hil.scenario._unread``'s to judge on the final tree.
STUDY_UNUSED_FIELDS: dict[str, dict[str, str]] = {
    "single_wheel": {
        "axles.cg_to_front_m": _CURVE_I,
        "axles.cg_to_rear_m": _CURVE_I,
        "axles.cg_height_m": _CURVE_I,
        "axles.track_m": _NO_RIDE,
        "drivetrain.damping_nm_per_radps": "the scooter layout's motor-shaft damping",
        "drivetrain.max_torque_nm": "the two_axle car's motor envelope: the DC machine's limit "
                                    "is plant.dc_machine.current_limit_a",
        "drivetrain.max_power_w": "the two_axle car's and the scooter's motor envelope: the DC "
                                  "machine's limit is plant.dc_machine.current_limit_a",
        "drivetrain.motor_efficiency": "the two_axle car's and the scooter's motor loss: the DC "
                                       "machine's loss is its plant.dc_machine.resistance_ohm",
        "study.coast_mode": "the two_axle AWD study's coast regeneration",
        "study.coast_low_decel_mps2": "the two_axle AWD study's coast regeneration",
        "study.coast_high_decel_mps2": "the two_axle AWD study's coast regeneration",
        "study.hydraulic_front_ratio": "the two_axle AWD study's front/rear friction split",
        "battery.bms_diode_drop_v": _BMS,
        "battery.bms_release_pct": _BMS,
    },
    "two_axle": {
        "vehicle.wheel_inertia_kgm2": "the single_wheel layout's: the two_axle car's wheels are "
                                      "rigid, the car a point mass",
        "axles.track_m": _NO_RIDE,
        "battery.model": _TWO_AXLE_BATTERY,
        "battery.internal_resistance_ohm": _TWO_AXLE_BATTERY,
        "battery.soc_by": _TWO_AXLE_BATTERY,
        "drivetrain.damping_nm_per_radps": "the scooter layout's motor-shaft damping",
        "drivetrain.boost_max_ratio": "the single_wheel layout's DC-machine controller ratio K",
        "study.speed_kp_nm_per_mps": _SPEED_LOOP,
        "study.speed_ki_nm_per_m": _SPEED_LOOP,
        "study.target_slip": _SLIP_CONTROL,
        "study.slip_kp_nm": _SLIP_CONTROL,
        "study.slip_ki_nm_per_s": _SLIP_CONTROL,
        "study.brake_slip_control": _SLIP_CONTROL,
        "battery.bms_diode_drop_v": _BMS,
        "battery.bms_release_pct": _BMS,
    },
}
#: The single_wheel layout's slip controller and speed loop (``hil.studies.phase_ride``,
#: ``profile_ride``): the first is read only by a [[phase]] ride with study.brake_slip_control,
#: the second only by a profile ride.
SLIP_CONTROL_FIELDS = ("target_slip", "slip_kp_nm", "slip_ki_nm_per_s")
SPEED_LOOP_FIELDS = ("speed_kp_nm_per_mps", "speed_ki_nm_per_m")
#: plant.study parameters only ``regen-hil reproduce``'s own cases read (the HEV study's
#: braking schedule, the EV study's reference and cycle scaling); a sil ride (its [[phase]]
#: levers, or a profile fitted by the scenario's cycle_fit) does not.
REPRODUCE_ONLY = ("brake_delay_s", "brake_torque_max_nm", "cycle_speed_scale", "reference_ramp_s")
#: Each battery model's own parameters (``initial_soc_pct`` and ``model`` are both's); the study
#: layouts never read the ecm pack's: single_wheel reads the constant-voltage source's with
#: ``model = "constant_voltage"``, else a stiff supply at dc_machine.supply_v stands in for the
#: pack; two_axle's is always a stiff supply at constant_ocv_v (``STUDY_UNUSED_FIELDS``).
BATTERY_FIELDS = {
    "ecm": ("series_cells", "cell_ocv_v", "capacity_ah", "r0_ohm", "r1_ohm", "tau1_s"),
    "constant_voltage": ("constant_ocv_v", "internal_resistance_ohm", "energy_capacity_wh",
                         "soc_by"),
}
BATTERY_MODELS = ("ecm", "constant_voltage")
TYRE_MODELS = ("burckhardt", "hev", "pacejka")
BURCKHARDT_SURFACES = ("dry", "wet", "snow", "ice")  # plant.tyre.BURCKHARDT's keys
HEV_SURFACES = ("dry", "wet", "dry-usual")  # plant.tyre.HEV_ABC's keys

DOCS: dict[str, tuple[str, str]] = {
    "step_s": ("s", "fixed plant integration step"),
    "vehicle.mass_kg": ("kg", "vehicle mass without the rider"),
    "vehicle.rider_mass_kg": ("kg", "rider mass"),
    "vehicle.wheel_radius_m": ("m", "effective rolling radius of the driven wheel"),
    "vehicle.wheel_inertia_kgm2": ("kg m^2", "rotating inertia on the wheel axle (hub rotor + tyres)"),
    "vehicle.rolling_resistance": ("1", "rolling resistance coefficient (force / normal load)"),
    "vehicle.drag_area_m2": ("m^2", "aerodynamic drag area Cd*A of vehicle and rider"),
    "vehicle.air_density_kgpm3": ("kg/m^3", "air density"),
    "vehicle.gravity_mps2": ("m/s^2", "gravitational acceleration"),
    "vehicle.initial_speed_mps": ("m/s", "speed at t = 0"),
    "vehicle.allow_rollback": ("bool", "if false the speed never goes below zero (rider's foot)"),
    "motor.back_emf_constant_vspr": ("V s/rad", "DC-equivalent back-EMF constant Ke (wheel rad/s)"),
    "motor.torque_constant_nmpa": ("N m/A", "DC-equivalent torque constant Kt"),
    "motor.resistance_ohm": ("ohm", "DC-equivalent winding resistance R"),
    "motor.inductance_h": ("H", "DC-equivalent winding inductance L"),
    "motor.pole_pairs": ("1", "hub motor pole pairs (electrical revs per wheel rev)"),
    "inverter.phase_current_limit_a": ("A", "motor (phase, DC-equivalent) current limit, both signs"),
    "inverter.battery_current_limit_a": ("A", "bus-side current limit while driving"),
    "inverter.conduction_resistance_ohm": ("ohm", "inverter conduction loss resistance in the motor path"),
    "inverter.command_timeout_s": ("s", "real time: with no ESC_CMD for this long the inverter "
                                   "applies zero current (motor and bank) until the next one"),
    "battery.series_cells": ("1", "cells in series"),
    "battery.cell_ocv_v": ("V", "table: cell open-circuit voltage at SOC evenly spaced 0..100 %"),
    "battery.capacity_ah": ("A h", "capacity for coulomb counting"),
    "battery.r0_ohm": ("ohm", "pack series resistance R0"),
    "battery.r1_ohm": ("ohm", "pack RC pair resistance R1"),
    "battery.tau1_s": ("s", "pack RC pair time constant R1*C1"),
    "battery.initial_soc_pct": ("%", "state of charge at t = 0"),
    "battery.bms_diode_drop_v": ("V", "the scooter layout's BMS (either pack): forward drop of "
                                      "the open discharge FET's body diode, through which an "
                                      "empty pack still takes charge"),
    "battery.bms_release_pct": ("%", "the scooter layout's BMS: its discharge FET opens at 0 % "
                                     "SOC and closes again at this SOC (regen is never blocked: the "
                                     "stock BMS opens only the charger path)"),
    "bank.enabled": ("bool", "fit the supercapacitor bank at all (false = stock m365)"),
    "bank.coupling": ("str", "'passive' (parallel through the switch) or 'dcdc' (ideal converter)"),
    "bank.series_cells": ("1", "supercapacitor cells in series"),
    "bank.cell_capacitance_f": ("F", "capacitance of one cell"),
    "bank.cell_rated_voltage_v": ("V", "rated voltage of one cell"),
    "bank.cell_esr_ohm": ("ohm", "equivalent series resistance of one cell"),
    "bank.cell_leakage_resistance_ohm": ("ohm", "self-discharge (parallel) resistance of one cell"),
    "bank.initial_voltage_v": ("V", "bank voltage at t = 0; 0 means the battery's initial OCV"),
    "bank.dcdc_efficiency": ("1", "DC/DC efficiency, applied in both directions"),
    "bank.dcdc_current_limit_a": ("A", "DC/DC bus-side current limit, both signs"),
    "bank.dcdc_min_voltage_fraction": ("1", "DC/DC stops discharging below this fraction of rated"),
    "brake.max_force_n": ("N", "rear mechanical brake force at full lever"),
    "sensors.supply_v": ("V", "5 V rail: ACS712 supply (ratiometric) and ADS1015 VDD"),
    "sensors.acs712_zero_v": ("V", "ACS712 output at zero current with a 5 V supply"),
    "sensors.acs712_sensitivity_vpa": ("V/A", "ACS712 sensitivity at 5 V (0.066 = 30 A part)"),
    "sensors.acs712_noise_v": ("V", "ACS712 output noise, standard deviation"),
    "sensors.battery_divider_top_ohm": ("ohm", "battery voltage divider, upper resistor"),
    "sensors.battery_divider_bottom_ohm": ("ohm", "battery voltage divider, lower resistor"),
    "sensors.bank_divider_top_ohm": ("ohm", "bank voltage divider, upper resistor"),
    "sensors.bank_divider_bottom_ohm": ("ohm", "bank voltage divider, lower resistor"),
    "sensors.adc_full_scale_v": ("V", "ADS1015 programmable full scale (FSR)"),
    "sensors.adc_full_scale_counts": ("counts", "ADS1015 counts at full scale (single-ended max + 1)"),
    "sensors.adc_data_rate_sps": ("1/s", "ADS1015 conversions per second, shared by 4 channels"),
    "sensors.adc_noise_v": ("V", "ADS1015 input-referred noise, standard deviation"),
    "sensors.hall_edges_per_electrical_rev": ("1", "Hall edges per electrical revolution"),
    "sensors.esp32_reference_v": ("V", "ESP32 ADC full-scale voltage"),
    "sensors.esp32_full_counts": ("counts", "ESP32 ADC counts at full scale"),
    "sensors.handlebar_idle_v": ("V", "throttle/brake Hall output at rest"),
    "sensors.handlebar_full_v": ("V", "throttle/brake Hall output fully on"),
    "sensors.handlebar_divider_ratio": ("1", "divider between the handlebar Hall and the ESP32 ADC"),
    "sensors.handlebar_noise_v": ("V", "handlebar signal noise at the ESP32 pin, standard deviation"),
    "rider.kp_per_mps": ("1/(m/s)", "speed-following rider: proportional gain"),
    "rider.ki_per_m": ("1/m", "speed-following rider: integral gain (per m/s per s)"),
    "rider.dead_zone": ("1", "rider output dead zone between throttle and brake"),
    "rider.notice_speed_error_mps": ("m/s", "speed-following rider: a speed error beyond this "
                                            "is noticed and corrected; smaller ones are not, the "
                                            "levers are held (0.139 m/s: 0.5 km/h, the "
                                            "rounding of a dashboard showing whole km/h)"),
    "rider.settle_speed_error_mps": ("m/s", "speed-following rider: a correction ends once the "
                                            "error is back to this (0.069 m/s, half the notice "
                                            "threshold: the speed looks right again), or past "
                                            "the target; at most notice_speed_error_mps"),
    "rider.cruise_reaction_s": ("s", "speed-following rider: held this long by cruise control "
                                     "below a speed it wants, it lets go of the throttle and "
                                     "twists it again (which releases cruise)"),
    "rider.cruise_let_go_s": ("s", "speed-following rider: how long it lets go of the throttle "
                                   "to leave cruise (the firmware must read it closed: its "
                                   "RIDER_INPUT cycle times the throttle filter, 30 ms)"),
    "layout": ("str", "which plant rides: 'scooter' (plant.scooter, one driven wheel, optional "
                      "gear; run, sil, sweep, node); 'single_wheel', 'two_axle': the studies' cars "
                      "(sil [[phase]] rides and reproduce; no CAN nodes)"),
    "battery.model": ("str", "'ecm' (OCV table, R0, RC pair) or 'constant_voltage' (V_oc behind R_int)"),
    "battery.constant_ocv_v": ("V", "constant_voltage model: open-circuit voltage"),
    "battery.internal_resistance_ohm": ("ohm", "constant_voltage model: internal resistance"),
    "battery.energy_capacity_wh": ("W h", "constant_voltage model: energy capacity"),
    "battery.soc_by": ("str", "constant_voltage model: SOC by 'energy' (I V_oc) or 'charge' (I)"),
    "tyre.model": ("str", "'burckhardt' (c1,c2,c3 sets), 'hev' (the HEV study's a,b,c form) or 'pacejka' (study layouts)"),
    "tyre.surface": ("str", "dry, wet, snow, ice (burckhardt); dry, wet, dry-usual (hev) (study layouts)"),
    "tyre.pacejka_b": ("1", "magic formula stiffness factor B (study layouts)"),
    "tyre.pacejka_c": ("1", "magic formula shape factor C (study layouts)"),
    "tyre.pacejka_d": ("1", "magic formula peak factor D (peak mu) (study layouts)"),
    "tyre.pacejka_e": ("1", "magic formula curvature factor E (study layouts)"),
    "tyre.slip_eps_mps": ("m/s", "slip denominator floor max(|v|, |w r|, eps) near standstill (study layouts)"),
    "friction_brake.kc_pa": ("Pa", "brake pressure gain Kc: steady pressure 1.5 Kc at full command (study layouts)"),
    "friction_brake.tau_s": ("s", "brake pressure lag time constant tau (study layouts)"),
    "friction_brake.kb_nm_per_pa": ("N m/Pa", "brake torque per pressure Kb (all wheels together) (study layouts)"),
    "friction_brake.theta_radps": ("rad/s", "wheel speed below which brake torque fades: min(1, w/theta) (study layouts)"),
    "dc_machine.resistance_ohm": ("ohm", "armature resistance R (study layouts)"),
    "dc_machine.inductance_h": ("H", "armature inductance L (study layouts)"),
    "dc_machine.kv_vs_per_rad": ("V s/rad", "back-EMF constant Kv (motor shaft) (study layouts)"),
    "dc_machine.k_nm_per_a": ("N m/A", "torque constant k (motor shaft) (study layouts)"),
    "dc_machine.supply_v": ("V", "supply voltage on the machine side of the controller (study layouts)"),
    "dc_machine.current_limit_a": ("A", "armature current limit, both signs: the machine's only limit, no power or rated limit (ev-speed-pi: 2000 A = V / R, not its 5 kW rating) (study layouts)"),
    "drivetrain.gear_ratio": ("1", "motor revolutions per wheel revolution"),
    "drivetrain.damping_nm_per_radps": ("N m s/rad", "motor-side viscous loss b (T_loss = b w)"),
    "drivetrain.max_torque_nm": ("N m", "motor torque limit (0 = not used)"),
    "drivetrain.max_power_w": ("W", "motor power limit: T_max(w) = min(T_max, P_max / w) (0 = not used)"),
    "drivetrain.motor_efficiency": ("1", "motor efficiency: P_loss = T w / eta - T w driving"),
    "drivetrain.boost_max_ratio": ("1", "ideal controller ratio K limit (VH = K VL)"),
    "axles.cg_to_front_m": ("m", "CG behind the front axle (a, lf) (study layouts)"),
    "axles.cg_to_rear_m": ("m", "CG ahead of the rear axle (b, lr) (study layouts)"),
    "axles.cg_height_m": ("m", "CG height h (study layouts)"),
    "axles.track_m": ("m", "track width (study layouts)"),
    "axles.drag_coefficient": ("1", "aerodynamic drag coefficient Cd (study layouts)"),
    "axles.frontal_area_m2": ("m^2", "frontal area A (study layouts)"),
    "study.speed_kp_nm_per_mps": ("N m/(m/s)", "EV speed PI: proportional gain (wheel torque)"),
    "study.speed_ki_nm_per_m": ("N m/m", "EV speed PI: integral gain (wheel torque per m/s per s)"),
    "study.brake_delay_s": ("s", "HEV braking: driver reaction before the brake is applied"),
    "study.target_slip": ("1", "HEV slip control: target braking slip"),
    "study.slip_kp_nm": ("N m", "HEV slip PI: proportional gain (brake torque per unit slip)"),
    "study.slip_ki_nm_per_s": ("N m/s", "HEV slip PI: integral gain"),
    "study.brake_torque_max_nm": ("N m", "HEV: brake torque request (and limit) at the wheel"),
    "study.coast_mode": ("str", "AWD coast regeneration mode with the pedal released: LOW or HIGH"),
    "study.coast_low_decel_mps2": ("m/s^2", "AWD LOW coast deceleration"),
    "study.coast_high_decel_mps2": ("m/s^2", "AWD HIGH coast deceleration"),
    "study.hydraulic_front_ratio": ("1", "AWD hydraulic front/rear friction ratio beta"),
    "study.cycle_speed_scale": ("1", "drive cycles are scaled by this before running (1 = as published)"),
    "study.reference_ramp_s": ("s", "EV constant-speed runs: the reference rises 0 -> set speed over this time"),
    "study.brake_slip_control": ("bool", "phase rides on a single_wheel plant: the brake pedal's torque passes through the firmware's PI slip controller (HEV)"),
    "tyre_slip.enabled": ("bool", "scooter: the front (driven) wheel's speed is its own state, coupled "
                          "to the vehicle through a Burckhardt tyre force (false = wheel rolls "
                          "without slip, lumped into the vehicle)"),
    "tyre_slip.surface": ("str", "scooter front tyre's road: dry, wet, snow or ice (Burckhardt sets)"),
    "tyre_slip.front_load_fraction": ("1", "static share of the weight on the front wheel"),
    "tyre_slip.cg_height_m": ("m", "CG height of scooter + rider (load transfer m a h / L); 0 = none"),
    "tyre_slip.wheelbase_m": ("m", "wheelbase L (load transfer m a h / L)"),
    "tyre_slip.front_wheel_inertia_kgm2": ("kg m^2", "front wheel's own inertia (hub rotor + tyre), "
                                           "taken out of vehicle.wheel_inertia_kgm2"),
    "tyre_slip.slip_eps_mps": ("m/s", "front slip denominator floor max(|v|, |w r|, eps)"),
}


def total_mass_kg(vehicle: VehicleConfig) -> float:
    return vehicle.mass_kg + vehicle.rider_mass_kg


#: Plant numbers that may be negative (Pacejka's curvature factor E); every other is a mass,
#: length, resistance, capacity, limit, gain, rate or coefficient, and >= 0.
SIGNED = frozenset({"tyre.pacejka_e"})


#: The single_wheel layout's step as a share of its wheel's electromechanical time constant
#: J R / (k G)^2 at most: the machine's back-EMF on the wheel is stepped explicitly, and a
#: wheel spinning up or at the top speed on a longer step left a gap between the machine's
#: electrical and mechanical energy (0.13 % at 0.3 of it, 0.47 % at 0.72; beyond 1 the wheel
#: oscillated, 26 % and more); the presets' is 0.08 (EV) and 0.02 (HEV).
WHEEL_TAU_STEPS = 0.2


def _at_most_3g(limit: float) -> str:
    """``limit`` (> 0) rounded down to 3 significant figures, as text: a value the limit
    accepts (``:.3g`` rounds to nearest, and 0.01248 printed as 0.0125, which it refuses)."""
    text = f"{limit:.3g}"
    if float(text) <= limit:
        return text
    unit = 10.0 ** (math.floor(math.log10(limit)) - 2)
    for k in (0, 1, 2):  # the digit below, once the text's rounding is accounted for
        text = f"{(math.floor(limit / unit) - k) * unit:.3g}"
        if float(text) <= limit:
            return text
    return f"{limit:.6g}"


def _require_step_resolves(step_s: float, tau_s: float, what: str, after: str = "") -> None:
    """ValueError unless the plant step resolves the time constant ``tau_s`` (at most
    WHEEL_TAU_STEPS of it): ``what`` says whose it is, up to its value, ``after`` follows it."""
    if step_s > WHEEL_TAU_STEPS * tau_s:
        raise ValueError(
            f"plant.step_s {step_s:g} s is too long for {what}{tau_s:.3g} s{after}; use "
            f"plant.step_s at most {_at_most_3g(WHEEL_TAU_STEPS * tau_s)} s "
            f"({WHEEL_TAU_STEPS:g} x the time constant)")


def _numbers(record: Any, prefix: str = "") -> Iterator[tuple[str, float]]:
    """(dotted name below plant., value) of every number in the record, tuples' items too."""
    for field in record._fields:
        value = getattr(record, field)
        name = f"{prefix}{field}"
        if hasattr(value, "_fields"):
            yield from _numbers(value, name + ".")
        elif isinstance(value, tuple):
            yield from ((name, v) for v in value if isinstance(v, (int, float)))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield name, value


def validate(config: PlantConfig) -> None:
    """Cross-field checks; raises ValueError naming the parameter."""
    if config.step_s <= 0.0:
        raise ValueError(f"plant.step_s must be > 0, got {config.step_s}")
    if config.inverter.command_timeout_s <= 0.0:
        raise ValueError("plant.inverter.command_timeout_s must be > 0, got "
                         f"{config.inverter.command_timeout_s}")
    if config.bank.coupling not in COUPLINGS:
        raise ValueError(f"plant.bank.coupling must be one of {', '.join(COUPLINGS)}, "
                         f"got {config.bank.coupling!r}")
    if len(config.battery.cell_ocv_v) < 2:
        raise ValueError("plant.battery.cell_ocv_v needs at least 2 points")
    table = config.battery.cell_ocv_v
    # The firmware's cell_ocv_mv rule (firmware/config.py; the plant may not import it): a flat
    # table has no SOC to read from its voltage, and a pack that never changes voltage.
    if any(b < a for a, b in zip(table, table[1:])) or table[-1] <= table[0]:
        raise ValueError("plant.battery.cell_ocv_v must not decrease with SOC, and rise from "
                         "its first point to its last")
    if config.layout not in LAYOUTS:
        raise ValueError(f"plant.layout must be one of {', '.join(LAYOUTS)}, got {config.layout!r}")
    if config.battery.model not in BATTERY_MODELS:
        raise ValueError(f"plant.battery.model must be one of {', '.join(BATTERY_MODELS)}, "
                         f"got {config.battery.model!r}")
    if config.battery.soc_by not in ("energy", "charge"):
        raise ValueError(f"plant.battery.soc_by must be energy or charge, got {config.battery.soc_by!r}")
    if config.tyre.model not in TYRE_MODELS:
        raise ValueError(f"plant.tyre.model must be one of {', '.join(TYRE_MODELS)}, "
                         f"got {config.tyre.model!r}")
    surfaces = {"burckhardt": BURCKHARDT_SURFACES, "hev": HEV_SURFACES}.get(config.tyre.model)
    if surfaces is not None and config.tyre.surface not in surfaces:
        raise ValueError(f"plant.tyre.surface must be one of {', '.join(surfaces)} for the "
                         f"{config.tyre.model} model, got {config.tyre.surface!r}")
    if config.study.coast_mode not in ("LOW", "HIGH"):
        raise ValueError(f"plant.study.coast_mode must be LOW or HIGH, got {config.study.coast_mode!r}")
    if config.drivetrain.gear_ratio <= 0.0:
        raise ValueError(f"plant.drivetrain.gear_ratio must be > 0, got {config.drivetrain.gear_ratio}")
    ts = config.tyre_slip
    if ts.surface not in BURCKHARDT_SURFACES:
        raise ValueError(f"plant.tyre_slip.surface must be one of {', '.join(BURCKHARDT_SURFACES)}, "
                         f"got {ts.surface!r}")
    if not 0.0 <= ts.front_load_fraction <= 1.0:
        raise ValueError(f"plant.tyre_slip.front_load_fraction must be in 0..1, "
                         f"got {ts.front_load_fraction}")
    if ts.enabled:
        if ts.cg_height_m < 0.0 or ts.wheelbase_m <= 0.0:
            raise ValueError("plant.tyre_slip.cg_height_m must be >= 0 and wheelbase_m > 0")
        if not 0.0 < ts.front_wheel_inertia_kgm2 <= config.vehicle.wheel_inertia_kgm2:
            raise ValueError("plant.tyre_slip.front_wheel_inertia_kgm2 must be > 0 and at most "
                             f"plant.vehicle.wheel_inertia_kgm2, got {ts.front_wheel_inertia_kgm2}")
        if ts.slip_eps_mps <= 0.0:
            raise ValueError(f"plant.tyre_slip.slip_eps_mps must be > 0, got {ts.slip_eps_mps}")
    positive = {
        "vehicle.mass_kg": config.vehicle.mass_kg,
        "vehicle.wheel_radius_m": config.vehicle.wheel_radius_m,
        "motor.resistance_ohm": config.motor.resistance_ohm,
        "battery.capacity_ah": config.battery.capacity_ah,
        "battery.r0_ohm": config.battery.r0_ohm,
        "bank.cell_capacitance_f": config.bank.cell_capacitance_f,
        "bank.cell_rated_voltage_v": config.bank.cell_rated_voltage_v,
        "bank.cell_esr_ohm": config.bank.cell_esr_ohm,
        "bank.dcdc_efficiency": config.bank.dcdc_efficiency,
        "sensors.adc_data_rate_sps": config.sensors.adc_data_rate_sps,
    }
    # The study plants' parts: each divides by its value (0 was a ZeroDivisionError mid-ride).
    positive.update({
        "battery.constant_ocv_v": config.battery.constant_ocv_v,
        "battery.energy_capacity_wh": config.battery.energy_capacity_wh,
        "tyre.slip_eps_mps": config.tyre.slip_eps_mps,
        "friction_brake.kc_pa": config.friction_brake.kc_pa,
        "friction_brake.kb_nm_per_pa": config.friction_brake.kb_nm_per_pa,
        "friction_brake.theta_radps": config.friction_brake.theta_radps,
        "dc_machine.resistance_ohm": config.dc_machine.resistance_ohm,
        "dc_machine.k_nm_per_a": config.dc_machine.k_nm_per_a,
        "dc_machine.kv_vs_per_rad": config.dc_machine.kv_vs_per_rad,
        "dc_machine.supply_v": config.dc_machine.supply_v,
        "drivetrain.motor_efficiency": config.drivetrain.motor_efficiency,
        # and the scooter's: 0 divided by zero too (a 0 ohm leakage is a shorted bank)
        "bank.cell_leakage_resistance_ohm": config.bank.cell_leakage_resistance_ohm,
        "sensors.adc_full_scale_v": config.sensors.adc_full_scale_v,
        "sensors.esp32_reference_v": config.sensors.esp32_reference_v,
    })
    positive.update({"battery.series_cells": config.battery.series_cells,
                     "bank.series_cells": config.bank.series_cells,
                     "motor.pole_pairs": config.motor.pole_pairs})
    for name, value in positive.items():
        if value <= 0.0:
            raise ValueError(f"plant.{name} must be > 0, got {value}")
    not_negative = {
        "vehicle.rider_mass_kg": config.vehicle.rider_mass_kg,
        "vehicle.initial_speed_mps": config.vehicle.initial_speed_mps,
        "bank.initial_voltage_v": config.bank.initial_voltage_v,
        "motor.inductance_h": config.motor.inductance_h,
        "battery.r1_ohm": config.battery.r1_ohm,
        "battery.internal_resistance_ohm": config.battery.internal_resistance_ohm,
        "brake.max_force_n": config.brake.max_force_n,
        "battery.bms_diode_drop_v": config.battery.bms_diode_drop_v,
    }
    for name, value in not_negative.items():
        if value < 0.0:
            raise ValueError(f"plant.{name} must be >= 0, got {value}")
    if not 0.0 <= config.battery.initial_soc_pct <= 100.0:
        raise ValueError("plant.battery.initial_soc_pct must be within 0..100, "
                         f"got {config.battery.initial_soc_pct}")
    if not 0.0 < config.battery.bms_release_pct < 100.0:
        raise ValueError("plant.battery.bms_release_pct must be in (0, 100) % (the SOC at "
                         "which the discharge FET closes again), got "
                         f"{config.battery.bms_release_pct}")
    rated_v = config.bank.series_cells * config.bank.cell_rated_voltage_v
    if config.bank.initial_voltage_v > rated_v:
        raise ValueError(f"plant.bank.initial_voltage_v must be at most the bank's rated "
                         f"{rated_v:g} V (series_cells x cell_rated_voltage_v), "
                         f"got {config.bank.initial_voltage_v}")
    if (config.layout == "scooter" and config.bank.enabled
            and (config.bank.initial_voltage_v == 0.0 or config.bank.coupling == "passive")):
        # 0 starts the bank at the battery's initial OCV (plant.scooter): that start is held to
        # the rating as a given one is (a 13S pack at 100 % charged an 18-cell bank to 54.6 V);
        # and a passive bank, in parallel with the battery once its switch closes, is charged to
        # the battery's voltage whatever it starts at (a 30 V bank started at 25 V rode at 39.7 V)
        from .battery import ocv_v  # plant.battery imports this module
        b = config.battery
        start_v = (b.constant_ocv_v if b.model == "constant_voltage"
                   else b.series_cells * ocv_v(b.initial_soc_pct / 100.0, b.cell_ocv_v))
        if start_v > rated_v and config.bank.initial_voltage_v == 0.0:
            raise ValueError(f"plant.bank.initial_voltage_v 0 starts the bank at the battery's "
                             f"initial {start_v:.4g} V (plant.battery.series_cells, "
                             f"initial_soc_pct), over the bank's rated {rated_v:.4g} V "
                             "(plant.bank.series_cells x cell_rated_voltage_v); set "
                             "plant.bank.initial_voltage_v to a start at most its rating, or "
                             "give the bank more cells")
        if start_v > rated_v:
            # (the message names no coupling: an error blames the last parameter set that it
            # names, and split-report sets the coupling in each of its cases)
            raise ValueError(f"plant.bank.cell_rated_voltage_v x series_cells rates the bank "
                             f"at {rated_v:.4g} V, under the battery's initial {start_v:.4g} V "
                             "(plant.battery.series_cells, initial_soc_pct): in parallel with "
                             "the battery (passive) the bank is charged past its rating as soon "
                             "as its switch closes; use more cells in series, or the bank "
                             "behind its DC/DC ('dcdc')")
    if (config.layout == "scooter" and config.battery.model == "constant_voltage"
            and config.battery.internal_resistance_ohm <= 0.0):
        raise ValueError("plant.battery.internal_resistance_ohm must be > 0 on the scooter "
                         "layout (its DC bus is solved through the battery's resistance, the "
                         f"bank in parallel), got {config.battery.internal_resistance_ohm}")
    dc = config.dc_machine
    if not math.isclose(dc.k_nm_per_a, dc.kv_vs_per_rad, rel_tol=1e-9):
        # T = k i and E = kv w: in SI units the power balance T w = E i needs k = kv, else the
        # machine makes or destroys energy (kv = 0 gave a 3.5 % balance error)
        raise ValueError(f"plant.dc_machine.k_nm_per_a ({dc.k_nm_per_a:g} N m/A) must equal "
                         f"plant.dc_machine.kv_vs_per_rad ({dc.kv_vs_per_rad:g} V s/rad): in SI "
                         "units a DC machine's torque and back-EMF constants are one number")
    mc = config.motor
    if config.layout == "scooter" and not math.isclose(
            mc.torque_constant_nmpa, mc.back_emf_constant_vspr, rel_tol=1e-9):
        # the scooter's DC-equivalent motor: force Kt i / r and back-EMF Ke w exchange
        # Kt i w = Ke w i only for Kt = Ke (Kt 0.8, Ke 0.5 gave a 29.6 % balance error)
        raise ValueError(f"plant.motor.torque_constant_nmpa ({mc.torque_constant_nmpa:g} N m/A) "
                         f"must equal plant.motor.back_emf_constant_vspr "
                         f"({mc.back_emf_constant_vspr:g} V s/rad): in SI units a DC-equivalent "
                         "motor's torque and back-EMF constants are one number")
    if config.layout == "single_wheel":
        if config.vehicle.wheel_inertia_kgm2 <= 0.0:
            # its wheel's speed is a state of its own (J dw/dt = T - T_b - r Fx): J = 0
            # divided by zero mid-ride once the tyre force saturated
            raise ValueError("plant.vehicle.wheel_inertia_kgm2 must be > 0 on the single_wheel "
                             "layout (its wheel turns on its own inertia against the tyre "
                             f"force), got {config.vehicle.wheel_inertia_kgm2}")
        # The DC machine's torque on the wheel is held over a step at an extrapolated speed
        # (plant.single_wheel): its back-EMF brakes the wheel alone (a spinning or
        # voltage-limited wheel) with tau = J R / (k G)^2, which the step must resolve.
        wheel_tau_s = (config.vehicle.wheel_inertia_kgm2 * config.dc_machine.resistance_ohm
                       / (config.dc_machine.k_nm_per_a * config.drivetrain.gear_ratio) ** 2)
        _require_step_resolves(
            config.step_s, wheel_tau_s,
            "this single_wheel car's wheel: its DC machine's back-EMF brakes it with the time "
            "constant plant.vehicle.wheel_inertia_kgm2 x plant.dc_machine.resistance_ohm / "
            "(plant.dc_machine.k_nm_per_a x plant.drivetrain.gear_ratio)^2 = ",
            ", stepped explicitly")
    if config.layout == "two_axle" and config.drivetrain.max_power_w > 0.0:
        # Above the base speed the motors' drive force is constant power, 2 P / v, held over a
        # step at its start speed: the speed relaxes towards where it balances with the time
        # constant M v^2 / (2 P), shortest at the base speed v_b, which the step must resolve.
        dt, vc = config.drivetrain, config.vehicle
        base_mps = dt.max_power_w / dt.max_torque_nm * vc.wheel_radius_m / dt.gear_ratio \
            if dt.max_torque_nm > 0.0 else 0.0
        power_tau_s = total_mass_kg(vc) * base_mps ** 2 / (2.0 * dt.max_power_w)
        if power_tau_s > 0.0:
            _require_step_resolves(
                config.step_s, power_tau_s,
                "this two_axle car: above the base speed v_b (plant.drivetrain.max_power_w / "
                "max_torque_nm x vehicle.wheel_radius_m / drivetrain.gear_ratio) its motors' "
                "constant-power force 2 P / v, stepped explicitly, settles the speed with the "
                "time constant M v_b^2 / (2 P) = ")
    if config.rider.settle_speed_error_mps > config.rider.notice_speed_error_mps:
        raise ValueError("plant.rider.settle_speed_error_mps must be at most "
                         "plant.rider.notice_speed_error_mps (a correction ends no later than "
                         f"where it starts), got {config.rider.settle_speed_error_mps} > "
                         f"{config.rider.notice_speed_error_mps}")
    if config.drivetrain.motor_efficiency > 1.0:
        raise ValueError("plant.drivetrain.motor_efficiency must be <= 1, "
                         f"got {config.drivetrain.motor_efficiency}")
    if not 0.0 < config.study.target_slip < 1.0:
        raise ValueError(f"plant.study.target_slip must be in (0, 1), got {config.study.target_slip}")
    if config.bank.dcdc_efficiency > 1.0:
        raise ValueError(f"plant.bank.dcdc_efficiency must be <= 1, got {config.bank.dcdc_efficiency}")
    # Last, so that the checks above name their own limits (> 0, within 0..1) first.
    for name, value in _numbers(config):
        if not math.isfinite(value):
            raise ValueError(f"plant.{name} must be a finite number, got {value}")
        if value < 0 and name not in SIGNED:
            raise ValueError(f"plant.{name} must be >= 0 (a physical magnitude), got {value}")
