"""Longitudinal vehicle dynamics for the study layouts (single wheel, two axles):

    M dv/dt = Fx_total - F_aero - F_roll - F_grade
    F_aero = rho Cd A v |v| / 2,  F_roll = Crr M g cos(theta),  F_grade = M g sin(theta)
    Fz_front = M (lr g cos + h a) / (lf + lr) when braking (a = deceleration > 0),
    Fz_rear  = M (lf g cos - h a) / (lf + lr)

Drag and rolling resistance oppose the motion in either direction: ``aero_n`` is signed like the
speed (v |v|), ``rolling_n`` is a magnitude that ``plant.vehicle.advance`` (the scooter's
integrator: Coulomb friction, exact stop at zero speed, static hold at rest, ``allow_rollback``)
turns against the motion. This module gives the forces and the axle loads.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class AxleLoads(NamedTuple):
    front_n: float
    rear_n: float


def axle_loads(mass_kg: float, lf_m: float, lr_m: float, cg_height_m: float,
               decel_mps2: float, gravity_mps2: float = 9.81, grade_pct: float = 0.0) -> AxleLoads:
    """Front/rear normal loads with load transfer; ``decel_mps2`` > 0 when braking
    (lf, lr: CG to front and rear axle)."""
    cos = math.cos(math.atan(grade_pct / 100.0))
    base = lf_m + lr_m
    front = mass_kg * (lr_m * gravity_mps2 * cos + cg_height_m * decel_mps2) / base
    rear = mass_kg * (lf_m * gravity_mps2 * cos - cg_height_m * decel_mps2) / base
    return AxleLoads(front, rear)


def aero_n(speed_mps: float, air_density_kgpm3: float, drag_coefficient: float,
           frontal_area_m2: float) -> float:
    """Drag rho Cd A v |v| / 2 (N), signed like the speed: positive opposes forward motion,
    negative (rolling backwards) opposes backward motion."""
    return 0.5 * air_density_kgpm3 * drag_coefficient * frontal_area_m2 * speed_mps * abs(speed_mps)


def rolling_n(mass_kg: float, crr: float, gravity_mps2: float, grade_pct: float) -> float:
    return crr * mass_kg * gravity_mps2 * math.cos(math.atan(grade_pct / 100.0))


def grade_n(mass_kg: float, gravity_mps2: float, grade_pct: float) -> float:
    """Grade force, positive uphill (opposes forward motion)."""
    return mass_kg * gravity_mps2 * math.sin(math.atan(grade_pct / 100.0))


def ideal_brake_split(decel_mps2: float, lf_m: float, lr_m: float, cg_height_m: float,
                      gravity_mps2: float = 9.81) -> tuple[float, float]:
    """Curve I: the front and rear shares of a total braking force that lock both axles together,
    F_f / F_r = Fz_f / Fz_r = (lr + z h) / (lf - z h), z = decel / g."""
    z = decel_mps2 / gravity_mps2
    front = lr_m + z * cg_height_m
    rear = lf_m - z * cg_height_m
    total = front + rear
    return front / total, rear / total
