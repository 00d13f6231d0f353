"""One wheel (or an axle's lumped wheels) on a vehicle: rotational and longitudinal dynamics
coupled through the tyre force, stepped stably at 1 ms.

    J dw/dt = T_drive - T_brake(w) - r Fx          (Fx positive pushing the vehicle forward)
    M dv/dt = Fx - F_resist
    Fx = mu(s) Fz,  s = (w r - v) / max(|v|, |w r|, v_eps)

The slip is regularised by ``v_eps`` so it stays finite at standstill (it becomes a stiff
viscous coupling there). The pair is stiff at low speed (dFx/dw ~ Fz mu' r / v), so a step is
linearised implicit Euler in (w, v): the forces are evaluated at the end of the step to first
order. The step reports the *effective* held tyre force and brake torque it used, so the
wheel's and the vehicle's kinetic energy changes equal the work of those held forces over the
step's mean speeds exactly: the energy ledger closes to rounding.

The brake torque is T_b = T_b,max min(1, w / theta) (friction brake regularisation, as the EV
study's Tb = Pb Kb min(1, w / theta)); it never drives the wheel backwards.
"""

from __future__ import annotations

from typing import Callable, NamedTuple


# The implicit step is solved by Newton iterations on the tyre force (at most this many), until
# the linearised force at the end of the step is the tyre curve's to NEWTON_TOLERANCE x Fz: a
# single linearisation about the step's start overshoots the curve where the slip jumps (a
# brake applied at once booked 1.66 Fz for one step, above the tyre's peak).
NEWTON_ITERATIONS = 6
NEWTON_TOLERANCE = 1e-6


class WheelStep(NamedTuple):
    wheel_speed_radps: float  # end of step
    speed_mps: float  # vehicle, end of step
    tyre_force_n: float  # effective held Fx over the step
    brake_torque_nm: float  # effective held brake torque over the step
    slip: float  # at the start of the step
    distance_m: float
    angle_rad: float  # wheel rotation over the step
    slip_loss_j: float  # Fx (v - w r) h: heat in the contact patch
    brake_j: float  # brake torque times wheel rotation
    drive_j: float  # drive torque times wheel rotation
    resist_j: float  # resisting force times distance


def slip_ratio(wheel_speed_radps: float, speed_mps: float, radius_m: float, eps_mps: float) -> float:
    """Signed slip (w r - v) / max(|v|, |w r|, eps): positive driving, negative braking."""
    u = wheel_speed_radps * radius_m
    den = max(abs(speed_mps), abs(u), eps_mps)
    s = (u - speed_mps) / den
    return -1.0 if s < -1.0 else (1.0 if s > 1.0 else s)


def _brake(wheel_speed_radps: float, max_nm: float, theta_radps: float) -> float:
    x = wheel_speed_radps / theta_radps
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return max_nm * x


def _against_turning(brake_nm: float, angle_rad: float) -> float:
    """A friction brake's torque opposes the wheel's turning (T_b max min(1, w / theta) has the
    sign of w, which a step never reverses): the residual that closes the wheel's equation,
    ``brake_nm``, crosses zero the wrong way only by rounding (-1.8e-12 N m with no brake,
    -2.5e-274 under a decayed pressure), and is held at zero there, which moves the ledger
    by that rounding times the step's angle."""
    if angle_rad > 0.0:
        return max(0.0, brake_nm)
    if angle_rad < 0.0:
        return min(0.0, brake_nm)
    return brake_nm


