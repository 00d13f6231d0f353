"""A vehicle's top speed on flat ground, from its own plant models.

The speed at which the full-throttle drive force at the tyre equals the road load (rolling
resistance plus drag): a profile faster than this cannot be followed, whatever the firmware
allows (``hil.scenario`` fits profiles to the lower of the two). Steady state: no inductance
transient, the battery at its starting charge (an ECM pack's RC pair charged), no bank (it cannot carry a steady load).

* ``scooter``: the motor current at full throttle is the firmware's ``max_drive_current_a``,
  within the inverter's phase limit and the motor's power envelope, and at most what the bus can
  drive: terminal voltage R i + Ke w within the bus voltage, bus power within the battery
  current limit and the node's power margin (``plant.scooter``'s limits, held steady);
  drive force Kt i / r_m less the shaft damping.
* ``single_wheel``: the DC machine's steady current (K_max V_oc - Kv w) / (R + K_max^2 R_int)
  within its current limit (``plant.single_wheel``: K_max times the battery's terminal
  voltage, which sags by R_int K I).
* ``two_axle``: both motors' force capacity (constant torque, then constant power).
"""

from __future__ import annotations

import math
from typing import Any, Callable

from . import longitudinal
from . import vehicle as vehicle_model
from .battery import make_battery
from .dc_bus import solve_bus_voltage_v
from .scooter import NODE_POWER_MARGIN
from .two_axle import motor_force_capacity_n, road_load_n


def flat_top_speed_mps(tree: Any) -> float:
    """The top speed (m/s) on flat ground of ``tree``'s vehicle at full throttle."""
    layout = tree.plant.layout
    if layout == "single_wheel":
        return _crossing(*_single_wheel(tree.plant))
    if layout == "two_axle":
        return _crossing(lambda v: 2.0 * motor_force_capacity_n(tree, v) - road_load_n(tree, v),
                         math.inf)
    return _crossing(*_scooter(tree.plant, tree.firmware.max_drive_current_a))


def _crossing(excess_n: Callable[[float], float], no_load_mps: float) -> float:
    """The speed in (0, ``no_load_mps``] where the falling ``excess_n`` (drive force less road
    load) reaches zero; 0 if there is no drive force left over at a standstill."""
    if not excess_n(1e-9) > 0.0:
        return 0.0
    lo, hi = 0.0, no_load_mps
    if math.isinf(hi):  # no voltage limit: double until the road load wins
        hi = 1.0
        while excess_n(hi) > 0.0 and hi < 1e4:
            lo, hi = hi, 2.0 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if excess_n(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return lo


def _single_wheel(p: Any) -> tuple[Callable[[float], float], float]:
    vc, ax, dc, dt = p.vehicle, p.axles, p.dc_machine, p.drivetrain
    stiff = p.battery.model != "constant_voltage"
    volts = dt.boost_max_ratio * (dc.supply_v if stiff else p.battery.constant_ocv_v)
    # the battery's terminal voltage sags by R_int K I under the battery current K I
    loop_ohm = dc.resistance_ohm + (0.0 if stiff else
                                    dt.boost_max_ratio ** 2 * p.battery.internal_resistance_ohm)
    m = vc.mass_kg + vc.rider_mass_kg
    rolling = longitudinal.rolling_n(m, vc.rolling_resistance, vc.gravity_mps2, 0.0)
    per_mps = dt.gear_ratio / vc.wheel_radius_m  # motor rad/s per m/s

    def excess(v: float) -> float:
        current = min(dc.current_limit_a, (volts - dc.kv_vs_per_rad * v * per_mps)
                      / loop_ohm)
        return (dc.k_nm_per_a * current * per_mps - rolling
                - longitudinal.aero_n(v, vc.air_density_kgpm3, ax.drag_coefficient,
                                      ax.frontal_area_m2))

    return excess, volts / (dc.kv_vs_per_rad * per_mps)


def _scooter(p: Any, command_a: float) -> tuple[Callable[[float], float], float]:
    vc, mc, ic, dt = p.vehicle, p.motor, p.inverter, p.drivetrain
    rm = vc.wheel_radius_m / dt.gear_ratio
    battery = make_battery(p.battery, p.step_s)
    source_v, source_ohm = battery.thevenin()
    if p.battery.model == "ecm":  # a steady current: its RC pair charged to R1 i
        source_v, source_ohm = battery.open_circuit_v(), p.battery.r0_ohm + p.battery.r1_ohm
    conductance, source_a = 1.0 / source_ohm, source_v / source_ohm
    node_w = NODE_POWER_MARGIN * source_a * source_a / (4.0 * conductance)
    rolling = vehicle_model.road_load(vc, 0.0).rolling_n
    aero_k = vehicle_model.aero_coefficient(vc)
    damping_n_per_mps = dt.damping_nm_per_radps / (rm * rm)
    eta = dt.motor_efficiency

    def drives(current: float, emf: float) -> bool:
        """Whether the bus can hold ``current`` steady against ``emf``."""
        terminal = mc.resistance_ohm * current + emf
        power = terminal * current + ic.conduction_resistance_ohm * current * current
        converted = emf * current
        if eta < 1.0:
            power += converted * (1.0 / eta - 1.0) if converted > 0.0 else -converted * (1.0 - eta)
        if power > node_w:
            return False
        bus_v = solve_bus_voltage_v(conductance, source_a, power)
        return terminal <= bus_v and power <= ic.battery_current_limit_a * bus_v

    def excess(v: float) -> float:
        w = v / rm
        emf = mc.back_emf_constant_vspr * w
        cap = min(command_a, ic.phase_current_limit_a)
        if dt.max_power_w > 0.0:
            cap = min(cap, dt.max_power_w / (mc.torque_constant_nmpa * w))
        lo, hi = 0.0, cap
        if not drives(cap, emf):
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if drives(mid, emf) else (lo, mid)
            cap = lo
        return (mc.torque_constant_nmpa * cap / rm - damping_n_per_mps * v - rolling
                - aero_k * v * v)

    return excess, source_v * rm / mc.back_emf_constant_vspr
