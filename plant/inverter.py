"""The current-controlled inverter (DC-equivalent H-bridge) between the bus and the hub motor.

Given the commanded motor current (A, positive drives, negative regenerates) it clamps the
command to the phase current limit, picks the terminal voltage that reaches the command at the
end of the step on the exact R-L solution (deadbeat), lowers it so the bus power stays within
the bus-side drive limit, clamps |V| to the bus voltage, and returns what the bus supplies:
terminal energy plus conduction loss (R_cond times the exact integral of i^2).
Regeneration needs back-EMF: at a standstill a negative current can only be forced by a
negative terminal voltage, which draws power from the bus (plugging), as in the real machine.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import motor
from .config import InverterConfig, MotorConfig


class InverterStep(NamedTuple):
    voltage_v: float  # terminal voltage held over the step
    current_a: float  # motor current at the end of the step
    mean_current_a: float  # motor current mean over the step (torque = Kt * this)
    copper_loss_j: float
    conduction_loss_j: float
    bus_energy_j: float  # energy drawn from the DC bus over the step (negative = regenerated)
    bus_power_w: float  # its mean power


class Inverter:
    """Deadbeat current control of the motor; holds only precomputed constants."""

    def __init__(self, motor_config: MotorConfig, config: InverterConfig, step_s: float):
        self.config = config
        self.step_s = step_s
        self.resistance_ohm = motor_config.resistance_ohm
        self.conduction_ohm = config.conduction_resistance_ohm
        self.k = k = motor.rl_coefficients(motor_config, step_s)
        # Bus power as a quadratic in the held steady current s: P = A s^2 + B(i0, E) s + C(i0, E).
        c = k.mean_weight
        rc_h = self.conduction_ohm / step_s
        self._a = self.resistance_ohm * (1.0 - c) + rc_h * (step_s - 2.0 * k.cross_s + k.square_s)
        self._b_i0 = self.resistance_ohm * c + 2.0 * rc_h * (k.cross_s - k.square_s)
        self._b_e = 1.0 - c
        self._c_i0 = c
        self._c_i0sq = rc_h * k.square_s

    def bus_power_w(self, current_a: float, steady_a: float, back_emf_v: float) -> float:
        """Mean bus power over a step from ``current_a`` with the held steady current ``steady_a``."""
        a, b, c = self._quadratic(current_a, back_emf_v)
        return (a * steady_a + b) * steady_a + c

    def _quadratic(self, i0: float, emf: float) -> tuple[float, float, float]:
        return (self._a, self._b_i0 * i0 + self._b_e * emf,
                self._c_i0 * emf * i0 + self._c_i0sq * i0 * i0)

    def step(self, current_a: float, command_a: float, back_emf_v: float, bus_voltage_v: float,
             bus_power_limit_w: float) -> InverterStep:
        """Advance the motor current one step toward ``command_a`` within the limits."""
        limit = self.config.phase_current_limit_a
        target = limit if command_a > limit else (-limit if command_a < -limit else command_a)
        k = self.k
        r = self.resistance_ohm
        steady = motor.steady_current_to_reach(current_a, target, k)
        # (``_quadratic``, inlined: this runs every plant step)
        a = self._a
        b = self._b_i0 * current_a + self._b_e * back_emf_v
        c = self._c_i0 * back_emf_v * current_a + self._c_i0sq * current_a * current_a
        power = (a * steady + b) * steady + c
        if power > bus_power_limit_w:
            vertex = -b / (2.0 * a)
            disc = b * b - 4.0 * a * (c - bus_power_limit_w)
            if disc <= 0.0:
                steady = vertex
            elif steady > vertex:
                steady = (-b + math.sqrt(disc)) / (2.0 * a)
            else:
                steady = (-b - math.sqrt(disc)) / (2.0 * a)
        voltage = r * steady + back_emf_v
        v_max = bus_voltage_v if bus_voltage_v > 0.0 else 0.0
        if voltage > v_max:
            voltage = v_max
        elif voltage < -v_max:
            voltage = -v_max
        ms = motor.rl_step(current_a, voltage, back_emf_v, r, k)
        conduction_j = ms.copper_loss_j * (self.conduction_ohm / r)
        bus_j = ms.terminal_energy_j + conduction_j
        return InverterStep(voltage, ms.current_a, ms.mean_current_a, ms.copper_loss_j,
                            conduction_j, bus_j, bus_j / self.step_s)
