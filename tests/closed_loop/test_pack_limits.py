"""Rides at the ends of the pack: the firmware stops drive before the pack is empty without
chattering, the plant's BMS keeps the SOC from going below empty where the firmware lets it
go, and a full pack is the firmware's regen fold-back's alone (the BMS never blocks regen)."""

import csv

import pytest

from firmware import faults
from hil.harness import run_sil
from hil.report import format_summary
from hil.scenario import load_scenario

EMPTY = """name = "empty"
vehicle = "m365-bench"
[[phase]]
duration_s = 1
[[phase]]
duration_s = {throttle_s}
throttle = 0.8
[set]
"firmware.cruise_enabled" = false
"plant.battery.initial_soc_pct" = {soc}
"""
# 20 s of throttle (it was 40): from 5 % BATTERY_UNDERVOLTAGE trips at 8.64 s and the resting
# pack climbs back past the 33 V trip voltage (not the 34 V recovery) by 11 s, where a cut-off
# without hysteresis would let drive chatter; a firmware that lets the pack go empty meets its
# BMS from 1 % at 17.6 s.
EMPTY_THROTTLE_S = 20.0

FULL_DOWNHILL = """name = "full-downhill"
vehicle = "{vehicle}"
[[phase]]
duration_s = 1
[[phase]]
duration_s = 4
throttle = 0.8
[[phase]]
duration_s = 12
grade_pct = -8
[[phase]]
duration_s = 5
grade_pct = -8
brake = 0.6
[set]
"firmware.cruise_enabled" = false
"firmware.kers_level" = "strong"
"plant.battery.initial_soc_pct" = 99.98
"""
# 12 s of coasting downhill before the brake (it was 20): without the fold-back the pack is past
# full from 15.3 s (m365-bench) and 15.8 s (m365) coasting, 100.09 % and 100.04 % at the end.


def _ride(tmp_path, text, *overrides, plot=False):
    """The summary and signals.csv rows of a SIL ride of ``text``; run.png only if ``plot``."""
    (tmp_path / "s.toml").write_text(text)
    summary = run_sil(load_scenario(str(tmp_path / "s.toml"), overrides), tmp_path, plot=plot)
    with (tmp_path / "signals.csv").open() as f:
        rows = list(csv.DictReader(f))
    return summary, rows


