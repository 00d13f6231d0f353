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
