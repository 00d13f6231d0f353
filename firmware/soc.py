"""Battery state-of-charge estimate from the open-circuit voltage.

The terminal voltage is corrected by the internal-resistance drop, looked up in a per-cell
Li-ion OCV table (3.2 V empty, 4.2 V full: 32 V / 42 V for 10S) and low-pass filtered, because
load steps move the terminal voltage much faster than the charge changes.
"""

#: An empty Li-ion cell's open-circuit voltage (mV): the table's 0 %.
EMPTY_CELL_MV = 3200

# (cell open-circuit voltage mV, SOC %): a generic NMC 18650 curve.
_OCV_TABLE_MV_PCT = (
    (EMPTY_CELL_MV, 0.0),
    (3400, 5.0),
    (3500, 10.0),
    (3600, 20.0),
    (3700, 40.0),
    (3800, 55.0),
    (3900, 70.0),
    (4000, 80.0),
    (4100, 90.0),
    (4200, 100.0),
)


def soc_from_cell_ocv_pct(cell_ocv_mv: float) -> float:
    """SOC (%) from a cell's open-circuit voltage (mV), linear between table points."""
    first_mv, first_pct = _OCV_TABLE_MV_PCT[0]
    if cell_ocv_mv <= first_mv:
        return first_pct
    prev_mv, prev_pct = first_mv, first_pct
    for point_mv, point_pct in _OCV_TABLE_MV_PCT[1:]:
        if cell_ocv_mv <= point_mv:
            slope_pct_per_mv = (point_pct - prev_pct) / (point_mv - prev_mv)
            return prev_pct + slope_pct_per_mv * (cell_ocv_mv - prev_mv)
        prev_mv, prev_pct = point_mv, point_pct
    return prev_pct


def soc_from_pack_pct(battery_voltage_v: float, battery_current_a: float, cell_count: int,
                      internal_resistance_ohm: float) -> float:
    """Unfiltered SOC (%) from pack voltage (V) and battery current (A, + = discharging)."""
    ocv_v = battery_voltage_v + battery_current_a * internal_resistance_ohm
    return soc_from_cell_ocv_pct(ocv_v * 1000.0 / cell_count)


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
