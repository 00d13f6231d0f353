"""Battery state-of-charge estimate from the open-circuit voltage.

The terminal voltage is corrected by the internal-resistance drop, looked up in the pack's
per-cell OCV table (``FirmwareConfig.cell_ocv_mv``: mV at SOC evenly spaced 0..100 %) and
low-pass filtered, because load steps move the terminal voltage much faster than the charge
changes.
"""

from typing import Sequence

#: The M365 pack's cells (3.20 V empty, 4.20 V full: 32 V / 42 V for 10S), mV at SOC 0, 10,
#: ..., 100 %: the curve the plant's pack models (``plant.battery.cell_ocv_v``), as a firmware
#: is calibrated to its pack's cells.
M365_CELL_OCV_MV = (3200, 3460, 3550, 3620, 3680, 3740, 3810, 3890, 3970, 4070, 4200)


def soc_from_cell_ocv_pct(cell_ocv_mv: float, table_mv: Sequence[int]) -> float:
    """SOC (%) from a cell's open-circuit voltage (mV): linear between the points of
    ``table_mv`` (non-decreasing, at SOC evenly spaced 0..100 %), 0 % and 100 % beyond its
    ends; where the table is flat, the lowest SOC of that voltage."""
    last = len(table_mv) - 1
    if cell_ocv_mv <= table_mv[0]:
        return 0.0
    for k in range(1, last + 1):
        point_mv = table_mv[k]
        if cell_ocv_mv <= point_mv:
            prev_mv = table_mv[k - 1]
            fraction = (cell_ocv_mv - prev_mv) / (point_mv - prev_mv)
            return (k - 1 + fraction) * 100.0 / last
    return 100.0


def soc_from_pack_pct(battery_voltage_v: float, battery_current_a: float, cell_count: int,
                      internal_resistance_ohm: float, table_mv: Sequence[int]) -> float:
    """Unfiltered SOC (%) from pack voltage (V) and battery current (A, + = discharging)."""
    ocv_v = battery_voltage_v + battery_current_a * internal_resistance_ohm
    return soc_from_cell_ocv_pct(ocv_v * 1000.0 / cell_count, table_mv)


class SocFilter:
    """First-order filter on the SOC estimate; starts at the first measurement."""

    __slots__ = ("soc_pct", "started")

    def __init__(self) -> None:
        self.soc_pct = 0.0
        self.started = False

    def reset(self) -> None:
        """Forget the estimate: the next measurement initialises it."""
        self.soc_pct = 0.0
        self.started = False

    def update(self, raw_soc_pct: float, tau_s: float, period_s: float) -> float:
        """Filter one sample; return the estimate (%)."""
        if not self.started or tau_s <= 0.0:
            self.soc_pct = raw_soc_pct
            self.started = True
        else:
            self.soc_pct += (raw_soc_pct - self.soc_pct) * (period_s / (tau_s + period_s))
        return self.soc_pct
