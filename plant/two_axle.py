"""The ``two_axle`` plant layout, stepped: the AWD preset's car (REFERENCE section 4).

A point mass on two axles with rigid wheels (the study's distribution is about forces), one
equal motor per axle (constant torque below the base speed, constant power above it, constant
efficiency both ways), a constant-voltage battery with SOC by energy that the motors never take
past full (regeneration beyond it goes to the friction brakes) nor below empty (the drive falls
to what the battery still holds).

The car takes forces at the tyres, not lever positions: a drive force shared by both motors, the
front motor's regenerative braking force and the friction brakes' front and rear forces. How a
driver's levers become those forces (the coast mode, the series strategy, curve I) is the
controller's business: ``hil/studies/awd.py`` (``brake_split``) and the phase ride's adapter.

Forces are held over a step and integrated by ``plant.vehicle.advance`` (as on the scooter), so
every force's work is booked exactly and the ledger closes to rounding. Brakes and rolling
resistance are Coulomb friction: they oppose the motion in either direction, stop the car at the
exact zero crossing and hold it at rest; drag is k v |v|. ``plant.vehicle.allow_rollback``
decides whether a grade can roll the car backwards.
"""

from __future__ import annotations

from typing import Any

from . import longitudinal, vehicle
from .battery import EMPTY_MARGIN_FRAC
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

    def regen_headroom_j(self) -> float:
        """Energy the battery can still take before it is full (J, >= 0)."""
        return max(0.0, (1.0 - self.soc_frac) * self.capacity_j)

    def drive_headroom_j(self) -> float:
        """Energy the battery can still give before it is empty (J, >= 0), less
        ``plant.battery.EMPTY_MARGIN_FRAC`` of its capacity (so that rounding never takes the
        SOC below 0 %)."""
        return max(0.0, (self.soc_frac - EMPTY_MARGIN_FRAC) * self.capacity_j)

    def step(self, drive_n: float, regen_n: float, front_friction_n: float,
             rear_friction_n: float, grade_pct: float = 0.0,
             rear_regen_n: float = 0.0) -> dict[str, float]:
        """Hold the forces for one step (all >= 0): ``drive_n`` from both motors, ``regen_n``
        braking from the front motor (``rear_regen_n`` from the rear one), the friction brakes'
        forces on each axle.

        ``plant.vehicle.advance`` integrates (the scooter's mechanism): the brakes and rolling
        resistance are Coulomb friction against the motion in either direction, drag is
        k v |v|; a car that would cross zero stops there at the exact crossing, and at rest it
        holds unless the drive and grade forces overcome the friction, rolling backwards only
        with ``plant.vehicle.allow_rollback``. A held car does no work, so the ledger closes
        with nothing booked for the holding force. The motor regenerates only moving forwards
        and only into a battery that is not full: regeneration the battery cannot take this
        step goes to the same axle's friction brake (same force, so the same motion). The
        motors draw no more than the battery still holds: at empty the drive force falls to
        what is left, zero at 0 %."""
        p, h, m, v0, led = self.plant, self.step_s, self.mass_kg, self.v, self.ledger
        vc, ax = p.vehicle, p.axles
        g = vc.gravity_mps2
        eta = p.drivetrain.motor_efficiency
        if v0 <= 0.0:  # regeneration needs forward motion; the friction brakes still hold
            front_friction_n += regen_n
            rear_friction_n += rear_regen_n
            regen_n = rear_regen_n = 0.0
        roll = longitudinal.rolling_n(m, vc.rolling_resistance, g, grade_pct)
        aero = abs(longitudinal.aero_n(v0, vc.air_density_kgpm3, ax.drag_coefficient,
                                       ax.frontal_area_m2))
        climb = longitudinal.grade_n(m, g, grade_pct)
        friction = front_friction_n + rear_friction_n
        vs = vehicle.advance(v0, drive_n, climb, regen_n + rear_regen_n + friction + roll, aero,
                             m, h, vc.allow_rollback)
        left_j = self.drive_headroom_j()
        if drive_n * vs.distance_m > left_j * eta:
            # an empty battery gives no more: the drive falls to what it still holds (without
            # counting this step's regeneration; less drive moves the car less, so it draws
            # less than that)
            drive_n *= left_j * eta / (drive_n * vs.distance_m)
            vs = vehicle.advance(v0, drive_n, climb, regen_n + rear_regen_n + friction + roll,
                                 aero, m, h, vc.allow_rollback)
        v1, dx = vs.speed_mps, vs.distance_m
        adx = abs(dx)
        regen_j = (regen_n + rear_regen_n) * adx * eta
        headroom_j = self.regen_headroom_j()
        if regen_j > headroom_j:  # a full battery takes no more: each axle's friction brake does it
            keep = headroom_j / regen_j
            front_friction_n += regen_n * (1.0 - keep)
            rear_friction_n += rear_regen_n * (1.0 - keep)
            friction = front_friction_n + rear_friction_n
            regen_n *= keep
            rear_regen_n *= keep
            regen_j = headroom_j
        drive_j = drive_n * dx  # motor work on the car (negative: driven backwards)
        drive_elec_j = drive_j / eta if drive_j >= 0.0 else drive_j * eta
        electric_j = drive_elec_j - regen_j
        led.add("battery", electric_j)
        led.add("motor_loss", drive_elec_j - drive_j
                + (regen_n + rear_regen_n) * adx * (1.0 - eta))
        led.add("friction_brake", friction * adx)
        led.add("rolling", roll * adx)
        led.add("aero", aero * adx)
        led.add("potential", climb * dx)
        self.v = v1
        led.kinetic_j = 0.5 * m * v1 * v1
        self.soc_frac -= electric_j / self.capacity_j
        power_w = electric_j / h + 0.0  # + 0.0: a held car reports 0, not -0
        return {"speed_mps": v1, "distance_m": dx, "drive_force_n": drive_n - regen_n - rear_regen_n,
                "friction_force_n": friction, "battery_current_a": power_w / self.ocv_v,
                "battery_power_w": power_w, "soc_pct": self.soc_frac * 100.0}
