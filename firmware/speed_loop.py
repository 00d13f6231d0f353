"""Speed loop: the PI speed controller, cruise control and the top-speed limiter.

Throttle is torque mode (motor current = throttle x max drive current), like the stock
controller; the speed loop only takes over in cruise, and the limiter shapes whatever current
is demanded near and above the top speed.  Currents are motor currents in A, positive drives,
negative regenerates; speeds are in m/s.
"""


class PiState:
    """Integrator of one PI controller (A) and its last output (A, for the rate limit)."""

    __slots__ = ("integral_a", "output_a")

    def __init__(self) -> None:
        self.integral_a = 0.0
        self.output_a = 0.0


def pi_engage(state: PiState, present_a: float, proportional_a: float) -> None:
    """Bumpless transfer: start the PI so that its first output equals ``present_a``
    (the current already being commanded) given this step's proportional term."""
    state.integral_a = present_a - proportional_a
    state.output_a = present_a


def rate_limited_pi_step(state: PiState, error_mps: float, kp_a_per_mps: float,
                         ki_a_per_m: float, period_s: float, out_min_a: float, out_max_a: float,
                         rate_a_per_s: float) -> float:
    """PI step whose output also moves at most ``rate_a_per_s`` per second (0 = no limit).

    The rate window is handed to :func:`pi_step` as its output limits, so the clamping
    anti-windup also holds the integrator while the rate limit is active.
    """
    lo, hi = out_min_a, out_max_a
    if rate_a_per_s > 0.0:
        step_a = rate_a_per_s * period_s
        previous_a = max(out_min_a, min(out_max_a, state.output_a))
        lo = max(out_min_a, previous_a - step_a)
        hi = min(out_max_a, previous_a + step_a)
    state.output_a = pi_step(state, error_mps, kp_a_per_mps, ki_a_per_m, period_s, lo, hi)
    return state.output_a


def pi_step(state: PiState, error_mps: float, kp_a_per_mps: float, ki_a_per_m: float,
            period_s: float, out_min_a: float, out_max_a: float) -> float:
    """One PI update on a speed error (m/s); returns the clamped current demand (A).

    Clamping anti-windup: the integrator keeps its value whenever the output is saturated and
    the error would drive it further into saturation, so it never grows while the output
    cannot follow, and recovery from saturation is immediate.
    """
    proportional_a = kp_a_per_mps * error_mps
    candidate_a = state.integral_a + ki_a_per_m * error_mps * period_s
    output_a = proportional_a + candidate_a
    if output_a > out_max_a:
        if error_mps < 0.0:
            state.integral_a = max(out_min_a, min(out_max_a, candidate_a))
        return out_max_a
    if output_a < out_min_a:
        if error_mps > 0.0:
            state.integral_a = max(out_min_a, min(out_max_a, candidate_a))
        return out_min_a
    state.integral_a = candidate_a
    return output_a


class CruiseState:
    """Cruise control memory: engagement, target and the steadiness count (periods)."""

    __slots__ = ("engaged", "target_speed_mps", "steady_steps", "steady_ref_throttle",
                 "steady_ref_speed_mps", "min_throttle_since_engage", "button_was_pressed", "pi")

    def __init__(self) -> None:
        self.pi = PiState()
        self.engaged = False
        self.target_speed_mps = 0.0
        self.steady_steps = 0
        self.steady_ref_throttle = 0.0
        self.steady_ref_speed_mps = 0.0
        self.min_throttle_since_engage = 0.0
        self.button_was_pressed = False

    def reset(self) -> None:
        """Disengage and forget the steadiness timer."""
        self.engaged = False
        self.target_speed_mps = 0.0
        self.steady_steps = 0
        self.steady_ref_throttle = 0.0
        self.steady_ref_speed_mps = 0.0
        self.min_throttle_since_engage = 0.0
        self.pi.integral_a = 0.0
        self.pi.output_a = 0.0
        # button_was_pressed is kept: a button held through a reset must not re-trigger.


def _engage(state: CruiseState, speed_mps: float, throttle: float, present_command_a: float,
            speed_limit_mps: float) -> None:
    state.engaged = True
    state.target_speed_mps = min(speed_mps, speed_limit_mps)
    state.min_throttle_since_engage = throttle
    # Bumpless: start the integrator at the current the motor was already commanded.
    state.pi.integral_a = present_command_a
    state.pi.output_a = present_command_a


