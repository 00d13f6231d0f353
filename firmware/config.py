"""Every firmware tunable in one record, with its default, unit and meaning.

Like VESC's ``mcconf_default.h``: one place holds what the controller may be tuned by.  Field
types are exactly ``int``, ``float``, ``bool``, ``str`` or a table ``tuple[int, ...]`` because
the harness's ``--set NAME=VALUE`` layer type-checks overrides against these annotations (this
module therefore does not use ``from __future__ import annotations``: the annotations must stay
real types).  Enumerated options are strings checked by :func:`validate`.
"""

import math
from typing import NamedTuple

from firmware import adc, soc
from firmware.io import HALL_PERIOD_MAX_US

INT32_MAX = 2**31 - 1  # the target's int: integer intermediates must stay at or below this
LEVER_ADC_MAX_COUNTS = 4095  # the ESP32's 12-bit ADC: RIDER_INPUT's throttle and brake counts

KERS_LEVELS = ("weak", "medium", "strong")
SPLIT_MODES = ("passive", "switched", "dcdc", "lowpass", "soe_target")
REGEN_LAWS = ("kers", "constant_fraction", "target_decel")
DRIVE_LAWS = ("current", "torque_envelope")
DECEL_LEVELS = ("low", "high")


class FirmwareConfig(NamedTuple):
    """The firmware's parameter tree; see ``DOCS`` for each field's unit and meaning."""

    # --- timing and message supervision ---
    control_period_s: float = 0.002
    rider_cycle_steps: int = 5
    adc_timeout_steps: int = 2
    wheel_timeout_steps: int = 2
    rider_timeout_margin_s: float = 0.014
    e2e_max_counter_delta: int = 2
    comm_fault_resume_s: float = 0.02
    e2e_error_weight: int = 9
    e2e_escalate_score: int = 250
    # --- wheel and Hall sensors ---
    wheel_radius_m: float = 0.109
    motor_pole_pairs: int = 15
    hall_edges_per_erev: int = 6
    hall_standstill_period_us: int = 65535
    speed_filter_tau_s: float = 0.01
    motor_bemf_v_per_mps: float = 4.75
    gear_ratio: float = 1.0
    # --- ADS1015 and analog front end ---
    ads1015_full_scale_mv: int = 6144
    ads1015_full_scale_counts: int = 2048
    bus_current_sensitivity_mv_per_a: int = 66
    bus_current_zero_mv: int = 2500
    bus_current_polarity: int = 1
    bank_current_sensitivity_mv_per_a: int = 66
    bank_current_zero_mv: int = 2500
    bank_current_polarity: int = 1
    battery_divider_top_ohm: int = 2200
    battery_divider_bottom_ohm: int = 256
    bank_divider_top_ohm: int = 2200
    bank_divider_bottom_ohm: int = 200
    # --- handlebar (ESP32 12-bit ADC) ---
    throttle_idle_counts: int = 662
    throttle_full_counts: int = 3475
    throttle_valid_min_counts: int = 250
    throttle_valid_max_counts: int = 3900
    throttle_deadband: float = 0.05
    throttle_drive_hysteresis_counts: int = 28
    brake_idle_counts: int = 662
    brake_full_counts: int = 3475
    brake_valid_min_counts: int = 250
    brake_valid_max_counts: int = 3900
    brake_deadband: float = 0.05
    throttle_filter_length: int = 3
    brake_filter_length: int = 2
    throttle_ramp_up_s: float = 0.3
    throttle_ramp_down_s: float = 0.1
    safe_start_zero_s: float = 0.5
    # --- drive ---
    max_drive_current_a: float = 25.0
    drive_law: str = "current"
    # --- regeneration ---
    max_regen_current_a: float = 20.0
    min_regen_current_a: float = 4.0
    lever_regen: bool = True
    kers_level: str = "medium"
    coast_regen_weak_a: float = 2.0
    coast_regen_medium_a: float = 4.0
    coast_regen_strong_a: float = 7.0
    coast_regen_on_speed_mps: float = 1.667
    coast_regen_off_speed_mps: float = 1.389
    coast_regen_attack_a_per_s: float = 10.0
    coast_regen_release_a_per_s: float = 100.0
    regen_law: str = "kers"
    coast_fraction: float = 0.5
    coast_fraction_min_speed_mps: float = 2.5
    coast_fraction_resume_band_mps: float = 0.5
    coast_decel_level: str = "low"
    coast_decel_low_mps2: float = 0.5
    coast_decel_high_mps2: float = 1.0
    vehicle_mass_kg: float = 89.0
    motor_torque_constant_nm_per_a: float = 0.5
    motor_max_torque_nm: float = 10.0
    motor_max_power_w: float = 350.0
    abs_enabled: bool = True
    abs_target_slip: float = 0.1
    vehicle_max_decel_mps2: float = 7.0
    abs_rear_brake_decel_mps2: float = 2.8
    abs_road_decel_mps2: float = 0.25
    abs_decel_margin_mps2: float = 0.2
    abs_front_load_fraction: float = 0.4
    abs_reapply_fraction: float = 0.5
    abs_reapply_rate_a_per_s: float = 10.0
    abs_release_settle_s: float = 0.02
    abs_release_max_s: float = 0.3
    regen_fade_start_speed_mps: float = 2.0
    regen_fade_end_speed_mps: float = 1.0
    battery_regen_cut_start_v: float = 41.0
    battery_regen_cut_end_v: float = 42.0
    battery_charge_current_limit_a: float = 5.0
    charge_limiter_gain_per_s: float = 20.0
    brake_light_regen_on_a: float = 3.0
    brake_light_regen_off_a: float = 2.0
    # --- speed limiter ---
    speed_limit_mps: float = 6.944
    speed_limit_taper_mps: float = 0.278
    speed_limit_regen_gain_a_per_mps: float = 40.0
    speed_limit_regen_max_a: float = 10.0
    # --- cruise control ---
    cruise_enabled: bool = True
    cruise_engage_delay_s: float = 5.0
    cruise_throttle_tolerance: float = 0.03
    cruise_speed_tolerance_mps: float = 0.01
    cruise_min_speed_mps: float = 1.667
    cruise_kp_a_per_mps: float = 60.0
    cruise_ki_a_per_m: float = 200.0
    cruise_max_regen_a: float = 5.0
    speed_loop_rate_a_per_s: float = 250.0
    # --- target-speed tracking (SPEED_TARGET over CAN) ---
    target_timeout_s: float = 0.1
    target_max_regen_a: float = 10.0
    target_limit_margin_mps: float = 0.05
    target_kp_a_per_mps: float = 60.0
    target_ki_a_per_m: float = 200.0
    # --- battery ---
    cell_count: int = 10
    cell_ocv_mv: tuple[int, ...] = soc.M365_CELL_OCV_MV
    battery_internal_resistance_ohm: float = 0.15
    soc_filter_tau_s: float = 5.0
    battery_overvoltage_v: float = 43.0
    battery_undervoltage_v: float = 33.0
    battery_undervoltage_recover_v: float = 34.0
    overcurrent_a: float = 35.0
    fault_holdoff_s: float = 0.5
    temperature_derate_start_c: float = 80.0
    temperature_derate_end_c: float = 100.0
    ambient_temperature_c: float = 25.0
    sensor_stuck_steps: int = 0
    sensor_stuck_min_current_a: float = 3.0
    stall_time_s: float = 3.0
    stall_current_a: float = 15.0
    stall_speed_mps: float = 0.3
    # --- ionistor bank and split ---
    bank_rated_voltage_v: float = 54.0
    bank_capacitance_f: float = 1.0
    bank_overvoltage_v: float = 55.0
    bank_undervoltage_v: float = 20.0
    split_mode: str = "passive"
    dcdc_current_limit_a: float = 10.0
    dcdc_charge_taper_v: float = 2.0
    dcdc_discharge_taper_v: float = 2.0
    dcdc_assist_threshold_a: float = 5.0
    lowpass_tau_s: float = 5.0
    soe_gain_a_per_v: float = 2.0
    soe_regen_efficiency: float = 0.7
    soe_recharge_a: float = 1.0


