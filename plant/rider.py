"""Riders: what moves the throttle and the brake lever.

``SpeedFollower`` tracks a speed profile with a PI on the speed error (anti-windup by
conditional integration): a positive output opens the throttle (0..1), a negative one pulls the
brake lever (0..1), with a dead zone between them so it does not dither, and the throttle is
released fully for one step before the lever moves.  Like a human rider it corrects a speed
error only once it notices it (``notice_speed_error_mps``), until the speed looks right again
(``settle_speed_error_mps``), and holds the levers still in between; it lets go of the throttle
where the scooter waits for it to (``interlock``: a safe-start interlock) and where its target
is 0 and it has (nearly) stopped; told to stand still while rolling backwards, it brakes the
roll as it would a forward one. Held by cruise control (``cruise``) below the speed it wants,
it lets go of the throttle and twists it again, as a rider of the stock scooter does: cruise
keeps the speed while the throttle is let go and hands control back once it opens again.
``PhaseRider`` plays open-loop phases.
Both answer ``command(t_s, speed_mps, step_s, distance_m[, interlock, cruise]) ->
RiderCommand``:
``distance_m`` is
the vehicle's distance along the road, where ``SpeedFollower`` looks up the profile's grade (the
road is a place: a rider who lags the profile still rides the road the file gives); a phase is
a time span, so ``PhaseRider``'s grade goes by time and it ignores the distance.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from .config import RiderConfig
from .profile import SpeedProfile


class RiderCommand(NamedTuple):
    throttle: float  # 0..1
    brake: float  # 0..1, the mechanical brake lever
    grade_pct: float  # the road under the rider now


class SpeedFollower:
    """PI speed tracking through throttle and brake lever."""

    def __init__(self, config: RiderConfig, profile: SpeedProfile):
        self.config = config
        self.profile = profile
        self.integral = 0.0  # the integral term's contribution to the output (dimensionless)
        self.throttle = 0.0
        self.brake = 0.0
        self.correcting = 0  # the sign of the speed error being corrected; 0: levers held
        self.output = 0.0  # last PI output, -1 (full brake lever) .. 1 (full throttle)
        self.held_by_cruise_s = 0.0  # how long cruise has held it below a speed it wants
        self.letting_go_s = 0.0  # what is left of letting go of the throttle to leave cruise

    @property
    def duration_s(self) -> float:
        return self.profile.duration_s

    def command(self, t_s: float, speed_mps: float, step_s: float,
                distance_m: float, interlock: bool = False, cruise: bool = False) -> RiderCommand:
        """The levers now. ``interlock``: the scooter shows it waits for the throttle to be
        let go (a safe-start interlock): the rider holding it open for a correction would wait
        for good. ``cruise``: the scooter shows cruise control holding the speed, which an
        opened throttle cannot raise (at full throttle it cannot open further)."""
        cfg = self.config
        target_mps = self.profile.speed_at(t_s)
        grade_pct = self.profile.grade_at(distance_m)
        # A rider told to stand still who rolls backwards (a hill, ``allow_rollback``) brakes
        # that roll to a stop as a forward one: the lever brakes either way. Judged by the
        # signed speed it counted as stopped, let go of everything and rolled on.
        stopping = target_mps <= 0.0
        error = target_mps - (abs(speed_mps) if stopping else speed_mps)
        # A rider told to stand still who has (nearly) stopped lets go of the throttle (the
        # brake may stay held): held where a correction left it, it stayed open at a standstill.
        let_go = interlock or (stopping and abs(speed_mps) <= cfg.notice_speed_error_mps)
        # A rider corrects a speed error once it is noticed, until the speed looks right again,
        # and holds the levers still in between. One reacting to every mm/s held the throttle on
        # the firmware's drive/coast edge down a slope, between drive and coast regen several
        # times a second.
        if self.correcting != 0 and self.correcting * error <= cfg.settle_speed_error_mps:
            self.correcting = 0
            self.integral = self.output  # the levers stay where the correction left them
        if let_go and self.integral > 0.0:
            self.integral = 0.0
        if self.correcting == 0 and abs(error) > cfg.notice_speed_error_mps:
            self.correcting = 1 if error > 0.0 else -1
        if self.correcting == 0:
            error = 0.0
        # Cruise holding it below a speed it wants: once it has noticed for a reaction time
        # that the throttle does nothing, it lets go (cruise keeps the speed) and twists again
        # (which releases cruise). Held at full throttle it stayed at the speed cruise took.
        if cruise and self.correcting > 0 and self.letting_go_s <= 0.0:
            self.held_by_cruise_s += step_s
            if self.held_by_cruise_s >= cfg.cruise_reaction_s:
                self.held_by_cruise_s = 0.0
                self.letting_go_s = cfg.cruise_let_go_s
        else:
            self.held_by_cruise_s = 0.0
        letting_go = self.letting_go_s > 0.0
        if letting_go:
            self.letting_go_s -= step_s
        p = cfg.kp_per_mps * error
        u = p + self.integral
        # Integrate only while the output is not saturated in the error's direction (nor
        # towards the throttle while letting go of it).
        if not ((u >= 1.0 and error > 0.0) or (u <= -1.0 and error < 0.0)
                or ((let_go or letting_go) and error > 0.0)):
            self.integral += cfg.ki_per_m * error * step_s
            if self.integral > 1.0:
                self.integral = 1.0
            elif self.integral < -1.0:
                self.integral = -1.0
            u = p + self.integral
        u = 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
        if let_go and u > 0.0:
            u = 0.0
        self.output = u
        dz = cfg.dead_zone
        throttle = (u - dz) / (1.0 - dz) if u > dz and not letting_go else 0.0
        brake = (-u - dz) / (1.0 - dz) if u < -dz else 0.0
        if (brake > 0.0 and self.throttle > 0.0) or (throttle > 0.0 and self.brake > 0.0):
            throttle = brake = 0.0  # one hand at a time: release first
        self.throttle, self.brake = throttle, brake
        return RiderCommand(throttle, brake, grade_pct)


class Phase(NamedTuple):
    """One open-loop phase: lever positions (0..1) and road grade held for ``duration_s``."""

    duration_s: float
    throttle: float = 0.0
    brake: float = 0.0
    grade_pct: float = 0.0


class PhaseRider:
    """Open-loop phases of (duration_s, throttle, brake[, grade_pct]); idle after the last."""

    def __init__(self, phases: Sequence[Sequence[float]]):
        self.phases = tuple(Phase(*p) for p in phases)
        ends = []
        t = 0.0
        for p in self.phases:
            t += p.duration_s
            ends.append(t)
        self.ends_s = tuple(ends)

    @property
    def duration_s(self) -> float:
        return self.ends_s[-1] if self.ends_s else 0.0

    #: A phase ends at the first step at or after its end time; this much below counts as at
    #: it (float sums: 0.8 + 2.1 s of phases end at 2.9000000000000004 s, and the step at
    #: 1450 x 2 ms, 2.9 s, would still be in the second phase).
    END_TOLERANCE_S = 1e-9

    def command(self, t_s: float, speed_mps: float, step_s: float,
                distance_m: float, interlock: bool = False, cruise: bool = False) -> RiderCommand:
        """The phase's levers at ``t_s``: open-loop, so ``interlock`` and ``cruise`` change
        nothing (the scenario's phases are what is ridden; a ride says where the firmware
        waited)."""
        for end, p in zip(self.ends_s, self.phases):
            if t_s < end - self.END_TOLERANCE_S:
                return RiderCommand(p.throttle, p.brake, p.grade_pct)
        last = self.phases[-1].grade_pct if self.phases else 0.0
        return RiderCommand(0.0, 0.0, last)
