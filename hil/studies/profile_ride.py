"""Speed-profile rides on the study plants: the studies' own closed loops follow a scenario's
profile (drive cycle, constant speed, CSV with grade or altitude), as ``regen-hil reproduce``
rides its cycles.

* ``single_wheel`` with a speed loop (``ev-speed-pi``, ``ev-iswara``): the firmware's PI
  (``ev_speed_pi.pi_demand_nm``, the loop ``reproduce`` rides) turns the error to the profile's
  speed into a wheel-torque demand on ``plant.single_wheel.SingleWheelCar``; drive when
  positive, the machine regenerates first when negative, the friction brake takes the rest.
* ``two_axle`` (``awd-regen``): the driver follows the trace (``awd.trace_force``, the follower
  of ``awd.drive_cycle``): each step the force that brings the car from its speed to the
  profile's next-step speed, clipped to both motors; braking goes through ``awd.brake_split``
  (the coast mode's regeneration first, friction beyond it by curve I and beta). Unlike
  ``drive_cycle`` (forces worked out per route segment) the car is stepped on
  ``plant.two_axle.TwoAxleCar``, so its energy balance is an integration's.
* A ``single_wheel`` preset with ``study.brake_slip_control`` (``hev-brake``) has no speed loop:
  refused (``require_profile_ride``).

The profile's grade (a CSV's grade_pct column, linear between rows, or the grade of each
segment of its altitude_m column) reaches the
plant every step, looked up at the car's distance along the road the profile's target covers
(``SpeedProfile.grade_at``), so a car that lags the target still climbs what the file gives.
The run folder is the phase ride's (``phase_ride.record_ride``), with a
``target_speed_mps`` column (the profile's speed at the row's time, what the tracking error
compares the row's speed with, as on the scooter layout); ``throttle`` and ``brake`` record the loop's command as the phase
ride's lever fractions (single_wheel: drive over the machine's limit, braking over the friction
brake's full torque; two_axle: drive over both motors' capacity, braking over M g).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Optional

from firmware.speed_loop import PiState
from hil.errors import UserError, line_of
from plant import longitudinal

from .phase_ride import COLUMNS as PHASE_COLUMNS
from .phase_ride import record_ride, single_wheel_row

COLUMNS = PHASE_COLUMNS + ("target_speed_mps",)


def require_profile_ride(scenario: Any) -> None:
    """Refuse a profile on a study plant with no loop to follow it (the HEV braking study)."""
    from hil.scenario import rides_no_profile

    if rides_no_profile(scenario.tree):
        raise UserError(f"field profile: vehicle {scenario.vehicle!r} rides as a braking study "
                        "(plant.study.brake_slip_control = true) with no speed loop to follow a "
                        "profile: ride it with [[phase]] (throttle, brake; from "
                        "plant.vehicle.initial_speed_mps), or set "
                        "plant.study.brake_slip_control = false for the EV study's PI speed loop",
                        _profile_line(scenario), field="profile")


def _profile_line(scenario: Any) -> str:
    """``FILE:LINE`` of the scenario's ``profile`` key (the file alone where it cannot be read
    again)."""
    from hil.scenario import DATA, scenario_ref

    ref = scenario_ref(scenario)
    try:
        text = (Path(ref) if "/" in ref else DATA / "scenarios" / f"{ref}.toml").read_text(
            encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return str(scenario.source)
    line = line_of(text, "profile")
    return f"{scenario.source}:{line}" if line else str(scenario.source)


class _PiFollower:
    """The EV study's PI speed loop on ``SingleWheelCar``."""

    lead_s = 0.0  # the loop aims at the profile's speed now, as ``ev_speed_pi.simulate``

    def __init__(self, tree: Any):
        from plant.single_wheel import SingleWheelCar

        self.car = SingleWheelCar(tree)
        self.step_s, self.ledger = self.car.step_s, self.car.ledger
        self.radius_m = tree.plant.vehicle.wheel_radius_m
        self.pi = PiState()

    @property
    def speed_mps(self) -> float:
        return float(self.car.v)

    def step(self, target_mps: float, grade_pct: float) -> dict[str, float]:
        from .ev_speed_pi import pi_demand_nm

        car = self.car
        demand = pi_demand_nm(car, self.pi, target_mps)
        s = car.step(demand, grade_pct)
        return {"throttle": max(0.0, demand) / car.motor_max_wheel_nm,
                "brake": min(1.0, max(0.0, -demand) / car.brake_full_nm),
                **single_wheel_row(s, self.radius_m)}


