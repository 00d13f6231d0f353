"""Tyre-road friction curves mu(slip): Burckhardt, the HEV study's a,b,c form, Pacejka.

Slip is signed (positive driving, negative braking) and the curves are odd in it, so one call
serves both. Every curve is 0 at zero slip and saturates: the wheel module turns it into a force
mu * Fz and regularises the slip near standstill.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

# Burckhardt mu = c1 (1 - exp(-c2 s)) - c3 s (REFERENCE tyre notes).
BURCKHARDT: dict[str, tuple[float, float, float]] = {
    "dry": (1.2801, 23.99, 0.52),
    "wet": (0.857, 33.822, 0.347),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}

# The HEV study's printed sets for mu = a (1 - exp(-b s) - c s); "dry-usual" is the common
# dry-asphalt set it quotes beside its own.
HEV_ABC: dict[str, tuple[float, float, float]] = {
    "dry": (0.6, 18.0, 0.52),
    "wet": (0.15, 40.0, 0.52),
    "dry-usual": (1.28, 23.99, 0.52),
}

MODELS = ("burckhardt", "hev", "pacejka")


def burckhardt_mu(slip: float, c1: float, c2: float, c3: float) -> float:
    """Burckhardt friction coefficient at signed ``slip``."""
    s = abs(slip)
    mu = c1 * -math.expm1(-c2 * s) - c3 * s
    return mu if slip >= 0.0 else -mu


def hev_mu(slip: float, a: float, b: float, c: float) -> float:
    """The HEV study's friction a (1 - exp(-b s) - c s) at signed ``slip``."""
    s = abs(slip)
    mu = a * (-math.expm1(-b * s) - c * s)
    return mu if slip >= 0.0 else -mu


def pacejka_mu(slip: float, b: float, c: float, d: float, e: float) -> float:
    """Magic formula D sin(C atan(B s - E (B s - atan(B s)))) at signed ``slip`` (odd by itself)."""
    bs = b * slip
    return d * math.sin(c * math.atan(bs - e * (bs - math.atan(bs))))


def burckhardt_peak_slip(c1: float, c2: float, c3: float) -> float:
    """Slip of the Burckhardt maximum: c1 c2 exp(-c2 s) = c3 (inf when c3 = 0)."""
    if c3 <= 0.0:
        return math.inf
    return math.log(c1 * c2 / c3) / c2


def hev_peak_slip(b: float, c: float) -> float:
    """Slip of the a,b,c-form maximum: b exp(-b s) = c."""
    return math.log(b / c) / b


class TyreCurve(NamedTuple):
    model: str
    coefficients: tuple[float, ...]

    def mu(self, slip: float) -> float:
        return _FUNCS[self.model](slip, *self.coefficients)


_FUNCS: dict[str, Callable[..., float]] = {
    "burckhardt": burckhardt_mu, "hev": hev_mu, "pacejka": pacejka_mu}


def curve(model: str, surface: str, pacejka: tuple[float, float, float, float]) -> TyreCurve:
    """The friction curve for ``model`` on ``surface`` (Pacejka uses its B, C, D, E as given)."""
    if model == "burckhardt":
        return TyreCurve(model, BURCKHARDT[surface])
    if model == "hev":
        return TyreCurve(model, HEV_ABC[surface])
    if model == "pacejka":
        return TyreCurve(model, tuple(pacejka))
    raise ValueError(f"unknown tyre model {model!r} (expected {', '.join(MODELS)})")


def curve_of(config: Any) -> TyreCurve:
    """The curve a ``plant.tyre`` record names, reading only its model's own parameters: the
    surface's set (burckhardt, hev) or Pacejka's B, C, D, E (``hil.scenario`` refuses the other
    model's as unread)."""
    if config.model == "pacejka":
        return curve("pacejka", "", (config.pacejka_b, config.pacejka_c, config.pacejka_d,
                                     config.pacejka_e))
    return curve(config.model, config.surface, (0.0, 0.0, 0.0, 0.0))
