"""`regen-hil sweep --resume DIR`: a sweep stopped by Ctrl-C, a failed case or a kill is finished
in its own folder, and ends as the same sweep ridden at one go would."""

import csv
import json
import os
import subprocess
import sys
import time

import pytest

from hil import outdir, sweep
from hil.cli import main

SCENARIO = "m365-coast"  # 2 s standstill, then full throttle: 3 s rides move
DURATION = "3"
VARY = "plant.vehicle.rider_mass_kg=60,80,100"
ARGS = ["--scenario", SCENARIO, "--duration", DURATION, "--vary", VARY, "--jobs", "1",
        "--no-progress"]


def csv_rows(folder):
    with (folder / "sweep.csv").open(newline="") as f:
        return list(csv.reader(f))


def summary_of(folder):
    return json.loads((folder / "summary.json").read_text())


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """The sweep ridden at one go: its folder."""
    out = tmp_path_factory.mktemp("whole") / "out"
    assert main(["sweep", *ARGS, "--out", str(out)]) == 0
    return out


def stop_at_case(monkeypatch, number, error):
    """Cases from ``number`` on raise ``error`` as they start (the sweep rides in this process)."""
    real = sweep.ride_scenario
    mass = [60.0, 80.0, 100.0][number]

    def ride(sc):
        if sc.tree.plant.vehicle.rider_mass_kg == mass:
            raise error
        return real(sc)

    monkeypatch.setattr(sweep, "ride_scenario", ride)


def assert_same_sweep(resumed, whole):
    a, b = summary_of(resumed), summary_of(whole)
    assert a["status"] == "completed" and a["rows"] == b["rows"]
    head, *rows = csv_rows(resumed)
    assert head == csv_rows(whole)[0] and sorted(rows) == sorted(csv_rows(whole)[1:])
    assert (resumed / "sweep.png").read_bytes() == (whole / "sweep.png").read_bytes()
    assert not (resumed / outdir.CLAIM_FILE).exists()
    return a


def test_a_sweep_stopped_by_ctrl_c_resumed_is_the_sweep_ridden_at_one_go(
        tmp_path, whole, monkeypatch, capsys):
    out = tmp_path / "out"
    stop_at_case(monkeypatch, 1, KeyboardInterrupt())
    assert main(["sweep", *ARGS, "--out", str(out)]) == 130
    assert summary_of(out)["status"] == "interrupted"
    kept = (out / "sweep.csv").read_bytes()
    monkeypatch.undo()
    assert (f"exists and is not empty; choose another --out, or finish the sweep it holds with "
            f"`regen-hil sweep --resume {out}`" in refused([*ARGS, "--out", str(out)], capsys))
    capsys.readouterr()
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 0
    summary = assert_same_sweep(out, whole)
    assert summary["resumed"] == 1 and summary["finished"] == summary["cases"] == 3
    assert (out / "sweep.csv").read_bytes().startswith(kept)  # the rows before, byte for byte
    printed = capsys.readouterr()
    assert "3 of 3 cases finished in" in printed.out
    assert (f"regen-hil: resuming the interrupted sweep in {out}: 1 of 3 cases finished "
            "before, riding the other 2") in printed.err


def test_a_failed_case_rides_again_when_the_sweep_is_resumed(tmp_path, whole, monkeypatch):
    out = tmp_path / "out"
    stop_at_case(monkeypatch, 2, ZeroDivisionError("float division by zero"))
    assert main(["sweep", *ARGS, "--out", str(out)]) == 1
    assert summary_of(out)["status"] == "failed" and (out / "case-2-traceback.txt").exists()
    monkeypatch.undo()
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 0
    assert assert_same_sweep(out, whole)["resumed"] == 2
    assert not (out / "case-2-traceback.txt").exists()  # that ride's, which now succeeded


KILLABLE = """import sys, time
from hil import sweep
from hil.cli import main
real = sweep.ride_scenario
def ride(sc):
    if sc.tree.plant.vehicle.rider_mass_kg == 80.0:
        time.sleep(600)  # killed here, its first case's row written
    return real(sc)
sweep.ride_scenario = ride
sys.exit(main(sys.argv[1:]))
"""


