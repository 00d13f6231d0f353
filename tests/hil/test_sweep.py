"""`regen-hil sweep`: every combination ridden, the figures follow the physics, bad input and
Ctrl-C behave."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil import codec as C
from hil import loops, sweep
from hil.cli import main
from hil.errors import UserError
from hil.harness import make_nodes
from hil.scenario import load_scenario

# m365-coast: 2 s standstill, 20 s full throttle, then coasting with KERS regeneration.
SCENARIO = "m365-coast"

# The swept ride: m365-coast with 12 s of full throttle instead of 20 s, then its first 4 s of
# coasting (the 26 s the sweep used to ride of it). A 100 kg rider reaches the 25 km/h limit
# after 11 s of throttle, so every case still coasts from top speed; m365-coast then only holds
# that speed for longer.
COAST_PHASES = [{"duration_s": 2, "throttle": 0.0}, {"duration_s": 12, "throttle": 1.0},
                {"duration_s": 4, "throttle": 0.0}]
COAST_SETTINGS = {"firmware.kers_level": "strong", "firmware.cruise_enabled": False}
DURATION_S = 18.0


def run_cli(*args, **kw):
    """The CLI as its own process with Ctrl-C deliverable, as from a terminal: a shell's
    background job (`pytest &`, nohup) starts with it ignored, and so would its children."""
    return subprocess.Popen([sys.executable, "-m", "hil", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, phase_scenario):
    tmp = tmp_path_factory.mktemp("sweep")
    scenario = phase_scenario(tmp, "m365-coast-short", COAST_PHASES, COAST_SETTINGS)
    out = tmp / "out"
    varies = sweep.parse_vary(["firmware.kers_level=weak,strong",
                               "plant.vehicle.rider_mass_kg=60,100"])
    summary = sweep.sweep(str(scenario), varies, out, duration_s=DURATION_S, jobs=2)
    return out, summary, str(scenario)


def test_every_combination_is_a_row_in_case_order(swept):
    out, summary, _ = swept
    assert summary["status"] == "completed" and summary["finished"] == summary["cases"] == 4
    got = [(r["firmware.kers_level"], r["plant.vehicle.rider_mass_kg"]) for r in summary["rows"]]
    assert got == [("weak", 60.0), ("weak", 100.0), ("strong", 60.0), ("strong", 100.0)]
    with (out / "sweep.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted(int(r["case"]) for r in rows) == [0, 1, 2, 3]
    by_case = {int(r["case"]): r for r in rows}
    for r in summary["rows"]:
        assert float(by_case[r["case"]]["energy_recovered_wh"]) == r["energy_recovered_wh"]
    assert json.loads((out / "summary.json").read_text())["rows"] == summary["rows"]
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_the_summary_records_the_values_the_cases_rode(swept):
    """No --seed: "seed": null; the varied masses as the strings "60" and "100"."""
    out, _, _ = swept
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 1 and summary["duration_s"] == DURATION_S
    assert summary["vary"] == {"firmware.kers_level": ["weak", "strong"],
                               "plant.vehicle.rider_mass_kg": [60.0, 100.0]}
    assert summary["rows"][1]["plant.vehicle.rider_mass_kg"] == 100.0
    # the scenario's own [set], which only run/sil's summaries named (a --vary overrides it)
    assert summary["scenario_set"] == ["firmware.kers_level=strong",
                                       "firmware.cruise_enabled=false"]


def test_the_table_shows_a_profile_ride_s_speed_error_within_120_columns():
    row = {**dict.fromkeys(sweep.KEYS, 1.0), "speed_mean_abs_err_mps": 0.1234,
           "plant.vehicle.rider_mass_kg": 100.0}
    summary = {"vary": {"plant.vehicle.rider_mass_kg": [100.0]}, "finished": 1, "cases": 1,
               "rows": [row], "status": "completed", "wall_s": 0.5, "jobs": 1, "error": None}
    head, line = sweep.format_table(summary, Path("out")).splitlines()[:2]
    assert "v err m/s" in head and "0.1234" in line and line.split()[0] == "100"
    assert len(head) <= 120 and len(line) <= 120


def test_a_worker_rides_a_case_exactly_as_this_process_does(swept):
    _, summary, scenario = swept
    here = sweep.ride(scenario, ("firmware.kers_level=strong", "plant.vehicle.rider_mass_kg=100"),
                      DURATION_S, None)
    row = summary["rows"][3]
    assert {k: row[k] for k in here} == here  # bit for bit


def test_stronger_kers_and_a_heavier_rider_recover_more(swept):
    _, summary, _ = swept
    rec = {(r["firmware.kers_level"], r["plant.vehicle.rider_mass_kg"]): r["energy_recovered_wh"]
           for r in summary["rows"]}
    for mass in (60.0, 100.0):
        assert rec[("strong", mass)] > rec[("weak", mass)] > 0
    dist = {(r["firmware.kers_level"], r["plant.vehicle.rider_mass_kg"]): r["distance_m"]
            for r in summary["rows"]}
    for level in ("weak", "strong"):  # the same current-limited throttle moves less mass further
        assert dist[(level, 60.0)] > dist[(level, 100.0)]
    assert all(r["energy_balance_error_pct"] <= 0.1 and r["fault_steps"] == 0
               for r in summary["rows"])


# 0.5 s standstill, 3 s full throttle, 1.5 s on the lever: regen within 5 s of riding.
BRAKE_TOML = """name = "throttle-brake"
vehicle = "m365-bench"
seed = 1
[[phase]]
duration_s = 0.5
throttle = 0.0
[[phase]]
duration_s = 3
throttle = 1.0
[[phase]]
duration_s = 1.5
throttle = 0.0
brake = 0.6
"""
SET = "firmware.max_drive_current_a=20"  # a 16 A battery peak becomes 10 A
VARY = "plant.vehicle.rider_mass_kg"


@pytest.fixture(scope="module")
def set_and_vary(tmp_path_factory):
    """`regen-hil sweep --set ... --vary ...` (in this process, one job), and the first case
    ridden directly with both overrides, its battery current recorded every control period."""
    tmp = tmp_path_factory.mktemp("setvary")
    scenario = tmp / "throttle-brake.toml"
    scenario.write_text(BRAKE_TOML)
    out = tmp / "out"
    assert main(["sweep", "--scenario", str(scenario), "--set", SET, "--vary", f"{VARY}=60,100",
                 "--jobs", "1", "--out", str(out), "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    sc = load_scenario(str(scenario), (SET, f"{VARY}=60"))
    direct = tmp / "direct"
    direct.mkdir()
    plant, firmware, recorder = make_nodes(sc, C.Codec(), direct,
                                           1.0 / sc.tree.firmware.control_period_s)
    loops.run_sil(plant, firmware)
    plant.close_recording()
    with (direct / "signals.csv").open() as f:
        current = [float(r["battery_current_a"]) for r in csv.DictReader(f)]
    return summary, plant.report(), firmware.report(), current


def test_a_sweep_rides_each_case_with_the_set_and_its_varied_value(set_and_vary):
    summary, rep, fw, _ = set_and_vary
    assert summary["status"] == "completed" and summary["set"] == [SET]
    assert [r[VARY] for r in summary["rows"]] == [60.0, 100.0]
    row = summary["rows"][0]
    for key in ("distance_m", "energy_battery_out_wh", "energy_recovered_wh",
                "max_battery_voltage_v", "final_soc_pct", "energy_balance_error_pct"):
        assert row[key] == rep[key], key  # bit for bit: the same ride
    assert row["fault_steps"] == fw["fault_steps"] == 0
    assert summary["rows"][1]["distance_m"] < row["distance_m"]  # the varied mass counts too


def test_battery_peak_rms_and_recovered_pct_follow_from_the_ride(set_and_vary):
    summary, rep, _, current = set_and_vary
    row = summary["rows"][0]
    assert len(current) == round(5.0 / 0.002) + 1
    # the recorder samples t = 0 to the ride's end, the sweep after each period: the t = 0 row more
    assert row["battery_peak_a"] == pytest.approx(max(abs(i) for i in current), abs=1e-5)
    rms = math.sqrt(sum(i * i for i in current) / len(current))
    assert row["battery_rms_a"] == pytest.approx(rms, rel=1e-3)
    assert 0.0 < rms < row["battery_peak_a"]
    assert rep["energy_recovered_wh"] > 0.0  # the lever regenerates
    assert row["recovered_pct"] == pytest.approx(
        100.0 * rep["energy_recovered_wh"] / rep["energy_battery_out_wh"], rel=1e-12)


@pytest.mark.parametrize("args,fragment", [
    (["--vary", "firmware.kers_level"], "expected NAME=V1,V2"),
    (["--vary", "firmware.kers_level=weak,"], "value 2 of 2 is empty"),
    (["--vary", "plant.vehicle.rider_mass_kg=60,,100"], "value 2 of 3 is empty"),
    (["--vary", "firmware.no_such=1,2"], "--vary firmware.no_such=1: unknown parameter"),
    (["--vary", "plant.vehicle.rider_mass_kg=60,heavy"],
     "--vary plant.vehicle.rider_mass_kg=heavy: wrong type"),
    (["--vary", "firmware.kers_level=weak,weak"], "the value weak is given twice"),
    (["--vary", "plant.vehicle.mass_kg=1800,1800.0,1.8e3"],
     "the value 1800 is given twice (1800.0 is 1800)"),
    (["--vary", "plant.vehicle.rider_mass_kg=70,60:80:10"], "the value 70 is given twice"),
    (["--vary", "firmware.kers_level=weak", "--set", "firmware.kers_level=strong"],
     "also given with --set"),
    (["--vary", "firmware.kers_level=weak,WEAK"],
     "--vary firmware.kers_level=WEAK: firmware.kers_level: 'WEAK' is not one of"),
    (["--vary", "firmware.kers_level=weak", "--jobs", "0"], "--jobs 0: must be 1 or more"),
    (["--vary", "plant.vehicle.rider_mass_kg=60,80_0"],  # float() reads 80_0 as 800
     "--vary plant.vehicle.rider_mass_kg=80_0: plant.vehicle.rider_mass_kg: '80_0': an "
     "underscore in a number is refused"),
    (["--vary", "plant.rider.kp_per_mps=1,2"],  # a [[phase]] ride's levers are open-loop
     "--vary plant.rider.kp_per_mps=1: plant.rider.kp_per_mps: read only on a profile ride"),
    ([], "one of the arguments --vary --resume is required"),
    (["--vary", "firmware.cell_ocv_mv=3200,3460,4200"], "firmware.cell_ocv_mv is a table: give "
     "each value in parentheses"),
    (["--vary", "firmware.cell_ocv_mv=(3200, 3460,(3300, 3500)"], "unbalanced parentheses"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, args, fragment):
    out = tmp_path / "out"
    proc = run_cli("sweep", "--scenario", SCENARIO, *args, "--out", str(out), "--no-progress")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    assert not out.exists()


def test_a_table_is_varied_with_each_value_as_params_prints_it():
    """A table's commas are its own: `(3200, 3460, 4200),(3300, 3500, 4200)` is two values (it
    was six, and 4200 "given twice")."""
    varies = sweep.parse_vary(["firmware.cell_ocv_mv=(3200, 3460, 4200),[3300, 3500, 4200]"])
    assert varies[0].values == ("(3200, 3460, 4200)", "[3300, 3500, 4200]")
    assert varies[0].parsed == ([3200, 3460, 4200], [3300, 3500, 4200])
    cases = sweep.make_cases(varies)
    trees = [sc.tree for sc in sweep.check_cases(SCENARIO, cases, varies, 1.0, None)]
    assert [t.firmware.cell_ocv_mv for t in trees] == [(3200, 3460, 4200), (3300, 3500, 4200)]


def test_the_check_builds_one_codec_for_all_its_cases(monkeypatch):
    """Every case takes the project's DBC: the check builds its codec once (it built three a
    case, for the cross-field checks and the nodes), and refuses and loads as before."""
    built = []
    real = C.Codec.__init__

    def counting(self, *args, **kwargs):
        built.append(args)
        real(self, *args, **kwargs)

    monkeypatch.setattr(C.Codec, "__init__", counting)
    varies = sweep.parse_vary(["firmware.kers_level=weak,medium,strong"])
    cases = sweep.make_cases(varies)
    checked = sweep.check_cases(SCENARIO, cases, varies, 1.0, None)
    assert built == [()]
    assert [sc.tree for sc in checked] == [
        load_scenario(SCENARIO, case.overrides, 1.0).tree for case in cases]
    bad = sweep.make_cases(sweep.parse_vary(["firmware.max_regen_current_a=10,500"]))
    with pytest.raises(UserError, match="--vary firmware.max_regen_current_a=500: .*ESC_CMD"):
        sweep.check_cases(SCENARIO, bad, sweep.parse_vary(
            ["firmware.max_regen_current_a=10,500"]), 1.0, None)


def test_a_case_that_fails_ends_the_sweep_naming_it_and_keeps_the_rows_before(tmp_path,
                                                                            monkeypatch):
    real = sweep.ride_scenario

    def ride(sc):
        if sc.tree.plant.vehicle.rider_mass_kg == 80:
            raise ZeroDivisionError("float division by zero")
        return real(sc)

    monkeypatch.setattr(sweep, "ride_scenario", ride)
    varies = sweep.parse_vary(["plant.vehicle.rider_mass_kg=60,80,100"])
    summary = sweep.sweep(SCENARIO, varies, tmp_path, duration_s=3.0, jobs=1, plot=False)
    assert summary["status"] == "failed" and summary["finished"] == 1
    # A bug's traceback is kept beside the rows (it was one line, with nothing to debug it by).
    kept = tmp_path / "case-1-traceback.txt"
    assert summary["error"] == ("case 1 (plant.vehicle.rider_mass_kg=80) failed: "
                                f"ZeroDivisionError: float division by zero (traceback in {kept})")
    assert json.loads((tmp_path / "summary.json").read_text())["error"] == summary["error"]
    text = kept.read_text()
    assert text.startswith("Traceback (most recent call last):\n") and "in ride\n" in text
    assert text.endswith("ZeroDivisionError: float division by zero\n")
    assert len((tmp_path / "sweep.csv").read_text().splitlines()) == 2  # header + case 0
    assert "error: case 1" in sweep.format_table(summary, tmp_path)


def test_a_case_refused_as_bad_input_is_one_line_and_keeps_no_traceback(tmp_path, monkeypatch):
    def ride(sc):
        raise UserError("no such gear", "gears.toml:3", "gear")

    monkeypatch.setattr(sweep, "ride_scenario", ride)
    varies = sweep.parse_vary(["plant.vehicle.rider_mass_kg=60,80"])
    summary = sweep.sweep(SCENARIO, varies, tmp_path, duration_s=3.0, jobs=1, plot=False)
    assert summary["error"] == ("case 0 (plant.vehicle.rider_mass_kg=60) failed: "
                                "UserError: gears.toml:3: no such gear")
    assert not list(tmp_path.glob("*traceback*"))


def test_the_table_prints_a_count_of_fault_steps_whole():
    """A low-SOC ride's 85000 fault steps printed as 8.5e+04."""
    row = dict.fromkeys(sweep.KEYS, 1.0)
    summary = {"vary": {"plant.battery.initial_soc_pct": [3]}, "finished": 1, "cases": 1,
               "rows": [{**row, "plant.battery.initial_soc_pct": 3, "fault_steps": 85000}],
               "status": "completed", "wall_s": 0.5, "jobs": 1, "error": None}
    assert sweep.format_table(summary, Path("out")).splitlines()[1].split()[-1] == "85000"


