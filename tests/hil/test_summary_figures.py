"""summary.json's link and timing figures and the one-screen summary's notes, from hand-made
node reports (``build_summary``): what the ride tests only see end to end."""

import pytest

from firmware import faults
from hil.report import build_summary, format_flows, format_summary
from hil.scenario import load_scenario


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("m365-urban")


def summarise(scenario, *, mode="lockstep", status="completed", plant=None, firmware=None,
              wall_s=5.0):
    plant = {"duration_s": 10.0, "steps": 5000, "link": {}, **(plant or {})}
    firmware = {"link": {}, **(firmware or {})}
    return build_summary(scenario, mode=mode, interface="udp_multicast", channel="239.0.0.1",
                         plant=plant, firmware=firmware, bus_frames=None, wall_s=wall_s,
                         processes={}, status=status)


# plant sent 100, the firmware heard 98 of them (and 2 HIL_CTRL from the harness, no plant
# frames); the firmware sent 50, the plant heard 49: 2 + 1 lost
LINKS = {"plant": {"link": {"sent": 100, "received_by_message": {"ESC_CMD": 45, "FW_STATUS": 4,
                                                                "HIL_CTRL": 2}}},
         "firmware": {"link": {"sent": 50, "received_by_message": {"SENSOR_ADC": 60,
                                                                   "WHEEL_SPEED": 38,
                                                                   "HIL_CTRL": 2}}}}


def test_frames_lost_counts_both_directions_and_not_the_harnesss_control_frames(scenario):
    s = summarise(scenario, status="interrupted", **LINKS)
    assert s["frames_lost"] == 3
    assert s["frames_received"] == 98 + 49
    assert s["frames_sent"] == 150


def test_lost_frames_break_a_completed_lockstep_ride_but_not_one_stopped_mid_period(scenario):
    """A ride interrupted or failed mid-period leaves frames unanswered: that is no sign of
    another sender on the channel. A completed one lost none on a healthy bus."""
    stopped = summarise(scenario, status="interrupted", **LINKS)
    assert stopped["status"] == "interrupted" and stopped["link_problem"] is None
    completed = summarise(scenario, status="completed", **LINKS)
    assert completed["link_problem"].startswith("3 frames lost and 0 E2E errors in lock-step")
    assert completed["status"] == f"failed: {completed['link_problem']}"
    realtime = summarise(scenario, mode="realtime", status="completed", **LINKS)
    assert realtime["link_problem"] is None and realtime["status"] == "completed"


def test_the_firmwares_reply_after_an_interrupted_plant_stopped_is_not_lost(scenario):
    """SIGTERM at 15 s to a lock-step run: the plant stopped after sending its period 293's
    frames, the firmware stepped on them and replied, and the harness logged every frame; the
    plant, gone, heard 322 of the firmware's 323. That reply was not lost (`frames_lost` was 1
    with no link problem and no note)."""
    plant = {"steps": 292, "link": {"sent": 645, "received_by_message": {
        "HIL_CTRL": 1, "FW_STATUS": 30, "ESC_CMD": 292}}}
    firmware = {"steps": 293, "link": {"sent": 323, "received_by_message": {
        "HIL_CTRL": 1, "WHEEL_SPEED": 293, "RIDER_INPUT": 59, "SENSOR_ADC": 293}}}
    kw = dict(mode="lockstep", interface="udp_multicast", channel="c", plant=plant,
              firmware=firmware, wall_s=1.7, processes={})
    logged = {"logged": 969, "log_file": "bus.log", "harness_sent": 1}
    s = build_summary(scenario, bus_frames=logged, status="interrupted", **kw)
    assert (s["frames_sent"], s["frames_lost"], s["link_problem"]) == (969, 0, None)
    short = build_summary(scenario, bus_frames={**logged, "logged": 967}, status="interrupted",
                          **kw)
    assert short["frames_lost"] == 2  # what the harness's log missed still is
    # A completed ride's nodes listen to its end: a reply the plant missed there is lost.
    completed = build_summary(scenario, bus_frames=logged, status="completed", **kw)
    assert completed["frames_lost"] == 1 and completed["link_problem"] is not None