class Wheel:
    """Wheel + vehicle mass pair on one tyre curve (mu as a function of slip)."""

    def __init__(self, mu: Callable[[float], float], radius_m: float, inertia_kgm2: float,
                 mass_kg: float, eps_mps: float = 0.5, brake_theta_radps: float = 1.0):
        self.mu = mu
        self.radius_m = radius_m
        self.inertia_kgm2 = inertia_kgm2
        self.mass_kg = mass_kg
        self.eps_mps = eps_mps
        self.theta_radps = brake_theta_radps
        self.mu_max = max(abs(mu(k / 1000.0)) for k in range(1, 1001))

    def force_n(self, wheel_speed_radps: float, speed_mps: float, normal_n: float) -> float:
        return self.mu(slip_ratio(wheel_speed_radps, speed_mps, self.radius_m, self.eps_mps)) * normal_n

    def step(self, w0: float, v0: float, drive_nm: float, brake_max_nm: float, normal_n: float,
             resist_n: float, step_s: float, held: bool = False) -> WheelStep:
        """One linearised implicit-Euler step under held drive torque, brake capacity,
        normal load and resisting force (signed, positive opposing forward motion).

        ``held``: the vehicle is held at rest (``v0`` = 0) by static friction over the step;
        only the wheel turns, against the tyre force on the standing vehicle (``tyre_force_n``
        is that force, which the caller compares with the static friction). The held vehicle
        does no work: no distance, no resisting work."""
        h = step_s
        r = self.radius_m
        jw = self.inertia_kgm2
        m = self.mass_kg
        c_lin = brake_max_nm / self.theta_radps
        zones: tuple[tuple[float, float], ...]  # (brake torque at dW = 0, its slope in dW), in turn
        if abs(w0) < self.theta_radps:
            zones = ((w0 * c_lin, c_lin),)
        else:
            zones = ((_brake(w0, brake_max_nm, self.theta_radps), 0.0), (w0 * c_lin, c_lin))
        tolerance_n = NEWTON_TOLERANCE * max(abs(normal_n), 1.0)
        dw = dv = 0.0
        wk, vk = w0, v0
        fk = self.force_n(wk, vk, normal_n)
        for _ in range(NEWTON_ITERATIONS):
            # The tyre force linearised about the current end-of-step estimate (wk, vk):
            # F ~ fk + a (dW - dw) + b (dV - dv) = f0 + a dW + b dV.
            dw_eps = 1e-6 * max(1.0, abs(wk))
            dv_eps = 1e-6 * max(1.0, abs(vk))
            a = (self.force_n(wk + dw_eps, vk, normal_n) - fk) / dw_eps  # dFx/dw
            b = (self.force_n(wk, vk + dv_eps, normal_n) - fk) / dv_eps  # dFx/dv
            f0 = fk - a * dw - b * dv
            dw, dv = self._linear_step(w0, zones, a, b, f0, drive_nm, resist_n, h, held)
            wk, vk = w0 + dw, v0 + dv
            fk = self.force_n(wk, vk, normal_n)
            if abs(fk - (f0 + a * dw + b * dv)) <= tolerance_n:  # the step's force is on the curve
                break
        else:
            dw, dv, a, b, f0 = self._bisect(w0, v0, zones, drive_nm, normal_n, resist_n, h,
                                            held, tolerance_n)
        w1 = w0 + dw
        if held:
            # The effective held tyre force (linearised end-of-step value) and the brake torque
            # that closes the wheel's own equation exactly.
            fx = f0 + a * dw
            tb = drive_nm - r * fx - jw * dw / h
            dth = 0.5 * (w0 + w1) * h
            tb = _against_turning(tb, dth)
            return WheelStep(w1, v0, fx, tb, slip_ratio(w0, v0, r, self.eps_mps), 0.0, dth,
                             fx * r * dth, tb * dth, drive_nm * dth, 0.0)
        v1 = v0 + dv
        # The effective held forces (= the linearised end-of-step values f0 + a dw + b dv and
        # tb0 + c dw, written so that the work bookkeeping is exact in floating point too).
        fx = m * dv / h + resist_n
        tb = drive_nm - r * fx - jw * dw / h
        dx = 0.5 * (v0 + v1) * h
        dth = 0.5 * (w0 + w1) * h
        tb = _against_turning(tb, dth)
        return WheelStep(w1, v1, fx, tb, slip_ratio(w0, v0, r, self.eps_mps), dx, dth,
                         fx * (r * dth - dx),
                         tb * dth, drive_nm * dth, resist_n * dx)

    def _linear_step(self, w0: float, zones: tuple[tuple[float, float], ...], a: float,
                     b: float, f0: float, drive_nm: float, resist_n: float, h: float,
                     held: bool) -> tuple[float, float]:
        """(dW, dV) of the step with the tyre force F = f0 + a dW + b dV. The brake is piecewise
        linear in w: first assume it stays in the zone it starts in; if the wheel would cross
        theta, redo the step in the linear zone |w| < theta, where the torque is implicit
        (T_b,max w1 / theta), so it can never reverse the wheel."""
        r, jw, m = self.radius_m, self.inertia_kgm2, self.mass_kg
        dw = dv = 0.0
        for tb0, c in zones:
            # [jw + h(r a + c)] dW + h r b dV = h (T - r f0 - tb0);
            # -h a dW + (m - h b) dV = h (f0 - R)
            a11 = jw + h * (r * a + c)
            a12 = h * r * b
            a21 = -h * a
            a22 = m - h * b
            r1 = h * (drive_nm - r * f0 - tb0)
            r2 = h * (f0 - resist_n)
            if held:  # the vehicle's equation is replaced by dV = 0
                dw, dv = r1 / a11, 0.0
            else:
                det = a11 * a22 - a12 * a21
                dw = (r1 * a22 - a12 * r2) / det
                dv = (a11 * r2 - a21 * r1) / det
            if c > 0.0 or (w0 + dw) * w0 >= self.theta_radps * abs(w0):  # still saturated
                break
        return dw, dv

    def _bisect(self, w0: float, v0: float, zones: tuple[tuple[float, float], ...],
                drive_nm: float, normal_n: float, resist_n: float, h: float, held: bool,
                tolerance_n: float) -> tuple[float, float, float, float, float]:
        """The implicit step where Newton did not converge: past a curve's peak (its slope
        changes sign) and with a stiff contact (a 5 ms step on a 4 kg m^2 wheel on snow, at
        walking pace) the iterations jump between the curve's two sides, and the step booked a
        force of the wrong sign (the tyre pushing the braked car forward while its wheel turned
        slower than the road). Given the held tyre force F, the step's end is linear in it
        (``_linear_step`` with a = b = 0), so F = mu(s1(F)) Fz is one equation in F, whose
        residual is continuous, >= 0 at -mu_max Fz and <= 0 at +mu_max Fz: bisected to the
        Newton tolerance. Returns (dw, dv, a, b, f0) with a = b = 0, f0 = F."""
        def end(force: float) -> tuple[float, float]:
            return self._linear_step(w0, zones, 0.0, 0.0, force, drive_nm, resist_n, h, held)

        bound = 1.01 * self.mu_max * abs(normal_n) + tolerance_n
        lo, hi = -bound, bound
        force = 0.0
        for _ in range(200):
            force = 0.5 * (lo + hi)
            dw, dv = end(force)
            g = self.force_n(w0 + dw, v0 + dv, normal_n) - force
            if abs(g) <= tolerance_n or hi - lo <= tolerance_n:
                break
            if g > 0.0:
                lo = force
            else:
                hi = force
        dw, dv = end(force)
        return dw, dv, 0.0, 0.0, force