def test_the_table_of_a_sweep_stopped_before_any_case_finished():
    summary = {"vary": {"firmware.kers_level": ["weak"]}, "rows": [], "finished": 0, "cases": 1,
               "status": "interrupted", "wall_s": 0.5, "jobs": 1, "error": None}
    text = sweep.format_table(summary, Path("out"))
    assert "0 of 1 cases finished (sweep interrupted)" in text and "sweep.png" not in text


@pytest.mark.parametrize("jobs,signum", [("1", signal.SIGINT), ("2", signal.SIGTERM)])
def test_a_stop_keeps_the_finished_cases(tmp_path, jobs, signum):
    out = tmp_path / "out"
    proc = run_cli("sweep", "--scenario", SCENARIO, "--duration", "6", "--jobs", jobs,
                   "--vary", "plant.vehicle.rider_mass_kg=60,70,80,90,100,110,120,130",
                   "--out", str(out), "--no-progress")
    csv_path = out / "sweep.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait for the first finished case
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 2:
            break
        time.sleep(0.1)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 1 <= summary["finished"] < summary["cases"] == 8
    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["finished"]
    assert all(float(r["distance_m"]) > 0 for r in rows)
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


def test_a_case_failing_in_a_worker_process_is_reported_by_its_own_error(tmp_path):
    """The error crosses the process boundary pickled; it used to come back as "a worker
    process died" (CaseFailed could not be rebuilt from its args)."""
    import pickle

    again = pickle.loads(pickle.dumps(sweep.CaseFailed(3, "ValueError: no", "Traceback ...")))
    assert (again.index, str(again), again.traceback) == (3, "ValueError: no", "Traceback ...")
    varies = sweep.parse_vary(["firmware.kers_level=weak,strong"])
    cases = sweep.make_cases(varies)
    good = load_scenario(SCENARIO, cases[0].overrides, 1.0)
    # A plant the checks would refuse, past them: it fails while riding, in the worker.
    bad = good._replace(tree=good.tree._replace(
        plant=good.tree.plant._replace(step_s=-0.001)))
    with pytest.raises(sweep.CaseFailed) as failed:
        list(sweep.run_cases(cases, [good, bad], jobs=2))
    assert failed.value.index == 1
    assert "step_s" in str(failed.value) and "worker process died" not in str(failed.value)
    assert failed.value.traceback.startswith("Traceback (most recent call last):")


