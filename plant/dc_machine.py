"""Separately excited / permanent-magnet DC machine: L di/dt + Kv w + R i = V, T = k i.

Stepped exactly with V and w held over the step (zero-order hold), like the hub motor in
``plant/motor.py``: the end current, the step-mean current and the copper-loss integral are
closed forms. Positive current motors; a negative current generates (regeneration).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import first_order
from .motor import rl_step


class DcStep(NamedTuple):
    current_a: float  # end of step
    mean_current_a: float
    torque_nm: float  # k * mean current, held over the step
    copper_loss_j: float
    terminal_j: float  # V * mean current * h (negative = delivered by the machine)
    emf_j: float  # Kv w * mean current * h: electrical power converted to mechanical


class DcMachine:
    def __init__(self, resistance_ohm: float, inductance_h: float, kv_vs_per_rad: float,
                 k_nm_per_a: float, step_s: float):
        self.resistance_ohm = resistance_ohm
        self.inductance_h = inductance_h
        self.kv = kv_vs_per_rad
        self.k = k_nm_per_a
        self.step_s = step_s
        self.coeff = first_order.coefficients(step_s, inductance_h / resistance_ohm)
        self.current_a = 0.0

    def magnetic_energy_j(self) -> float:
        return 0.5 * self.inductance_h * self.current_a * self.current_a

    def step(self, voltage_v: float, speed_radps: float) -> DcStep:
        emf = self.kv * speed_radps
        s = rl_step(self.current_a, voltage_v, emf, self.resistance_ohm, self.coeff)
        self.current_a = s.current_a
        h = self.step_s
        return DcStep(s.current_a, s.mean_current_a, self.k * s.mean_current_a, s.copper_loss_j,
                      s.terminal_energy_j, emf * s.mean_current_a * h)

    def open_step(self) -> DcStep:
        """The controller disconnects the machine for a step: no current, no torque, nothing
        at its terminals; the energy its inductance held (0.5 L i^2, the current interrupted)
        is dissipated in the machine and booked as its copper loss."""
        loss_j = self.magnetic_energy_j()
        self.current_a = 0.0
        return DcStep(0.0, 0.0, 0.0, loss_j, 0.0, 0.0)

    def voltage_for_current(self, target_a: float, speed_radps: float) -> float:
        """The held voltage that brings the current to ``target_a`` by the end of the step."""
        k = self.coeff
        steady = target_a if k.decay >= 1.0 else (target_a - k.decay * self.current_a) / (1.0 - k.decay)
        return steady * self.resistance_ohm + self.kv * speed_radps

    def mean_current_line(self, speed_radps: float) -> tuple[float, float]:
        """(slope, zero_v): the step-mean current a held voltage V gives this step is
        slope (V - zero_v), slope > 0 (``zero_v`` is the voltage of zero mean current)."""
        k = self.coeff
        slope = (1.0 - k.mean_weight) / self.resistance_ohm
        emf = self.kv * speed_radps
        if slope <= 0.0:
            return 0.0, emf
        return slope, emf - self.current_a * k.mean_weight / slope

    def end_current_line(self, speed_radps: float) -> tuple[float, float]:
        """(slope, zero_v): the end-of-step current a held voltage V gives is
        slope (V - zero_v), slope > 0 (``zero_v`` is ``voltage_for_current(0)``)."""
        k = self.coeff
        emf = self.kv * speed_radps
        if k.decay >= 1.0:
            return 0.0, emf
        slope = (1.0 - k.decay) / self.resistance_ohm
        return slope, emf - self.current_a * k.decay / slope

    def ramp_down_charge_terms(self, speed_radps: float,
                               max_voltage_v: float) -> tuple[float, float]:
        """(q, l): at most q i^2 + l |i| joules reach the supply while the highest voltage
        ``max_voltage_v`` held step by step brings a generating current i (< 0) back to zero,
        the speed held (or falling). With a = V_max - Kv w > 0 the current rises at least at
        a / L, so the supply gets at most V_max L i^2 / (2 a) (exact for R = 0: the charge is
        V_max times the integral of |i|); the step that ends at zero (at a voltage <= V_max)
        takes V_max beta |i| h more at most, beta the weight of the start current in that
        step's mean. At or above that speed (Kv w >= V_max) the current cannot be brought down
        at all: q is infinite."""
        a = max_voltage_v - self.kv * speed_radps
        k = self.coeff
        beta = (k.mean_weight - k.decay) / (1.0 - k.decay) if k.decay < 1.0 else 1.0
        last = max_voltage_v * beta * self.step_s
        if a <= 0.0:
            return math.inf, last
        return 0.5 * self.inductance_h * max_voltage_v / a, last
