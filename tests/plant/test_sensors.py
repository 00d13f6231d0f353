import math
import random

import pytest

from plant import sensors
from plant.config import SensorConfig
from plant.sensors import Ads1015, HallTimer

CFG = SensorConfig()


def _counts(front_end, value, config=CFG):
    """What the plant's ADS1015 reads on a channel at ``value`` (A or V) through ``front_end``
    (the plant's acs712_front_end or divider_front_end), noise aside."""
    return Ads1015(config, (front_end,) * 4, (0.0,) * 4, random.Random(0), (value,) * 4).counts[0]


def _input_v(front_end, value):
    gain, offset = front_end
    return gain * value + offset


ACS712 = sensors.acs712_front_end(CFG)


def test_zero_current_reads_2500_mv_and_833_counts():
    assert _input_v(ACS712, 0.0) == pytest.approx(2.5)
    assert _counts(ACS712, 0.0) == 833


def test_ten_amps_reads_3160_mv_and_1053_counts():
    assert _input_v(ACS712, 10.0) == pytest.approx(3.16)
    assert _counts(ACS712, 10.0) == 1053


def test_regen_current_reads_below_the_zero_point():
    assert _counts(ACS712, -10.0) == round((2.5 - 0.66) / 0.003)


def test_acs712_is_ratiometric_to_its_supply():
    low = CFG._replace(supply_v=4.8)
    assert _input_v(sensors.acs712_front_end(low), 10.0) == pytest.approx(3.16 * 4.8 / 5.0)


def test_acs712_output_clips_at_the_rails():
    assert _counts(ACS712, 100.0) == sensors.ads1015_counts(5.0, CFG) == round(5.0 / 0.003)
    assert _counts(ACS712, -100.0) == 0


def test_42_volt_battery_divider_reads_1459_counts():
    divider = sensors.divider_front_end(CFG.battery_divider_top_ohm, CFG.battery_divider_bottom_ohm)
    assert _input_v(divider, 42.0) == pytest.approx(42.0 * 256.0 / 2456.0)
    assert _counts(divider, 42.0) == 1459


def test_54_volt_bank_divider_stays_under_5_volts():
    divider = sensors.divider_front_end(CFG.bank_divider_top_ohm, CFG.bank_divider_bottom_ohm)
    assert _input_v(divider, 54.0) == pytest.approx(4.5)
    assert _counts(divider, 54.0) == 1500


def test_ads1015_clips_inputs_to_vdd_and_zero():
    assert sensors.ads1015_counts(6.0, CFG) == round(5.0 / 0.003)
    assert sensors.ads1015_counts(-0.5, CFG) == 0


def test_ads1015_clips_codes_to_2047():
    narrow = CFG._replace(adc_full_scale_v=4.096)
    assert sensors.ads1015_counts(4.5, narrow) == 2047


def test_ads1015_is_3_mv_per_count_at_6_144_v():
    assert sensors.ads1015_counts(0.300, CFG) == 100


def test_handlebar_idle_reads_662_and_full_reads_3475():
    assert sensors.handlebar_counts(0.0, CFG) == 662
    assert sensors.handlebar_counts(1.0, CFG) == 3475


def test_ads1015_converts_round_robin_at_the_shared_rate():
    quiet = CFG._replace(acs712_noise_v=0.0)
    adc = Ads1015(quiet, ((1.0, 0.0),) * 4, (0.0,) * 4, random.Random(0), (0.0,) * 4)
    adc.advance(0.0, 0.001, (1.0, 1.0, 1.0, 1.0))
    assert adc.conversions == 3  # at 0.303, 0.606, 0.909 ms
    assert adc.counts[3] == 0  # AIN3 converts at 1.212 ms
    adc.advance(0.001, 0.002, (1.0, 1.0, 1.0, 1.0))
    assert adc.conversions == 6
    assert adc.counts[3] == sensors.ads1015_counts(1.0, quiet)


def test_ads1015_channels_hold_the_value_at_their_own_conversion_time():
    quiet = CFG._replace(acs712_noise_v=0.0)
    adc = Ads1015(quiet, ((1.0, 0.0),) * 4, (0.0,) * 4, random.Random(0), (0.0,) * 4)
    # A 0..3 V ramp over the first millisecond on every channel.
    adc.advance(0.0, 0.001, (3.0, 3.0, 3.0, 3.0))
    for ch in range(3):
        t = (ch + 1) / 3300.0
        assert adc.counts[ch] == sensors.ads1015_counts(3.0 * t / 0.001, quiet)
    assert adc.counts[0] < adc.counts[1] < adc.counts[2]


def _spin(timer, speed_rad_s, t_end_s, step_s=0.001):
    angle = 0.0
    for k in range(int(round(t_end_s / step_s))):
        a1 = angle + speed_rad_s * step_s
        timer.advance(k * step_s, step_s, angle, a1)
        angle = a1
    return t_end_s


def test_hall_period_at_a_known_speed():
    timer = HallTimer(15, 6)
    speed_rad_s = 5.0 / 0.109
    t = _spin(timer, speed_rad_s, 0.5)
    expected_us = 2.0 * math.pi / (90.0 * speed_rad_s) * 1e6  # 1521.9 us
    assert abs(timer.period_us(t) - expected_us) <= 1.0


def test_hall_counts_90_edges_per_wheel_revolution_rolling_over_at_256():
    timer = HallTimer(15, 6)
    _spin(timer, 2.0 * math.pi * 2.99, 1.0)  # 2.99 revolutions: 269.1 edge spacings
    assert timer.edges == 269
    assert timer.edge_count() == 269 - 256


def test_hall_period_is_65535_at_standstill():
    timer = HallTimer(15, 6)
    assert timer.period_us(0.0) == 65535
    _spin(timer, 0.0, 1.0)
    assert timer.period_us(1.0) == 65535


def test_hall_period_grows_with_the_time_since_the_last_edge_when_slowing():
    timer = HallTimer(15, 6)
    _spin(timer, 10.0, 0.2)
    last = timer.last_edge_s
    assert timer.period_us(last + 0.030) == 30000


def test_hall_period_saturates_when_the_wheel_stops():
    timer = HallTimer(15, 6)
    _spin(timer, 10.0, 0.2)
    assert timer.period_us(0.2 + 0.1) == 65535


def test_the_hall_timer_tells_the_direction_of_the_last_edge():
    """The Hall states' order gives the direction: reverse once an edge is crossed with the
    angle decreasing, held while no edge comes, forward again at the next forward edge."""
    timer = HallTimer(15, 6)
    assert not timer.reverse  # at power-up
    _spin(timer, 10.0, 0.1)
    assert not timer.reverse
    spacing = 2.0 * math.pi / 90.0
    angle = timer.edge_index * spacing + 0.5 * spacing  # between two edges
    timer.advance(0.1, 0.001, angle, angle - spacing)  # back across one edge
    assert timer.reverse
    timer.advance(0.101, 0.001, angle - spacing, angle - 0.9 * spacing)  # no edge: held
    assert timer.reverse
    timer.advance(0.102, 0.001, angle - 0.9 * spacing, angle + 0.1 * spacing)
    assert not timer.reverse
