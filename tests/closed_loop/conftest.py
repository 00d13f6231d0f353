"""A closed loop without the bus: the real plant (plant.scooter.Scooter) stepped against the
firmware Controller, with frames built from the plant's sensor readings.

Used where a test needs an input the scenario rider does not give (a SPEED_TARGET frame, a
worst-case lever pattern) or per-step access to both sides.  The bus-level loop is exercised
by the hil tests (``hil.harness.run_sil``).
"""

from typing import Any, Callable, Optional

import pytest

from firmware.controller import Controller
from firmware.io import AdcFrame, Inputs, Outputs, RiderFrame, TargetFrame, WheelFrame
from hil.scenario import load_scenario
from plant.scooter import Scooter


class PlantLoop:
    def __init__(self, overrides: tuple[str, ...] = (), seed: int = 1) -> None:
        tree = load_scenario("m365-urban", overrides=overrides, duration_s=1.0).tree
        self.config = tree.firmware
        self.plant_config = tree.plant
        self.controller = Controller(self.config)
        self.scooter = Scooter(tree.plant, seed)
        self.substeps = max(1, round(self.config.control_period_s / tree.plant.step_s))
        self.k = 0
        self.counters = [0, 0, 0, 0]
        self.throttle = 0.0
        self.brake = 0.0
        self.grade_pct = 0.0
        self.kers_level = 0
        self.target: Optional[tuple[float, bool]] = None  # (speed, enable) sent every 10 steps
        self.last: Optional[Outputs] = None

    @property
    def t_s(self) -> float:
        return self.k * self.config.control_period_s

    def _next(self, i: int) -> int:
        self.counters[i] = (self.counters[i] + 1) % 15
        return self.counters[i]

    def step(self) -> Outputs:
        s = self.scooter
        self.scooter.throttle = self.throttle  # the handlebar sensors read these
        self.scooter.brake = self.brake
        r = s.sensors()
        rider = None
        if self.k % self.config.rider_cycle_steps == 0:
            rider = RiderFrame(self._next(2), True, r.throttle_counts, r.brake_counts, False,
                               self.kers_level)
        target = None
        if self.target is not None and self.k % 10 == 0:
            target = TargetFrame(self._next(3), True, self.target[0], self.target[1])
        inputs = Inputs(
            adc=AdcFrame(self._next(0), True, r.bus_current_counts, r.battery_voltage_counts,
                         r.supercap_voltage_counts, r.supercap_current_counts),
            wheel=WheelFrame(self._next(1), True, r.hall_period_us, r.hall_edges,
                             r.hall_reverse),
            rider=rider, target=target)
        out = self.controller.step(inputs)
        for _ in range(self.substeps):
            s.step(out.motor_current_cmd_a, out.supercap_switch_closed,
                   out.supercap_current_cmd_a, self.throttle, self.brake, self.grade_pct)
        self.k += 1
        self.last = out
        return out

    def run_s(self, seconds: float, each: Optional[Callable[["PlantLoop", Outputs], Any]] = None
              ) -> Outputs:
        out = self.last
        for _ in range(round(seconds / self.config.control_period_s)):
            out = self.step()
            if each is not None:
                each(self, out)
        assert out is not None
        return out


@pytest.fixture
def plant_loop() -> Callable[..., PlantLoop]:
    def make(*overrides: str, seed: int = 1) -> PlantLoop:
        return PlantLoop(tuple(overrides), seed)
    return make