DOCS: dict[str, tuple[str, str]] = {
    "control_period_s": ("s", "time between two calls of Controller.step; every other time "
                              "below is in seconds and holds at any period (rounded to whole "
                              "periods: see periods_at_least), the *_steps counts are not"),
    "rider_cycle_steps": ("steps", "RIDER_INPUT arrives once every this many control steps (its "
                                   "DBC cycle over control_period_s: 5 at 2 ms, 10 at 1 ms)"),
    "adc_timeout_steps": ("steps", "SENSOR_ADC missing or rejected this many steps in a row "
                                   "sets CAN_TIMEOUT, or E2E_ERROR if rejected frames caused it "
                                   "(frames: it comes every period, so 4 ms at 2 ms)"),
    "wheel_timeout_steps": ("steps", "WHEEL_SPEED missing or rejected this many steps in a row: "
                                     "CAN_TIMEOUT, or E2E_ERROR if rejected frames caused it "
                                     "(frames: it comes every period)"),
    "rider_timeout_margin_s": (
        "s",
        "RIDER_INPUT times out this long after its cycle (rider_cycle_steps periods) without a "
        "frame (14 ms: one lost frame and 4 ms of jitter, as SENSOR_ADC's two frames)",
    ),
    "e2e_max_counter_delta": ("counts", "largest accepted alive-counter step (1 = no frame lost; "
                                        "2 accepts one lost frame, AUTOSAR OK-SOME-LOST)"),
    "comm_fault_resume_s": ("s", "a CAN timeout/E2E outage at most this long, counted from the "
                                 "last good frame, resumes without re-arming the throttle; longer "
                                 "ones need zero throttle"),
    "e2e_error_weight": ("-", "E2E error score added per step with a rejected frame (a clean step "
                              "takes 1 off): sustained errors above 1 in (weight + 1) frames escalate"),
    "e2e_escalate_score": ("-", "E2E error score at which rejected frames are no blip: E2E_ERROR "
                                "(zero torque) until the score has drained to 0, then the throttle "
                                "re-armed (0 = never)"),
    "wheel_radius_m": ("m", "effective rolling radius of the front wheel"),
    "motor_pole_pairs": ("-", "hub motor pole pairs (electrical revs per mechanical rev)"),
    "hall_edges_per_erev": ("-", "Hall edges per electrical revolution"),
    "hall_standstill_period_us": ("us", "hall_period_us at or above which the wheel stands still: "
                                        "at most 65535, WHEEL_SPEED's HallPeriod maximum (its "
                                        "standstill), and at least the Hall period at the lowest "
                                        "speed a law of this configuration tells from standstill "
                                        "(every slower wheel reads 0 m/s): 25366 us on the m365, "
                                        "7.61 mm per edge at stall_speed_mps 0.3 m/s"),
    "speed_filter_tau_s": ("s", "first-order filter time constant on the Hall speed (0 = none)"),
    "motor_bemf_v_per_mps": ("V/(m/s)", "motor back-EMF per wheel speed at gear 1, Ke / "
                                        "wheel_radius_m; the default is the M365 community "
                                        "figure, 33 V at 25 km/h (the plant's Kt-derived "
                                        "0.5 / 0.109 is 3.5 % lower: the firmware's own "
                                        "calibration, not the plant's; a higher figure only "
                                        "makes the regen allowance conservative); the "
                                        "firmware multiplies it by gear_ratio"),
    "gear_ratio": ("-", "motor revolutions per wheel revolution (1 = hub motor); the Hall "
                        "sensors sit on the motor shaft, motor speed = gear x wheel speed and "
                        "wheel torque = gear x motor torque"),
    "ads1015_full_scale_mv": ("mV", "ADS1015 programmed full scale (PGA setting)"),
    "ads1015_full_scale_counts": ("counts", "ADS1015 single-ended count at full scale"),
    "bus_current_sensitivity_mv_per_a": ("mV/A", "bus ACS712 sensitivity (66 for the 30 A part)"),
    "bus_current_zero_mv": ("mV", "bus ACS712 output at zero current"),
    "bus_current_polarity": ("-", "+1 if discharge raises the bus sensor output, else -1"),
    "bank_current_sensitivity_mv_per_a": ("mV/A", "bank ACS712 sensitivity"),
    "bank_current_zero_mv": ("mV", "bank ACS712 output at zero current"),
    "bank_current_polarity": ("-", "+1 if bank discharge raises the bank sensor output, else -1"),
    "battery_divider_top_ohm": ("ohm", "battery voltage divider, resistor to the battery"),
    "battery_divider_bottom_ohm": ("ohm", "battery voltage divider, resistor to ground"),
    "bank_divider_top_ohm": ("ohm", "bank voltage divider, resistor to the bank"),
    "bank_divider_bottom_ohm": ("ohm", "bank voltage divider, resistor to ground"),
    "throttle_idle_counts": ("counts", "throttle reading when released"),
    "throttle_full_counts": ("counts", "throttle reading when fully open"),
    "throttle_valid_min_counts": ("counts", "throttle readings below this are a sensor fault"),
    "throttle_valid_max_counts": ("counts", "throttle readings above this are a sensor fault"),
    "throttle_deadband": ("fraction", "throttle travel ignored at the idle end"),
    "throttle_drive_hysteresis_counts": (
        "counts",
        "drive/coast hysteresis: a released throttle drives once its filtered reading is this "
        "far past the deadband's edge, and coasts (coast regen) again only back inside the "
        "deadband (28 = 1 % of the default span: about 20 x the bench handlebar's noise after "
        "the filter, 1.4 counts rms, and small beside a deliberate press)",
    ),
    "brake_idle_counts": ("counts", "brake lever reading when released"),
    "brake_full_counts": ("counts", "brake lever reading when fully pulled"),
    "brake_valid_min_counts": ("counts", "brake readings below this are a sensor fault"),
    "brake_valid_max_counts": ("counts", "brake readings above this are a sensor fault"),
    "brake_deadband": ("fraction", "brake lever travel ignored at the idle end"),
    "throttle_filter_length": ("frames", "moving-average length on throttle readings (1..16)"),
    "brake_filter_length": ("frames", "moving-average length on brake-lever readings (1..16)"),
    "throttle_ramp_up_s": ("s", "shortest time for the throttle travel to rise 0 -> 1 (0 = none)"),
    "throttle_ramp_down_s": ("s", "shortest time for the throttle travel to fall 1 -> 0 (0 = none)"),
    "safe_start_zero_s": ("s", "throttle must read zero this long after power-up before drive"),
    "max_drive_current_a": ("A", "motor current at full throttle (torque mode); the cap on "
                                 "every drive demand"),
    "drive_law": ("current|torque_envelope",
                  "throttle law: current = throttle x max_drive_current_a; torque_envelope = "
                  "throttle x T_max(w) / Kt, T_max(w) = min(motor_max_torque_nm, "
                  "motor_max_power_w / w), w the motor speed (the go-kart study's)"),
    "max_regen_current_a": ("A", "regen motor current at full brake lever"),
    "min_regen_current_a": ("A", "regen motor current as the lever leaves its deadband"),
    "lever_regen": ("-", "the brake lever asks for regen (min..max_regen_current_a); false: "
                         "it brakes by friction only and regen is the coast law's, as the "
                         "go-kart study's pedal"),
    "kers_level": ("weak|medium|strong", "coast-regen strength when the rider frame says 0"),
    "coast_regen_weak_a": ("A", "coast regen motor current at KERS level weak"),
    "coast_regen_medium_a": ("A", "coast regen motor current at KERS level medium"),
    "coast_regen_strong_a": ("A", "coast regen motor current at KERS level strong"),
    "coast_regen_on_speed_mps": ("m/s", "coast regen, once off, is enabled again only above this speed"),
    "coast_regen_off_speed_mps": ("m/s", "coast regen is disabled at and below this speed (hysteresis)"),
    "coast_regen_attack_a_per_s": ("A/s", "largest rate at which coast regen current grows"),
    "coast_regen_release_a_per_s": ("A/s", "largest rate at which coast regen current falls"),
    "regen_law": ("kers|constant_fraction|target_decel", "coast-regen law (with throttle released)"),
    "coast_fraction": ("fraction", "constant_fraction law: share of the available torque T_max(w)"),
    "coast_fraction_min_speed_mps": ("m/s", "constant_fraction law acts only above this speed"),
    "coast_fraction_resume_band_mps": ("m/s", "constant_fraction law: once faded out at or below coast_fraction_min_speed_mps, it resumes only above that speed plus this band (hysteresis)"),
    "coast_decel_level": ("low|high", "target_decel law: which deceleration to coast at"),
    "coast_decel_low_mps2": ("m/s^2", "target_decel law: LOW mode deceleration"),
    "coast_decel_high_mps2": ("m/s^2", "target_decel law: HIGH mode deceleration"),
    "vehicle_mass_kg": ("kg", "scooter plus rider, to turn a deceleration into a current"),
    "motor_torque_constant_nm_per_a": ("N m/A", "hub motor torque per motor current"),
    "motor_max_torque_nm": ("N m", "motor torque envelope T_max (constant-torque region)"),
    "motor_max_power_w": ("W", "motor power envelope P_max: T_max(w) = min(T_max, P_max / w)"),
    "abs_enabled": ("-", "e-ABS: limit regen when the front wheel slips"),
    "abs_target_slip": ("fraction", "e-ABS: slip against the reference speed that starts a "
                                    "release of regen"),
    "vehicle_max_decel_mps2": ("m/s^2", "largest plausible vehicle deceleration, and "
                                        "acceleration (the reference speed estimate)"),
    "abs_rear_brake_decel_mps2": ("m/s^2", "e-ABS reference speed: deceleration the rear "
                                           "mechanical brake gives at full lever on a dry road "
                                           "(scaled by the lever travel)"),
    "abs_road_decel_mps2": ("m/s^2", "e-ABS reference speed: rolling resistance + drag "
                                     "deceleration at top speed"),
    "abs_decel_margin_mps2": ("m/s^2", "e-ABS reference speed: margin added to the deceleration "
                                       "the applied brakes can give"),
    "abs_reapply_fraction": ("fraction", "e-ABS: after a release regen restarts at this share "
                                         "of the current that locked the wheel"),
    "abs_reapply_rate_a_per_s": ("A/s", "e-ABS: regen ramps back up at this rate after a "
                                        "release, until it meets the request or no regen is "
                                        "asked (the next pull starts afresh)"),
    "abs_release_settle_s": ("s", "e-ABS: a release ends once the wheel has stopped spinning "
                                  "up for this long (the reference is re-anchored on it)"),
    "abs_release_max_s": ("s", "e-ABS: longest release (regen at 0)"),
    "abs_front_load_fraction": ("fraction", "e-ABS reference speed: static share of the weight "
                                            "on the front wheel (rear grip while slipping)"),
    "regen_fade_start_speed_mps": ("m/s", "regen starts fading below this speed"),
    "regen_fade_end_speed_mps": ("m/s", "regen is zero at and below this speed"),
    "battery_regen_cut_start_v": ("V", "battery voltage where regen fold-back starts (factor 1)"),
    "battery_regen_cut_end_v": ("V", "battery voltage where regen fold-back ends (factor 0)"),
    "battery_charge_current_limit_a": ("A", "largest battery charge current regen may cause"),
    "charge_limiter_gain_per_s": ("1/s", "integrating gain of the measured charge-current limiter"),
    "brake_light_regen_on_a": ("A", "regen current above which the brake light turns on"),
    "brake_light_regen_off_a": ("A", "regen current below which the brake light turns off"),
    "speed_limit_mps": ("m/s", "top speed (25 km/h)"),
    "speed_limit_taper_mps": ("m/s", "drive current tapers to zero over this band below the limit"),
    "speed_limit_regen_gain_a_per_mps": ("A/(m/s)", "regen current per m/s above the limit"),
    "speed_limit_regen_max_a": ("A", "largest regen current the limiter applies above the limit"),
    "cruise_enabled": ("-", "whether cruise control may engage at all"),
    "cruise_engage_delay_s": ("s", "throttle and speed held steady this long engage cruise"),
    "cruise_throttle_tolerance": ("fraction", "throttle variation still counted as steady"),
    "cruise_speed_tolerance_mps": ("m/s", "speed variation still counted as steady (about twice "
                                   "the 0.004 m/s a held throttle's filtered Hall speed wanders "
                                   "by over 5 s at cruise on the m365)"),
    "cruise_min_speed_mps": ("m/s", "cruise engages only above this speed"),
    "cruise_kp_a_per_mps": ("A/(m/s)", "cruise PI proportional gain"),
    "cruise_ki_a_per_m": ("A/m", "cruise PI integral gain (A per m/s of error per second)"),
    "cruise_max_regen_a": ("A", "largest regen current cruise may command to hold speed"),
    "speed_loop_rate_a_per_s": ("A/s", "largest rate of change of the speed-loop output (0 = none)"),
    "target_timeout_s": ("s", "SPEED_TARGET missing this long while enabled: CAN_TIMEOUT"),
    "target_max_regen_a": ("A", "largest regen current target-speed tracking may command"),
    "target_limit_margin_mps": ("m/s", "a CAN target is clamped this far below the speed limit, "
                                       "so the loop's overshoot stays under it"),
    "target_kp_a_per_mps": ("A/(m/s)", "target-speed tracking PI proportional gain"),
    "target_ki_a_per_m": ("A/m", "target-speed tracking PI integral gain (A per m/s per s)"),
    "cell_count": ("-", "Li-ion cells in series in the battery"),
    "cell_ocv_mv": ("mV", "table: a cell's open-circuit voltage at SOC evenly spaced 0..100 %, "
                          "the SOC estimate's curve (the M365 pack's cells, the curve the "
                          "plant's plant.battery.cell_ocv_v models; its first point is the "
                          "empty cell)"),
    "battery_internal_resistance_ohm": ("ohm", "pack resistance used to correct OCV for SOC"),
    "soc_filter_tau_s": ("s", "first-order filter time constant of the SOC estimate"),
    "battery_overvoltage_v": ("V", "battery voltage above which BATTERY_OVERVOLTAGE is set"),
    "battery_undervoltage_v": ("V", "BATTERY_UNDERVOLTAGE (no drive; regen still allowed) "
                                    "below this terminal voltage plus the discharge I R sag "
                                    "(battery_internal_resistance_ohm), the pack's open-circuit "
                                    "voltage: 3.30 V a cell (33 V for the M365's 10S Li-ion), "
                                    "about 4 % SOC on the plant's OCV table (3.20 V a cell "
                                    "empty, 3.46 V at 10 %), so drive stops before the pack is "
                                    "empty even with the RC-pair polarisation the firmware's R0 "
                                    "does not see (at most 0.085 V a cell at the 17 A limit); "
                                    "at least cell_count x 3.20 V, the empty cell of the "
                                    "firmware's own SOC table (cell_ocv_mv's first point)"),
    "battery_undervoltage_recover_v": ("V", "once under-voltage, drive comes back only when the "
                                            "terminal voltage plus I R (either sign) reaches "
                                            "this: 3.40 V a cell (34 V, about 8 % SOC) is above "
                                            "what a resting pack's relaxation returns, so only "
                                            "charge (regen) brings drive back, not the sag "
                                            "going away; a power cycle judges it afresh"),
    "overcurrent_a": ("A", "bus or bank current magnitude above which OVERCURRENT is set; "
                           "below the most each current sensor reads in both directions short "
                           "of the ADS1015's rails (37.83 A on the 66 mV/A ACS712 with its "
                           "2.5 V zero: count 1, 3 mV, reads (3 - 2500) / 66 A)"),
    "fault_holdoff_s": ("s", "a non-link fault stays active this long after its cause is gone"),
    "temperature_derate_start_c": ("C", "current limits start falling at this temperature"),
    "temperature_derate_end_c": ("C", "current limits reach zero here: OVER_TEMPERATURE"),
    "ambient_temperature_c": ("C", "temperature assumed while no sensor reports one"),
    "sensor_stuck_steps": ("steps", "bus current reading unchanged this long while commanding "
                                    "current is SENSOR_FAULT (0 = off; needs sensor noise)"),
    "sensor_stuck_min_current_a": ("A", "stuck check only while |command| is above this"),
    "stall_time_s": ("s", "drive current of at least stall_current_a this long with the wheel "
                          "below stall_speed_mps is MOTOR_STALL (0 = off)"),
    "stall_current_a": ("A", "stall check: the drive current that counts as pushing"),
    "stall_speed_mps": ("m/s", "stall check: a wheel slower than this is not turning"),
    "bank_undervoltage_v": ("V", "bank voltage below which BANK_UNDERVOLTAGE is set"),
    "bank_rated_voltage_v": ("V", "ionistor bank rated voltage (20 x 2.7 V)"),
    "bank_capacitance_f": ("F", "ionistor bank capacitance"),
    "bank_overvoltage_v": ("V", "bank voltage above which BANK_OVERVOLTAGE is set"),
    "split_mode": ("passive|switched|dcdc|lowpass|soe_target",
                   "battery/bank current split strategy (the last three need a DC/DC plant)"),
    "lowpass_tau_s": ("s", "lowpass split: battery share = first-order low-pass of the "
                           "measured bus current"),
    "soe_gain_a_per_v": ("A/V", "soe_target split: bank current per volt off its target"),
    "soe_recharge_a": ("A", "soe_target split: largest bank charge current taken from the battery"),
    "soe_regen_efficiency": ("fraction", "soe_target split: share of kinetic energy expected "
                                         "back in the bank on a stop"),
    "dcdc_current_limit_a": ("A", "largest bank DC/DC current on the bus side, either direction"),
    "dcdc_charge_taper_v": ("V", "bank charging tapers to zero over this band below rated"),
    "dcdc_discharge_taper_v": ("V", "bank discharge tapers to zero over this band above rated/2"),
    "dcdc_assist_threshold_a": ("A", "bus drive current above which the bank helps the battery"),
}


