"""signals.csv's rate and formatting rules (README "Outputs"): the default rate is 100 Hz or
the nearest rate below it that is the control rate divided by a whole number; a cell is blank
for NaN, a flag is 0 or 1, and a value that rounds to zero at six decimals is "0", never "-0"
(a byte-for-byte comparison of two runs' signals.csv relies on it)."""

import math

import pytest

from hil.recorder import SignalRecorder, record_rate_hz


@pytest.mark.parametrize("period_s, rate_hz", [
    (0.002, 100.0),  # the shipped 500 Hz loop: every 5th period
    (0.004, 250.0 / 3),  # 250 Hz: every 3rd (every 2nd would be 125 Hz, above 100)
    (0.003, 1000.0 / 3 / 4),  # 333 Hz: every 4th, 83.3 Hz
    (0.01, 100.0),
    (0.02, 50.0),  # a loop slower than 100 Hz records every period
])
def test_the_default_record_rate_is_at_most_100_hz_and_divides_the_control_rate(period_s,
                                                                               rate_hz):
    rate = record_rate_hz(None, period_s)
    assert rate == pytest.approx(rate_hz, rel=1e-12)
    every = (1.0 / period_s) / rate
    assert rate <= 100.0 + 1e-9 and every == pytest.approx(round(every), abs=1e-9)


def test_nan_is_blank_flags_are_0_or_1_and_minus_zero_is_0(tmp_path):
    path = tmp_path / "signals.csv"
    rec = SignalRecorder(path, ["t_s", "on", "off", "tiny", "gone", "n", "x", "neg"])
    rec.write([0.0, True, False, -1e-9, math.nan, 3, 1.2500004, -0.0])
    rec.write([0.01, False, True, -0.4, float("nan"), -2, -7.0, 12.0])
    rec.close()
    assert path.read_text().splitlines() == [
        "t_s,on,off,tiny,gone,n,x,neg",
        "0,1,0,0,,3,1.25,0",
        "0.01,0,1,-0.4,,-2,-7,12",
    ]