# The 40 s run that failed on a loaded machine: each node heard every frame of the other, and
# the harness's bus.log missed 442 that its socket dropped (summary.json blamed another sender).
WHOLE = {"plant": {"steps": 8000, "link": {"sent": 44000, "received_by_message": {
             "HIL_CTRL": 1, "ESC_CMD": 8000, "FW_STATUS": 14000}}},
         "firmware": {"steps": 8000, "link": {"sent": 22000, "received_by_message": {
             "HIL_CTRL": 2, "SENSOR_ADC": 8000, "WHEEL_SPEED": 20000, "RIDER_INPUT": 16000}}}}


def whole_links_logged(scenario, logged, dropped):
    return build_summary(scenario, mode="lockstep", interface="udp_multicast", channel="c",
                         bus_frames={"logged": logged, "log_file": "bus.log", "harness_sent": 2,
                                     "dropped": dropped},
                         wall_s=40.0, processes={}, status="completed", **WHOLE)


def test_a_bus_log_short_by_what_its_socket_dropped_says_so_not_another_sender(scenario):
    s = whole_links_logged(scenario, 66002 - 442, dropped=442)
    assert s["frames_lost"] == 442 and s["bus_log_dropped"] == 442 and s["e2e_errors"] == 0
    assert s["link_problem"].startswith(
        "the harness's bus.log missed 442 frames that its socket dropped (bus.log is incomplete")
    assert "another sender" not in s["link_problem"]
    assert s["status"] == f"failed: {s['link_problem']}"  # its log is incomplete all the same
    assert s["link_problem"] in s["notes"]


@pytest.mark.parametrize("dropped", [None, 0, 441])
def test_a_bus_log_short_by_more_than_its_socket_dropped_is_still_another_sender(scenario,
                                                                                   dropped):
    s = whole_links_logged(scenario, 66002 - 442, dropped=dropped)
    assert s["bus_log_dropped"] == dropped
    assert s["link_problem"].startswith("442 frames lost and 0 E2E errors in lock-step: another")


def test_a_node_link_that_lost_frames_is_another_sender_whatever_the_log_dropped(scenario):
    links = {role: {**r, "link": {**r["link"]}} for role, r in WHOLE.items()}
    links["plant"]["link"]["sent"] += 3  # three frames the firmware never heard
    s = build_summary(scenario, mode="lockstep", interface="udp_multicast", channel="c",
                      bus_frames={"logged": 66005 - 3, "log_file": "bus.log",
                                  "harness_sent": 2, "dropped": 3},
                      wall_s=40.0, processes={}, status="completed", **links)
    assert s["bus_log_dropped"] == 3
    assert s["link_problem"].startswith("3 frames lost and 0 E2E errors in lock-step: another")


def test_realtime_factor_is_simulated_over_wall_time_and_both_nodes_misses_count(scenario):
    s = summarise(scenario, mode="realtime", plant={"deadline_misses": 2},
                  firmware={"deadline_misses": 3}, wall_s=5.0)
    assert s["realtime_factor"] == 2.0  # 10 s ridden in 5 s of wall time
    assert s["deadline_misses"] == 5
    assert "(2.0 x real time)" in format_summary(s, "out")
    assert "  note      5 deadline misses" in format_summary(s, "out")


def test_the_interlock_note_allows_a_second_past_the_safe_start_time(scenario):
    needed = scenario.tree.firmware.safe_start_zero_s
    short = summarise(scenario, firmware={"interlock_s": needed + 0.5})
    assert "throttle interlock" not in format_summary(short, "out")
    long = summarise(scenario, firmware={"interlock_s": needed + 1.5})
    assert (f"  note      the firmware waited {needed + 1.5:.1f} s in INIT: its throttle "
            "interlock") in format_summary(long, "out")
    assert "(start the profile or the phases with a standstill)" in format_summary(long, "out")

def test_the_interlock_note_says_what_timed_out_as_far_as_the_counts_show(scenario):
    """A real-time ride held in INIT by SENSOR_ADC/WHEEL_SPEED timeouts was told "its
    RIDER_INPUT frames may have come too late": the report counts fault steps and their bits,
    not which input timed out, so the note names none; deadline misses without a timeout
    leave the throttle read, and open."""
    needed = scenario.tree.firmware.safe_start_zero_s
    late = summarise(scenario, mode="realtime", plant={"deadline_misses": 163},
                     firmware={"interlock_s": needed + 4.0, "fault_steps": 379,
                               "fault_bits_seen": 1})  # a profile that starts at rest
    text = format_summary(late, "out")
    assert "RIDER_INPUT" not in text and "standstill" not in text
    assert ("(its inputs timed out: 379 fault steps (CAN_TIMEOUT) with 163 deadline misses, "
            "and an outage past comm_fault_resume_s starts that count over)") in text
    missed = summarise(scenario, mode="realtime", plant={"deadline_misses": 163},
                       firmware={"interlock_s": needed + 4.0})
    assert "(start the profile or the phases with a standstill)" in format_summary(missed, "out")


