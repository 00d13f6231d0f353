"""Sensor front ends at and beyond their ranges (ADC clips, handlebar travel clip), the ADS1015's
own noise, and the Hall timer when several edges fall in one step, backwards, and at the 8-bit
edge-count wrap."""

import math
import random
import statistics

import pytest

from plant import sensors
from plant.config import SensorConfig
from plant.sensors import Ads1015, HallTimer

CFG = SensorConfig()


def test_esp32_counts_clip_at_zero_and_full():
    assert sensors.esp32_counts(-0.1, CFG) == 0
    assert sensors.esp32_counts(10.0, CFG) == CFG.esp32_full_counts


def test_handlebar_travel_is_clipped_to_0_1():
    assert sensors.handlebar_counts(1.5, CFG) == sensors.handlebar_counts(1.0, CFG)
    assert sensors.handlebar_counts(-0.5, CFG) == sensors.handlebar_counts(0.0, CFG)
    assert sensors.handlebar_sensor_v(1.5, CFG) == CFG.handlebar_full_v


def test_ads1015_channel_above_vdd_reads_the_vdd_code():
    # VDD (5 V) is below the ADC's full scale (6.144 V): the input clips at VDD first.
    ads = Ads1015(CFG, ((1.0, 0.0),) * 4, (0.0,) * 4, random.Random(1), (5.5,) * 4)
    ads.advance(0.0, 0.01, (5.5,) * 4)
    assert ads.counts == [sensors.ads1015_counts(5.0, CFG)] * 4
    assert ads.counts[0] < CFG.adc_full_scale_counts - 1


def test_ads1015_adds_its_own_noise_to_a_noiseless_channel():
    cfg = CFG._replace(adc_noise_v=0.01)
    ads = Ads1015(cfg, ((1.0, 0.0),) * 4, (0.0,) * 4, random.Random(7), (2.0,) * 4)
    period = 4.0 / cfg.adc_data_rate_sps  # four conversions: one per channel
    samples = []
    for k in range(2500):
        ads.advance(k * period, (k + 1) * period, (2.0,) * 4)
        samples.extend(ads.counts)
    counts_per_v = cfg.adc_full_scale_counts / cfg.adc_full_scale_v
    expected = math.hypot(0.01 * counts_per_v, math.sqrt(1.0 / 12.0))  # noise and rounding
    assert statistics.pstdev(samples) == pytest.approx(expected, rel=0.05)


POLE_PAIRS, EDGES = 15, 6
EDGES_PER_RAD = POLE_PAIRS * EDGES / (2.0 * math.pi)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_hall_period_with_two_or_three_edges_per_step(direction):
    h, edges_per_step = 0.001, 2.5
    omega = direction * edges_per_step / (h * EDGES_PER_RAD)
    edge_period_us = 1e6 * h / edges_per_step  # 400 us
    timer = HallTimer(POLE_PAIRS, EDGES)
    angle = (0.5 - 0.4 * direction) / EDGES_PER_RAD  # within edge 0, 0.1 edge from its end
    for k in range(40):
        a1 = angle + omega * h
        timer.advance(k * h, h, angle, a1)
        angle = a1
        if k >= 1:
            assert timer.period_us((k + 1) * h) == pytest.approx(edge_period_us, abs=1)
    assert timer.edges == 100
    # Stopped: the period grows as the time since the last edge, crossed at 99.9 edges / 2.5 per ms.
    assert timer.period_us(0.043) == pytest.approx(1e6 * (0.043 - 99.9 / 2500.0), abs=1)


def test_hall_edge_count_wraps_at_8_bits():
    timer = HallTimer(POLE_PAIRS, EDGES)
    h, omega = 0.001, 2.0 / (0.001 * EDGES_PER_RAD)  # two edges a step
    angle = 0.5 / EDGES_PER_RAD
    for k in range(228):
        timer.advance(k * h, h, angle, angle + omega * h)
        angle += omega * h
    assert timer.edges == 456
    assert timer.edge_count() == 456 - 256  # 8 bits (456 & 0x7F would be 72)
