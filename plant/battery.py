"""The Li-ion pack: OCV(SOC) table, series R0, one RC pair, coulomb-counted SOC.

v_terminal = OCV(SOC) - R0 i - v1, with tau1 dv1/dt = R1 i - v1. The current is held over a
step, so v1 is stepped exactly and its step mean is linear in i: over one step the pack is a
Thevenin source (``thevenin``) that the bus node solves against. Positive current discharges.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from . import first_order
from .config import BatteryConfig

#: A study car's guard against an empty pack (``discharge_headroom_j``) plans its draw against
#: the energy the pack holds less this share of its capacity, so that a step's rounding never
#: takes the SOC below 0 %: a pack drawn down stops within 1e-7 % of empty.
EMPTY_MARGIN_FRAC = 1e-9


def ocv_v(soc_frac: float, table_v: Sequence[float]) -> float:
    """Open-circuit voltage at ``soc_frac`` (0..1) from a table evenly spaced over SOC 0..1.

    Outside 0..1 the end values hold.
    """
    last = len(table_v) - 1
    x = soc_frac * last
    if x <= 0.0:
        return table_v[0]
    if x >= last:
        return table_v[last]
    i = int(x)
    lo = table_v[i]
    return lo + (table_v[i + 1] - lo) * (x - i)


class BatteryStep(NamedTuple):
    current_a: float  # held over the step, positive discharging
    terminal_voltage_v: float  # mean terminal voltage over the step
    terminal_j: float  # energy delivered at the terminals (negative = charged)
    chemical_j: float  # OCV * charge: energy taken from the chemistry (negative = stored)
    loss_j: float  # R0 and R1 Joule heat over the step


class Battery:
    """Pack state (SOC and RC-pair voltage) and its exact step."""

    def __init__(self, config: BatteryConfig, step_s: float):
        self.config = config
        self.step_s = step_s
        self.table_v = tuple(v * config.series_cells for v in config.cell_ocv_v)
        self.capacity_as = config.capacity_ah * 3600.0
        self.k = first_order.coefficients(step_s, config.tau1_s)
        self.c1_f = config.tau1_s / config.r1_ohm if config.r1_ohm > 0.0 else 0.0
        self.soc_frac = config.initial_soc_pct / 100.0
        self.rc_voltage_v = 0.0
        self.ocv_v = ocv_v(self.soc_frac, self.table_v)  # kept in step with soc_frac
        self.effective_resistance_ohm = config.r0_ohm + config.r1_ohm * (1.0 - self.k.mean_weight)

    def open_circuit_v(self) -> float:
        return self.ocv_v

    def thevenin(self) -> tuple[float, float]:
        """(source_v, resistance_ohm) such that the step-mean terminal voltage is E - R i."""
        return (self.ocv_v - self.rc_voltage_v * self.k.mean_weight,
                self.effective_resistance_ohm)

    def rc_energy_j(self) -> float:
        """Energy held in the RC pair's capacitance, 0.5 C1 v1^2."""
        return 0.5 * self.c1_f * self.rc_voltage_v * self.rc_voltage_v

    def soc_after_frac(self, current_a: float) -> float:
        """The SOC a step drawing ``current_a`` leaves (what ``step`` sets it to)."""
        return self.soc_frac - current_a * self.step_s / self.capacity_as

    def step(self, current_a: float) -> BatteryStep:
        """Draw ``current_a`` for one step: update SOC and v1, return the step's energies."""
        cfg = self.config
        k = self.k
        h = self.step_s
        ocv = self.ocv_v
        v0 = self.rc_voltage_v
        v_ss = current_a * cfg.r1_ohm
        d = v0 - v_ss
        v1_mean = v_ss + d * k.mean_weight
        r1_loss_j = 0.0
        if cfg.r1_ohm > 0.0:
            r1_loss_j = (v_ss * v_ss * h + 2.0 * v_ss * d * k.cross_s + d * d * k.square_s) / cfg.r1_ohm
        self.rc_voltage_v = v_ss + d * k.decay
        self.soc_frac = self.soc_after_frac(current_a)
        self.ocv_v = ocv_v(self.soc_frac, self.table_v)
        terminal_v = ocv - cfg.r0_ohm * current_a - v1_mean
        return BatteryStep(current_a, terminal_v, terminal_v * current_a * h, ocv * current_a * h,
                           cfg.r0_ohm * current_a * current_a * h + r1_loss_j)


class SourceStep(NamedTuple):
    current_a: float  # positive discharging
    terminal_voltage_v: float
    terminal_j: float  # delivered at the terminals (negative = charged)
    chemical_j: float  # V_oc * I * h (negative = stored)
    loss_j: float  # R_int I^2 h