def test_init_time_after_the_first_arm_is_blamed_on_its_fault_not_the_power_up(scenario):
    """A ride armed at 0.5 s, stalled at 6.04 s and held in INIT for 14.8 s with the throttle
    open was told its power-up interlock had waited 15.3 s; the two waits are apart now."""
    needed = scenario.tree.firmware.safe_start_zero_s
    s = summarise(scenario, firmware={"interlock_s": needed, "rearm_s": 14.8,
                                      "rearm_fault_bits": faults.MOTOR_STALL,
                                      "first_rearm_fault_t_s": 6.04, "fault_steps": 251,
                                      "fault_bits_seen": faults.MOTOR_STALL})
    text = format_summary(s, "out")
    assert "after power-up" not in text and "standstill" not in text
    assert ("  note      the firmware waited 14.8 s in INIT after MOTOR_STALL at 6.04 s: once it "
            "clears, the firmware drives again only after the throttle is released to zero for "
            f"{needed:g} s (re-arm)") in text
    assert s["rearm_faults"] == ["MOTOR_STALL"]


def test_the_end_soc_is_printed_to_a_hundredth_of_a_percent(scenario):
    """Regen-on and regen-off go-kart rides (93.631 % and 93.601 %) both printed "SOC at end
    93.6 %": a 0.03 % difference shows now."""
    on, off = (format_summary(summarise(scenario, plant={"final_soc_pct": soc}), "out")
               for soc in (93.631, 93.601))
    assert "SOC at end 93.63 %" in on and "SOC at end 93.60 %" in off


def test_energy_flows_are_printed_largest_first_by_size_whatever_their_sign(scenario):
    """A ride downhill gains a large negative flow (potential gain): it comes first."""
    assert format_flows({"friction_brake": 2.0, "potential_gain": -3.0, "bank_loss": 0.5}) == (
        "potential gain -3.000, friction brake 2.000, bank loss 0.500 Wh")
    s = summarise(scenario, plant={"energy_flows_wh": {"inverter": 0.1, "potential_gain": -3.0}})
    assert "  flows     potential gain -3.000, inverter 0.100 Wh" in format_summary(s, "out")


def test_a_ride_past_an_empty_or_full_pack_says_so_and_a_ride_within_does_not(tmp_path):
    """A scooter started at 0.5 % SOC rode to -0.2 % with nothing said (its firmware's 28 V
    undervoltage lay below the empty pack's 32 V, and the plant had no cut-off). Now its
    firmware stops drive at once and its ecm pack's BMS keeps it within 0..100 %: nothing
    past empty to note. Past full (no pack's BMS blocks regeneration) still says so, and a
    summary below empty says the plant's cut-off did not hold. A study car from 0.001 % (it
    rode to -0.19 % before its empty guard) stays within 0..100 %: nothing to note."""
    from hil import harness
    from hil.studies.phase_ride import format_study_summary

    def ride(scenario, name):
        out = tmp_path / name
        out.mkdir()
        return harness.ride_sil(scenario, harness.plan_sil(scenario, None), out)

    empty = ride(load_scenario("m365-coast", ("plant.battery.initial_soc_pct=0.5",),
                               duration_s=10.0), "empty")
    assert 0.0 <= empty["min_soc_pct"] <= empty["max_soc_pct"] <= 0.5
    assert "SOC went" not in format_summary(empty, tmp_path)
    past = {**empty, "min_soc_pct": -0.2, "bms_openings": None}
    text = format_summary(past, tmp_path)
    assert "the battery's SOC went below empty (min -0.20 %)" in text
    assert "the plant's empty cut-off (a study car's own, the scooter layout's BMS) did " \
        "not hold" in text
    full = {**empty, "min_soc_pct": 99.0, "max_soc_pct": 100.04}
    assert "past full (max 100.04 %): this pack's BMS never blocks regeneration" in \
        format_summary(full, tmp_path)
    # a pack ridden from 100 % went to 100.00048 %: "past full (max 100.00 %)" said it had not
    barely = format_summary({**full, "max_soc_pct": 100.00047584748002}, tmp_path)
    assert "past full (max 100.0005 %)" in barely
    assert "below empty (min -0.00002 %)" in format_summary(
        {**past, "min_soc_pct": -1.6e-5}, tmp_path)
    within = ride(load_scenario("m365-coast", duration_s=10.0), "within")
    assert 0.0 <= within["min_soc_pct"] <= within["final_soc_pct"] <= within["max_soc_pct"] <= 100
    assert "SOC went" not in format_summary(within, tmp_path)
    (tmp_path / "ev.toml").write_text(
        'name = "ev"\nvehicle = "ev-speed-pi"\n[set]\n"plant.battery.initial_soc_pct" = 0.001\n'
        '[[phase]]\nduration_s = 3\nthrottle = 1.0\n')
    study = ride(load_scenario(str(tmp_path / "ev.toml")), "study")
    assert 0.0 <= study["min_soc_pct"] <= study["max_soc_pct"] <= 100.0
    assert "SOC went" not in format_study_summary(study, tmp_path)