def periods(seconds: float, period_s: float) -> int:
    """A time in whole control periods, to the nearest (what a C port computes once, as a
    const): the supervision's times are given in seconds so that they mean the same at any
    ``control_period_s``; a time the period does not divide is off by at most half a period."""
    return int(math.floor(seconds / period_s + 0.5))


#: The times the controller counts in whole control periods (``periods``, its MessageMonitor
#: timeouts and step counters); each is checked to be 0 or at least one period as counted.
PERIOD_COUNTED_TIMES = ("rider_timeout_margin_s", "comm_fault_resume_s", "safe_start_zero_s",
                        "cruise_engage_delay_s", "target_timeout_s", "fault_holdoff_s",
                        "stall_time_s")


class _Invalid(ValueError):
    """A field that cannot work: its name and what is wrong (``validate`` adds the values)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"FirmwareConfig.{field}: {message}")
        self.field, self.message = field, message


def _require(ok: bool, field: str, message: str) -> None:
    if not ok:
        raise _Invalid(field, message)


def _with_values(c: FirmwareConfig, invalid: _Invalid) -> str:
    """``invalid``'s message with the values it is about: the field's own (unless the message
    shows it) and each other field it names, so that ``must be in [0, max_regen_current_a]``
    says what both are."""
    value = getattr(c, invalid.field)
    head = invalid.field if repr(value) in invalid.message else f"{invalid.field} = {value!r}"
    words: list[str] = []
    word = ""
    for ch in invalid.message + " ":
        if ch.isalnum() or ch == "_":
            word += ch
        elif word:
            words.append(word)
            word = ""
    others = [w for w in dict.fromkeys(words) if w in FirmwareConfig._fields
              and w != invalid.field]
    tail = (" (" + ", ".join(f"{name} = {getattr(c, name)!r}" for name in others) + ")"
            if others else "")
    return f"FirmwareConfig.{head}: {invalid.message}{tail}"


_KINDS = {float: "a number", int: "an integer", bool: "true or false", str: "a string",
          tuple[int, ...]: "a list of integers"}


def _speed_thresholds(c: FirmwareConfig) -> list[tuple[str, float]]:
    """The speeds (m/s, > 0) at which a law this configuration runs starts or stops acting,
    each with the field(s) it comes from: a wheel reading 0 m/s must be on the standstill side of
    each (a threshold of 0 is "at any speed", which no Hall period resolves)."""
    thresholds = [("regen_fade_end_speed_mps", c.regen_fade_end_speed_mps),  # regen, e-ABS
                  ("coast_regen_off_speed_mps", c.coast_regen_off_speed_mps),
                  ("speed_limit_mps - speed_limit_taper_mps",
                   c.speed_limit_mps - c.speed_limit_taper_mps)]
    if c.regen_law == "constant_fraction":
        thresholds.append(("coast_fraction_min_speed_mps", c.coast_fraction_min_speed_mps))
    if c.cruise_enabled:
        thresholds.append(("cruise_min_speed_mps", c.cruise_min_speed_mps))
    if c.stall_time_s > 0.0:  # the stall check: a wheel below it is not turning
        thresholds.append(("stall_speed_mps", c.stall_speed_mps))
    return [(name, mps) for name, mps in thresholds if mps > 0.0]


def _require_types(c: FirmwareConfig) -> None:
    """Each field holds its annotated type (an int where a float is wanted is fine; a bool is
    no int), and every number is finite: a string or a NaN must not get as far as a law, and a
    float in an integer field would turn the integer ADC chain into float arithmetic."""
    for name, kind in FirmwareConfig.__annotations__.items():
        value = getattr(c, name)
        if kind is float:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            try:
                finite = ok and math.isfinite(value)
            except OverflowError:  # an int beyond any float: math.isfinite cannot convert it
                finite = False
            if ok and not finite:
                _require(False, name, f"{value!r} is not a finite number")
        elif kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif kind == tuple[int, ...]:
            ok = isinstance(value, tuple) and all(
                isinstance(v, int) and not isinstance(v, bool) for v in value)
        else:
            ok = isinstance(value, kind)
        _require(ok, name, f"must be {_KINDS[kind]}, got {value!r} ({type(value).__name__})")


def validate(config: FirmwareConfig) -> None:
    """Raise ValueError naming the first field whose value cannot work, with its value and
    those of the fields its rule names."""
    if not isinstance(config, FirmwareConfig):
        raise TypeError(f"expected a FirmwareConfig, got {type(config).__name__}")
    try:
        _require_types(config)
        _require_values(config)
    except _Invalid as invalid:
        raise ValueError(_with_values(config, invalid)) from None


def _require_values(c: FirmwareConfig) -> None:
    _require(c.kers_level in KERS_LEVELS, "kers_level",
             f"{c.kers_level!r} is not one of {'|'.join(KERS_LEVELS)}")
    _require(c.split_mode in SPLIT_MODES, "split_mode",
             f"{c.split_mode!r} is not one of {'|'.join(SPLIT_MODES)}")
    _require(c.control_period_s > 0.0, "control_period_s", "must be > 0")
    _require(c.rider_cycle_steps >= 1, "rider_cycle_steps", "must be >= 1")
    _require(c.adc_timeout_steps >= 1, "adc_timeout_steps", "must be >= 1")
    _require(c.wheel_timeout_steps >= 1, "wheel_timeout_steps", "must be >= 1")
    _require(c.rider_timeout_margin_s >= 0.0, "rider_timeout_margin_s", "must be >= 0")
    _require(1 <= c.e2e_max_counter_delta <= 14, "e2e_max_counter_delta", "must be 1..14")
    _require(c.comm_fault_resume_s >= 0.0, "comm_fault_resume_s", "must be >= 0")
    _require(c.e2e_error_weight >= 1, "e2e_error_weight", "must be >= 1")
    _require(c.e2e_escalate_score >= 0, "e2e_escalate_score", "must be >= 0")
    _require(c.wheel_radius_m > 0.0, "wheel_radius_m", "must be > 0")
    _require(c.motor_pole_pairs >= 1, "motor_pole_pairs", "must be >= 1")
    _require(c.hall_edges_per_erev >= 1, "hall_edges_per_erev", "must be >= 1")
    _require(c.hall_standstill_period_us >= 1, "hall_standstill_period_us", "must be >= 1")
    _require(c.speed_filter_tau_s >= 0.0, "speed_filter_tau_s", "must be >= 0")
    _require(c.motor_bemf_v_per_mps > 0.0, "motor_bemf_v_per_mps", "must be > 0")
    _require(c.gear_ratio > 0.0, "gear_ratio", "must be > 0")
    edges = c.motor_pole_pairs * c.hall_edges_per_erev
    max_period_mps = (adc.hall_shaft_travel_um(c.wheel_radius_m, c.gear_ratio)
                      / (edges * HALL_PERIOD_MAX_US))
    _require(c.hall_standstill_period_us <= HALL_PERIOD_MAX_US, "hall_standstill_period_us",
             f"must be at most {HALL_PERIOD_MAX_US}, the largest period WHEEL_SPEED's 16-bit "
             f"HallPeriod carries (its standstill): above it no frame reads standstill and a "
             f"stopped wheel reads {max_period_mps:.3g} m/s")
    # The Hall period -> speed conversion runs in 32-bit integers on the target: bound what it
    # forms (adc.hall_speed_intermediate_bound), ten times edges x period and the speed at 1 us.
    _require(10 * edges * (c.hall_standstill_period_us - 1) <= INT32_MAX,
             "hall_standstill_period_us",
             f"motor_pole_pairs x hall_edges_per_erev x (hall_standstill_period_us - 1) must be "
             f"<= {INT32_MAX // 10} (32-bit Hall speed arithmetic)")
    shaft_travel_um = adc.hall_shaft_travel_um(c.wheel_radius_m, c.gear_ratio)
    _require(shaft_travel_um < INT32_MAX and adc.hall_speed_intermediate_bound(
        adc.hall_circumference_um(c.wheel_radius_m, c.gear_ratio), edges,
        c.hall_standstill_period_us) <= INT32_MAX, "wheel_radius_m",
        f"wheel travel per Hall edge, 2 pi wheel_radius_m / gear_ratio / (motor_pole_pairs x "
        f"hall_edges_per_erev), must be under {INT32_MAX / 1e9:.3f} m (32-bit Hall speed "
        f"arithmetic)")
    _require(c.drive_law in DRIVE_LAWS, "drive_law",
             f"{c.drive_law!r} is not one of {'|'.join(DRIVE_LAWS)}")
    _require(c.ads1015_full_scale_mv > 0, "ads1015_full_scale_mv", "must be > 0")
    _require(c.ads1015_full_scale_counts > 0, "ads1015_full_scale_counts", "must be > 0")
    for name in ("bus_current_sensitivity_mv_per_a", "bank_current_sensitivity_mv_per_a",
                 "battery_divider_top_ohm", "battery_divider_bottom_ohm",
                 "bank_divider_top_ohm", "bank_divider_bottom_ohm"):
        _require(getattr(c, name) > 0, name, "must be > 0")
    # The analog chain runs in 32-bit integers too: the largest intermediate is a divider's
    # (the full-scale tap voltage times top + bottom, doubled inside div_round).
    for store in ("battery", "bank"):
        top = getattr(c, f"{store}_divider_top_ohm")
        bottom = getattr(c, f"{store}_divider_bottom_ohm")
        _require(adc.divider_intermediate_bound(c.ads1015_full_scale_mv, top, bottom)
                 <= INT32_MAX, f"{store}_divider_top_ohm",
                 f"ads1015_full_scale_mv x ({store}_divider_top_ohm + {store}_divider_bottom_ohm) "
                 f"must be under {INT32_MAX // 2} (32-bit divider arithmetic: use smaller "
                 f"resistor values of the same ratio)")
    # An over-voltage trip the divider cannot bring under the ADS1015's full scale never sets.
    for store in ("battery", "bank"):
        top = getattr(c, f"{store}_divider_top_ohm")
        bottom = getattr(c, f"{store}_divider_bottom_ohm")
        readable_v = c.ads1015_full_scale_mv * (top + bottom) / bottom / 1000.0
        _require(getattr(c, f"{store}_overvoltage_v") < readable_v, f"{store}_overvoltage_v",
                 f"must be below {readable_v:.2f} V, the most the ADC reads through the "
                 f"divider (ads1015_full_scale_mv x ({store}_divider_top_ohm + "
                 f"{store}_divider_bottom_ohm) / {store}_divider_bottom_ohm): above it the "
                 f"fault never sets")
    _require(adc.ads1015_intermediate_bound(c.ads1015_full_scale_mv, c.ads1015_full_scale_counts)
             <= INT32_MAX, "ads1015_full_scale_mv",
             "ads1015_full_scale_mv x ads1015_full_scale_counts leaves 32-bit arithmetic")
    for sensor in ("bus", "bank"):
        zero = getattr(c, f"{sensor}_current_zero_mv")
        _require(0 <= zero <= c.ads1015_full_scale_mv, f"{sensor}_current_zero_mv",
                 f"must be a voltage the ADC reads, 0 to ads1015_full_scale_mv "
                 f"{c.ads1015_full_scale_mv} mV (else zero current reads as a large one)")
        _require(adc.acs712_intermediate_bound(
            c.ads1015_full_scale_mv, zero, getattr(c, f"{sensor}_current_sensitivity_mv_per_a"))
            <= INT32_MAX, "ads1015_full_scale_mv",
            f"ads1015_full_scale_mv x 2000 leaves the {sensor} current's 32-bit arithmetic")
    for name in ("bus_current_polarity", "bank_current_polarity"):
        _require(getattr(c, name) in (1, -1), name, "must be 1 or -1")
    for lever in ("throttle", "brake"):
        idle = getattr(c, f"{lever}_idle_counts")
        full = getattr(c, f"{lever}_full_counts")
        lo = getattr(c, f"{lever}_valid_min_counts")
        hi = getattr(c, f"{lever}_valid_max_counts")
        _require(idle < full, f"{lever}_full_counts", f"must be above {lever}_idle_counts")
        for end in ("idle", "full"):
            _require(0 <= getattr(c, f"{lever}_{end}_counts") <= LEVER_ADC_MAX_COUNTS,
                     f"{lever}_{end}_counts",
                     f"must be a reading the handlebar's 12-bit ADC gives, "
                     f"0..{LEVER_ADC_MAX_COUNTS} (else the lever's travel never reaches "
                     f"{'0' if end == 'idle' else '1'})")
        _require(lo <= idle, f"{lever}_valid_min_counts", f"must be <= {lever}_idle_counts")
        _require(hi >= full, f"{lever}_valid_max_counts", f"must be >= {lever}_full_counts")
        db = getattr(c, f"{lever}_deadband")
        _require(0.0 <= db < 1.0, f"{lever}_deadband", "must be in [0, 1)")
    span = c.throttle_full_counts - c.throttle_idle_counts
    _require(0 <= c.throttle_drive_hysteresis_counts < (1.0 - c.throttle_deadband) * span,
             "throttle_drive_hysteresis_counts",
             "must be >= 0 and leave the drive point (deadband edge + hysteresis) short of "
             "throttle_full_counts, else the throttle never drives")
    for name in ("throttle_filter_length", "brake_filter_length"):
        _require(1 <= getattr(c, name) <= 16, name, "must be 1..16")
    for name in ("throttle_ramp_up_s", "throttle_ramp_down_s", "safe_start_zero_s"):
        _require(getattr(c, name) >= 0.0, name, "must be >= 0")
    _require(c.max_drive_current_a >= 0.0, "max_drive_current_a", "must be >= 0")
    _require(c.max_regen_current_a >= 0.0, "max_regen_current_a", "must be >= 0")
    _require(0.0 <= c.min_regen_current_a <= c.max_regen_current_a, "min_regen_current_a",
             "must be in [0, max_regen_current_a]")
    _require(0.0 <= c.coast_regen_weak_a <= c.coast_regen_medium_a, "coast_regen_medium_a",
             "must be >= coast_regen_weak_a >= 0")
    _require(c.coast_regen_medium_a <= c.coast_regen_strong_a, "coast_regen_strong_a",
             "must be >= coast_regen_medium_a")
    _require(c.coast_regen_strong_a <= c.max_regen_current_a, "coast_regen_strong_a",
             "must be <= max_regen_current_a")
    _require(c.coast_regen_off_speed_mps <= c.coast_regen_on_speed_mps,
             "coast_regen_off_speed_mps", "must be <= coast_regen_on_speed_mps")
    _require(c.coast_regen_attack_a_per_s > 0.0, "coast_regen_attack_a_per_s", "must be > 0")
    _require(c.coast_regen_release_a_per_s > 0.0, "coast_regen_release_a_per_s", "must be > 0")
    _require(c.regen_law in REGEN_LAWS, "regen_law",
             f"{c.regen_law!r} is not one of {'|'.join(REGEN_LAWS)}")
    _require(c.coast_decel_level in DECEL_LEVELS, "coast_decel_level",
             f"{c.coast_decel_level!r} is not one of {'|'.join(DECEL_LEVELS)}")
    _require(0.0 <= c.coast_fraction <= 1.0, "coast_fraction", "must be in [0, 1]")
    _require(c.coast_fraction_min_speed_mps >= 0.0, "coast_fraction_min_speed_mps", "must be >= 0")
    _require(c.coast_fraction_resume_band_mps >= 0.0, "coast_fraction_resume_band_mps",
             "must be >= 0")
    _require(0.0 <= c.coast_decel_low_mps2 <= c.coast_decel_high_mps2, "coast_decel_high_mps2",
             "must be >= coast_decel_low_mps2 >= 0")
    for name in ("vehicle_mass_kg", "motor_torque_constant_nm_per_a", "motor_max_torque_nm",
                 "motor_max_power_w", "vehicle_max_decel_mps2"):
        _require(getattr(c, name) > 0.0, name, "must be > 0")
    for name in ("abs_rear_brake_decel_mps2", "abs_road_decel_mps2", "abs_decel_margin_mps2"):
        _require(getattr(c, name) >= 0.0, name, "must be >= 0")
    _require(0.0 <= c.abs_reapply_fraction <= 1.0, "abs_reapply_fraction", "must be in [0, 1]")
    _require(c.abs_reapply_rate_a_per_s > 0.0, "abs_reapply_rate_a_per_s", "must be > 0")
    _require(0.0 < c.abs_release_settle_s <= c.abs_release_max_s, "abs_release_settle_s",
             "must be in (0, abs_release_max_s]")
    _require(0.0 < c.abs_front_load_fraction < 1.0, "abs_front_load_fraction",
             "must be in (0, 1)")
    _require(0.0 < c.abs_target_slip < 1.0, "abs_target_slip", "must be in (0, 1)")
    _require(0.0 <= c.regen_fade_end_speed_mps < c.regen_fade_start_speed_mps,
             "regen_fade_start_speed_mps", "must be above regen_fade_end_speed_mps >= 0")
    _require(c.battery_regen_cut_start_v < c.battery_regen_cut_end_v,
             "battery_regen_cut_end_v", "must be above battery_regen_cut_start_v")
    _require(c.battery_charge_current_limit_a >= 0.0, "battery_charge_current_limit_a",
             "must be >= 0")
    _require(c.charge_limiter_gain_per_s >= 0.0, "charge_limiter_gain_per_s", "must be >= 0")
    _require(c.brake_light_regen_off_a <= c.brake_light_regen_on_a, "brake_light_regen_off_a",
             "must be <= brake_light_regen_on_a")
    _require(c.speed_limit_mps > 0.0, "speed_limit_mps", "must be > 0")
    _require(0.0 < c.speed_limit_taper_mps < c.speed_limit_mps, "speed_limit_taper_mps",
             "must be in (0, speed_limit_mps)")
    _require(c.speed_limit_regen_gain_a_per_mps >= 0.0, "speed_limit_regen_gain_a_per_mps",
             "must be >= 0")
    _require(c.speed_limit_regen_max_a >= 0.0, "speed_limit_regen_max_a", "must be >= 0")
    _require(c.cruise_engage_delay_s > 0.0, "cruise_engage_delay_s", "must be > 0")
    _require(c.cruise_min_speed_mps > 0.0, "cruise_min_speed_mps",
             "must be > 0 (cruise lets go of a wheel that stops below it)")
    _require(c.cruise_throttle_tolerance >= 0.0, "cruise_throttle_tolerance", "must be >= 0")
    _require(c.cruise_speed_tolerance_mps >= 0.0, "cruise_speed_tolerance_mps", "must be >= 0")
    _require(c.cruise_kp_a_per_mps >= 0.0, "cruise_kp_a_per_mps", "must be >= 0")
    _require(c.cruise_ki_a_per_m >= 0.0, "cruise_ki_a_per_m", "must be >= 0")
    _require(c.cruise_max_regen_a >= 0.0, "cruise_max_regen_a", "must be >= 0")
    _require(c.speed_loop_rate_a_per_s >= 0.0, "speed_loop_rate_a_per_s", "must be >= 0")
    _require(c.target_kp_a_per_mps >= 0.0, "target_kp_a_per_mps", "must be >= 0")
    _require(c.target_ki_a_per_m >= 0.0, "target_ki_a_per_m", "must be >= 0")
    _require(c.target_timeout_s > 0.0, "target_timeout_s", "must be > 0")
    _require(0.0 <= c.target_limit_margin_mps < c.speed_limit_mps, "target_limit_margin_mps",
             "must be >= 0 and below speed_limit_mps")
    _require(0.0 <= c.target_max_regen_a <= c.max_regen_current_a, "target_max_regen_a",
             "must be in [0, max_regen_current_a]")
    _require(c.cell_count >= 1, "cell_count", "must be >= 1")
    _require(c.battery_internal_resistance_ohm >= 0.0, "battery_internal_resistance_ohm",
             "must be >= 0")
    _require(c.soc_filter_tau_s >= 0.0, "soc_filter_tau_s", "must be >= 0")
    _require(c.battery_undervoltage_v < c.battery_overvoltage_v, "battery_overvoltage_v",
             "must be above battery_undervoltage_v")
    table = c.cell_ocv_mv
    _require(len(table) >= 2 and all(mv > 0 for mv in table), "cell_ocv_mv",
             "must be at least 2 points, each above 0 mV")
    _require(all(b >= a for a, b in zip(table, table[1:])) and table[-1] > table[0],
             "cell_ocv_mv", "must not decrease with SOC, and rise from its first point to its "
                            "last")
    empty_v = c.cell_count * table[0] / 1000.0
    _require(c.battery_undervoltage_v >= empty_v, "battery_undervoltage_v",
             f"must be at least cell_count x {table[0] / 1000.0:.2f} V = {empty_v:g} V "
             "(an empty cell, cell_ocv_mv's first point): below it the pack is empty before "
             "drive stops")
    _require(c.battery_undervoltage_v <= c.battery_undervoltage_recover_v
             < c.battery_overvoltage_v, "battery_undervoltage_recover_v",
             "must be in [battery_undervoltage_v, battery_overvoltage_v)")
    _require(c.overcurrent_a > 0.0, "overcurrent_a", "must be > 0")
    # OVERCURRENT compares the current's magnitude: above what a sensor reads short of the
    # ADS1015's rails (counts 0 and full scale - 1 are a range fault), in either direction,
    # the reading saturates below the trip.
    for sensor in ("bus", "bank"):
        readable_a = min(abs(adc.acs712_mv_to_ma(
            adc.ads1015_counts_to_mv(counts, c.ads1015_full_scale_mv, c.ads1015_full_scale_counts),
            getattr(c, f"{sensor}_current_zero_mv"),
            getattr(c, f"{sensor}_current_sensitivity_mv_per_a")))
            for counts in (1, c.ads1015_full_scale_counts - 2)) / 1000.0
        _require(c.overcurrent_a < readable_a, "overcurrent_a",
                 f"must be below {readable_a:.2f} A, the most the {sensor} current sensor reads "
                 f"in both directions (ADS1015 counts 1 and ads1015_full_scale_counts - 2, the "
                 f"last short of its rails, through {sensor}_current_zero_mv and "
                 f"{sensor}_current_sensitivity_mv_per_a): above it OVERCURRENT never sets")
    _require(c.fault_holdoff_s >= 0.0, "fault_holdoff_s", "must be >= 0")
    _require(c.temperature_derate_start_c < c.temperature_derate_end_c,
             "temperature_derate_end_c", "must be above temperature_derate_start_c")
    _require(c.sensor_stuck_steps >= 0, "sensor_stuck_steps", "must be >= 0")
    _require(c.sensor_stuck_min_current_a >= 0.0, "sensor_stuck_min_current_a", "must be >= 0")
    _require(c.stall_time_s >= 0.0, "stall_time_s", "must be >= 0")
    _require(c.stall_current_a > 0.0, "stall_current_a", "must be > 0")
    _require(c.stall_speed_mps >= 0.0, "stall_speed_mps", "must be >= 0")
    _require(0.0 <= c.bank_undervoltage_v < c.bank_rated_voltage_v, "bank_undervoltage_v",
             "must be in [0, bank_rated_voltage_v)")
    _require(c.bank_rated_voltage_v > 0.0, "bank_rated_voltage_v", "must be > 0")
    _require(c.bank_capacitance_f > 0.0, "bank_capacitance_f", "must be > 0")
    _require(c.bank_overvoltage_v >= c.bank_rated_voltage_v, "bank_overvoltage_v",
             "must be >= bank_rated_voltage_v")
    _require(c.dcdc_current_limit_a >= 0.0, "dcdc_current_limit_a", "must be >= 0")
    _require(c.dcdc_charge_taper_v > 0.0, "dcdc_charge_taper_v", "must be > 0")
    _require(c.dcdc_discharge_taper_v > 0.0, "dcdc_discharge_taper_v", "must be > 0")
    _require(c.lowpass_tau_s > 0.0, "lowpass_tau_s", "must be > 0")
    _require(c.soe_recharge_a >= 0.0, "soe_recharge_a", "must be >= 0")
    _require(c.soe_gain_a_per_v >= 0.0, "soe_gain_a_per_v", "must be >= 0")
    _require(0.0 <= c.soe_regen_efficiency <= 1.0, "soe_regen_efficiency", "must be in [0, 1]")
    _require(c.dcdc_assist_threshold_a >= 0.0, "dcdc_assist_threshold_a", "must be >= 0")
    # A time under half a period rounds to none: a stall time of 0.9 ms at 2 ms was a stall
    # every step, a cruise delay as short engaged at once.
    for name in PERIOD_COUNTED_TIMES:
        seconds = getattr(c, name)
        _require(seconds == 0.0 or periods(seconds, c.control_period_s) >= 1, name,
                 "is counted in whole control periods (control_period_s) and rounds to none: "
                 "give 0 or at least half a period")
    # Last, once the laws' speeds are known good: a wheel slower than its travel per Hall edge
    # over the standstill period reads 0 m/s, so that speed must be one no law tells apart from
    # standstill (at 1 us every wheel read 0: no regen, no limiter, a ride as if stopped).
    edges = c.motor_pole_pairs * c.hall_edges_per_erev
    label, lowest_mps = min(_speed_thresholds(c), key=lambda t: t[1])
    circumference_um = adc.hall_circumference_um(c.wheel_radius_m, c.gear_ratio)
    shortest_us = math.ceil(circumference_um / (edges * lowest_mps))
    if shortest_us > 1 and circumference_um / (edges * (shortest_us - 1)) <= lowest_mps:
        shortest_us -= 1  # edges x lowest_mps rounded up: 152172 / 7.2 is 21135, not 21136
    standstill_mps = circumference_um / (edges * c.hall_standstill_period_us)
    beyond = ("" if shortest_us <= HALL_PERIOD_MAX_US else
              f"; that is above the {HALL_PERIOD_MAX_US} us WHEEL_SPEED carries: raise {label} "
              f"or give the wheel more Hall edges per metre")
    _require(c.hall_standstill_period_us >= shortest_us, "hall_standstill_period_us",
             f"must be at least {shortest_us} us, the Hall period at {lowest_mps:g} m/s ({label}, "
             f"the lowest speed a firmware law tells from standstill): a wheel slower than its "
             f"travel per Hall edge / hall_standstill_period_us ({standstill_mps:.3g} m/s here) "
             f"reads 0 m/s{beyond}")
