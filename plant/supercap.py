"""The supercapacitor ("ionistor") bank and its two couplings to the bus.

The bank is a capacitance C behind its ESR, with a leakage resistance across C. With the branch
current held over a step the capacitor voltage follows an exact first-order step (toward
-I R_leak with time constant R_leak C), so it is unconditionally stable at any step, and its step
mean is linear in the current: one step of the bank is a Thevenin source (``thevenin``).

* passive: the bank sits on the bus through the switch; the bus node solves it with the battery.
* dcdc: an ideal current-controlled converter injects a commanded bus-side current; the bank
  side carries the bus power divided (discharging) or multiplied (charging) by the efficiency.
  It stops discharging below ``dcdc_min_voltage_fraction`` of rated voltage and stops charging
  at rated voltage. Positive current discharges the bank.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import first_order
from .config import BankConfig


class BankStep(NamedTuple):
    current_a: float  # held over the step, positive discharging
    terminal_voltage_v: float  # mean terminal voltage over the step
    terminal_j: float  # energy delivered at the terminals (negative = charged)
    esr_loss_j: float
    leakage_loss_j: float


class Bank:
    """Capacitor voltage state and its exact step."""

    def __init__(self, config: BankConfig, step_s: float, initial_voltage_v: float):
        n = config.series_cells
        self.config = config
        self.step_s = step_s
        self.capacitance_f = config.cell_capacitance_f / n
        self.esr_ohm = config.cell_esr_ohm * n
        self.leakage_ohm = config.cell_leakage_resistance_ohm * n
        self.rated_voltage_v = config.cell_rated_voltage_v * n
        tau = self.leakage_ohm * self.capacitance_f if self.leakage_ohm > 0.0 else math.inf
        self.k = first_order.coefficients(step_s, tau)
        self.voltage_v = initial_voltage_v  # capacitor (internal) voltage
        if math.isinf(tau):
            self._current_to_mean_ohm = step_s / (2.0 * self.capacitance_f)
        else:
            self._current_to_mean_ohm = self.leakage_ohm * (1.0 - self.k.mean_weight)
        self.effective_resistance_ohm = self.esr_ohm + self._current_to_mean_ohm
        # No leakage path (or none within a step's resolution): the capacitor integrates.
        self._integrating = math.isinf(self.k.cross_s) or self.k.decay == 1.0

    def thevenin(self) -> tuple[float, float]:
        """(source_v, resistance_ohm) such that the step-mean terminal voltage is E - R i."""
        return self.voltage_v * self.k.mean_weight, self.effective_resistance_ohm

    def stored_energy_j(self) -> float:
        return 0.5 * self.capacitance_f * self.voltage_v * self.voltage_v

    def step(self, current_a: float) -> BankStep:
        """Carry ``current_a`` for one step: update the capacitor voltage, return the energies."""
        h = self.step_s
        v0 = self.voltage_v
        mean_v = v0 * self.k.mean_weight - current_a * self._current_to_mean_ohm
        if self._integrating:
            v1 = v0 - current_a * h / self.capacitance_f
        else:
            v_ss = -current_a * self.leakage_ohm
            v1 = v_ss + (v0 - v_ss) * self.k.decay
        self.voltage_v = v1
        # Leakage heat from the exact identity: -v i = C v dv/dt + v^2 / R_leak, integrated.
        stored_change_j = 0.5 * self.capacitance_f * (v1 - v0) * (v1 + v0)
        leakage_j = -stored_change_j - mean_v * current_a * h
        esr_j = self.esr_ohm * current_a * current_a * h
        terminal_v = mean_v - self.esr_ohm * current_a
        return BankStep(current_a, terminal_v, terminal_v * current_a * h, esr_j, leakage_j)


class DcDc:
    """Ideal current-controlled DC/DC between the bus and the bank."""

    def __init__(self, config: BankConfig, rated_voltage_v: float):
        self.efficiency = config.dcdc_efficiency
        self.current_limit_a = config.dcdc_current_limit_a
        self.rated_voltage_v = rated_voltage_v
        self.min_voltage_v = config.dcdc_min_voltage_fraction * rated_voltage_v

    def bus_current_a(self, command_a: float, bank: Bank, bus_voltage_v: float) -> float:
        """The bus-side current the converter will inject (positive = from the bank to the bus).

        Clamped to the current limit on both sides, and zero when the bank is too empty to
        discharge or full.
        """
        lim = self.current_limit_a
        i = lim if command_a > lim else (-lim if command_a < -lim else command_a)
        if i > 0.0:
            if bank.voltage_v <= self.min_voltage_v:
                return 0.0
            # Bank-side current limit: the bank delivers at most (E - R I_lim) I_lim.
            e, r = bank.thevenin()
            p_max = (e - r * lim) * lim * self.efficiency
            if p_max <= 0.0:
                return 0.0
            if i * bus_voltage_v > p_max:
                i = p_max / bus_voltage_v
        elif i < 0.0:
            if bank.voltage_v >= self.rated_voltage_v:
                return 0.0
            e, r = bank.thevenin()
            p_max = (e + r * lim) * lim / self.efficiency
            if -i * bus_voltage_v > p_max:
                i = -p_max / bus_voltage_v
        return i

    def bank_power_w(self, bus_power_w: float) -> float:
        """Bank-side power for a bus-side power (both positive when the bank discharges)."""
        if bus_power_w > 0.0:
            return bus_power_w / self.efficiency
        return bus_power_w * self.efficiency


def bank_current_for_power_a(source_v: float, resistance_ohm: float, power_w: float) -> float:
    """Bank current that delivers ``power_w`` at its terminals: the low root of R i^2 - E i + P = 0.

    Beyond the maximum power E^2 / (4 R) it returns the current at that maximum.
    """
    disc = source_v * source_v - 4.0 * resistance_ohm * power_w
    if disc <= 0.0:
        return source_v / (2.0 * resistance_ohm)
    return (source_v - math.sqrt(disc)) / (2.0 * resistance_ohm)