def test_run_png_draws_a_nearly_still_soc_flat_not_as_a_fall(tmp_path, monkeypatch):
    """A ride that moved the SOC by 1e-5 % filled its panel as a steep fall under an axis
    offset; a panel spans at least 1 % of SOC now, in plain numbers. A real fall keeps its
    autoscaled axis."""
    import hil.report as report

    drawn = []
    monkeypatch.setattr(report, "write_png", lambda fig, png, dpi: drawn.append(fig))
    header = ("t_s,speed_mps,target_speed_mps,motor_current_a,battery_current_a,"
              "supercap_current_a,battery_voltage_v,supercap_voltage_v,soc_pct\n")
    for name, socs in (("still", (3.0, 2.99999, 2.99998)), ("falls", (80.0, 78.0, 75.5))):
        rows = "".join(f"{i},1,1,1,1,0,38,38,{soc}\n" for i, soc in enumerate(socs))
        (tmp_path / f"{name}.csv").write_text(header + rows)
        report.write_plot(tmp_path / f"{name}.csv", tmp_path / f"{name}.png", bank=False)
    still, falls = (fig.axes[3] for fig in drawn)
    low, high = still.get_ylim()
    assert high - low == pytest.approx(1.0) and low < 2.99998 < 3.0 < high
    assert not still.yaxis.get_major_formatter().get_useOffset()
    low, high = falls.get_ylim()
    assert low <= 75.5 and high >= 80.0 and high - low < 6.0


def test_every_printed_note_is_in_summary_json_too(scenario):
    """The interlock, deadline-miss, SOC and BMS notes were printed only: a CI script reading
    summary.json never saw them. ``notes`` holds the same text, in the printout's order."""
    needed = scenario.tree.firmware.safe_start_zero_s
    s = summarise(scenario, mode="realtime", plant={"deadline_misses": 4, "max_soc_pct": 100.5,
                                                    "min_soc_pct": 90.0, "bms_openings": 1,
                                                    "bms_first_open_t_s": 2.0},
                  firmware={"interlock_s": needed + 3.0})
    assert len(s["notes"]) == 4
    printed = [line.removeprefix("  note      ") for line in format_summary(s, "out").splitlines()
               if line.startswith("  note      ")]
    assert printed == s["notes"]
    assert [n.split()[:3] for n in s["notes"]] == [
        ["the", "firmware", "waited"], ["4", "deadline", "misses:"], ["the", "battery's", "SOC"],
        ["the", "pack's", "BMS"]]
    assert summarise(scenario)["notes"] == []


def test_summary_times_carry_no_float_noise(scenario):
    """An interrupted sil wrote "duration_s": 7.3580000000000005 (a sum of 2 ms periods)."""
    s = summarise(scenario, plant={"duration_s": 7.3580000000000005, "bms_discharge_open_s":
                                   0.30000000000000004}, firmware={"interlock_s": 0.1 + 0.2})
    assert (s["duration_s"], s["bms_discharge_open_s"], s["interlock_s"]) == (7.358, 0.3, 0.3)
    assert "  ride      7.358 s," in format_summary(s, "out")


