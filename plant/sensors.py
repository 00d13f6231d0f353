"""What the controller's sensors make of the plant: ACS712 current sensors, resistive dividers,
the multiplexed ADS1015, the hub motor's Hall commutation sensors, and the handlebar Hall sensors
read by the ESP32's own ADC.

Transfer functions are pure functions; the two things with state over time are the ADS1015's
round-robin conversion schedule (``Ads1015``) and the Hall edge timer (``HallTimer``).
Noise comes from a ``random.Random`` the caller seeds.
"""

from __future__ import annotations

import math
import random
from typing import NamedTuple

from .config import SensorConfig

HALL_PERIOD_MAX_US = 65535


class SensorReadings(NamedTuple):
    """One snapshot of everything the controller reads, as the hardware gives it (integers)."""

    bus_current_counts: int  # ADS1015 AIN0: ACS712 on the controller's bus-side current
    battery_voltage_counts: int  # AIN1: battery voltage divider
    supercap_voltage_counts: int  # AIN2: bank voltage divider
    supercap_current_counts: int  # AIN3: ACS712 on the bank current
    hall_period_us: int  # max(time between the last two edges, time since the last), <= 65535
    hall_edges: int  # rolling 8-bit edge count
    throttle_counts: int  # ESP32 ADC, 0..4095
    brake_counts: int  # ESP32 ADC, 0..4095
    hall_reverse: bool = False  # the last Hall edge ran backwards (the Hall states' order)


def ads1015_counts(input_v: float, config: SensorConfig) -> int:
    """Single-ended ADS1015 result: input clipped to 0..VDD, code clipped to 0..full-1."""
    vdd = config.supply_v
    v = 0.0 if input_v < 0.0 else (vdd if input_v > vdd else input_v)
    full = config.adc_full_scale_counts
    code = int(round(v * full / config.adc_full_scale_v))
    return full - 1 if code > full - 1 else code


def handlebar_sensor_v(fraction: float, config: SensorConfig) -> float:
    """Hall throttle/brake output for a travel fraction 0..1 (clipped)."""
    x = 0.0 if fraction < 0.0 else (1.0 if fraction > 1.0 else fraction)
    return config.handlebar_idle_v + (config.handlebar_full_v - config.handlebar_idle_v) * x


def esp32_counts(pin_v: float, config: SensorConfig) -> int:
    """ESP32 12-bit ADC reading (ideal, linear), clipped to 0..full."""
    full = config.esp32_full_counts
    code = int(round(pin_v * full / config.esp32_reference_v))
    return 0 if code < 0 else (full if code > full else code)


def handlebar_counts(fraction: float, config: SensorConfig, noise_v: float = 0.0) -> int:
    """ESP32 counts for a throttle or brake travel fraction through the divider."""
    pin_v = handlebar_sensor_v(fraction, config) * config.handlebar_divider_ratio + noise_v
    return esp32_counts(pin_v, config)