def killed_sweep(tmp_path):
    """A sweep SIGKILLed while riding its second case, the first one's row in sweep.csv."""
    out = tmp_path / "out"
    script = tmp_path / "killable.py"
    script.write_text(KILLABLE)
    proc = subprocess.Popen([sys.executable, str(script), "sweep", *ARGS, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not ((out / "sweep.csv").exists() and len(csv_rows(out)) == 2):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=30)
    assert (out / outdir.CLAIM_FILE).exists() and summary_of(out)["status"] == "running"
    return out


def test_a_sweep_killed_outright_with_a_row_cut_short_is_resumed(tmp_path, whole, capsys):
    out = killed_sweep(tmp_path)
    with (out / "sweep.csv").open("a") as f:  # as a kill mid-write leaves it
        f.write("1,80,12.5,0.0")
    # the hint for this folder (exit 2, one line)
    assert f"`regen-hil sweep --resume {out}`" in refused([*ARGS, "--out", str(out)], capsys)
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 0
    assert assert_same_sweep(out, whole)["resumed"] == 1
    err = capsys.readouterr().err
    assert f"resuming the killed sweep in {out}: 1 of 3 cases finished before" in err
    assert f"{out / 'sweep.csv'}: dropped its last line, which has no end of line (cut short: line 3)" in err


def interrupted(tmp_path, monkeypatch, scenario=SCENARIO):
    out = tmp_path / "out"
    stop_at_case(monkeypatch, 1, KeyboardInterrupt())
    args = [a if a != SCENARIO else str(scenario) for a in ARGS]
    assert main(["sweep", *args, "--out", str(out)]) == 130
    monkeypatch.undo()
    return out


def refused(args, capsys):
    """The command's exit status 2 and its one line."""
    capsys.readouterr()
    assert main(["sweep", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    return err


def unchanged(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_a_folder_that_holds_no_sweep_is_refused(tmp_path, capsys):
    assert "--resume" in refused(["--resume", str(tmp_path / "none")], capsys)
    assert (f"--resume {tmp_path}: not a sweep's folder (no summary.json)"
            in refused(["--resume", str(tmp_path)], capsys))
    run = tmp_path / "run"
    assert main(["sil", "--scenario", SCENARIO, "--duration", "0.2", "--out", str(run),
                 "--no-progress", "--no-plot"]) == 0
    assert (f"{run / 'summary.json'}: not the summary of a sweep that can be resumed"
            in refused(["--resume", str(run)], capsys))


def test_a_completed_sweep_has_nothing_to_resume(whole, capsys):
    before = unchanged(whole)
    assert (f"{whole / 'summary.json'}: the sweep completed: nothing to resume"
            in refused(["--resume", str(whole)], capsys))
    assert unchanged(whole) == before


def test_a_sweep_another_command_writes_is_refused(tmp_path, monkeypatch, capsys):
    out = interrupted(tmp_path, monkeypatch)
    (out / outdir.CLAIM_FILE).write_text(f"pid {os.getpid()}\n")  # a live writer's
    before = unchanged(out)
    assert (f"{out} is being written by another command (pid {os.getpid()})"
            in refused(["--resume", str(out)], capsys))
    assert unchanged(out) == before


def test_the_options_of_the_sweep_are_not_given_again(tmp_path, monkeypatch, capsys):
    out = interrupted(tmp_path, monkeypatch)
    for extra, option in ((["--set", "firmware.kers_level=weak"], "--set"),
                          (["--duration", "2"], "--duration"),
                          (["--scenario", SCENARIO], "--scenario")):
        assert (f"--resume takes the sweep from {out}/summary.json; drop {option}"
                in refused(["--resume", str(out), *extra], capsys))
    proc = subprocess.run([sys.executable, "-m", "hil", "sweep", "--resume", str(out), "--vary",
                           VARY], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"--resume takes the sweep from {out}/summary.json; drop --vary" in proc.stderr


def test_a_scenario_file_changed_since_is_refused(tmp_path, monkeypatch, capsys, phase_scenario):
    scenario = phase_scenario(tmp_path, "coast", [{"duration_s": 2, "throttle": 0.0},
                                                  {"duration_s": 2, "throttle": 1.0}])
    out = interrupted(tmp_path, monkeypatch, scenario)
    scenario.write_text(scenario.read_text().replace("throttle = 1.0", "throttle = 0.5"))
    before = unchanged(out)
    err = refused(["--resume", str(out)], capsys)
    assert err.startswith(f"regen-hil: error: {out / 'summary.json'}: the sweep's scenario file "
                          f"{scenario} has changed since the sweep started")
    assert unchanged(out) == before


@pytest.mark.parametrize("row,fragment", [
    ("7,60,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,0,0.0",
     "field case: '7' is not one of this sweep's cases (0 to 2)"),
    ("1,70,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,0,0.0",
     "field plant.vehicle.rider_mass_kg: '70' is not case 1's value (80)"),
    ("0,60,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,1.0,0,0.0", "field case: case 0 again (first on line 2)"),
])
def test_a_row_that_is_not_the_sweep_s_is_refused_naming_its_line(tmp_path, monkeypatch, capsys,
                                                                   row, fragment):
    out = interrupted(tmp_path, monkeypatch)
    with (out / "sweep.csv").open("a", newline="") as f:
        f.write(row + "\r\n")
    before = unchanged(out)
    err = refused(["--resume", str(out)], capsys)
    assert f"{out / 'sweep.csv'}:3: {fragment}" in err
    assert unchanged(out) == before


def test_a_study_plant_s_rows_kept_from_sweep_csv_say_how_they_counted_the_energy(
        tmp_path, monkeypatch):
    """sweep.csv has no energy_recovered_basis: a kept row's is the one its ride would give."""
    args = ["--scenario", "awd-throttle-coast", "--duration", "2", "--vary",
            "plant.study.coast_mode=LOW,HIGH", "--jobs", "1", "--no-progress"]
    assert main(["sweep", *args, "--out", str(tmp_path / "whole")]) == 0
    real = sweep.ride_scenario

    def ride(sc):
        if sc.tree.plant.study.coast_mode == "HIGH":
            raise KeyboardInterrupt
        return real(sc)

    monkeypatch.setattr(sweep, "ride_scenario", ride)
    out = tmp_path / "out"
    assert main(["sweep", *args, "--out", str(out)]) == 130
    monkeypatch.undo()
    assert main(["sweep", "--resume", str(out), "--no-progress"]) == 0
    rows = summary_of(out)["rows"]
    assert rows == summary_of(tmp_path / "whole")["rows"]
    assert {r["energy_recovered_basis"] for r in rows} == {
        "battery input while regenerating (the study plants have no bank)"}


@pytest.mark.parametrize("given", [["--res", "runs/s"], ["--resu=runs/s"]])
def test_resume_with_vary_names_the_folder_given_with_an_abbreviated_option(given, capsys):
    """argparse takes ``--res`` for ``--resume``; the refusal names its folder, not DIR."""
    with pytest.raises(SystemExit) as stop:
        main(["sweep", *given, "--vary", VARY])
    assert stop.value.code == 2
    refusal = capsys.readouterr().err
    assert "--resume takes the sweep from runs/s/summary.json; drop --vary" in refusal