#: A profile ride on the two_axle car brakes as the AWD study's drive cycles do, not by the
#: series strategy of a [[phase]] ride's pedal (summary.json's ``braking_note``).
AWD_BRAKING = ("braking follows the AWD study's drive-cycle reading, the coast mode's "
               "regeneration first and friction beyond it (awd.brake_split), not the series "
               "strategy of a [[phase]] ride's pedal: with full motor capacity behind the "
               "brake, LOW and HIGH would regenerate alike (hil/studies/awd.py notes)")


class _TraceFollower:
    """The AWD study's driver on ``TwoAxleCar``: aims at the profile's speed one step ahead."""

    def __init__(self, tree: Any):
        from plant.two_axle import TwoAxleCar

        self.car = TwoAxleCar(tree)
        self.tree = tree
        self.step_s, self.ledger = self.car.step_s, self.car.ledger
        self.lead_s = self.step_s
        self.mode = tree.plant.study.coast_mode

    @property
    def speed_mps(self) -> float:
        return float(self.car.v)

    def step(self, target_mps: float, grade_pct: float) -> dict[str, float]:
        from .awd import BrakeSplit, brake_split, trace_force

        car, vc = self.car, self.tree.plant.vehicle
        m, g, v0 = car.mass_kg, vc.gravity_mps2, car.v
        climb = longitudinal.grade_n(m, g, grade_pct)
        roll = longitudinal.rolling_n(m, vc.rolling_resistance, g, grade_pct) if v0 > 0.0 else 0.0
        dx = 0.5 * (v0 + target_mps) * self.step_s
        drive, split, cap = max(0.0, climb), BrakeSplit(0.0, 0.0, 0.0), car.motor_capacity_n()
        if dx > 0.0:  # else standing, to stay standing: hold against the grade
            f = trace_force(self.tree, v0, target_mps, dx, roll, climb)
            drive, cap = max(0.0, f.need_n), f.capacity_n
            if f.need_n < 0.0:
                split = brake_split(self.tree, self.mode, 0.5 * (v0 + f.v1_mps), -f.need_n, cap)
        s = car.step(drive, *split, grade_pct)
        return {"throttle": min(1.0, drive / (2.0 * cap)) if cap > 0.0 else 0.0,
                "brake": (split.regen_n + split.front_friction_n + split.rear_friction_n)
                / (m * g), **s}


def ride(scenario: Any, out_dir: Optional[Path], record_hz: float,
         progress: Optional[Callable[[int, int], None]] = None, plot: bool = True
         ) -> dict[str, Any]:
    """Ride ``scenario``'s profile on its study plant; write the run folder (none for
    ``out_dir`` None; no run.png for ``plot`` False); return the summary (the phase ride's, with the profile's tracking
    error)."""
    require_profile_ride(scenario)
    tree = scenario.tree
    follower = (_PiFollower if tree.plant.layout == "single_wheel" else _TraceFollower)(tree)
    profile = scenario.profile.road()
    h = follower.step_s
    err = {"abs": 0.0, "sq": 0.0, "n": 0}
    road = {"distance_m": 0.0}  # the car's distance along the profile's road

    def step(t: float) -> dict[str, float]:
        target = profile.speed_at(t + follower.lead_s)
        grade = profile.grade_at(road["distance_m"])
        s = follower.step(target, grade)
        road["distance_m"] += s["distance_m"]
        wanted = profile.speed_at(t + h)  # at the step's end, the time of its row
        e = s["speed_mps"] - wanted
        err["abs"] += abs(e)
        err["sq"] += e * e
        err["n"] += 1
        return {**s, "grade_pct": grade, "target_speed_mps": wanted}

    def extra() -> dict[str, Any]:
        n = max(1, err["n"])
        return {"profile": scenario.profile.name, "profile_fit": scenario.profile_fit or None,
                "controller": ("the AWD study's trace follower, coast mode "
                               f"{follower.mode} (awd.trace_force, awd.brake_split)"
                               if isinstance(follower, _TraceFollower) else
                               "the EV study's PI speed loop (firmware.speed_loop)"),
                "speed_mean_abs_err_mps": err["abs"] / n,
                "speed_rmse_mps": (err["sq"] / n) ** 0.5,
                **({} if tree.plant.layout == "single_wheel" else {"braking_note": AWD_BRAKING})}

    v0, g0 = profile.speed_at(0.0), profile.grade_at(0.0)
    return record_ride(scenario, out_dir, record_hz, follower, step, progress, COLUMNS,
                       {"grade_pct": g0, "target_speed_mps": v0}, extra, plot)
