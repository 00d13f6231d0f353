"""Slip control (e-ABS): limit a braking torque so that the braked wheel does not lock.

Slip while braking is ``(v - w r) / max(v, eps)``: 0 while the wheel rolls freely, 1 when it is
locked.  Two modulators turn a requested braking torque into a limited one (any consistent
unit: the scooter uses regen motor current in A, the HEV single-wheel study brake torque in
N m):

- :class:`SlipController`, a PI on the slip (the HEV study, which knows the vehicle speed);
- :class:`ReleaseReapply`, the scooter's e-ABS, a production-style cycle: on excess slip drop
  the torque, let the wheel spin back up, re-anchor the reference speed on it, reapply on a
  ramp from a share of the torque that locked.

The scooter senses only its front wheel, so the vehicle speed is a reference estimated by
:class:`VehicleSpeedEstimator`: it follows the wheel while the wheel slows plausibly, and while
the wheel slows faster than the applied brakes can slow the vehicle
(:func:`plausible_decel_mps2`) it falls only at that rate.  The wheel then looks slower than the
reference, which is slip.  The bound must be tight: on ice the vehicle slows at ~0.8 m/s^2,
and a reference falling at the 7 m/s^2 a vehicle can do on a dry road collapses onto a locking
wheel within ~0.2 s (measured slip 0, e-ABS lets go).  The release-reapply cycle corrects what
drift remains, each time the wheel has spun back up to the vehicle speed.  Upward the reference
follows the wheel only as fast as a vehicle can accelerate: one glitched Hall period (a good
frame reading hundreds of m/s) moves it by max_accel x dt (1.4 cm/s at 7 m/s^2 and 2 ms), not
to that speed for the next minute.

All are small state records with :meth:`reset` (or pure functions), nothing allocated per step.
"""

from typing import Optional

DEFAULT_EPS_MPS = 0.5  # below this vehicle speed slip is measured against eps, not v


def slip_ratio(wheel_speed_mps: float, vehicle_speed_mps: float,
               eps_mps: float = DEFAULT_EPS_MPS) -> float:
    """Braking slip (v - w r) / max(v, eps), clamped to -1..1 (positive = wheel slower)."""
    slip = (vehicle_speed_mps - wheel_speed_mps) / max(vehicle_speed_mps, eps_mps)
    return max(-1.0, min(1.0, slip))


class SlipController:
    """PI slip controller that bounds a braking-torque request (magnitudes, >= 0).

    Constructor:
    - ``kp``: proportional gain, torque per unit of slip error;
    - ``ki``: integral gain, torque per unit of slip error per second;
    - ``target_slip``: slip held while the request is too strong for the road (e.g. 0.05 wet,
      0.1 dry);
    - ``torque_min`` / ``torque_max``: bounds of the limited output (``torque_min`` is the
      least braking torque kept even while slipping, usually 0);
    - ``eps_mps``: speed floor of the slip denominator.

    The integrator *is* the torque limit.  It never rises above the present request (clamping
    anti-windup).  While the wheel rolls (slip at or below target and not limiting) the limit
    follows the request, so the output equals the request; when slip exceeds the target the
    limit falls from the present torque (bumpless) and settles where the slip equals the
    target; it hands back to the request once the integrator has climbed back up to it.
    """

    __slots__ = ("kp", "ki", "target_slip", "torque_min", "torque_max", "eps_mps",
                 "limit", "slip", "limiting")

    def __init__(self, kp: float, ki: float, target_slip: float, torque_min: float,
                 torque_max: float, eps_mps: float = DEFAULT_EPS_MPS) -> None:
        if not (kp >= 0.0 and ki >= 0.0):
            raise ValueError("SlipController: kp and ki must be >= 0")
        if not 0.0 < target_slip < 1.0:
            raise ValueError("SlipController: target_slip must be in (0, 1)")
        if not 0.0 <= torque_min <= torque_max:
            raise ValueError("SlipController: need 0 <= torque_min <= torque_max")
        if not eps_mps > 0.0:
            raise ValueError("SlipController: eps_mps must be > 0")
        self.kp = kp
        self.ki = ki
        self.target_slip = target_slip
        self.torque_min = torque_min
        self.torque_max = torque_max
        self.eps_mps = eps_mps
        self.limit = torque_max  # integrator: the present torque limit
        self.slip = 0.0  # last computed slip, for logging
        self.limiting = False  # True while the output is below the request

    def reset(self) -> None:
        """Forget the integrator (power-up, or the brake released)."""
        self.limit = self.torque_max
        self.slip = 0.0
        self.limiting = False

    def update(self, wheel_speed_mps: float, vehicle_speed_mps: float,
               regen_torque_request: float, dt_s: float) -> float:
        """One control period: return the braking torque to apply (0 .. request).

        ``wheel_speed_mps`` is the wheel's surface speed w r, ``vehicle_speed_mps`` the
        (estimated) vehicle speed, ``regen_torque_request`` the wanted braking torque
        (magnitude), ``dt_s`` the period.
        """
        request = max(0.0, min(self.torque_max, regen_torque_request))
        self.slip = slip_ratio(wheel_speed_mps, vehicle_speed_mps, self.eps_mps)
        error = self.target_slip - self.slip  # negative while slipping too much
        upper = request
        lower = min(self.torque_min, upper)
        if not self.limiting and error >= 0.0:
            self.limit = upper  # rolling freely: the limit follows the request at once
        else:
            self.limit = max(lower, min(upper, self.limit + self.ki * error * dt_s))
        output = max(lower, min(upper, self.limit + self.kp * min(0.0, error)))
        # The proportional part acts only against excess slip: below the target the limit is the
        # request anyway, and a positive kp term would only hide the integrator's state.
        self.limiting = output < request
        return output


