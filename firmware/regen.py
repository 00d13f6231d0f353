"""Regenerative braking law: how much regen current to ask for, and how much is allowed.

All currents here are regen *magnitudes* in A (>= 0) on the motor side; the controller negates
them into ``motor_current_cmd_a``.  Battery-side currents follow the project's sign convention
(positive = discharging), so a battery *charge* current is ``max(0, -battery_current_a)``.

Pieces, applied by the controller in this order:
1. demand: brake lever (min..max regen, overrides throttle) or coast regen at the KERS level
   through an attack/release ramp;
2. allowance: what the battery (after voltage fold-back) and the bank may take, turned into a
   motor current by the power balance I_bus ~= I_motor x V_bemf / V_bus, corrected by an
   integrating limiter on the measured battery charge current; the demand is cut to it;
3. speed fade: a smoothstep from 1 at the fade start speed to 0 at the cutoff speed, scaling
   what the allowance left (so near standstill the fade, not the allowance, sets the current).

Rolling backwards (the Hall edges' direction) the demand asks no regen at all
(``no_regen_in_reverse_a``): a regen current there would drive the wheel backwards.
"""

KERS_WEAK = 1
KERS_MEDIUM = 2
KERS_STRONG = 3
_KERS_BY_NAME = {"weak": KERS_WEAK, "medium": KERS_MEDIUM, "strong": KERS_STRONG}


def kers_level_code(name: str) -> int:
    """KERS level code (1..3) of a configured level name."""
    return _KERS_BY_NAME[name]


def lever_regen_a(brake_fraction: float, min_regen_a: float, max_regen_a: float) -> float:
    """Regen demand (A) for a brake lever travel beyond its deadband (0..1).

    0 when the lever is released; otherwise linear from ``min_regen_a`` at lever touch to
    ``max_regen_a`` at full lever, so a touch of the lever already brakes noticeably.
    """
    if brake_fraction <= 0.0:
        return 0.0
    fraction = min(1.0, brake_fraction)
    return min_regen_a + (max_regen_a - min_regen_a) * fraction


def no_regen_in_reverse_a(demand_a: float, reverse: bool) -> float:
    """No braking request may drive the wheel: ``demand_a`` (A, < 0 regenerates) with a regen
    demand cut to 0 while the wheel turns backwards (``reverse``, the Hall edges' order).

    The firmware's speed is a magnitude (the Hall period has no sign), so a negative current
    there is a torque adding to the backward roll: coast regen at -4 A rolling back at 4.3 m/s
    pushed the scooter downhill with the battery discharging 2 A. Every regen law, the lever
    and the speed loops go through this; a drive demand (the throttle) stays, as it brakes
    the roll; the rear mechanical brake still brakes by the lever.
    """
    if reverse and demand_a < 0.0:
        return 0.0
    return demand_a


def coast_regen_target_a(level: int, weak_a: float, medium_a: float, strong_a: float) -> float:
    """Coast regen demand (A) at a KERS level code (1 weak, 2 medium, 3 strong; else 0)."""
    if level == KERS_WEAK:
        return weak_a
    if level == KERS_MEDIUM:
        return medium_a
    if level == KERS_STRONG:
        return strong_a
    return 0.0


class SpeedGate:
    """A speed gate with hysteresis, switching a regen law off at a low speed and back on only
    above a higher one (the coast regen gate; the constant_fraction law's resume band).

    Edge rules, the same on both thresholds: the gate is on exactly while the speed is above its
    current threshold, ``off_speed_mps`` while on and ``on_speed_mps`` while off. So ``update``
    switches it off at or below ``off_speed_mps`` and on only above ``on_speed_mps``; a speed
    in between (``off`` < v <= ``on``) keeps the state, and a sequence of speeds inside the band
    ``off`` <= v <= ``on`` toggles it at most once (off, at ``off`` exactly). Equal thresholds
    are a bare threshold: on above it, off at and below it. Off after ``reset``; ``rearm``
    switches it on whatever the speed (the next ``update`` then judges by ``off_speed_mps``).
    """

    __slots__ = ("off_speed_mps", "on_speed_mps", "on")

    def __init__(self, off_speed_mps: float, on_speed_mps: float) -> None:
        self.off_speed_mps = off_speed_mps
        self.on_speed_mps = on_speed_mps
        self.on = False

    def update(self, speed_mps: float) -> bool:
        """Judge ``speed_mps``; return whether the gate is on."""
        if speed_mps <= self.off_speed_mps:
            self.on = False
        elif speed_mps > self.on_speed_mps:
            self.on = True
        return self.on

    def reset(self) -> None:
        """Off (power-up)."""
        self.on = False

    def rearm(self) -> None:
        """On, whatever the speed, until a speed at or below ``off_speed_mps``."""
        self.on = True