@pytest.mark.parametrize("soc_pct", [1.0, 5.0])
def test_a_nearly_empty_pack_stops_drive_once_and_for_good_before_it_is_empty(tmp_path, soc_pct,
                                                                             monkeypatch):
    """Full throttle from 1 % and 5 % SOC: the firmware's 28 V cut-off lay under the empty
    pack's 32 V, so the ride drained it below 0 % (1 %) or never tripped (5 %). Now
    BATTERY_UNDERVOLTAGE trips and stays (no DRIVE/no-drive chatter as the sag comes and
    goes), the pack never reaches empty, so its BMS never has to open, and the ledger closes.
    The summary names the fault its fault steps were (it gave only their count), and run.png
    draws the cut-off (it drew only the over-voltage)."""
    import hil.report
    drawn = {}
    monkeypatch.setattr(hil.report, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    summary, rows = _ride(tmp_path, EMPTY.format(soc=soc_pct, throttle_s=EMPTY_THROTTLE_S),
                          plot=True)
    legend = [t.get_text() for t in drawn["fig"].axes[2].get_legend().get_texts()]
    assert "33 V under-voltage\ncut-off (firmware)" in legend
    assert summary["status"] == "completed"
    assert summary["min_soc_pct"] > 0.0
    assert summary["fault_bits_seen"] & faults.BATTERY_UNDERVOLTAGE
    # the bitmask's names too, so a script need not decode it (it had only the number)
    assert "BATTERY_UNDERVOLTAGE" in summary["faults_seen"]
    low = [int(float(r["fault_bits"])) & faults.BATTERY_UNDERVOLTAGE != 0 for r in rows]
    assert sum(1 for a, b in zip(low, low[1:]) if a != b) <= 1  # raised once, never cleared
    assert low[-1]
    assert summary["bms_openings"] == 0
    assert summary["energy_balance_error_pct"] <= 0.1
    assert (f"{summary['faults']} fault steps (BATTERY_UNDERVOLTAGE)"
            in format_summary(summary, tmp_path))


def test_a_firmware_that_lets_the_pack_go_empty_meets_its_bms(tmp_path):
    """A firmware set up for a smaller pack (8 cells, 28 V) does not stop drive before empty:
    the plant's BMS opens the discharge FET at 0 %, the SOC stays there (it went to -0.2 %),
    and the summary says when and for how long."""
    summary, _ = _ride(tmp_path, EMPTY.format(soc=1.0, throttle_s=EMPTY_THROTTLE_S),
                       "firmware.cell_count=8",
                       "firmware.battery_undervoltage_v=28", "firmware.battery_undervoltage_recover_v=29")
    assert summary["min_soc_pct"] >= 0.0 and summary["final_soc_pct"] < 0.01
    assert summary["bms_openings"] >= 1 and summary["bms_discharge_open_s"] > 1.0
    ride_s = 1.0 + EMPTY_THROTTLE_S
    assert 0.0 < summary["bms_first_open_t_s"] < ride_s - summary["bms_discharge_open_s"] + 0.01
    assert summary["energy_balance_error_pct"] <= 0.1
    text = format_summary(summary, tmp_path)
    assert "the pack's BMS cut it off empty 1 time, first at" in text
    assert "SOC went" not in text


@pytest.mark.parametrize("scenario,duration_s", [("m365-urban", 1.0),
                                                 ("gokart-coast-regen", 2.0)])
def test_a_ride_from_an_empty_pack_says_it_started_empty_not_that_the_firmware_failed(
        tmp_path, scenario, duration_s):
    """The empty pack's discharge FET is open from the start, whether the first draw comes at
    once (the bench's bank charging from it) or only when the throttle opens (the go-kart's
    constant 48 V pack, which no under-voltage cut-off can see empty: its BMS first opened at
    1.01 s and the note blamed the firmware's limit)."""
    summary = run_sil(load_scenario(scenario, ("plant.battery.initial_soc_pct=0",),
                                    duration_s=duration_s), tmp_path)
    assert summary["bms_first_open_t_s"] == 0.0 and summary["energy_battery_out_wh"] < 1e-6
    text = format_summary(summary, tmp_path)
    assert "note      the pack started empty: its BMS cut it off 1 time, from the start" in text
    assert "did not keep the pack from it" not in text


@pytest.mark.parametrize("vehicle", ["m365", "m365-bench"])
def test_a_nearly_full_pack_braking_downhill_is_kept_from_full_by_the_firmware(tmp_path, vehicle):
    """99.98 % SOC down an 8 % grade with strong KERS: the firmware's regen fold-back keeps the
    pack under 100 %. Set past the full pack's 42 V, nothing else does (the stock BMS never
    blocks regen): the pack charges past full and the summary says which limit let it."""
    summary, rows = _ride(tmp_path, FULL_DOWNHILL.format(vehicle=vehicle))
    assert summary["max_soc_pct"] <= 100.0 and summary["bms_openings"] == 0
    assert "SOC went" not in format_summary(summary, tmp_path)
    past = tmp_path / "past"
    past.mkdir()
    summary, rows = _ride(past, FULL_DOWNHILL.format(vehicle=vehicle),
                          "firmware.battery_regen_cut_start_v=44",
                          "firmware.battery_regen_cut_end_v=45", "firmware.battery_overvoltage_v=46")
    assert summary["max_soc_pct"] > 100.0 and summary["bms_openings"] == 0
    assert summary["energy_balance_error_pct"] <= 0.1
    text = format_summary(summary, past)
    assert "SOC went past full" in text and "never blocks regeneration" in text
    assert "firmware.battery_regen_cut_start_v/end_v) did not stop it" in text
