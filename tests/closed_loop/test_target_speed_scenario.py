"""Target-speed tracking through the CAN path: SPEED_TARGET frames from the bench, SIL."""

import csv

from hil.harness import run_sil
from hil.report import steady_tracking_errors
from hil.scenario import load_scenario

PROFILE = """t_s,speed_mps,grade_pct
0,0,0
2,0,0
6,4.0,0
16,4.0,0
18,6.8,0
30,6.8,0
31,6.8,-3
40,6.8,-3
"""


def steady_errors(rows, settle_s=3.0, record_hz=100):
    """|speed - target| where the target has not changed for settle_s (and is not a stop)."""
    return steady_tracking_errors([float(r["target_speed_mps"]) for r in rows],
                                  [float(r["speed_mps"]) for r in rows], int(settle_s * record_hz))


def test_steady_tracking_error_of_a_can_target_is_below_a_centimetre_per_second(tmp_path):
    (tmp_path / "p.csv").write_text(PROFILE)
    (tmp_path / "s.toml").write_text('name = "t"\nprofile = "p.csv"\ntarget_speed = true\n')
    summary = run_sil(load_scenario(str(tmp_path / "s.toml")), tmp_path, plot=False)  # no run.png
    assert summary["faults"] == 0
    with (tmp_path / "signals.csv").open() as f:
        errors = steady_errors(list(csv.DictReader(f)))
    assert len(errors) > 1500  # the 4 m/s, the 6.8 m/s (24.5 km/h) and the downhill segments
    assert sum(errors) / len(errors) <= 0.01
