"""A scripted bench for the firmware tests: builds well-formed frames from physical values.

``Bench`` keeps the "physics" the test sets (battery voltage, currents, speed, lever counts) and
turns it into the raw frames the CAN codec would hand the controller, with proper alive
counters, a RIDER_INPUT every ``rider_cycle_steps`` steps, and options to drop, corrupt or
repeat a frame.
"""

import math
from typing import Any, Callable, Collection, Optional

import pytest

from firmware.config import FirmwareConfig
from firmware.controller import Controller
from firmware.io import AdcFrame, Inputs, Outputs, RiderFrame, WheelFrame

THROTTLE_IDLE = 662
THROTTLE_FULL = 3475


class Bench:
    def __init__(self, config: Optional[FirmwareConfig] = None) -> None:
        self.config = config if config is not None else FirmwareConfig()
        self.controller = Controller(self.config)
        self.k = 0
        self.counters = {"adc": 0, "wheel": 0, "rider": 0}
        self.battery_v = 38.0
        self.bus_a = 0.0
        self.bank_v = 38.0
        self.bank_a = 0.0
        self.speed_mps = 0.0
        self.hall_reverse = False  # WHEEL_SPEED's HallReverse: the wheel rolls back
        self.throttle_counts = THROTTLE_IDLE
        self.brake_counts = 662
        self.cruise_button = False
        self.kers_level = 0
        self.last: Optional[Outputs] = None

    # --- physical value -> counts ---
    def _mv_to_adc_counts(self, mv: float) -> int:
        c = self.config
        return max(0, min(2047, round(mv * c.ads1015_full_scale_counts / c.ads1015_full_scale_mv)))

    def current_counts(self, current_a: float) -> int:
        c = self.config
        return self._mv_to_adc_counts(c.bus_current_zero_mv + c.bus_current_sensitivity_mv_per_a
                                      * current_a)

    def voltage_counts(self, voltage_v: float, top_ohm: int, bottom_ohm: int) -> int:
        return self._mv_to_adc_counts(voltage_v * 1000.0 * bottom_ohm / (top_ohm + bottom_ohm))

    def measured_battery_v(self) -> float:
        """What the firmware reads for ``battery_v`` (quantised by the ADS1015)."""
        c = self.config
        counts = self.voltage_counts(self.battery_v, c.battery_divider_top_ohm,
                                     c.battery_divider_bottom_ohm)
        tap_mv = counts * c.ads1015_full_scale_mv / c.ads1015_full_scale_counts
        return tap_mv * (c.battery_divider_top_ohm + c.battery_divider_bottom_ohm) / (
            c.battery_divider_bottom_ohm * 1000.0)

    def hall_period_us(self, speed_mps: float) -> int:
        c = self.config
        if speed_mps <= 0.0:
            return 65535
        edges = c.motor_pole_pairs * c.hall_edges_per_erev
        travel_um = 2.0 * math.pi * c.wheel_radius_m * 1e6 / c.gear_ratio  # per motor rev
        return min(65535, round(travel_um / (edges * speed_mps)))

    # --- frames ---
    def _next(self, name: str, repeat: bool) -> int:
        if not repeat:
            self.counters[name] = (self.counters[name] + 1) % 15
        return self.counters[name]

    def adc_frame(self, crc_ok: bool = True, repeat: bool = False) -> AdcFrame:
        c = self.config
        return AdcFrame(
            counter=self._next("adc", repeat), crc_ok=crc_ok,
            bus_current_counts=self.current_counts(self.bus_a),
            battery_voltage_counts=self.voltage_counts(
                self.battery_v, c.battery_divider_top_ohm, c.battery_divider_bottom_ohm),
            supercap_voltage_counts=self.voltage_counts(
                self.bank_v, c.bank_divider_top_ohm, c.bank_divider_bottom_ohm),
            supercap_current_counts=self.current_counts(self.bank_a))

    def wheel_frame(self, crc_ok: bool = True, repeat: bool = False) -> WheelFrame:
        return WheelFrame(self._next("wheel", repeat), crc_ok,
                          self.hall_period_us(self.speed_mps), self.k & 0xFF, self.hall_reverse)

    def rider_frame(self, crc_ok: bool = True, repeat: bool = False) -> RiderFrame:
        return RiderFrame(self._next("rider", repeat), crc_ok, self.throttle_counts,
                          self.brake_counts, self.cruise_button, self.kers_level)

    def step(self, drop: Collection[str] = (), corrupt: Collection[str] = (),
             repeat: Collection[str] = ()) -> Outputs:
        """One control step; ``drop``, ``corrupt``, ``repeat`` name frames: adc, wheel, rider."""
        rider_due = self.k % self.config.rider_cycle_steps == 0
        inputs = Inputs(
            adc=None if "adc" in drop else self.adc_frame("adc" not in corrupt, "adc" in repeat),
            wheel=None if "wheel" in drop else self.wheel_frame("wheel" not in corrupt,
                                                                "wheel" in repeat),
            rider=(self.rider_frame("rider" not in corrupt, "rider" in repeat)
                   if rider_due and "rider" not in drop else None),
        )
        self.k += 1
        self.last = self.controller.step(inputs)
        return self.last

    def run(self, steps: int, **kwargs: Collection[str]) -> Outputs:
        out = self.last
        for _ in range(steps):
            out = self.step(**kwargs)
        assert out is not None
        return out

    def run_s(self, seconds: float) -> Outputs:
        return self.run(round(seconds / self.config.control_period_s))

    def throttle(self, fraction: float) -> None:
        """Set the throttle to a raw travel fraction of its calibrated span."""
        self.throttle_counts = round(THROTTLE_IDLE + fraction * (THROTTLE_FULL - THROTTLE_IDLE))

    def brake(self, fraction: float) -> None:
        c = self.config
        self.brake_counts = round(c.brake_idle_counts
                                  + fraction * (c.brake_full_counts - c.brake_idle_counts))

    def start(self) -> Outputs:
        """Power up with the handlebar at rest and run until the INIT interlock clears
        (the safe-start time plus two rider frames)."""
        c = self.config
        return self.run(round(c.safe_start_zero_s / c.control_period_s)
                        + 2 * c.rider_cycle_steps)


@pytest.fixture
def make_bench() -> Callable[..., Bench]:
    def make(**overrides: Any) -> Bench:
        return Bench(FirmwareConfig()._replace(**overrides))
    return make


@pytest.fixture
def bench() -> Bench:
    return Bench()


#: Input mapping without its time behaviour (filter, ramps, safe-start wait), for tests that
#: pin the interlock and demand logic step by step.
INSTANT_MAPPING = dict(safe_start_zero_s=0.0, throttle_filter_length=1, brake_filter_length=1,
                       throttle_ramp_up_s=0.0, throttle_ramp_down_s=0.0)


@pytest.fixture
def instant_bench() -> Bench:
    return Bench(FirmwareConfig()._replace(**INSTANT_MAPPING))
