"""The pack's battery management system: its discharge FET (the scooter layout's, on the ecm
pack and the constant-voltage one alike).

The M365's BMS opens its discharge FET when the pack is empty; the FET's body diode still
conducts the other way, with its forward drop, so a pack cut off for discharge still takes
charge. The FET closes again once the SOC is ``release_pct`` back above 0 % (a protection IC's
release hysteresis, here on the SOC that sets the resting cell voltage through the OCV table),
so a pack at its limit does not chatter open and closed.

There is no charge cut-off on this path: the stock pack's BMS opens only the charger path on a
charge fault, so regeneration, which comes in through the discharge port, is never blocked by
it, and the controller alone must keep regen within the pack's limits (the firmware's regen
fold-back, ``battery_regen_cut_start_v``/``end_v``). A ride past full says so in its summary.

Empty is the OCV table's 0 % (3.20 V a cell for the M365's 10S pack): its cell voltage cut-off
is that point of the table. Under load the cells read lower (at the 17 A bus limit an empty
pack's terminals sag to about 2.86 V a cell, above the 2.80 V under-voltage the M365 BMS is
quoted with), so the SOC decides. The caller (``plant.scooter``) rides a step that would take
the SOC below 0 % with the FET open instead: the SOC never goes below empty.
"""

from __future__ import annotations


class Bms:
    """The discharge FET's state, its release and what the ride's summary reports of it."""

    __slots__ = ("diode_drop_v", "release_frac", "discharge_open", "discharge_open_s",
                 "first_open_t_s", "openings")

    def __init__(self, diode_drop_v: float, release_pct: float):
        self.diode_drop_v = diode_drop_v
        self.release_frac = release_pct / 100.0
        self.discharge_open = False
        self.discharge_open_s = 0.0  # time the discharge FET was open over the ride
        self.first_open_t_s: float | None = None  # when it first opened
        self.openings = 0  # how many times it opened

    def trip(self, t_s: float) -> None:
        """Open the discharge FET at time ``t_s``."""
        self.discharge_open = True
        self.openings += 1
        if self.first_open_t_s is None:
            self.first_open_t_s = t_s

    def after_step(self, soc_frac: float, step_s: float) -> None:
        """Count the step just ridden, then close the FET once the pack is back above its
        release."""
        if self.discharge_open:
            self.discharge_open_s += step_s
            if soc_frac >= self.release_frac:
                self.discharge_open = False

    def report(self) -> dict[str, float | int | None]:
        """The ride's BMS figures (summary.json)."""
        return {"bms_discharge_open_s": self.discharge_open_s,
                "bms_first_open_t_s": self.first_open_t_s,
                "bms_openings": self.openings}