def plausible_decel_mps2(regen_torque_nm: float, wheel_radius_m: float, mass_kg: float,
                         rear_brake_decel_mps2: float, road_decel_mps2: float,
                         margin_mps2: float, front_load_fraction: float,
                         slip_control_active: bool, max_decel_mps2: float) -> float:
    """Largest deceleration (m/s^2, > 0) the vehicle can have under the braking applied now.

    The front tyre transmits at most the regen torque at the wheel, ``a_f = T / (r m)`` (while
    the wheel slows, part of T only decelerates the wheel itself).  Before slip control is
    active the rear mechanical brake may add its full nominal ``rear_brake_decel_mps2`` (the
    caller scales it by the lever); once slip control is active the front tyre is at the road's
    grip, ``mu ~ a_f / (f g)`` with ``f`` the front load share, and the rear tyre on the same
    road can give at most ``mu (1 - f) g``, so the vehicle decelerates at most at ``a_f / f``
    (when that is less).  Rolling resistance and drag add ``road_decel_mps2``, and a margin is
    kept on top.  The result never exceeds ``max_decel_mps2`` (best road, all brakes).

    This is what lets a reference speed stay with the vehicle while the front wheel locks: on
    ice the vehicle slows at ~0.8 m/s^2, and a bound of several m/s^2 lets the reference fall
    onto the skidding wheel within a fraction of a second.
    """
    front_mps2 = max(0.0, regen_torque_nm) / (wheel_radius_m * mass_kg)
    rear_mps2 = max(0.0, rear_brake_decel_mps2)
    if slip_control_active:
        rear_mps2 = min(rear_mps2, front_mps2 * (1.0 - front_load_fraction) / front_load_fraction)
    decel = front_mps2 + rear_mps2 + road_decel_mps2 + margin_mps2
    return max(1e-3, min(max_decel_mps2, decel))


