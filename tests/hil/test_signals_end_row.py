"""signals.csv's last row is the ride's end: the state summary.json's duration, distance, final
speed and SOC give, on the scooter's CAN path and on a study plant, also for a length that is
no whole number of record periods (it ended a record period or less short of the summary)."""

import csv
import json

import pytest

from hil.cli import main


def last_row_and_summary(out):
    with (out / "signals.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("duration", ["6", "6.004"], ids=["on-the-record-rate", "between-rows"])
def test_the_last_row_of_a_scooter_ride_is_the_state_at_its_end(tmp_path, duration):
    out = tmp_path / "sil"
    assert main(["sil", "--duration", duration, "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0
    rows, summary = last_row_and_summary(out)
    last = rows[-1]
    assert float(last["t_s"]) == summary["duration_s"] == float(duration)
    assert summary["distance_m"] > 1.0  # riding: a row short of the end is another distance
    for column, key in (("distance_m", "distance_m"), ("speed_mps", "final_speed_mps"),
                        ("soc_pct", "final_soc_pct")):
        assert float(last[column]) == pytest.approx(summary[key], abs=1e-6), column
    times = [float(r["t_s"]) for r in rows]
    assert len(set(times)) == len(times)
    assert times[-2] == pytest.approx(5.99 if duration == "6" else 6.0)  # the rows before it


def test_the_last_row_of_a_study_ride_off_the_record_rate_is_its_end(tmp_path):
    out = tmp_path / "sil"
    assert main(["sil", "--scenario", "ev-throttle-brake", "--duration", "3.05", "--record-hz",
                 "10", "--out", str(out), "--no-progress", "--no-plot"]) == 0
    rows, summary = last_row_and_summary(out)
    assert float(rows[-1]["t_s"]) == summary["duration_s"] == 3.05
    assert float(rows[-1]["distance_m"]) == pytest.approx(summary["distance_m"], rel=1e-5)
    assert float(rows[-2]["t_s"]) == pytest.approx(3.0)
