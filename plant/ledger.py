"""Joules per named flow: the energy ledger of the study plants (``single_wheel``,
``two_axle``) and the study drivers in ``hil/studies``.

The scooter plant keeps its fixed set of counters in ``energy.EnergyLedger``; the study plants
book whatever flows their parts have (``battery``, ``motor_copper``, ``friction_brake``,
``rolling``, ``aero``, ...) by name, so one ledger serves models with different parts.
"""

from __future__ import annotations


class Ledger:
    """Joules per named flow. Sources and sinks are both positive numbers."""

    SOURCES = ("battery", "bank")  # chemical energy out of the stores (negative = stored)

    def __init__(self) -> None:
        self.terms: dict[str, float] = {}
        self.kinetic0_j = 0.0
        self.kinetic_j = 0.0

    def add(self, name: str, joules: float) -> None:
        """Book ``joules`` on a flow. Names starting with ``gap_`` are diagnostics (the
        integration's own mismatch between two sides of one conversion): reported, never
        counted, so the balance error shows them."""
        self.terms[name] = self.terms.get(name, 0.0) + joules

    def start(self, kinetic_j: float) -> None:
        self.kinetic0_j = self.kinetic_j = kinetic_j

    def sources_j(self) -> float:
        return sum(self.terms.get(k, 0.0) for k in self.SOURCES) - self.terms.get("stored", 0.0)

    def sinks_j(self) -> float:
        losses = sum(v for k, v in self.terms.items()
                     if k not in self.SOURCES + ("stored",) and not k.startswith("gap_"))
        return losses + self.kinetic_j - self.kinetic0_j

    def balance_error_pct(self) -> float:
        moved = sum(abs(v) for k, v in self.terms.items() if not k.startswith("gap_")) + abs(
            self.kinetic_j - self.kinetic0_j)
        if moved <= 0.0:
            return 0.0
        return 100.0 * abs(self.sources_j() - self.sinks_j()) / moved

    def as_dict(self) -> dict[str, float]:
        return {**self.terms, "kinetic_change": self.kinetic_j - self.kinetic0_j,
                "energy_balance_error_pct": self.balance_error_pct()}