def test_the_cases_ride_the_scenario_as_checked_not_as_the_file_is_later(tmp_path,
                                                                         phase_scenario):
    scenario = phase_scenario(tmp_path, "s", COAST_PHASES, COAST_SETTINGS)
    varies = sweep.parse_vary(["firmware.kers_level=weak,strong"])
    cases = sweep.make_cases(varies)
    checked = sweep.check_cases(str(scenario), cases, varies, 3.0, None)
    scenario.write_text("this is no longer a scenario [")
    rows = dict(sweep.run_cases(cases, checked, jobs=2))
    assert sorted(rows) == [0, 1] and rows[0]["distance_m"] > 0
    assert rows[0] == sweep.ride_scenario(checked[0])


def test_a_sweep_says_when_its_profile_was_fitted_to_the_vehicle(tmp_path, capsys):
    """A profile faster than the scooter (to 12 m/s in 3 s, from 3 s) is clipped to its 25 km/h,
    as run and sil say (once the ride gets there, from 4.7 s); the sweep said nothing of it."""
    (tmp_path / "fast.csv").write_text("t_s,speed_mps\n0,0\n3,0\n6,12\n9,0\n")
    (tmp_path / "udds.toml").write_text('name = "fast-scooter"\nprofile = "fast.csv"\n')
    out = tmp_path / "out"
    assert main(["sweep", "--scenario", str(tmp_path / "udds.toml"), "--duration", "6",
                 "--vary", "firmware.kers_level=weak,strong", "--jobs", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    note = json.loads((out / "summary.json").read_text())["profile_fit"]
    assert note and "clipped" in note
    assert note in capsys.readouterr().err


def test_a_sweep_notes_a_length_that_is_no_whole_number_of_periods_as_sil_does(tmp_path,
                                                                               capsys):
    """sil notes that 0.501 s at 2 ms rides 250 periods; a sweep said nothing of it. Where
    the cases' periods differ, the note names the cases it applies to."""
    out = tmp_path / "out"
    assert main(["sweep", "--duration", "0.501", "--vary", "firmware.kers_level=weak,strong",
                 "--jobs", "1", "--out", str(out), "--no-progress", "--no-plot"]) == 0
    note = ("duration 0.501 s is no whole number of control periods (0.002 s): the ride is 250 "
            "periods, 0.5 s")
    assert json.loads((out / "summary.json").read_text())["notes"] == [note]
    assert f"regen-hil: {note}" in capsys.readouterr().err.splitlines()
    varies = sweep.parse_vary(["firmware.kers_level=weak,strong"])
    cases = sweep.make_cases(varies)
    scenarios = [load_scenario(SCENARIO, duration_s=0.501),
                 load_scenario(SCENARIO, ("firmware.control_period_s=0.001",
                                          "firmware.rider_cycle_steps=10"), 0.501)]
    assert sweep.sweep_notes(varies, cases, scenarios) == [
        "case 0 (firmware.kers_level=weak): " + note]


def test_the_summary_names_its_scenario_as_a_run_does_and_keeps_the_printed_notes(
        tmp_path, capsys, monkeypatch, phase_scenario):
    """A scenario file given by a relative path: summary.json's scenario was that path as
    typed (a run's summary has the scenario's name, and its scenario_ref an absolute path that
    loads it from anywhere), and the note the sweep printed (a --duration past the phases'
    end) was in no list of notes, as sil's summary keeps its own."""
    phase_scenario(tmp_path, "short-coast", [{"duration_s": 1, "throttle": 1.0}])
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", "--scenario", "short-coast.toml", "--duration", "2", "--vary",
                 "firmware.kers_level=weak,strong", "--jobs", "1", "--out", str(out),
                 "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "short-coast"
    assert summary["scenario_ref"] == str(tmp_path / "short-coast.toml")
    assert summary["notes"] == ["--duration 2 s is longer than the scenario's 1 s: after its "
                                "end the rider releases both levers"]
    assert [f"regen-hil: {n}" for n in summary["notes"]] == capsys.readouterr().err.splitlines()
    # a built-in scenario by its name, which loads it from anywhere; no note, an empty list
    summary = sweep.sweep(SCENARIO, sweep.parse_vary(["firmware.kers_level=weak"]),
                          tmp_path / "built-in", duration_s=0.5, jobs=1, plot=False)
    assert (summary["scenario"], summary["scenario_ref"], summary["notes"]) == (
        SCENARIO, SCENARIO, [])


def _children(pid):
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as f:
            out += [int(p) for p in f.read().split()]
    return out


def test_a_ctrl_c_while_the_workers_start_prints_no_traceback_from_them(tmp_path):
    """Ctrl-C reaches the whole process group, workers that are still starting included:
    those used to die each with a KeyboardInterrupt traceback, since they ignored Ctrl-C only
    once their initializer ran. Here every worker gets Ctrl-C again and again from the moment
    it exists, the whole start-up through (it must not die of it), then the sweep gets one."""
    out = tmp_path / "out"
    # 40 s rides: the sweep is still riding at the Ctrl-C however fast the machine (6 s ones
    # were all done within the 4 s of worker Ctrl-Cs on an idle one, and the late Ctrl-C met
    # an interpreter already exiting: killed by SIGINT, status -2)
    proc = run_cli("sweep", "--scenario", SCENARIO, "--duration", "40", "--jobs", "4",
                   "--vary", "plant.vehicle.rider_mass_kg=60,70,80,90,100,110,120,130",
                   "--out", str(out), "--no-progress", start_new_session=True)

    def workers():
        found = []
        for pid in _children(proc.pid):
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    if b"spawn_main" in f.read():
                        found.append(pid)
            except OSError:  # gone meanwhile
                pass
        return found

    deadline = time.monotonic() + 120
    while not workers():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.005)
    until = time.monotonic() + 4.0  # the start-up of all four, on a loaded machine
    while time.monotonic() < until and proc.poll() is None:
        for pid in workers():
            try:
                os.kill(pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted", summary["error"]  # no worker died


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_the_workers_of_a_sweep_killed_outright_do_not_outlive_it(tmp_path):
    """SIGKILL to the sweep (no clean-up runs): its spawned workers waited on their call queue's
    pipe for ever, and multiprocessing's resource tracker on its own, reparented to init."""
    out = tmp_path / "out"
    proc = run_cli("sweep", "--scenario", SCENARIO, "--duration", "60", "--jobs", "2",
                   "--vary", "firmware.kers_level=weak,medium,strong", "--out", str(out),
                   "--no-progress")
    deadline = time.monotonic() + 120
    while not (out / "sweep.csv").is_file() or len(_children(proc.pid)) < 3:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.2)
    time.sleep(1.0)  # the workers past their initializer, riding
    children = _children(proc.pid)  # two workers and the resource tracker
    proc.kill()
    proc.wait(timeout=30)  # (not its pipes' end: a worker left behind holds them open)
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not all(_gone(pid) for pid in children):
            time.sleep(0.2)
        left = [pid for pid in children if not _gone(pid)]
    finally:
        for pid in children:  # none left behind, whatever failed
            if not _gone(pid):
                os.kill(pid, signal.SIGKILL)
        proc.stdout.close()
        proc.stderr.close()
    assert not left, children


def test_a_sweep_without_a_terminal_says_how_far_it_is_on_plain_lines(capsys):
    from hil.progress import case_progress

    bar, update = case_progress(True, 3)  # capsys: stderr is no terminal
    for done in (1, 2, 3):
        update(done, 3)
    assert capsys.readouterr().err.splitlines() == [
        f"regen-hil: {n} of 3 cases finished" for n in (1, 2, 3)]
    for total in (100, 28, 21):  # a line per 5 %: 28 cases printed 28 lines
        bar, update = case_progress(True, total)
        for done in range(1, total + 1):
            update(done, total)
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 20 and lines[-1] == f"regen-hil: {total} of {total} cases finished"
    assert case_progress(False, 3) == (None, None)


# --- study presets: the cases ride the study plant, as `sil` does -------------------------------

def test_a_study_preset_sweeps_its_coast_modes_on_the_study_plant_as_sil_rides_them(tmp_path):
    """awd-regen's coast modes in one sweep (two workers): each row is the figures of `sil`
    with that --set, bit for bit; HIGH recovers more than LOW (the AWD study's claim); the
    figures the study plant has no source for (its CAN firmware's faults, a battery voltage)
    are blank, and no case leaves a run folder behind."""
    from hil.harness import plan_sil, ride_sil

    out = tmp_path / "out"
    varies = sweep.parse_vary(["plant.study.coast_mode=LOW,HIGH"])
    summary = sweep.sweep("awd-throttle-coast", varies, out, jobs=2)
    assert summary["status"] == "completed" and summary["jobs"] == 2
    rows = {r["plant.study.coast_mode"]: r for r in summary["rows"]}
    for mode, row in rows.items():
        sc = load_scenario("awd-throttle-coast", (f"plant.study.coast_mode={mode}",))
        folder = tmp_path / mode
        folder.mkdir()
        rep = ride_sil(sc, plan_sil(sc, None), folder)
        for key in ("distance_m", "energy_battery_out_wh", "energy_recovered_wh",
                    "battery_peak_a", "battery_rms_a", "final_soc_pct",
                    "energy_balance_error_pct"):
            assert row[key] == rep[key], (mode, key)
        assert row["fault_steps"] is None and row["max_battery_voltage_v"] is None
        assert row["speed_mean_abs_err_mps"] is None  # [[phase]]: no profile to track
        assert row["energy_balance_error_pct"] <= 0.1
    assert rows["HIGH"]["energy_recovered_wh"] > rows["LOW"]["energy_recovered_wh"]
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "sweep.csv", "sweep.png"]
    with (out / "sweep.csv").open() as f:
        cells = list(csv.DictReader(f))
    assert [c["fault_steps"] for c in cells] == ["", ""]