def test_a_ride_shorter_than_its_periods_add_up_to_says_so_with_its_digits():
    """--duration 0.0031 rode 0.004 s (two 2 ms periods) without a word, printed as 0.0 s."""
    short = load_scenario("m365-urban", duration_s=0.0031)
    s = summarise(short, plant={"duration_s": 0.004, "steps": 2})
    note = ("duration 0.0031 s is no whole number of control periods (0.002 s): the ride is "
            "2 periods, 0.004 s")
    assert s["notes"] == [note]
    text = format_summary(s, "out")
    assert f"  note      {note}" in text and "  ride      0.004 s," in text
    assert "for 0.004 s simulated" in text
    assert summarise(load_scenario("m365-urban", duration_s=0.004))["notes"] == []


def test_a_vehicle_without_a_bank_shows_no_ionistor_line(scenario):
    nobank = summarise(load_scenario("m365-urban-nobank"))
    assert nobank["bank_enabled"] is False
    assert "ionistor" not in format_summary(nobank, "out")
    assert "  ionistor  in " in format_summary(summarise(scenario), "out")


def test_a_ride_without_the_plants_report_prints_no_none_and_only_the_files_it_wrote(
        scenario, tmp_path):
    """A Ctrl-C before the plant wrote its report: the summary said "(None x real time)" and
    listed signals.csv and run.png, which were not there."""
    s = build_summary(scenario, mode="lockstep", interface="udp_multicast", channel="c",
                      plant={}, firmware={}, bus_frames={"logged": 0, "log_file": "bus.log"},
                      wall_s=0.355, processes={}, status="interrupted")
    for name in ("summary.json", "bus.log"):
        (tmp_path / name).write_text("")
    text = format_summary(s, tmp_path)
    assert "None" not in text, text
    assert text.splitlines()[-1] == f"  wrote     {tmp_path}/ (summary.json, bus.log)"
    assert "  wall      0.355 s for - s simulated\n" in text + "\n"
    for name in ("signals.csv", "run.png", "plant.json", "firmware.json"):
        (tmp_path / name).write_text("")
    assert format_summary(s, tmp_path).splitlines()[-1] == (
        f"  wrote     {tmp_path}/ (summary.json, signals.csv, bus.log, run.png, plant.json, "
        "firmware.json)")


def test_a_study_rides_summary_json_has_its_notes_too(tmp_path):
    from hil import harness
    from hil.studies.phase_ride import format_study_summary, study_notes

    ride = load_scenario("ev-throttle-brake", duration_s=1.0)
    summary = harness.ride_sil(ride, harness.plan_sil(ride, None), tmp_path)
    assert summary["notes"] == []
    past = {**summary, "min_soc_pct": 50.0, "max_soc_pct": 100.5}
    assert study_notes(past)[0].startswith("the battery's SOC went past full (max 100.50 %)")
    assert f"  note      {study_notes(past)[0]}" in format_study_summary(past, tmp_path)


def test_run_png_draws_the_road_grade_where_the_ride_has_one(tmp_path, monkeypatch):
    """A grade or altitude profile's ride drew no road at all: a fifth panel has its grade and
    the height climbed on it (sin(atan(grade)) over the distance ridden); flat rides keep four."""
    import math

    import hil.report as report

    drawn = []
    monkeypatch.setattr(report, "write_png", lambda fig, png, dpi: drawn.append(fig))
    header = ("t_s,speed_mps,distance_m,target_speed_mps,motor_current_a,battery_current_a,"
              "supercap_current_a,battery_voltage_v,supercap_voltage_v,soc_pct,grade_pct\n")
    for name, grade in (("flat", 0.0), ("hill", 5.0)):
        rows = "".join(f"{i},5,{5 * i},5,1,1,0,38,38,80,{grade if i else 0}\n" for i in range(5))
        (tmp_path / f"{name}.csv").write_text(header + rows)
        report.write_plot(tmp_path / f"{name}.csv", tmp_path / f"{name}.png", bank=False)
    flat, hill = drawn
    assert len(flat.axes) == 4
    grade_ax, climbed_ax = hill.axes[4], hill.axes[5]  # the grade panel and its twin
    assert list(grade_ax.lines[0].get_ydata()) == [0.0, 5.0, 5.0, 5.0, 5.0]
    assert climbed_ax.lines[0].get_ydata()[-1] == pytest.approx(20.0 * math.sin(math.atan(0.05)))


