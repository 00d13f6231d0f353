"""Exact step of a first-order lag x' = (x_ss - x) / tau with x_ss held over the step.

x(t) = x_ss + (x0 - x_ss) exp(-t / tau). Over a step h the end value, the step mean and the
integral of x^2 all have closed forms; the coefficients depend only on h and tau, so they are
computed once (``coefficients``) and the per-step work is a few multiplications.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class StepCoefficients(NamedTuple):
    step_s: float
    decay: float  # exp(-h / tau): weight of the old deviation at the end of the step
    mean_weight: float  # (tau / h) (1 - exp(-h / tau)): weight of the old deviation in the mean
    cross_s: float  # tau (1 - exp(-h / tau)) = integral of exp(-t / tau) over the step
    square_s: float  # (tau / 2) (1 - exp(-2 h / tau)) = integral of exp(-2 t / tau)


def coefficients(step_s: float, tau_s: float) -> StepCoefficients:
    """Coefficients for a lag of time constant ``tau_s`` (0 = instant, inf = integrator-free hold)."""
    if tau_s <= 0.0:
        return StepCoefficients(step_s, 0.0, 0.0, 0.0, 0.0)
    if math.isinf(tau_s):
        return StepCoefficients(step_s, 1.0, 1.0, step_s, step_s)
    x = step_s / tau_s
    one_minus_decay = -math.expm1(-x)
    return StepCoefficients(
        step_s,
        math.exp(-x),
        one_minus_decay / x,
        tau_s * one_minus_decay,
        0.5 * tau_s * -math.expm1(-2.0 * x),
    )


def end_value(x0: float, x_ss: float, k: StepCoefficients) -> float:
    """x at the end of the step."""
    return x_ss + (x0 - x_ss) * k.decay


def mean_value(x0: float, x_ss: float, k: StepCoefficients) -> float:
    """Mean of x over the step."""
    return x_ss + (x0 - x_ss) * k.mean_weight