@pytest.mark.parametrize("scenario, vary", [
    ("awd-throttle-coast", "plant.study.coast_mode=LOW,HIGH"),
    (SCENARIO, "firmware.kers_level=weak,strong"),
])
def test_the_summary_says_how_its_rides_counted_the_energy_recovered(tmp_path, scenario, vary):
    """A study ride's summary counts energy_recovered_wh as the battery's input while
    regenerating, a scooter ride's as the motor's regeneration onto the bus; the sweep's
    summary said the latter of both (and compare warns where two rides differ in it)."""
    from hil.harness import plan_sil, ride_sil

    summary = sweep.sweep(scenario, sweep.parse_vary([vary]), tmp_path / "out",
                          duration_s=2.0, jobs=1, plot=False)
    name, value = vary.split(",")[0].split("=")
    sc = load_scenario(scenario, (f"{name}={value}",), duration_s=2.0)
    (tmp_path / "sil").mkdir()
    basis = ride_sil(sc, plan_sil(sc, None), tmp_path / "sil")["energy_recovered_basis"]
    assert summary["energy_recovered_basis"] == basis
    assert [r["energy_recovered_basis"] for r in summary["rows"]] == [basis, basis]
    written = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert written["energy_recovered_basis"] == basis
    assert "onto the bus" not in written["metrics"]["energy_recovered_wh"]["meaning"]


def test_a_study_plants_battery_peak_and_rms_are_of_every_step(tmp_path):
    """The study ride's summary gives the battery current's peak and RMS over every plant step:
    recorded at the plant's rate, they are signals.csv's (to its 6 significant digits)."""
    from hil.harness import plan_sil, ride_sil

    sc = load_scenario("ev-throttle-brake", duration_s=30.0)
    rate = 1.0 / sc.tree.plant.step_s
    rep = ride_sil(sc, plan_sil(sc, rate), tmp_path, None)
    with (tmp_path / "signals.csv").open() as f:
        current = [float(r["battery_current_a"]) for r in list(csv.DictReader(f))[1:]]  # t > 0
    assert len(current) == round(30.0 / sc.tree.plant.step_s)
    assert rep["battery_peak_a"] == pytest.approx(max(abs(i) for i in current), rel=1e-5)
    rms = math.sqrt(sum(i * i for i in current) / len(current))
    assert rep["battery_rms_a"] == pytest.approx(rms, rel=1e-5)
    assert 0.0 < rms < rep["battery_peak_a"]