def _legends_clear_of_their_panels(fig):
    """Each legend's box and its panel's, in pixels, once drawn: (legends, overlapping,
    outside the figure)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    legends = overlapping = outside = 0
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        legends += 1
        box = legend.get_window_extent(renderer)
        overlapping += box.overlaps(ax.bbox)
        outside += not (page.x0 <= box.x0 and box.x1 <= page.x1
                        and page.y0 <= box.y0 and box.y1 <= page.y1)
    return legends, overlapping, outside


def test_no_legend_of_run_png_covers_a_trace_or_leaves_the_page(tmp_path, monkeypatch):
    """The legends sat in each panel's upper right, over the traces' right end: a ride's last
    stop was hidden behind the speed panel's. Each stands beside its panel now, whole, even
    the voltage panel's with both firmware thresholds."""
    import hil.report as report

    drawn = []
    monkeypatch.setattr(report, "write_png", lambda fig, png, dpi: drawn.append(fig))
    header = ("t_s,speed_mps,distance_m,target_speed_mps,motor_current_a,battery_current_a,"
              "supercap_current_a,battery_voltage_v,supercap_voltage_v,soc_pct,grade_pct\n")
    rows = "".join(f"{i},5,{5 * i},5,1,1,0,{38 - i},38,80,{2 if i else 0}\n" for i in range(5))
    (tmp_path / "ride.csv").write_text(header + rows)
    report.write_plot(tmp_path / "ride.csv", tmp_path / "run.png", overvoltage_v=43.0,
                      undervoltage_v=(31.0, 36.0))
    assert _legends_clear_of_their_panels(drawn[0]) == (3, 0, 0)


def test_a_realtime_summary_counts_the_plants_command_timeouts_and_names_the_longest_gap(
        scenario):
    s = summarise(scenario, mode="realtime",
                  plant={"command_timeout_steps": 1496, "longest_command_gap_s": 3.002})
    assert (s["command_timeout_steps"], s["longest_command_gap_s"]) == (1496, 3.002)
    timeout = scenario.tree.plant.inverter.command_timeout_s
    assert ("  note      1496 command timeout steps: the plant went up to 3.002 s without an "
            f"ESC_CMD and, once one was {timeout:g} s old (plant.inverter.command_timeout_s), "
            "applied zero current") in format_summary(s, "out")
    one = summarise(scenario, mode="realtime", plant={"command_timeout_steps": 1,
                                                      "longest_command_gap_s": 0.01})
    assert "note      1 command timeout step: " in format_summary(one, "out")
    assert "command timeout" not in format_summary(summarise(scenario), "out")


def test_the_bus_line_counts_in_the_singular_where_there_is_one(scenario):
    one = summarise(scenario, mode="realtime", plant={"deadline_misses": 1},
                    firmware={"fault_steps": 1})
    assert ", 1 deadline miss, 1 fault step\n" in format_summary(one, "out")
    two = summarise(scenario, mode="realtime", plant={"deadline_misses": 2},
                    firmware={"fault_steps": 0})
    assert ", 2 deadline misses, 0 fault steps\n" in format_summary(two, "out")
    unknown = summarise(scenario, mode="realtime", plant={"deadline_misses": 2}, firmware={})
    unknown.update(deadline_misses=None, faults=None)  # (a node that left no report)
    assert ", - deadline misses, - fault steps\n" in format_summary(unknown, "out")


def test_a_profile_ride_prints_the_speed_it_ended_at(scenario, tmp_path):
    """A profile ride's ride line had its speed error but no end speed (only a [[phase]] ride
    showed `at the end`): a go-kart still at 2 m/s when the profile ended said nothing of it."""
    summary = summarise(scenario, plant={"speed_mean_abs_err_mps": 0.1, "speed_rmse_mps": 0.2,
                                         "final_speed_mps": 2.0, "distance_m": 2091.0})
    ride = next(line for line in format_summary(summary, tmp_path).splitlines()
                if line.startswith("  ride "))
    assert ride.endswith("speed error mean 0.100 m/s, rms 0.200 m/s, at the end 2.000 m/s")
