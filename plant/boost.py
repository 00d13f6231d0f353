"""Ideal motor controller / boost converter with ratio K: VH = K VL, IH = IL / K (no loss, no lag)."""

from __future__ import annotations


def high_side(low_voltage_v: float, low_current_a: float, ratio: float) -> tuple[float, float]:
    """(VH, IH) for a low-side voltage and current at ratio K."""
    return ratio * low_voltage_v, low_current_a / ratio


def low_side_current_a(high_current_a: float, ratio: float) -> float:
    """IL = K IH: the battery current that carries the high-side current."""
    return ratio * high_current_a


def ratio_for(high_voltage_v: float, low_voltage_v: float, max_ratio: float) -> float:
    """K that puts ``high_voltage_v`` on the motor, |K| limited to max_ratio (signed like the volts)."""
    if low_voltage_v <= 0.0:
        return 0.0
    k = high_voltage_v / low_voltage_v
    return max(-max_ratio, min(max_ratio, k))


def top_voltage_v(max_ratio: float, source_v: float, source_ohm: float, slope_a_per_v: float,
                  zero_v: float) -> float:
    """The high-side voltage at ratio K = ``max_ratio`` (signed) from a source of open-circuit
    ``source_v`` behind ``source_ohm``, feeding a load whose current is
    slope (VH - zero_v) (a DC machine's step mean, ``DcMachine.mean_current_line``).

    VL is the source's terminal voltage, which falls with the current it gives: VH = K VL,
    VL = V_oc - R IL, IL = K IH, so VH = K V_oc - R K^2 slope (VH - zero_v), linear in VH:
    VH = (K V_oc + R K^2 slope zero_v) / (1 + R K^2 slope). |VH| beyond it would need
    |K| > max_ratio (``VH - K VL`` grows with VH), so |IL| <= max_ratio |IH| holds at it."""
    g = source_ohm * max_ratio * max_ratio * slope_a_per_v
    return (max_ratio * source_v + g * zero_v) / (1.0 + g)