class ConstantVoltageBattery:
    """A constant open-circuit voltage behind an internal resistance, SOC by energy or by charge.

    The go-kart study's battery: P_in = I V_oc - I^2 R_int; with ``soc_by = "energy"`` the SOC
    integrates I V_oc over the energy capacity, with ``"charge"`` I over the charge capacity
    (capacity_wh / V_oc). Positive current discharges.
    """

    def __init__(self, ocv_v: float, r_int_ohm: float, capacity_wh: float, initial_soc_pct: float,
                 step_s: float, soc_by: str = "energy"):
        if soc_by not in ("energy", "charge"):
            raise ValueError(f"soc_by must be 'energy' or 'charge', got {soc_by!r}")
        self.ocv_v = ocv_v
        self.r_int_ohm = r_int_ohm
        self.capacity_j = capacity_wh * 3600.0
        self.capacity_as = self.capacity_j / ocv_v
        self.soc_by = soc_by
        self.soc_frac = initial_soc_pct / 100.0
        self.step_s = step_s

    def current_for_power_a(self, power_w: float) -> float:
        """Current delivering ``power_w`` at the terminals: the smaller root of
        R I^2 - V I + P = 0 (charging for P < 0); power beyond V^2 / 4R is capped there."""
        v, r = self.ocv_v, self.r_int_ohm
        if r <= 0.0:
            return power_w / v  # a stiff source
        disc = v * v - 4.0 * r * power_w
        if disc < 0.0:
            disc = 0.0
        return (v - disc ** 0.5) / (2.0 * r)

    def thevenin(self) -> tuple[float, float]:
        return self.ocv_v, self.r_int_ohm

    def charge_headroom_j(self) -> float:
        """Chemical energy the battery can still take before it is full (J, >= 0): a
        controller that keeps its charging power at the terminals within headroom / h never
        takes SOC above 100 % (the terminal power exceeds the chemical one by the I^2 R heat)."""
        return max(0.0, (1.0 - self.soc_frac) * self.capacity_j)

    def discharge_headroom_j(self) -> float:
        """Chemical energy the battery can still give before it is empty (J, >= 0), less
        ``EMPTY_MARGIN_FRAC`` of its capacity: a controller that keeps this step's chemical
        draw within it (``power_for_chemical_w``) never takes SOC below 0 %."""
        return max(0.0, (self.soc_frac - EMPTY_MARGIN_FRAC) * self.capacity_j)

    def power_for_chemical_w(self, chemical_j: float) -> float:
        """The terminal power (W, >= 0) whose step draws ``chemical_j`` (>= 0) from the
        chemistry: at I = chemical_j / (V_oc h), P = V_oc I - R I^2, at most V_oc^2 / 4R (the
        most ``current_for_power_a`` delivers, at a smaller current)."""
        v, r = self.ocv_v, self.r_int_ohm
        i = chemical_j / (v * self.step_s)
        if r > 0.0 and i > 0.5 * v / r:
            return 0.25 * v * v / r
        return v * i - r * i * i

    def soc_after_frac(self, current_a: float) -> float:
        """The SOC a step drawing ``current_a`` leaves (what ``step`` sets it to)."""
        if self.soc_by == "energy":
            return self.soc_frac - current_a * self.ocv_v * self.step_s / self.capacity_j
        return self.soc_frac - current_a * self.step_s / self.capacity_as

    def open_circuit_v(self) -> float:
        return self.ocv_v

    def rc_energy_j(self) -> float:
        """No RC pair: nothing stored besides the chemistry (same interface as ``Battery``)."""
        return 0.0

    def step(self, current_a: float) -> SourceStep:
        h = self.step_s
        self.soc_frac = self.soc_after_frac(current_a)
        terminal_v = self.ocv_v - self.r_int_ohm * current_a
        return SourceStep(current_a, terminal_v, terminal_v * current_a * h,
                          self.ocv_v * current_a * h, self.r_int_ohm * current_a * current_a * h)


def make_battery(config: BatteryConfig, step_s: float) -> "Battery | ConstantVoltageBattery":
    """The pack ``config.model`` names: ``"ecm"`` (``Battery``) or ``"constant_voltage"``
    (``ConstantVoltageBattery`` from the ``constant_*``, ``energy_capacity_wh`` and ``soc_by``
    fields). Both give ``thevenin``, ``step``, ``open_circuit_v``, ``rc_energy_j`` and ``soc_frac``."""
    if config.model == "constant_voltage":
        return ConstantVoltageBattery(config.constant_ocv_v, config.internal_resistance_ohm,
                                      config.energy_capacity_wh, config.initial_soc_pct, step_s,
                                      config.soc_by)
    if config.model != "ecm":
        raise ValueError(f"plant.battery.model must be ecm or constant_voltage, got {config.model!r}")
    return Battery(config, step_s)