class Ads1015:
    """Continuous round-robin over 4 single-ended channels at one shared data rate.

    Conversion n (0, 1, ...) completes at (n + 1) / rate on channel n mod 4 and holds the
    channel's analog value at that instant (linear between the plant's step values). A channel's
    result is therefore up to 4 conversion periods old and the four are never simultaneous.
    Each channel's front end is linear: input_v = gain * value + offset (ACS712 or divider), plus
    Gaussian noise, then clipped to 0..VDD and converted.
    """

    CHANNELS = 4

    def __init__(self, config: SensorConfig, front_ends: tuple[tuple[float, float], ...],
                 noise_v: tuple[float, ...], rng: random.Random,
                 initial_values: tuple[float, ...]):
        """``front_ends[ch] = (gain, offset)`` maps a channel's value (A or V) to its input (V);
        ``noise_v[ch]`` is that channel's sensor noise (the ADC's own noise is added to it)."""
        self.config = config
        self.rate_sps = config.adc_data_rate_sps
        self.front_ends = tuple(front_ends)
        self.rng = rng
        adc_noise = config.adc_noise_v
        self.noise = tuple((n * n + adc_noise * adc_noise) ** 0.5 for n in noise_v)
        # What a conversion reads of its channel, in one look-up: (gain, offset, noise).
        self._channels = tuple((gain, offset, sigma)
                               for (gain, offset), sigma in zip(self.front_ends, self.noise))
        self._vdd = config.supply_v
        self._counts_per_v = config.adc_full_scale_counts / config.adc_full_scale_v
        self._max_code = config.adc_full_scale_counts - 1
        self.conversions = 0
        self.next_time_s = 1.0 / self.rate_sps
        self.previous = tuple(initial_values)
        self.counts = [ads1015_counts(g * x + o, config)
                       for (g, o), x in zip(self.front_ends, initial_values)]

    def advance(self, t0_s: float, t1_s: float, values: tuple[float, float, float, float]) -> None:
        """Run every conversion completing in (t0, t1]; ``values`` are the channels at t1."""
        next_time_s = self.next_time_s
        if next_time_s <= t1_s:
            prev = self.previous
            span = t1_s - t0_s
            vdd = self._vdd
            scale = self._counts_per_v
            max_code = self._max_code
            channels, counts = self._channels, self.counts
            gauss = self.rng.gauss
            rate_sps = self.rate_sps
            conversions = self.conversions
            while next_time_s <= t1_s:
                ch = conversions % 4
                frac = (next_time_s - t0_s) / span
                x = prev[ch] + (values[ch] - prev[ch]) * frac
                gain, offset, sigma = channels[ch]
                v = gain * x + offset
                if sigma > 0.0:
                    v += gauss(0.0, sigma)
                # Same as ads1015_counts, inlined for speed (round of a float is an int).
                v = 0.0 if v < 0.0 else (vdd if v > vdd else v)
                code = round(v * scale)
                counts[ch] = max_code if code > max_code else code
                conversions += 1
                next_time_s = (conversions + 1) / rate_sps
            self.conversions = conversions
            self.next_time_s = next_time_s
        self.previous = values


def acs712_front_end(config: SensorConfig) -> tuple[float, float]:
    """(gain V/A, offset V) of the ACS712 at its supply (ratiometric)."""
    ratio = config.supply_v / 5.0
    return ratio * config.acs712_sensitivity_vpa, ratio * config.acs712_zero_v


def divider_front_end(top_ohm: float, bottom_ohm: float) -> tuple[float, float]:
    return bottom_ohm / (top_ohm + bottom_ohm), 0.0


class HallTimer:
    """Hall edges from the integrated wheel angle, timed inside the step by interpolation.

    The three Hall sensors' states follow one another in one order turning forward and in the
    other turning back, so the timer also knows the direction of the last edge (``reverse``:
    the angle decreased across it); it holds while no edge comes (forward at power-up)."""

    def __init__(self, pole_pairs: int, edges_per_electrical_rev: int):
        self.edges_per_rad = pole_pairs * edges_per_electrical_rev / (2.0 * math.pi)
        self.edge_index = 0  # floor(angle * edges_per_rad) at the last step end
        self.edges = 0  # total edges seen
        self.last_edge_s = -math.inf
        self.previous_edge_s = -math.inf
        self.reverse = False  # the last edge was crossed with the angle decreasing

    def advance(self, t0_s: float, step_s: float, angle0_rad: float, angle1_rad: float) -> None:
        """Register the edges crossed while the wheel turned from angle0 to angle1 in the step."""
        index = math.floor(angle1_rad * self.edges_per_rad)
        if index == self.edge_index:
            return
        moved = angle1_rad - angle0_rad
        forward = index > self.edge_index
        n = index - self.edge_index if forward else self.edge_index - index
        # The edge crossed last sits at index (forward) or index + 1 (backward).
        last = index if forward else index + 1
        last_t = t0_s + step_s * (last / self.edges_per_rad - angle0_rad) / moved
        if n >= 2:
            prev = last - 1 if forward else last + 1
            self.previous_edge_s = t0_s + step_s * (prev / self.edges_per_rad - angle0_rad) / moved
        else:
            self.previous_edge_s = self.last_edge_s
        self.last_edge_s = last_t
        self.edges += n
        self.edge_index = index
        self.reverse = not forward

    def period_us(self, t_s: float) -> int:
        """max(time between the last two edges, time since the last edge), saturating at 65535."""
        span = t_s - self.last_edge_s
        between = self.last_edge_s - self.previous_edge_s
        if between > span:
            span = between
        if span >= HALL_PERIOD_MAX_US * 1e-6:
            return HALL_PERIOD_MAX_US
        return int(round(span * 1e6))

    def edge_count(self) -> int:
        return self.edges & 0xFF