class VehicleSpeedEstimator:
    """Vehicle speed (m/s) from the single sensed wheel, with bounded deceleration and
    acceleration.

    ``max_decel_mps2`` is the largest deceleration the vehicle itself can have (all brakes,
    best road); a wheel slowing faster than that is slipping, and the estimate falls at that
    rate instead of following it.  ``max_accel_mps2`` (default: ``max_decel_mps2``, the same
    road grip) bounds its rise the same way: a vehicle cannot speed up faster than its
    traction allows, so a wheel reading that rises faster (a spinning wheel, or one glitched
    Hall period reading hundreds of m/s) is followed only at that rate.  From standstill
    (estimate 0: after power-up, or once the wheel has read 0 long enough) the reading is taken
    as it is, so the estimate starts at the first reading of a launch, or at the speed of a
    vehicle powered up while rolling; a glitched reading there is not caught by this bound.

    :meth:`update` may be given a tighter deceleration bound for the present step (see
    :func:`plausible_decel_mps2`: what the brakes applied now can actually do); :meth:`anchor`
    sets the estimate to the wheel once the wheel is known to roll with the vehicle (after a
    release of the slip control).
    """

    __slots__ = ("max_decel_mps2", "max_accel_mps2", "speed_mps")

    def __init__(self, max_decel_mps2: float, max_accel_mps2: Optional[float] = None) -> None:
        if not max_decel_mps2 > 0.0:
            raise ValueError("VehicleSpeedEstimator: max_decel_mps2 must be > 0")
        if max_accel_mps2 is None:
            max_accel_mps2 = max_decel_mps2
        if not max_accel_mps2 > 0.0:
            raise ValueError("VehicleSpeedEstimator: max_accel_mps2 must be > 0")
        self.max_decel_mps2 = max_decel_mps2
        self.max_accel_mps2 = max_accel_mps2
        self.speed_mps = 0.0

    def reset(self) -> None:
        """Standstill."""
        self.speed_mps = 0.0

    def update(self, wheel_speed_mps: float, dt_s: float,
               decel_bound_mps2: float = -1.0) -> float:
        """One period; return the estimate (>= 0).

        The estimate follows the wheel while it changes plausibly; it stays above a wheel
        slowing faster than the deceleration bound, and below one rising faster than
        ``max_accel_mps2`` (except from standstill, where it takes the reading).
        ``decel_bound_mps2`` (if > 0) is this step's largest plausible deceleration; it is
        capped by ``max_decel_mps2``.
        """
        if self.speed_mps <= 0.0:
            self.speed_mps = max(0.0, wheel_speed_mps)
            return self.speed_mps
        decel = self.max_decel_mps2
        if 0.0 < decel_bound_mps2 < decel:
            decel = decel_bound_mps2
        floor_mps = self.speed_mps - decel * dt_s
        ceiling_mps = self.speed_mps + self.max_accel_mps2 * dt_s
        self.speed_mps = max(0.0, floor_mps, min(wheel_speed_mps, ceiling_mps))
        return self.speed_mps

    def anchor(self, wheel_speed_mps: float) -> None:
        """The wheel rolls with the vehicle: take its speed as the estimate."""
        self.speed_mps = max(0.0, wheel_speed_mps)


ABS_OFF = 0  # the request passes unchanged
ABS_RELEASE = 1  # regen dropped: the wheel spins back up to the vehicle speed
ABS_REAPPLY = 2  # regen ramps back up from a fraction of the level that locked the wheel


