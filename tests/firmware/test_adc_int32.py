"""The Hall period -> speed conversion stays inside the target's 32-bit int.

A C port of :func:`firmware.adc.hall_period_to_speed_mmps` computes in ``int32_t``: every value
it forms must be below 2**31 for any configuration :func:`firmware.config.validate` accepts, and
the conversion must still be the exact rounded quotient circumference x 1000 / (edges x period).
"""

from fractions import Fraction
from typing import Any, Callable, Union

import pytest

from firmware import adc
from firmware.config import FirmwareConfig, validate

INT32_LIMIT = 2**31
STANDSTILL = 65535


class Traced:
    """An integer that records every value computed from it (what a C port would form)."""

    def __init__(self, value: int, seen: list[int]) -> None:
        self.value = value
        self.seen = seen
        seen.append(value)

    def _new(self, value: int) -> "Traced":
        return Traced(value, self.seen)

    @staticmethod
    def _int(other: Union["Traced", int]) -> int:
        return other.value if isinstance(other, Traced) else other

    def __add__(self, other: Union["Traced", int]) -> "Traced":
        return self._new(self.value + self._int(other))

    __radd__ = __add__

    def __sub__(self, other: Union["Traced", int]) -> "Traced":
        return self._new(self.value - self._int(other))

    def __rsub__(self, other: int) -> "Traced":
        return self._new(other - self.value)

    def __mul__(self, other: Union["Traced", int]) -> "Traced":
        return self._new(self.value * self._int(other))

    __rmul__ = __mul__

    def __floordiv__(self, other: Union["Traced", int]) -> "Traced":
        return self._new(self.value // self._int(other))

    def __rfloordiv__(self, other: int) -> "Traced":
        return self._new(other // self.value)

    def __mod__(self, other: Union["Traced", int]) -> "Traced":
        return self._new(self.value % self._int(other))

    def __rmod__(self, other: int) -> "Traced":
        return self._new(other % self.value)

    def __neg__(self) -> "Traced":
        return self._new(-self.value)

    def __lt__(self, other: Union["Traced", int]) -> bool:
        return self.value < self._int(other)

    def __le__(self, other: Union["Traced", int]) -> bool:
        return self.value <= self._int(other)

    def __gt__(self, other: Union["Traced", int]) -> bool:
        return self.value > self._int(other)

    def __ge__(self, other: Union["Traced", int]) -> bool:
        return self.value >= self._int(other)


def traced_speed(period_us: int, circumference_um: int, edges: int,
                 standstill_us: int) -> tuple[int, int]:
    """(speed in mm/s, largest magnitude of any value the conversion formed)."""
    seen: list[int] = []
    result: Any = adc.hall_period_to_speed_mmps(
        Traced(period_us, seen), Traced(circumference_um, seen),  # type: ignore[arg-type]
        Traced(edges, seen), Traced(standstill_us, seen))  # type: ignore[arg-type]
    speed = result.value if isinstance(result, Traced) else result
    return speed, max(abs(v) for v in seen)


def exact_speed(period_us: int, circumference_um: int, edges: int) -> int:
    """circumference x 1000 / (edges x period), rounded to nearest, halves up."""
    quotient = Fraction(circumference_um * 1000, edges * period_us)
    return int(quotient + Fraction(1, 2))  # int() floors a positive Fraction


def sample_periods(standstill_us: int) -> list[int]:
    """The shortest periods (largest speeds), a spread, and the longest ones (largest divisor)."""
    last = standstill_us - 1
    return sorted({*range(1, min(last, 300) + 1), *range(1, last + 1, 97),
                   *range(max(1, last - 300), last + 1)})


def hall_constants(config: FirmwareConfig) -> tuple[int, int, int]:
    return (adc.hall_circumference_um(config.wheel_radius_m, config.gear_ratio),
            config.motor_pole_pairs * config.hall_edges_per_erev,
            config.hall_standstill_period_us)


def largest_accepted_radius(**fixed: Any) -> float:
    """The largest wheel_radius_m validate() accepts with ``fixed`` (bisection)."""
    def accepted(radius: float) -> bool:
        try:
            validate(FirmwareConfig()._replace(wheel_radius_m=radius, **fixed))
        except ValueError:
            return False
        return True

    lo, hi = 0.1, 1.0e4
    assert accepted(lo) and not accepted(hi)
    for _ in range(100):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if accepted(mid) else (lo, mid)
    return lo


#: Every law's speed threshold at 40 m/s or more: a wheel of up to 2.6 m per Hall edge (32-bit
#: bounds' edge: 2.15 m) then reads 0 m/s only where no law acts (validate refuses a standstill
#: speed above the lowest threshold), so the bisection below finds the 32-bit bound, not that one.
FAST_LAWS: dict[str, Any] = dict(regen_fade_end_speed_mps=40.0, regen_fade_start_speed_mps=41.0,
                                 coast_regen_off_speed_mps=40.0, coast_regen_on_speed_mps=41.0,
                                 speed_limit_mps=50.0, cruise_enabled=False, stall_time_s=0.0)

# Configurations validate() accepts, from the shipped ones to the edges of its bound. The
# standstill period is at most WHEEL_SPEED's 65535 us (test_config), so the edges x period bound
# is the edge count's at that period.
ACCEPTED: list[tuple[str, dict[str, Any]]] = [
    ("m365 hub motor (default)", {}),
    ("gokart geared motor", dict(wheel_radius_m=0.15, gear_ratio=6.1935, motor_pole_pairs=4)),
    # its 0.373 m/s standstill speed (24.4 mm per Hall edge) is a stall at the default 0.3 m/s
    ("e-bike 28 inch hub motor", dict(wheel_radius_m=0.35, stall_speed_mps=0.4)),
    ("0.2 m hub motor", dict(wheel_radius_m=0.2)),
    ("overdriven Hall shaft", dict(gear_ratio=0.5)),
    ("most Hall edges the bound allows", dict(motor_pole_pairs=546)),  # 3276 x 65534 x 10
    ("one Hall edge a shaft revolution", dict(motor_pole_pairs=1, hall_edges_per_erev=1,
                                              **FAST_LAWS)),
]


@pytest.mark.parametrize("overrides", [o for _, o in ACCEPTED], ids=[n for n, _ in ACCEPTED])
def test_every_value_the_conversion_forms_fits_int32(overrides: dict[str, Any]) -> None:
    config = FirmwareConfig()._replace(**overrides)
    validate(config)
    circumference_um, edges, standstill_us = hall_constants(config)
    bound = adc.hall_speed_intermediate_bound(circumference_um, edges, standstill_us)
    assert bound < INT32_LIMIT
    for period_us in sample_periods(standstill_us):
        speed, largest = traced_speed(period_us, circumference_um, edges, standstill_us)
        assert largest <= bound, period_us
        assert speed == exact_speed(period_us, circumference_um, edges), period_us


@pytest.mark.parametrize("fixed", [FAST_LAWS, dict(motor_pole_pairs=1, hall_edges_per_erev=1,
                                                  **FAST_LAWS),
                                   dict(motor_pole_pairs=546, **FAST_LAWS)],
                         ids=["90 edges", "1 edge", "3276 edges"])
def test_the_largest_wheel_the_bound_allows_fits_int32(fixed: dict[str, Any]) -> None:
    config = FirmwareConfig()._replace(wheel_radius_m=largest_accepted_radius(**fixed), **fixed)
    circumference_um, edges, standstill_us = hall_constants(config)
    assert adc.hall_speed_intermediate_bound(circumference_um, edges, standstill_us) < INT32_LIMIT
    for period_us in (1, 2, 3, 1000, standstill_us - 1):  # 1 us: the largest speed
        speed, largest = traced_speed(period_us, circumference_um, edges, standstill_us)
        assert largest < INT32_LIMIT, period_us
        assert speed == exact_speed(period_us, circumference_um, edges), period_us


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (dict(motor_pole_pairs=547), "hall_standstill_period_us"),  # 3282 x 65534 x 10 > 2**31
        (dict(wheel_radius_m=31.0), "wheel_radius_m"),  # 2.16e9 mm/s at 1 us
        (dict(gear_ratio=0.003), "wheel_radius_m"),
        (dict(wheel_radius_m=0.35, motor_pole_pairs=1, hall_edges_per_erev=1), "wheel_radius_m"),
        (dict(wheel_radius_m=400.0, motor_pole_pairs=546), "wheel_radius_m"),  # 2.5e9 um
    ],
)
def test_validate_refuses_hall_constants_beyond_int32(overrides: dict[str, Any],
                                                      field: str) -> None:
    with pytest.raises(ValueError, match=f"FirmwareConfig.{field} = [^:]*: .*32-bit"):
        validate(FirmwareConfig()._replace(**overrides))


