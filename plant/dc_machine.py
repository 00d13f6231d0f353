"""Separately excited / permanent-magnet DC machine: L di/dt + Kv w + R i = V, T = k i.

Stepped exactly with V and w held over the step (zero-order hold), like the hub motor in
``plant/motor.py``: the end current, the step-mean current and the copper-loss integral are
closed forms. Positive current motors; a negative current generates (regeneration).
"""

from __future__ import annotations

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