class ReleaseReapply:
    """e-ABS as production ABS does it: release the braking torque, let the wheel spin back up,
    re-anchor the reference speed on it, then reapply gradually.

    Constructor:
    - ``target_slip``: slip (against the reference speed) that starts a release;
    - ``reapply_fraction``: the reapply starts at this share of the torque that locked;
    - ``reapply_rate``: torque per second of the reapply ramp;
    - ``settle_s``: the release ends once the wheel, after rising, has not risen for this long
      (it rolls with the vehicle again);
    - ``max_release_s``: the release ends after this long whatever the wheel does;
    - ``eps_mps``: speed floor of the slip denominator;
    - ``min_speed_mps``: below this reference speed the cycle is off (the request passes): a
      wheel sensor reading 0 near standstill is no lock, and regen is faded out there anyway.

    After each release :attr:`anchor_mps` is the wheel's speed when it stopped rising (the
    vehicle speed), for the caller to re-anchor its reference on; otherwise it is -1.  The
    cycle hands back to the request once the ramp reaches it without a new lock.  Any torque
    unit works (the scooter uses regen current in A).

    ``release_s`` and ``since_peak_s`` stay sums of ``dt_s`` in seconds, compared with their
    times as they are, without the half-period allowance the other timers had: no step count
    fixed at configuration matches them exactly (they round a time up to whole periods, not to
    the nearest, and a time the period divides now and then one period late: 0.05 s at 5 ms
    took 11 periods), and the law takes any ``dt_s``.
    """

    __slots__ = ("target_slip", "reapply_fraction", "reapply_rate", "settle_s", "max_release_s",
                 "eps_mps", "phase", "limiting", "slip", "level", "memory", "low_mps",
                 "peak_mps", "since_peak_s", "release_s", "anchor_mps", "min_speed_mps")

    def __init__(self, target_slip: float, reapply_fraction: float, reapply_rate: float,
                 settle_s: float, max_release_s: float, eps_mps: float = DEFAULT_EPS_MPS,
                 min_speed_mps: float = 0.0) -> None:
        if not 0.0 < target_slip < 1.0:
            raise ValueError("ReleaseReapply: target_slip must be in (0, 1)")
        if not 0.0 <= reapply_fraction <= 1.0:
            raise ValueError("ReleaseReapply: reapply_fraction must be in [0, 1]")
        if not reapply_rate > 0.0:
            raise ValueError("ReleaseReapply: reapply_rate must be > 0")
        if not 0.0 < settle_s <= max_release_s:
            raise ValueError("ReleaseReapply: need 0 < settle_s <= max_release_s")
        if not eps_mps > 0.0:
            raise ValueError("ReleaseReapply: eps_mps must be > 0")
        if not min_speed_mps >= 0.0:
            raise ValueError("ReleaseReapply: min_speed_mps must be >= 0")
        self.min_speed_mps = min_speed_mps
        self.target_slip = target_slip
        self.reapply_fraction = reapply_fraction
        self.reapply_rate = reapply_rate
        self.settle_s = settle_s
        self.max_release_s = max_release_s
        self.eps_mps = eps_mps
        self.phase = ABS_OFF
        self.limiting = False
        self.slip = 0.0
        self.level = 0.0  # torque output last period
        self.memory = 0.0  # torque at which the wheel last started to lock
        self.low_mps = 0.0
        self.peak_mps = 0.0
        self.since_peak_s = 0.0
        self.release_s = 0.0
        self.anchor_mps = -1.0

    def reset(self) -> None:
        """Power-up, or the brake released."""
        self.phase = ABS_OFF
        self.limiting = False
        self.slip = 0.0
        self.level = 0.0
        self.memory = 0.0
        self.release_s = 0.0
        self.since_peak_s = 0.0
        self.anchor_mps = -1.0

    def _release(self, wheel_speed_mps: float) -> None:
        self.phase = ABS_RELEASE
        self.memory = self.level
        self.low_mps = self.peak_mps = wheel_speed_mps
        self.since_peak_s = 0.0
        self.release_s = 0.0

    def update(self, wheel_speed_mps: float, reference_speed_mps: float,
               torque_request: float, dt_s: float) -> float:
        """One control period: return the braking torque to apply (0 .. request)."""
        request = max(0.0, torque_request)
        self.slip = slip_ratio(wheel_speed_mps, reference_speed_mps, self.eps_mps)
        self.anchor_mps = -1.0
        if request <= 0.0 or reference_speed_mps < self.min_speed_mps:
            self.phase = ABS_OFF
        elif self.phase == ABS_RELEASE:
            self.release_s += dt_s
            if wheel_speed_mps < self.low_mps:  # still falling (the current decays)
                self.low_mps = self.peak_mps = wheel_speed_mps
                self.since_peak_s = 0.0
            elif wheel_speed_mps > self.peak_mps:  # spinning back up
                self.peak_mps = wheel_speed_mps
                self.since_peak_s = 0.0
            else:
                self.since_peak_s += dt_s
            if ((self.peak_mps > self.low_mps and self.since_peak_s >= self.settle_s)
                    or self.release_s >= self.max_release_s):
                self.anchor_mps = self.peak_mps
                self.phase = ABS_REAPPLY
                self.level = self.reapply_fraction * self.memory
                self.slip = 0.0
        elif self.slip > self.target_slip:
            self.level = min(self.level, request) if self.phase == ABS_REAPPLY else request
            self._release(wheel_speed_mps)
        elif self.phase == ABS_REAPPLY:
            self.level = min(request, self.level + self.reapply_rate * dt_s)
            if self.level >= request:
                self.phase = ABS_OFF
        if self.phase == ABS_OFF:
            self.level = request
        elif self.phase == ABS_RELEASE:
            self.level = 0.0
        self.limiting = self.phase != ABS_OFF
        return self.level
