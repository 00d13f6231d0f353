"""Sensor conversions: raw counts and timer periods to engineering units.

Analog chains use integer arithmetic only, as the target would: counts -> mV -> mA or bus mV.
Every division rounds to nearest with halves away from zero (:func:`div_round`), so the result
does not depend on the sign and is bit-exact on any port.
"""

import math


def div_round(numerator: int, denominator: int) -> int:
    """Integer quotient rounded to nearest, halves away from zero (denominator > 0)."""
    if numerator >= 0:
        return (2 * numerator + denominator) // (2 * denominator)
    return -((-2 * numerator + denominator) // (2 * denominator))


def round_half_away(x: float) -> int:
    """``x`` (finite) to the nearest integer, halves away from zero: what C's ``lround(x)``
    returns, and the rule of :func:`div_round` (Python's ``round`` takes halves to even).
    ``m - floor(m)`` is exact for a double, so the half-way test is too (``floor(m + 0.5)``
    would round 0.49999999999999994 up)."""
    magnitude = abs(x)
    whole = math.floor(magnitude)
    rounded = whole + 1 if magnitude - whole >= 0.5 else whole
    return rounded if x >= 0.0 else -rounded


def ads1015_counts_to_mv(counts: int, full_scale_mv: int = 6144,
                         full_scale_counts: int = 2048) -> int:
    """ADS1015 single-ended result (counts) to input voltage (mV)."""
    return div_round(counts * full_scale_mv, full_scale_counts)


def acs712_mv_to_ma(output_mv: int, zero_mv: int = 2500, sensitivity_mv_per_a: int = 66,
                    polarity: int = 1) -> int:
    """ACS712 output (mV) to current (mA), signed: positive = discharging (drawn from the store).

    ``polarity`` is +1 when discharge current raises the sensor output, -1 when the sensor is
    mounted the other way round.
    """
    return polarity * div_round((output_mv - zero_mv) * 1000, sensitivity_mv_per_a)


def divider_mv_to_bus_mv(tap_mv: int, top_ohm: int, bottom_ohm: int) -> int:
    """Divider tap voltage (mV) back to the measured voltage (mV)."""
    return div_round(tap_mv * (top_ohm + bottom_ohm), bottom_ohm)


def divider_intermediate_bound(full_scale_mv: int, top_ohm: int, bottom_ohm: int) -> int:
    """Largest value :func:`divider_mv_to_bus_mv` forms (inside :func:`div_round`) for a tap
    reading up to ``full_scale_mv``; :func:`firmware.config.validate` keeps it inside int32."""
    return 2 * full_scale_mv * (top_ohm + bottom_ohm) + bottom_ohm


def acs712_intermediate_bound(full_scale_mv: int, zero_mv: int, sensitivity_mv_per_a: int) -> int:
    """Largest value :func:`acs712_mv_to_ma` forms (inside :func:`div_round`) for an output
    between 0 and ``full_scale_mv``."""
    return 2000 * max(abs(full_scale_mv - zero_mv), abs(zero_mv)) + sensitivity_mv_per_a


def ads1015_intermediate_bound(full_scale_mv: int, full_scale_counts: int) -> int:
    """Largest value :func:`ads1015_counts_to_mv` forms for a reading up to full scale."""
    return 2 * full_scale_counts * full_scale_mv + full_scale_counts


def hall_shaft_travel_um(wheel_radius_m: float, gear_ratio: float = 1.0) -> float:
    """Wheel travel (um) per revolution of the Hall sensors' shaft: the wheel circumference
    divided by the gear ratio (motor revolutions per wheel revolution; 1 for a hub motor, whose
    shaft is the wheel). Not rounded: configuration checks bound it before it is."""
    return 2.0 * math.pi * wheel_radius_m * 1_000_000.0 / gear_ratio


def hall_circumference_um(wheel_radius_m: float, gear_ratio: float = 1.0) -> int:
    """:func:`hall_shaft_travel_um` in whole um (to nearest, halves up: :func:`round_half_away`),
    computed once at configuration time."""
    return round_half_away(hall_shaft_travel_um(wheel_radius_m, gear_ratio))


def hall_period_to_speed_mmps(period_us: int, circumference_um: int, edges_per_wheel_rev: int,
                              standstill_period_us: int = 65535) -> int:
    """Hall edge period (us) to wheel speed (mm/s, integer, >= 0; Halls give no direction).

    One revolution of the Hall sensors' shaft is ``edges_per_wheel_rev`` edges (pole pairs x
    edges per electrical revolution) and ``circumference_um`` of wheel travel (see
    :func:`hall_circumference_um`; with a gear the shaft is the motor's, not the wheel's).
    A period of 0 (no measurement) or at/above ``standstill_period_us`` is 0 mm/s.
    """
    if period_us <= 0 or period_us >= standstill_period_us:
        return 0
    # mm/s = (um per edge) / (us per edge) * 1000 = circumference_um * 1000 / divisor, rounded to
    # nearest, halves up, exactly as div_round(circumference_um * 1000, divisor).  That product
    # (doubled inside div_round) leaves int32 for a hub-motor wheel of about 0.171 m and more,
    # so this is long division instead: divide first, then bring the factor 1000 in one decimal
    # digit at a time.  Every intermediate is >= 0 (C's / and % agree with Python's) and at most
    # max(circumference_um, 10 x divisor, the result): hall_speed_intermediate_bound, which
    # config.validate keeps inside int32.
    divisor = edges_per_wheel_rev * period_us
    quotient = circumference_um // divisor
    remainder = circumference_um % divisor
    for _ in range(3):  # x 10 ** 3
        remainder *= 10
        quotient = quotient * 10 + remainder // divisor
        remainder %= divisor
    if remainder >= divisor - remainder:  # remainder >= divisor / 2, without doubling it
        quotient += 1
    return quotient


def hall_speed_intermediate_bound(circumference_um: int, edges_per_wheel_rev: int,
                                  standstill_period_us: int) -> int:
    """Largest value :func:`hall_period_to_speed_mmps` can form for these constants, over
    every period it converts (1 .. ``standstill_period_us`` - 1 us); computed at configuration
    time, so that :func:`firmware.config.validate` can keep it inside a 32-bit int.

    The conversion forms the circumference, ten times its divisor (edges x period) at most, and
    quotients no larger than its result, which is largest at the shortest period, 1 us.
    """
    longest_period_us = standstill_period_us - 1
    if longest_period_us < 1:
        return circumference_um  # every period reads standstill: nothing is computed
    return max(circumference_um, 10 * edges_per_wheel_rev * longest_period_us,
               hall_period_to_speed_mmps(1, circumference_um, edges_per_wheel_rev,
                                         standstill_period_us))


def lever_fault(counts: int, valid_min_counts: int, valid_max_counts: int) -> bool:
    """True for a Hall lever reading (counts) outside its valid window: an open or shorted
    sensor.  The controller tests the raw reading, so a fault is never averaged away."""
    return counts < valid_min_counts or counts > valid_max_counts


def lever_counts_to_fraction(counts: int, idle_counts: int, full_counts: int,
                             deadband: float) -> float:
    """Hall lever reading (counts, inside its valid window: see :func:`lever_fault`) to
    travel 0..1.

    Travel below ``deadband`` reads 0 and the rest is rescaled so the map stays continuous
    (just past the deadband the fraction starts at 0, not at ``deadband``).
    """
    # Clamp to the calibrated span: a lever a little past its end stops is not a fault.
    span = full_counts - idle_counts
    travel = max(0, min(span, counts - idle_counts))
    raw = travel / span
    if raw <= deadband:
        return 0.0
    return min(1.0, (raw - deadband) / (1.0 - deadband))