@pytest.mark.parametrize(("radius_m", "gear", "pole_pairs"),
                         [(0.109, 1.0, 15), (0.15, 6.1935, 4)], ids=["m365", "gokart"])
def test_shipped_wheels_convert_bit_identically_at_every_period(radius_m: float, gear: float,
                                                                pole_pairs: int) -> None:
    """Same result as the plain div_round(circumference_um * 1000, edges x period)."""
    circumference_um = adc.hall_circumference_um(radius_m, gear)
    edges = pole_pairs * 6
    for period_us in range(1, STANDSTILL):
        assert adc.hall_period_to_speed_mmps(period_us, circumference_um, edges) == \
            adc.div_round(circumference_um * 1000, edges * period_us), period_us


def traced_divider(tap_mv: int, top_ohm: int, bottom_ohm: int) -> tuple[int, int]:
    """(bus mV, largest magnitude of any value the divider conversion formed)."""
    seen: list[int] = []
    result: Any = adc.divider_mv_to_bus_mv(Traced(tap_mv, seen),  # type: ignore[arg-type]
                                           Traced(top_ohm, seen),  # type: ignore[arg-type]
                                           Traced(bottom_ohm, seen))  # type: ignore[arg-type]
    return (result.value if isinstance(result, Traced) else result), max(abs(v) for v in seen)


