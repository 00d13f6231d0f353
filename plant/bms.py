"""The pack's battery management system: back-to-back discharge and charge FETs.

A Li-ion pack's BMS opens its discharge FET when the pack is empty and its charge FET when it
is full. Each FET's body diode still conducts the other way, with its forward drop: a pack cut
off for discharge still takes charge (through the closed charge FET and the open discharge
FET's diode), a full one still delivers. An open FET closes again once the SOC is
``release_pct`` back inside 0..100 % (a protection IC's release hysteresis, here on the SOC
that sets the resting cell voltage through the OCV table), so a pack at its limit does not
chatter open and closed.

Empty is the OCV table's 0 % (3.20 V a cell for the M365's 10S pack): its cell voltage cut-off
is that point of the table. Under load the cells read lower (at the 17 A bus limit an empty
pack's terminals sag to about 2.86 V a cell, above the 2.80 V under-voltage the M365 BMS is
quoted with), so the SOC decides. The caller (``plant.scooter``) rides a step that would take
the SOC past 0 or 100 % with that FET open instead: the SOC never leaves 0..100 %.
"""

from __future__ import annotations


class Bms:
    """FET states, their release and what the ride's summary reports of them."""

    __slots__ = ("diode_drop_v", "release_frac", "discharge_open", "charge_open",
                 "discharge_open_s", "charge_open_s", "first_open_t_s", "openings")

    def __init__(self, diode_drop_v: float, release_pct: float):
        self.diode_drop_v = diode_drop_v
        self.release_frac = release_pct / 100.0
        self.discharge_open = False
        self.charge_open = False
        self.discharge_open_s = 0.0  # time the discharge FET was open over the ride
        self.charge_open_s = 0.0
        self.first_open_t_s: float | None = None  # when a FET first opened
        self.openings = 0  # how many times a FET opened

    def trip(self, discharge: bool, t_s: float) -> None:
        """Open the discharge FET (``discharge``) or the charge FET at time ``t_s``."""
        if discharge:
            self.discharge_open = True
        else:
            self.charge_open = True
        self.openings += 1
        if self.first_open_t_s is None:
            self.first_open_t_s = t_s

    def after_step(self, soc_frac: float, step_s: float) -> None:
        """Count the step just ridden, then close a FET whose pack is back inside its release."""
        if self.discharge_open:
            self.discharge_open_s += step_s
            if soc_frac >= self.release_frac:
                self.discharge_open = False
        if self.charge_open:
            self.charge_open_s += step_s
            if soc_frac <= 1.0 - self.release_frac:
                self.charge_open = False

    def report(self) -> dict[str, float | int | None]:
        """The ride's BMS figures (summary.json)."""
        return {"bms_discharge_open_s": self.discharge_open_s,
                "bms_charge_open_s": self.charge_open_s,
                "bms_first_open_t_s": self.first_open_t_s,
                "bms_openings": self.openings}