def test_a_profile_case_on_a_study_plant_gives_its_tracking_error(tmp_path):
    """ev-speed-pi on a constant-speed CSV profile, swept over the car's mass: the PI loop's
    tracking error is in the rows, and the heavier car draws more from the battery."""
    (tmp_path / "v.csv").write_text("t_s,speed_mps\n0,0\n10,10\n20,10\n")
    (tmp_path / "v.toml").write_text('name = "v"\nvehicle = "ev-speed-pi"\nprofile = "v.csv"\n')
    varies = sweep.parse_vary(["plant.vehicle.mass_kg=1000,1500"])
    summary = sweep.sweep(str(tmp_path / "v.toml"), varies, tmp_path / "out", jobs=1,
                          plot=False)
    light, heavy = summary["rows"]
    assert 0.0 < light["speed_mean_abs_err_mps"] < 0.5 and heavy["speed_mean_abs_err_mps"] > 0
    assert heavy["energy_battery_out_wh"] > light["energy_battery_out_wh"]


@pytest.mark.parametrize("toml, vary, fragment", [
    ('name = "c"\nvehicle = "hev-brake"\nprofile = "udds"\n', "plant.study.target_slip=0.05,0.1",
     "no speed loop to follow a profile"),
    ('name = "b"\nvehicle = "ev-speed-pi"\n[[phase]]\nduration_s = 1\nthrottle = 0.1\n',
     "plant.bank.enabled=true,false", "--vary plant.bank.enabled=true: plant.bank.enabled: a "
     "single_wheel-layout ride does not read plant.bank"),
    # a single parameter of a section the ride reads: the AWD study's coast mode (it gave
    # identical rows on the single_wheel car)
    ('name = "b"\nvehicle = "ev-speed-pi"\n[[phase]]\nduration_s = 1\nthrottle = 0.1\n',
     "plant.study.coast_mode=LOW,HIGH", "--vary plant.study.coast_mode=LOW: "
     "plant.study.coast_mode: a single_wheel-layout ride does not read it (the two_axle AWD "
     "study's coast regeneration)"),
])
def test_a_study_case_sil_would_refuse_is_refused_before_any_ride(tmp_path, toml, vary,
                                                                  fragment):
    (tmp_path / "s.toml").write_text(toml)
    out = tmp_path / "out"
    proc = run_cli("sweep", "--scenario", str(tmp_path / "s.toml"), "--vary", vary, "--out",
                   str(out), "--no-progress")
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and fragment in lines[0], err
    assert not out.exists()


def test_a_value_that_makes_the_base_ride_lets_the_sweep_ride(tmp_path):
    """hev-brake rides a profile only with its slip control off: varied to false, every case
    rides (the sweep refused it, as the base scenario without the varied value cannot)."""
    (tmp_path / "v.csv").write_text("t_s,speed_mps\n0,0\n10,10\n")
    (tmp_path / "h.toml").write_text('name = "h"\nvehicle = "hev-brake"\nprofile = "v.csv"\n')
    varies = sweep.parse_vary(["plant.study.brake_slip_control=false",
                               "plant.vehicle.mass_kg=400,500"])
    summary = sweep.sweep(str(tmp_path / "h.toml"), varies, tmp_path / "out", jobs=1,
                          plot=False)
    assert summary["status"] == "completed" and len(summary["rows"]) == 2