def ramp_toward(value_a: float, target_a: float, rise_a_per_s: float, fall_a_per_s: float,
                period_s: float) -> float:
    """Move ``value_a`` toward ``target_a`` by at most one period's worth of the rate limits."""
    if target_a > value_a:
        return min(target_a, value_a + rise_a_per_s * period_s)
    return max(target_a, value_a - fall_a_per_s * period_s)


def fade_factor(speed_mps: float, fade_start_mps: float, fade_end_mps: float) -> float:
    """Regen speed fade 0..1: 0 at/below ``fade_end_mps``, 1 at/above ``fade_start_mps``.

    A smoothstep between them: continuous with a continuous slope and monotone in speed, so a
    speed hovering around the cutoff gives a regen current that moves as little as the speed
    does; there is no threshold to chatter on.
    """
    if speed_mps <= fade_end_mps:
        return 0.0
    if speed_mps >= fade_start_mps:
        return 1.0
    x = (speed_mps - fade_end_mps) / (fade_start_mps - fade_end_mps)
    return x * x * (3.0 - 2.0 * x)


def voltage_foldback(battery_voltage_v: float, cut_start_v: float, cut_end_v: float) -> float:
    """Battery-voltage regen fold-back 0..1: 1 at/below ``cut_start_v``, 0 at/above ``cut_end_v``,
    linear between."""
    if battery_voltage_v <= cut_start_v:
        return 1.0
    if battery_voltage_v >= cut_end_v:
        return 0.0
    return (cut_end_v - battery_voltage_v) / (cut_end_v - cut_start_v)


def bus_to_motor_current_a(bus_current_a: float, bus_voltage_v: float, bemf_v: float,
                           max_motor_a: float) -> float:
    """Motor current (A) whose converted power gives ``bus_current_a`` on the bus.

    Lossless power balance I_motor x V_bemf = I_bus x V_bus; at low back-EMF little power
    flows, so the motor current is bounded only by ``max_motor_a``.
    """
    if bemf_v <= 0.0:
        return max_motor_a
    power_w = max(0.0, bus_current_a * bus_voltage_v)
    return min(max_motor_a, power_w / bemf_v)


def motor_to_bus_current_a(motor_current_a: float, bus_voltage_v: float, bemf_v: float) -> float:
    """Bus current (A) estimated from a motor current by the lossless power balance."""
    if bus_voltage_v <= 1.0:
        return 0.0
    return motor_current_a * bemf_v / bus_voltage_v


class ChargeLimiter:
    """Integrating correction of the regen allowance from the measured battery charge current.

    The feed-forward allowance neglects losses and the passive bank's share, both of which make
    it approximate; when the measured battery charge current exceeds what the battery may take,
    ``reduction_a`` grows (gain x excess per second) and shrinks again when there is margin.
    """

    __slots__ = ("reduction_a",)

    def __init__(self) -> None:
        self.reduction_a = 0.0

    def reset(self) -> None:
        """Remove any correction."""
        self.reduction_a = 0.0

    def update(self, battery_charge_a: float, battery_allow_a: float, feedforward_allow_a: float,
               gain_per_s: float, period_s: float) -> float:
        """Integrate one step; return the corrected bus-side regen allowance (A, >= 0).

        ``battery_charge_a``: measured battery charge current (A, >= 0); ``battery_allow_a``:
        what the battery may take; ``feedforward_allow_a``: the bus-side allowance before the
        correction (battery plus bank share).
        """
        excess_a = battery_charge_a - battery_allow_a
        reduction_a = self.reduction_a + gain_per_s * excess_a * period_s
        self.reduction_a = max(0.0, min(feedforward_allow_a, reduction_a))
        return feedforward_allow_a - self.reduction_a