def cruise_update(state: CruiseState, enabled: bool, throttle: float, braking: bool,
                  button_pressed: bool, speed_mps: float, present_command_a: float,
                  engage_steps: int, tolerance: float, speed_tolerance_mps: float,
                  min_speed_mps: float, speed_limit_mps: float) -> bool:
    """Advance cruise engagement by one step; return True while cruise is engaged.

    Engages when the throttle (fraction, > 0) has stayed within ``tolerance`` of one value and
    the speed within ``speed_tolerance_mps`` of one value for ``engage_steps`` control periods
    (``cruise_engage_delay_s`` in whole periods) above ``min_speed_mps`` (as the stock M365:
    after a steady speed, so a throttle held while still accelerating does not latch a speed
    passed through; either leaving its band restarts the count from the present values), or on
    a cruise-button press while moving above ``min_speed_mps``; the target is the speed at
    engagement, and the PI starts from ``present_command_a`` (the last motor command).
    Releases on the brake, on a second button press, when the throttle rises by more than
    ``tolerance`` above the lowest it has been since engaging (so letting go of the throttle
    keeps cruising, and opening it again hands control back to the rider), or when the speed
    falls below ``min_speed_mps`` (a stalled wheel, a steep hill, or a speed reading lost to
    zero: cruise must not push full current into a wheel that does not turn). Faults release
    it through :meth:`CruiseState.reset`.
    """
    button_edge = button_pressed and not state.button_was_pressed
    state.button_was_pressed = button_pressed
    if not enabled or braking:
        state.reset()
        return False
    if state.engaged:
        state.min_throttle_since_engage = min(state.min_throttle_since_engage, throttle)
        if (button_edge or throttle > state.min_throttle_since_engage + tolerance
                or speed_mps < min_speed_mps):
            state.reset()
            return False
        return True
    moving = speed_mps > min_speed_mps
    if button_edge and moving:
        _engage(state, speed_mps, throttle, present_command_a, speed_limit_mps)
        return True
    if (throttle > 0.0 and moving and abs(throttle - state.steady_ref_throttle) <= tolerance
            and abs(speed_mps - state.steady_ref_speed_mps) <= speed_tolerance_mps):
        if state.steady_steps < engage_steps:  # saturating
            state.steady_steps += 1
    else:
        state.steady_steps = 0
        state.steady_ref_throttle = throttle
        state.steady_ref_speed_mps = speed_mps
    if state.steady_steps >= engage_steps:
        _engage(state, speed_mps, throttle, present_command_a, speed_limit_mps)
        return True
    return False


def cruise_current_a(state: CruiseState, speed_mps: float, kp_a_per_mps: float,
                     ki_a_per_m: float, period_s: float, max_drive_a: float,
                     max_regen_a: float, rate_a_per_s: float = 0.0) -> float:
    """Cruise PI output (A) holding ``state.target_speed_mps``."""
    return rate_limited_pi_step(state.pi, state.target_speed_mps - speed_mps, kp_a_per_mps,
                                ki_a_per_m, period_s, -max_regen_a, max_drive_a, rate_a_per_s)


class TargetState:
    """Target-speed tracking (a speed commanded over CAN): engagement and its PI."""

    __slots__ = ("engaged", "pi")

    def __init__(self) -> None:
        self.pi = PiState()
        self.engaged = False

    def reset(self) -> None:
        """Disengage."""
        self.engaged = False
        self.pi.integral_a = 0.0
        self.pi.output_a = 0.0


def target_current_a(state: TargetState, active: bool, target_speed_mps: float,
                     speed_mps: float, present_command_a: float, kp_a_per_mps: float,
                     ki_a_per_m: float, period_s: float, max_drive_a: float,
                     max_regen_a: float, rate_a_per_s: float, speed_limit_mps: float,
                     margin_mps: float) -> float:
    """Track a commanded speed (m/s); returns the current demand (A), 0 when not ``active``.

    On engagement the PI starts from ``present_command_a`` (bumpless).  The target is clamped
    ``margin_mps`` below the speed limit, and the caller shapes the result with the limiter
    without its drive taper: a loop that approaches its target smoothly needs none, and a taper
    would stop it short of any target in the last ``speed_limit_taper_mps``.
    """
    if not active:
        state.reset()
        return 0.0
    target_mps = max(0.0, min(target_speed_mps, speed_limit_mps - margin_mps))
    error_mps = target_mps - speed_mps
    if not state.engaged:
        state.engaged = True
        present_a = max(-max_regen_a, min(max_drive_a, present_command_a))
        pi_engage(state.pi, present_a, kp_a_per_mps * error_mps)
    return rate_limited_pi_step(state.pi, error_mps, kp_a_per_mps, ki_a_per_m, period_s,
                                -max_regen_a, max_drive_a, rate_a_per_s)


def speed_limit_current_a(demand_a: float, speed_mps: float, limit_mps: float, taper_mps: float,
                          regen_gain_a_per_mps: float, regen_max_a: float) -> float:
    """Shape a motor current demand (A) so the scooter stays at or below ``limit_mps``.

    Drive current is scaled down linearly over the last ``taper_mps`` below the limit (1 at
    ``limit - taper``, 0 at the limit); ``taper_mps <= 0`` means no taper (drive allowed up to
    the limit, for the speed-loop modes).  Above the limit the result is at most a regen current
    growing with the overspeed, so a downhill run is held near the limit; stronger braking
    already in the demand is kept.  Continuous in speed: 0 A right at the limit.
    """
    if demand_a > 0.0:
        if taper_mps > 0.0:
            factor = (limit_mps - speed_mps) / taper_mps
        else:
            factor = 1.0 if speed_mps < limit_mps else 0.0
        demand_a *= max(0.0, min(1.0, factor))
    if speed_mps > limit_mps:
        hold_a = -min(regen_max_a, regen_gain_a_per_mps * (speed_mps - limit_mps))
        demand_a = min(demand_a, hold_a)
    return demand_a