@pytest.mark.parametrize(("top_ohm", "bottom_ohm"),
                         [(2200, 256), (22000, 2560), (87000, 10000)],
                         ids=["bench 2.2k/256", "22k/2.56k", "87k/10k (near the bound)"])
def test_accepted_dividers_convert_a_full_scale_tap_inside_int32(top_ohm: int,
                                                                 bottom_ohm: int) -> None:
    config = FirmwareConfig()._replace(battery_divider_top_ohm=top_ohm,
                                       battery_divider_bottom_ohm=bottom_ohm)
    validate(config)
    fs_mv = config.ads1015_full_scale_mv
    bus_mv, largest = traced_divider(fs_mv, top_ohm, bottom_ohm)
    assert largest <= adc.divider_intermediate_bound(fs_mv, top_ohm, bottom_ohm) < INT32_LIMIT
    assert bus_mv == int(Fraction(fs_mv * (top_ohm + bottom_ohm), bottom_ohm) + Fraction(1, 2))


@pytest.mark.parametrize("store", ["battery", "bank"])
def test_validate_refuses_a_divider_whose_arithmetic_leaves_int32(store: str) -> None:
    """220 k / 25.6 k has the bench's ratio, but a full-scale tap times 245.6 k, doubled, is
    3.0e9: a C port read -25 V at 42 V, where the over-voltage checks must act."""
    config = FirmwareConfig()._replace(**{f"{store}_divider_top_ohm": 220_000,
                                          f"{store}_divider_bottom_ohm": 25_600})
    with pytest.raises(ValueError, match=f"FirmwareConfig.{store}_divider_top_ohm = [^:]*: .*32-bit"):
        validate(config)


def traced_largest(convert: Callable[..., Any], *args: int) -> int:
    """The largest magnitude of any value ``convert`` formed from ``args``."""
    seen: list[int] = []
    convert(*(Traced(arg, seen) for arg in args))
    return max(abs(v) for v in seen)


@pytest.mark.parametrize(("convert", "args", "bound"), [
    (adc.ads1015_counts_to_mv, (2048, 6144, 2048), adc.ads1015_intermediate_bound(6144, 2048)),
    (adc.acs712_mv_to_ma, (6144, 2500, 66), adc.acs712_intermediate_bound(6144, 2500, 66)),
    (adc.acs712_mv_to_ma, (0, 4000, 66), adc.acs712_intermediate_bound(6144, 4000, 66)),
    (adc.divider_mv_to_bus_mv, (6144, 2200, 256), adc.divider_intermediate_bound(6144, 2200, 256)),
], ids=["ADS1015 at full scale", "ACS712 at full scale", "ACS712 at 0 mV, zero above half",
        "divider at a full-scale tap"])
def test_each_analog_bound_is_what_its_conversion_forms_at_the_extreme_reading(
        convert: Callable[..., Any], args: tuple[int, ...], bound: int) -> None:
    """Each intermediate bound validate checks is reached, not merely never exceeded: a looser
    one would refuse configurations that fit int32."""
    assert traced_largest(convert, *args) == bound