# --- coast-regen laws, selected by ``regen_law`` -------------------------------------------
# Each returns a coast-regen motor current magnitude (A, >= 0) before the attack/release ramp,
# the fade and the allowance.

REGEN_LAWS = ("kers", "constant_fraction", "target_decel")


def motor_speed_rad_s(speed_mps: float, wheel_radius_m: float, gear_ratio: float = 1.0) -> float:
    """Motor shaft speed w = v G / r (rad/s) of a wheel speed; G = 1 is a hub motor."""
    return speed_mps * gear_ratio / wheel_radius_m


def available_torque_nm(speed_mps: float, wheel_radius_m: float, max_torque_nm: float,
                        max_power_w: float, gear_ratio: float = 1.0) -> float:
    """T_max(w) = min(T_max, P_max / w), w = v G / r the motor speed (the go-kart study's torque
    envelope, on the motor shaft)."""
    omega_rad_s = motor_speed_rad_s(speed_mps, wheel_radius_m, gear_ratio)
    if omega_rad_s <= 0.0:
        return max_torque_nm
    return min(max_torque_nm, max_power_w / omega_rad_s)


def torque_envelope_drive_a(throttle: float, speed_mps: float, wheel_radius_m: float,
                            gear_ratio: float, max_torque_nm: float, max_power_w: float,
                            torque_constant_nm_per_a: float) -> float:
    """Go-kart drive law: T_m = throttle x T_max(w), as a motor current T_m / Kt (A, >= 0)."""
    torque_nm = max(0.0, throttle) * available_torque_nm(speed_mps, wheel_radius_m,
                                                         max_torque_nm, max_power_w, gear_ratio)
    return torque_nm / torque_constant_nm_per_a


def constant_fraction_regen_a(speed_mps: float, fraction: float, min_speed_mps: float,
                              wheel_radius_m: float, max_torque_nm: float, max_power_w: float,
                              torque_constant_nm_per_a: float, gear_ratio: float = 1.0) -> float:
    """Go-kart law: T_rbs = -fraction x T_max(w), only above ``min_speed_mps`` (2.5 m/s there).

    The caller applies it only with the throttle at zero (it is a coast law), through a
    :class:`SpeedGate` from ``min_speed_mps`` to ``min_speed_mps`` + the resume band: once the
    law has faded out at or below ``min_speed_mps`` it resumes only above the band. Without it a
    kart coasting down a hill the law outbrakes held that speed with the law switching on and
    off every ~0.1 s (0 <-> -40 A at 2.51 m/s on -10 %). The gate is on at the start (nothing
    has faded out) and rearmed whenever the rider drives: a release is judged by the law's own
    threshold, as the study words it, and only a coast that has faded out needs the band.
    """
    if speed_mps <= min_speed_mps:
        return 0.0
    torque_nm = fraction * available_torque_nm(speed_mps, wheel_radius_m, max_torque_nm,
                                               max_power_w, gear_ratio)
    return torque_nm / torque_constant_nm_per_a


def target_decel_regen_a(decel_mps2: float, mass_kg: float, wheel_radius_m: float,
                         torque_constant_nm_per_a: float, gear_ratio: float = 1.0) -> float:
    """AWD-study law: the motor current whose torque alone decelerates ``mass_kg`` at
    ``decel_mps2`` (I = m a r / (G Kt): the wheel torque m a r is G times the motor's; road load
    only adds to it)."""
    return max(0.0, decel_mps2) * mass_kg * wheel_radius_m / (gear_ratio *
                                                              torque_constant_nm_per_a)
