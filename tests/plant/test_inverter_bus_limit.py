"""Inverter.step keeps the mean bus power at the bus-side drive limit, never above it."""

import pytest

from plant.config import InverterConfig, MotorConfig
from plant.inverter import Inverter

H = 0.001


def _unlimited_power_w(inv, emf_v):
    return inv.step(0.0, 30.0, emf_v, 48.0, 1e9).bus_power_w


@pytest.mark.parametrize("fraction", [1.0 / 1.03, 0.5])
def test_bus_power_is_held_at_the_limit(fraction):
    inv = Inverter(MotorConfig(), InverterConfig(), H)
    emf = 10.0
    demand = _unlimited_power_w(inv, emf)
    assert demand > 0.0
    limit = fraction * demand  # just below the demand (within 5 %) and well below it
    step = inv.step(0.0, 30.0, emf, 48.0, limit)
    assert step.bus_power_w == pytest.approx(limit, rel=1e-9)
    assert step.bus_power_w <= limit * (1.0 + 1e-12)