def test_a_set_that_only_the_varied_values_make_valid_lets_the_command_ride(tmp_path, capsys):
    """The DC/DC strategies side by side need the DC/DC bank: the command refused `--set
    plant.bank.coupling=dcdc` against the vehicle's passive split, though every case sets a
    DC/DC strategy (it loaded the scenario with --set alone to name the output folder)."""
    out = tmp_path / "out"
    assert main(["sweep", "--scenario", SCENARIO, "--vary", "firmware.split_mode=dcdc,lowpass",
                 "--set", "plant.bank.coupling=dcdc", "--duration", "0.004", "--jobs", "1",
                 "--out", str(out), "--no-progress", "--no-plot"]) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert [r["firmware.split_mode"] for r in summary["rows"]] == ["dcdc", "lowpass"]
    assert main(["sweep", "--scenario", SCENARIO, "--vary", "firmware.split_mode=passive,dcdc",
                 "--set", "plant.bank.coupling=dcdc", "--duration", "0.004",
                 "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    err = capsys.readouterr().err  # a case the --set does not fit is still refused
    assert err.count("\n") == 1 and "firmware.split_mode 'passive' needs a passive bank" in err
    assert not (tmp_path / "bad").exists()


def test_an_error_every_case_shares_is_named_once_without_a_case(tmp_path):
    (tmp_path / "h.toml").write_text('name = "h"\nvehicle = "hev-brake"\nprofile = "udds"\n')
    with pytest.raises(UserError) as info:
        sweep.sweep(str(tmp_path / "h.toml"), sweep.parse_vary(["plant.vehicle.mass_kg=400,500"]),
                    tmp_path / "out")
    assert "no speed loop to follow a profile" in str(info.value)
    assert "sweep case" not in str(info.value) and not (tmp_path / "out").exists()


def test_recovered_pct_is_blank_where_the_battery_gave_only_rounding():
    """A braking-only ride draws ~1e-18 Wh of integration noise from the battery: its share
    recovered read 1e47 %."""
    rep = {"distance_m": 1.0, "energy_battery_out_wh": 5.7e-46, "energy_recovered_wh": 5.0,
           "final_soc_pct": 80.0, "energy_balance_error_pct": 0.0}
    assert sweep._figures(rep, 1.0, 1.0, None)["recovered_pct"] is None
    rep["energy_battery_out_wh"] = 10.0
    assert sweep._figures(rep, 1.0, 1.0, None)["recovered_pct"] == pytest.approx(50.0)


def test_cases_whose_profile_is_fitted_differently_are_named_with_their_fit(tmp_path, capsys):
    """The car's top speed moves with a varied parameter (here its battery voltage): the note
    was the base scenario's for all (none, here), and summary.json claimed case 0's."""
    (tmp_path / "f.csv").write_text("t_s,speed_mps\n0,0\n20,30\n40,0\n")
    (tmp_path / "f.toml").write_text('name = "f"\nvehicle = "ev-speed-pi"\nprofile = "f.csv"\n')
    out = tmp_path / "out"
    assert main(["sweep", "--scenario", str(tmp_path / "f.toml"), "--duration", "9",
                 "--vary", "plant.battery.constant_ocv_v=400,150", "--jobs", "1",
                 "--out", str(out), "--no-progress", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["profile_fit"] is None
    fits = [r["profile_fit"] for r in summary["rows"]]
    assert fits[0] is None and "clipped" in fits[1]
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"regen-hil: case 1 (plant.battery.constant_ocv_v=150): {fits[1]}"]


def test_a_figure_the_same_in_every_case_is_drawn_flat_not_magnified(monkeypatch, tmp_path):
    """battery_peak_a that differed by 2e-9 A between KERS levels filled its panel's height as
    a drop; a real 1 % difference keeps the autoscaled axis."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies = [sweep.Vary("firmware.kers_level", ("weak", "medium", "strong"))]
    rows = [{"firmware.kers_level": level, "energy_recovered_wh": 0.3674 * (1 + 0.01 * i),
             "recovered_pct": 4.8, "battery_peak_a": 16.9676088879 - 2e-9 * i,
             "battery_rms_a": None}
            for i, level in enumerate(("weak", "medium", "strong"))]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    axes = {ax.get_ylabel().split()[0]: ax for ax in drawn["fig"].axes}
    low, high = axes["battery_peak_a"].get_ylim()
    assert low == pytest.approx(16.9676 * 0.99, rel=1e-4) and high == pytest.approx(
        16.9676 * 1.01, rel=1e-4)
    assert [t.get_text() for t in axes["battery_peak_a"].texts] == ["the same in every case"]
    assert [t.get_text() for t in axes["recovered_pct"].texts] == ["the same in every case"]
    low, high = axes["energy_recovered_wh"].get_ylim()
    assert high - low < 0.02 and not axes["energy_recovered_wh"].texts  # 1 %: autoscaled


def test_a_small_spread_keeps_its_magnified_axis_and_says_how_small(monkeypatch, tmp_path):
    """0.08 % between KERS levels filled the panel's height like a real trend, with nothing
    to tell it apart from one."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies = [sweep.Vary("firmware.kers_level", ("weak", "medium", "strong"))]
    rows = [{"firmware.kers_level": level, "energy_recovered_wh": 0.045556 + 0.000018 * i,
             "recovered_pct": 1.4 + 0.1 * i, "battery_peak_a": 17.0, "battery_rms_a": 6.7}
            for i, level in enumerate(("weak", "medium", "strong"))]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    axes = {ax.get_ylabel().split()[0]: ax for ax in drawn["fig"].axes}
    assert [t.get_text() for t in axes["energy_recovered_wh"].texts] == [
        "magnified: the cases differ by 0.079 % at most"]
    low, high = axes["energy_recovered_wh"].get_ylim()
    assert high - low < 0.0001  # still magnified: the difference is shown, and labelled
    assert not axes["recovered_pct"].texts  # 12.5 %: a plain autoscaled panel


def test_a_figure_blank_in_every_case_says_so_on_the_parameter_s_axis(monkeypatch, tmp_path):
    """A braking-only study ride (hev-brake from speed, the pedal on) has no recovered_pct in
    any case: its panel was drawn empty, on matplotlib's -0.05..0.05 x axis for a slip swept
    from 0.05 to 0.2, with nothing to say why."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies = [sweep.Vary("plant.study.target_slip", ("0.05", "0.1", "0.2"), (0.05, 0.1, 0.2))]
    rows = [{"plant.study.target_slip": slip, "energy_recovered_wh": 3.0 - i,
             "recovered_pct": None, "battery_peak_a": 90.0 - i, "battery_rms_a": 30.0 - i}
            for i, slip in enumerate((0.05, 0.1, 0.2))]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    axes = {ax.get_ylabel().split()[0]: ax for ax in drawn["fig"].axes}
    assert axes["recovered_pct"].get_xlim() == axes["battery_peak_a"].get_xlim()
    assert [t.get_text() for t in axes["recovered_pct"].texts] == [
        "no value in any case (blank in sweep.csv)"]
    assert not axes["battery_peak_a"].texts


def test_a_boolean_given_as_1_and_0_is_drawn_as_true_and_false(monkeypatch, tmp_path):
    """plant.bank.enabled=1,0 rides true and false, as the table shows them: the panels put
    them on a number axis from 0.0 to 1.0, ticked 0.2, 0.4, ..., as if a fraction of a bank."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies = [sweep.Vary("plant.bank.enabled", ("1", "0"), (True, False))]
    rows = [{"plant.bank.enabled": on, "energy_recovered_wh": 0.1, "recovered_pct": 3.0,
             "battery_peak_a": 16.0 + i, "battery_rms_a": 8.0 + i}
            for i, on in enumerate((True, False))]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    for ax in drawn["fig"].axes:
        assert [t.get_text() for t in ax.get_xticklabels()] == ["true", "false"]


def test_a_hangup_to_the_process_group_mid_sweep_prints_no_traceback(tmp_path):
    """A closing terminal sends SIGHUP to the whole group: the sweep keeps its finished rows
    and says it was interrupted, but multiprocessing's resource tracker, which ignores Ctrl-C
    and SIGTERM but not SIGHUP, died of it and was relaunched (a warning and a KeyError
    traceback per lock on stderr)."""
    out = tmp_path / "out"  # three waves of 6 s rides: two still to ride at the first row
    proc = run_cli("sweep", "--scenario", SCENARIO, "--duration", "6", "--jobs", "2",
                   "--vary", "plant.vehicle.rider_mass_kg=60,70,80,90,100,110", "--out", str(out),
                   "--no-progress", start_new_session=True)
    csv_path = out / "sweep.csv"
    deadline = time.monotonic() + 180
    while not (csv_path.exists() and len(csv_path.read_text().splitlines()) >= 2):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 129, err
    assert "Traceback" not in err and "resource_tracker" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["finished"] >= 1


def test_a_long_check_says_how_far_it_is_and_counts_in_wall_s(tmp_path, capsys, monkeypatch):
    """A sweep of many cases checked them all (about 5 ms each, 75 ms each before the DBC was
    parsed once) without a word: 10,000 cases were four silent minutes, and the summary's
    wall_s left the check out. Here "many" is 40, not CHECK_PROGRESS_FROM's 100 (two sweeps
    of 100 cases were 9.6 s): still a line per 5 % of them, every other case."""
    monkeypatch.setattr(sweep, "CHECK_PROGRESS_FROM", 40)
    out = tmp_path / "out"
    masses = ",".join(str(m) for m in range(40, 40 + sweep.CHECK_PROGRESS_FROM))
    assert main(["sweep", "--scenario", SCENARIO, "--duration", "0.002", "--jobs", "1",
                 "--vary", f"plant.vehicle.rider_mass_kg={masses}", "--out", str(out),
                 "--no-plot"]) == 0
    n = sweep.CHECK_PROGRESS_FROM
    lines = [line for line in capsys.readouterr().err.splitlines() if " of " in line]
    assert len(lines) == 40  # a line per 5 % of the check, then of the rides
    assert lines[19] == f"regen-hil: {n} of {n} cases checked"
    assert lines[-1] == f"regen-hil: {n} of {n} cases finished"
    summary = json.loads((out / "summary.json").read_text())
    assert 0 < summary["check_s"] <= summary["wall_s"]
    assert main(["sweep", "--scenario", SCENARIO, "--duration", "0.002", "--jobs", "1",
                 "--vary", f"plant.vehicle.rider_mass_kg={masses}", "--out", str(tmp_path / "2"),
                 "--no-progress", "--no-plot"]) == 0
    assert " of " not in capsys.readouterr().err


def test_a_plot_of_too_many_lines_to_label_says_so_instead_of_a_legend(monkeypatch, tmp_path):
    """100 combinations of the other parameters drew a 100-entry legend per panel (12 s, and
    the panels squeezed to nothing)."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    n = sweep.LEGEND_UP_TO + 1
    varies = [sweep.Vary("plant.vehicle.rider_mass_kg", ("60", "80"), (60.0, 80.0)),
              sweep.Vary("firmware.max_regen_current_a", tuple(str(10 + i) for i in range(n)),
                         tuple(10.0 + i for i in range(n)))]
    rows = [{"plant.vehicle.rider_mass_kg": m, "firmware.max_regen_current_a": 10.0 + i,
             **{k: m + i for k in sweep.PLOTTED}} for m in (60.0, 80.0) for i in range(n)]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    panels = drawn["fig"].axes[:4]  # then the colorbar's
    for ax in panels:
        assert ax.get_legend() is None and len(ax.lines) == n
    assert f"{n} lines per panel, one per firmware.max_regen_current_a" in \
        drawn["fig"].get_suptitle()
    sweep.write_plot(varies[:1] + [varies[1]._replace(values=("10",), parsed=(10.0,))],
                     [r for r in rows if r["firmware.max_regen_current_a"] == 10.0],
                     tmp_path / "sweep.png")
    assert all(ax.get_legend() is not None for ax in drawn["fig"].axes)


def _big_grid(lines_per_panel):
    """A sweep's varies and rows as the user test's: KERS level first, then rider masses and
    regen currents making ``lines_per_panel`` lines."""
    masses = tuple(50.0 + 10 * i for i in range(lines_per_panel // 5))
    currents = (10.0, 15.0, 20.0, 25.0, 30.0)[:lines_per_panel // len(masses)]
    varies = [sweep.Vary("firmware.kers_level", ("weak", "medium", "strong"),
                         ("weak", "medium", "strong")),
              sweep.Vary("plant.vehicle.rider_mass_kg", tuple(f"{m:g}" for m in masses), masses),
              sweep.Vary("firmware.max_regen_current_a", tuple(f"{c:g}" for c in currents),
                         currents)]
    rows = [{"firmware.kers_level": k, "plant.vehicle.rider_mass_kg": m,
             "firmware.max_regen_current_a": c,
             **{key: i + m / 10 + c / 100 for key in sweep.PLOTTED}}
            for i, k in enumerate(("weak", "medium", "strong")) for m in masses for c in currents]
    return varies, rows


@pytest.mark.parametrize("lines", [40, 5])
def test_the_plot_s_titles_fit_inside_the_figure(monkeypatch, tmp_path, lines):
    """The 40-line note, a title per panel, ran into the next panel and off the figure."""
    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies, rows = _big_grid(lines)
    sweep.write_plot(varies, rows, tmp_path / "sweep.png", "sweep of m365-coast")
    fig = drawn["fig"]
    fig.set_dpi(90)  # as written
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    texts = [t for t in [fig._suptitle, *(ax.title for ax in fig.axes)] if t and t.get_text()]
    assert texts
    for text in texts:
        extent = text.get_window_extent(renderer)
        assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and extent.y1 <= box.y1, \
            text.get_text()
    titles = [t.get_window_extent(renderer) for t in texts]
    for i, a in enumerate(titles):  # none runs into another
        assert not any(a.overlaps(b) for b in titles[i + 1:])


@pytest.mark.parametrize("lines", [40, 11])
def test_lines_beyond_the_colour_cycle_each_get_their_own_colour(monkeypatch, tmp_path, lines):
    """40 lines shared matplotlib's 10 default colours (and 11 in a legend, two alike)."""
    from matplotlib.colors import to_rgba

    drawn = {}
    monkeypatch.setattr(sweep, "write_png", lambda fig, png, dpi: drawn.update(fig=fig))
    varies, rows = _big_grid(40)
    if lines == 11:  # one regen current for 11 masses: a legend
        varies = [varies[0], varies[1]._replace(
            values=tuple(f"{50 + 5 * i}" for i in range(11)),
            parsed=tuple(50.0 + 5 * i for i in range(11)))]
        rows = [{"firmware.kers_level": k, "plant.vehicle.rider_mass_kg": 50.0 + 5 * i,
                 **{key: j + i for key in sweep.PLOTTED}}
                for j, k in enumerate(("weak", "medium", "strong")) for i in range(11)]
    sweep.write_plot(varies, rows, tmp_path / "sweep.png")
    for ax in drawn["fig"].axes[:4]:
        assert len(ax.lines) == lines
        assert len({to_rgba(line.get_color()) for line in ax.lines}) == lines


def test_the_usage_shows_vary_as_required():
    """`sweep --help` showed ``[--vary ...]``, optional, though a sweep without one (or
    without --resume, which takes the sweep's from its folder) is refused."""
    proc = run_cli("sweep", "--help")
    out, _ = proc.communicate(timeout=120)
    usage = " ".join(out.split("\n\n", 1)[0].split())
    assert " (--vary NAME=V1,V2,... | --resume DIR)" in usage and "[--vary" not in usage


def test_the_summary_gives_the_length_ridden_and_the_length_asked_as_sil_does(tmp_path):
    """--duration 0.0037 rides 2 control periods, 0.004 s (the sweep's note says so), but
    summary.json said duration_s 0.0037, where sil's says 0.004 and duration_requested_s
    0.0037. A varied period that rides the cases for different lengths leaves it null."""
    assert main(["sil", "--duration", "0.0037", "--out", str(tmp_path / "sil")]) == 0
    ride = json.loads((tmp_path / "sil" / "summary.json").read_text())
    out = tmp_path / "sweep"
    assert main(["sweep", "--duration", "0.0037", "--vary", "firmware.kers_level=weak,strong",
                 "--out", str(out), "--no-progress", "--jobs", "1", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["duration_s"], summary["duration_requested_s"]) == (0.004, 0.0037)
    assert (ride["duration_s"], ride["duration_requested_s"]) == (0.004, 0.0037)
    slow = ("firmware.control_period_s=0.005", "firmware.rider_cycle_steps=2")
    cases = [load_scenario("m365-urban", (), 0.011), load_scenario("m365-urban", slow, 0.011)]
    assert [sweep.ridden_s(sc) for sc in cases] == [0.012, 0.01]
    assert sweep.ride_lengths(cases, 0.011) == {"duration_s": None,
                                                "duration_requested_s": 0.011}


def test_a_sweep_of_more_cases_than_max_cases_is_refused_before_its_check(tmp_path, capsys):
    """Three --vary lists made 24,000 cases: two minutes of checking, then days of rides,
    with no word of how many. More than --max-cases (2000 unless given) is refused at once,
    in one line saying how many and how to allow them."""
    out = tmp_path / "out"
    masses = ",".join(str(m) for m in range(40, 90))
    currents = ",".join(str(a) for a in range(5, 55))
    assert main(["sweep", "--vary", f"plant.vehicle.rider_mass_kg={masses}", "--vary",
                 f"firmware.max_regen_current_a={currents}", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "2500 cases (50 plant.vehicle.rider_mass_kg x 50 " \
        "firmware.max_regen_current_a) are more than --max-cases 2000: give --max-cases " \
        "2500" in err[0], err
    assert not out.exists() and sweep.MAX_CASES == 2000
    assert "(default: 2000)" in " ".join(build_help("sweep").split())
    assert main(["sweep", "--vary", "firmware.kers_level=weak,medium,strong", "--max-cases",
                 "2", "--out", str(out)]) == 2
    assert "3 cases (3 firmware.kers_level) are more than --max-cases 2" in \
        capsys.readouterr().err and not out.exists()
    assert main(["sweep", "--vary", "firmware.kers_level=weak,medium,strong", "--max-cases",
                 "3", "--duration", "0.01", "--out", str(out), "--no-progress",
                 "--no-plot"]) == 0


def build_help(command):
    from hil.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.choices and command in a.choices)
    return sub.choices[command].format_help()


def test_a_sweep_says_what_its_other_cases_should_take_once_the_first_have_ridden(tmp_path):
    """No estimate: a sweep of hours said nothing of it (a bar's ETA only on a terminal)."""
    notes = []
    sweep.sweep("m365-urban", sweep.parse_vary(["firmware.kers_level=weak,medium,strong"]),
                tmp_path / "out", duration_s=0.01, jobs=1, note=notes.append, plot=False)
    said = [n for n in notes if n.startswith("the first ")]
    assert len(said) == 1 and said[0].startswith("the first case took ") and \
        "s: the other 2 should take about " in said[0] and said[0].endswith(" more on 1 worker")
    assert sweep._about(40) == "40 s" and sweep._about(720) == "12 min"
    assert sweep._about(0.07) == "0.1 s" and sweep._about(9.94) == "9.9 s"  # was "1 s"
    assert sweep._about(12000) == "3 h 20 min" and sweep._about(216000) == "2.5 days"


@pytest.mark.parametrize("given, values", [
    ("5:25:5", ("5", "10", "15", "20", "25")),  # STOP included where it lands on a step
    ("0:1:0.3", ("0", "0.3", "0.6", "0.9")),  # and not passed where it does not
    ("0.1:0.7:0.1", ("0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7")),  # no 0.30000000000000004
    ("25:15:-5", ("25", "20", "15")),
    ("2,5:7:1", ("2", "5", "6", "7")),  # a range beside listed values
])
def test_vary_takes_a_start_stop_step_range_of_a_number_parameter(given, values):
    """`firmware.max_regen_current_a=5:25:5` was refused as the wrong type."""
    (vary,) = sweep.parse_vary([f"firmware.max_regen_current_a={given}"])
    assert vary.values == values
    assert vary.parsed == tuple(float(v) for v in values)


@pytest.mark.parametrize("item, fragment", [
    ("firmware.max_regen_current_a=5:1:1", "5:1:1 ranges over no value (the step 1 leads "
                                           "from 5 away from 1)"),
    ("firmware.max_regen_current_a=5:25:0", "5:25:0 ranges over no value (the step is 0)"),
    ("firmware.max_regen_current_a=5:25:x", "'5:25:x' is no START:STOP:STEP range of numbers"),
    ("firmware.kers_level=1:3:1", "ranges are for number parameters; firmware.kers_level is a "
                                  "str parameter"),
    ("firmware.max_regen_current_a=0:1:1e-9", "is 1,000,000,001 values, more than 100,000"),
    ("firmware.max_regen_current_a=1e-300:1:1e-300", "is about 1.0e+300 values, more than"),
    ("firmware.max_regen_current_a=5:25", "5:25 is no range: a range is START:STOP:STEP, "
                                          "with its step (e.g. 5:25:1)"),
    ("firmware.e2e_error_weight=1:2:0.5", "1:2:0.5 gives 1.5, but firmware.e2e_error_weight "
                                          "takes whole numbers"),
])
def test_a_range_of_no_values_or_of_no_number_parameter_is_one_line(item, fragment, tmp_path,
                                                                     capsys):
    out = tmp_path / "out"
    assert main(["sweep", "--vary", item, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--vary {item!r}: " in err[0] and fragment in err[0], err
    assert not out.exists()


def test_a_coast_regen_parameter_the_vehicles_law_ignores_is_refused_as_unread(capsys, tmp_path):
    """The go-kart's law is constant_fraction: --vary firmware.kers_level=weak,strong gave two
    identical rows with no word, where a parameter the ride never reads is refused."""
    out = tmp_path / "out"
    assert main(["sweep", "--vehicle", "gokart-regen", "--vary",
                 "firmware.kers_level=weak,strong", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--vary firmware.kers_level=weak: firmware.kers_level: read only " \
        "with firmware.regen_law = 'kers'; this ride's law is 'constant_fraction', which reads " \
        "firmware.coast_fraction" in err[0], err
    assert not out.exists()
    with pytest.raises(UserError, match="coast_fraction: read only with firmware.regen_law = "
                                        "'constant_fraction'; this ride's law is 'kers'"):
        load_scenario("m365-urban", ("firmware.coast_fraction=0.3",))
    with pytest.raises(UserError, match="read only with firmware.regen_law = 'target_decel'"):
        load_scenario("m365-urban", ("firmware.coast_decel_level=high",))
    tree = load_scenario("m365-urban", ("firmware.regen_law=constant_fraction",
                                        "firmware.coast_fraction=0.3")).tree  # read: let be
    assert tree.firmware.coast_fraction == 0.3
    assert load_scenario("m365-urban", ("firmware.kers_level=strong",)).tree.firmware.kers_level \
        == "strong"


def test_the_table_prints_a_tables_value_as_vary_takes_it_and_a_stop_names_resume():
    """README's cell_ocv_mv sweep printed 3200,3460,4200, which --vary refuses for a table;
    an interrupted sweep's closing line did not say how to finish it."""
    row = dict.fromkeys(sweep.KEYS, 1.0)
    summary = {"vary": {"firmware.cell_ocv_mv": [[3200, 3460, 4200]]}, "finished": 1,
               "cases": 2, "rows": [{**row, "firmware.cell_ocv_mv": [3200, 3460, 4200]}],
               "status": "interrupted", "wall_s": 0.5, "jobs": 1, "error": None}
    lines = sweep.format_table(summary, Path("ci")).splitlines()
    assert lines[1].startswith("(3200, 3460, 4200)  ")
    sweep.parse_vary([f"firmware.cell_ocv_mv={lines[1].split('  ')[0]}"])  # taken as printed
    assert lines[-1].startswith("1 of 2 cases finished (sweep interrupted) in 0.5 s")
    assert lines[-1].endswith("wrote ci/ (sweep.csv, summary.json, sweep.png); "
                              "`regen-hil sweep --resume ci/` finishes it")
    done = sweep.format_table({**summary, "status": "completed", "cases": 1}, Path("ci"))
    assert "--resume" not in done


def test_the_readmes_range_example_passes_the_cases_check(tmp_path):
    """README's `--vary firmware.max_regen_current_a=5:25:5` on m365-coast was refused: 5 A is
    under that scenario's coast_regen_strong_a (7 A)."""
    import re
    import shlex

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    (command,) = [line for line in readme.splitlines()
                  if line.startswith("regen-hil sweep") and re.search(r"=\S*\d:\d", line)]
    argv = shlex.split(command)[1:]
    assert main([*argv, "--duration", "0.004", "--out", str(tmp_path / "out")]) == 0


def test_a_split_parameter_the_chosen_strategy_ignores_is_refused_as_unread(capsys, tmp_path):
    """m365-urban's bank splits passively: --vary firmware.lowpass_tau_s=0.5,5 gave two
    identical rows with no word (the controller passed every strategy's parameters to the
    chosen one, which read only its own), where a parameter the ride never reads is refused."""
    out = tmp_path / "out"
    assert main(["sweep", "--vary", "firmware.lowpass_tau_s=0.5,5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--vary firmware.lowpass_tau_s=0.5: firmware.lowpass_tau_s: read " \
        "only with firmware.split_mode = 'lowpass'; this ride's strategy is 'passive', which " \
        "commands nothing" in err[0], err
    assert not out.exists()


def test_a_split_parameter_set_under_a_strategy_that_ignores_it_is_refused(tmp_path):
    """A file's [set] and --set alike: a parameter several strategies read is refused where
    the chosen one is none of them, and rides where it is one of them."""
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nvehicle = "m365-bench"\nprofile = "m365-urban"\n[set]\n'
                    '"firmware.split_mode" = "lowpass"\n"plant.bank.coupling" = "dcdc"\n'
                    '"firmware.dcdc_assist_threshold_a" = 8\n')
    with pytest.raises(UserError) as exc:
        load_scenario(str(path))
    assert str(exc.value) == (
        f"{path}:7: firmware.dcdc_assist_threshold_a: read only with firmware.split_mode = "
        "'switched', 'dcdc' or 'soe_target'; this ride's strategy is 'lowpass', which reads "
        "firmware.dcdc_current_limit_a, dcdc_charge_taper_v, dcdc_discharge_taper_v, "
        "lowpass_tau_s and bank_undervoltage_v (set firmware.split_mode too)")
    with pytest.raises(UserError, match=r"^--set firmware.soe_recharge_a=2: firmware.soe_recharge"
                                        r"_a: read only with firmware.split_mode = 'soe_target'; "
                                        r"this ride's strategy is 'switched', which reads "
                                        r"firmware.dcdc_assist_threshold_a and "):
        load_scenario("m365-urban", ("firmware.split_mode=switched", "firmware.soe_recharge_a=2"))
    # read by the chosen strategy: accepted, and it changes the ride
    rms_a = {threshold: sweep.ride_scenario(load_scenario(
        "m365-urban", ("firmware.split_mode=switched",
                       f"firmware.dcdc_assist_threshold_a={threshold}"), 6.0))["battery_rms_a"]
        for threshold in (1, 15)}
    assert rms_a[1] != rms_a[15], rms_a
