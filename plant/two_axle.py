"""The ``two_axle`` plant layout, stepped: the AWD preset's car (REFERENCE section 4).

A point mass on two axles with rigid wheels (the study's distribution is about forces), one
equal motor per axle (constant torque below the base speed, constant power above it, constant
efficiency both ways), a constant-voltage battery with SOC by energy.

The car takes forces at the tyres, not lever positions: a drive force shared by both motors, the
front motor's regenerative braking force and the friction brakes' front and rear forces. How a
driver's levers become those forces (the coast mode, the series strategy, curve I) is the
controller's business: ``hil/studies/awd.py`` (``brake_split``) and the phase ride's adapter.

Forces are held over a step and the step's distance is its mean speed times h, so every force's
work is booked exactly and the ledger closes to rounding. Brakes and rolling resistance that
would stop the car within a step hold just what stopping needs: they never push it backwards.
"""

from __future__ import annotations

from typing import Any

from . import longitudinal
from .ledger import Ledger


def motor_force_capacity_n(tree: Any, v: float) -> float:
    """One motor's force at the tyre (N) at speed ``v``: constant torque, then constant power."""
    dt, vc = tree.plant.drivetrain, tree.plant.vehicle
    w = v * dt.gear_ratio / vc.wheel_radius_m
    t = dt.max_torque_nm
    if dt.max_power_w > 0.0 and w * t > dt.max_power_w:
        t = dt.max_power_w / w
    return t * dt.gear_ratio / vc.wheel_radius_m


def road_load_n(tree: Any, v: float) -> float:
    """Rolling resistance plus aerodynamic drag on the level at speed ``v`` (N)."""
    p = tree.plant
    m = p.vehicle.mass_kg + p.vehicle.rider_mass_kg
    return longitudinal.rolling_n(m, p.vehicle.rolling_resistance, p.vehicle.gravity_mps2, 0.0) + \
        longitudinal.aero_n(v, p.vehicle.air_density_kgpm3, p.axles.drag_coefficient,
                            p.axles.frontal_area_m2)


class TwoAxleCar:
    def __init__(self, tree: Any):
        p = self.plant = tree.plant
        self.tree = tree
        self.step_s = p.step_s
        self.mass_kg = p.vehicle.mass_kg + p.vehicle.rider_mass_kg
        bc = p.battery
        self.ocv_v = bc.constant_ocv_v
        self.capacity_j = bc.energy_capacity_wh * 3600.0
        self.soc_frac = bc.initial_soc_pct / 100.0
        self.v = p.vehicle.initial_speed_mps
        self.ledger = Ledger()
        self.ledger.start(0.5 * self.mass_kg * self.v ** 2)

    @property
    def speed_mps(self) -> float:
        return self.v

    def motor_capacity_n(self) -> float:
        """One motor's force capacity at the tyre at the present speed."""
        return motor_force_capacity_n(self.tree, self.v)

    def step(self, drive_n: float, regen_n: float, front_friction_n: float,
             rear_friction_n: float, grade_pct: float = 0.0) -> dict[str, float]:
        """Hold the forces for one step (all >= 0): ``drive_n`` from both motors, ``regen_n``
        braking from the front motor, the friction brakes' forces on each axle."""
        p, h, m, v0, led = self.plant, self.step_s, self.mass_kg, self.v, self.ledger
        vc, ax = p.vehicle, p.axles
        g = vc.gravity_mps2
        eta = p.drivetrain.motor_efficiency
        if v0 <= 0.0:  # at rest there is nothing to brake
            regen_n = front_friction_n = rear_friction_n = 0.0
        roll = longitudinal.rolling_n(m, vc.rolling_resistance, g, grade_pct) if v0 > 0.0 else 0.0
        aero = longitudinal.aero_n(v0, vc.air_density_kgpm3, ax.drag_coefficient,
                                   ax.frontal_area_m2)
        climb = longitudinal.grade_n(m, g, grade_pct)
        stopping = regen_n + front_friction_n + rear_friction_n + roll
        net = drive_n - stopping - aero - climb
        v1 = v0 + h * net / m
        if v1 < 0.0 and stopping > 0.0:
            # The brakes and rolling resistance stop the car within the step; they hold just
            # what that needs (scaled alike), and never push it backwards.
            scale = max(0.0, min(1.0, (drive_n - aero - climb + m * v0 / h) / stopping))
            regen_n, front_friction_n, rear_friction_n, roll = (
                f * scale for f in (regen_n, front_friction_n, rear_friction_n, roll))
            stopping *= scale
            net = drive_n - stopping - aero - climb
            v1 = max(0.0, v0 + h * net / m) if scale > 0.0 else v0 + h * net / m
        dx = 0.5 * (v0 + v1) * h
        friction = front_friction_n + rear_friction_n
        electric_j = drive_n * dx / eta - regen_n * dx * eta
        led.add("battery", electric_j)
        led.add("motor_loss", drive_n * dx * (1.0 / eta - 1.0) + regen_n * dx * (1.0 - eta))
        led.add("friction_brake", friction * dx)
        led.add("rolling", roll * dx)
        led.add("aero", aero * dx)
        led.add("potential", climb * dx)
        self.v = v1
        led.kinetic_j = 0.5 * m * v1 * v1
        self.soc_frac -= electric_j / self.capacity_j
        power_w = electric_j / h
        return {"speed_mps": v1, "distance_m": dx, "drive_force_n": drive_n - regen_n,
                "friction_force_n": friction, "battery_current_a": power_w / self.ocv_v,
                "battery_power_w": power_w, "soc_pct": self.soc_frac * 100.0}
