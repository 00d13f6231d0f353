"""The split report: one row per strategy against the no-bank ride."""

import signal
import subprocess
import sys

import pytest

from hil.split_report import format_table, split_report


def test_split_report_rows_and_the_bank_cuts_rms_current() -> None:
    report = split_report(6.0, modes=("passive", "soe_target"), jobs=1)
    assert report.status == "completed"
    rows = report.rows
    assert [(r.case, r.coupling) for r in rows] == [
        ("no bank", "none"), ("passive", "passive"), ("soe_target", "dcdc")]
    assert all(r.faults == 0 for r in rows)
    base = rows[0]
    assert 0.0 < base.rms_a < base.peak_a
    assert base.peak_cut_pct == base.rms_cut_pct == 0.0
    for r in rows[1:]:  # each cut is the row's own reduction against the no-bank ride
        assert r.peak_cut_pct == pytest.approx(100.0 * (base.peak_a - r.peak_a) / base.peak_a)
        assert r.rms_cut_pct == pytest.approx(100.0 * (base.rms_a - r.rms_a) / base.rms_a)
    assert rows[2].rms_a < rows[0].rms_a and rows[2].rms_cut_pct > 0.0
    table = format_table(rows).splitlines()
    assert len(table) == 1 + len(rows)
    for line, r in zip(table[1:], rows):  # strategy, coupling, peak, RMS, cuts, faults
        cells = line.replace("no bank", "no-bank").split()
        assert cells[1] == r.coupling and int(cells[6]) == r.faults
        assert [float(c.rstrip("%")) for c in cells[2:6]] == pytest.approx(
            [r.peak_a, r.rms_a, r.peak_cut_pct, r.rms_cut_pct], abs=0.051)


def test_a_vehicle_without_a_bank_gets_one_for_the_strategies() -> None:
    """m365-urban-nobank: the strategy rows ride with the bank switched on (they were the
    no-bank ride again, every step a fault for the DC/DC ones)."""
    rows = split_report(6.0, "m365-urban-nobank", modes=("soe_target",), jobs=1).rows
    assert all(r.faults == 0 for r in rows)
    assert rows[1].rms_a < rows[0].rms_a


@pytest.mark.parametrize("argv, fragment", [
    (["--scenario", "nope", "--duration", "2"], "unknown scenario 'nope'"),
    (["--duration", "0"], "--duration 0.0: duration must be a positive number"),
    (["--duration", "nan"], "duration must be a positive number"),
    (["--scenario", "hev-coast-brake", "--duration", "2"], "only 'scooter' layouts ride in "
                                                          "split-report (its cases switch the "
                                                          "scooter's ionistor bank"),
    (["--set", "firmware.split_mode=dcdc"], "--set firmware.split_mode=dcdc: split-report sets "
                                            "firmware.split_mode in its cases"),
    (["--set", "firmware.lowpass_tau_s=-1"], "--set firmware.lowpass_tau_s=-1"),
    (["--jobs", "0"], "--jobs 0: must be 1 or more"),
    # the study vehicle came from --vehicle: the error blamed the default scenario's file
    (["--vehicle", "ev-speed-pi", "--duration", "1"], "error: --vehicle ev-speed-pi: vehicle "
                                                      "'ev-speed-pi' has plant.layout"),
])
def test_bad_input_is_one_line_exit_2_before_any_ride(argv, fragment, capsys, tmp_path) -> None:
    from hil.cli import main

    out = tmp_path / "out"
    assert main(["split-report", *argv, "--no-progress", "--out", str(out)]) == 2
    assert not out.exists()
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and "sweep case" not in err[0], err
    assert captured.out == ""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stopped_split_report_prints_the_rides_that_finished(signum):
    """It printed "regen-hil: interrupted" alone, every finished ride lost."""
    proc = subprocess.Popen([sys.executable, "-m", "hil", "split-report", "--duration", "4"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = proc.stderr.readline()  # no terminal: a plain line per finished ride
    assert first.startswith("regen-hil: 1 of ") and "cases finished" in first, first
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signum, err
    table = out.strip().splitlines()
    assert table[0].startswith("strategy") and 2 <= len(table) < 7, out
    finished = int(err.split(" rides finished")[0].rsplit(" of ", 1)[0].rsplit(" ", 1)[1])
    assert "split-report interrupted" in err and finished == len(table) - 1, (out, err)
    assert "Traceback" not in err


def test_set_seed_vehicle_and_out_ride_every_case_and_write_a_sweeps_files(tmp_path, capsys):
    """split-report had no --set, --vehicle, --seed, --jobs or --out: another bank size or
    low-pass constant could not be tried, nor the table kept."""
    import csv
    import json

    from hil.cli import main

    quick = split_report(3.0, modes=("lowpass",), overrides=("firmware.lowpass_tau_s=0.5",),
                         jobs=1)
    slow = split_report(3.0, modes=("lowpass",), jobs=1)
    assert quick.rows[0] == slow.rows[0]  # no bank: the low-pass is not ridden
    assert quick.rows[1].rms_a != slow.rows[1].rms_a
    out = tmp_path / "out"
    assert main(["split-report", "--duration", "3", "--set", "firmware.lowpass_tau_s=0.5",
                 "--seed", "4", "--vehicle", "m365-bench", "--jobs", "2", "--out", str(out),
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[-1] == f"wrote {out}/ (split.csv, summary.json)"
    with (out / "split.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["strategy"] for r in sorted(rows, key=lambda r: int(r["case"]))] == [
        "no bank", "passive", "switched", "dcdc", "lowpass", "soe_target"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["seed"] == 4
    assert summary["set"] == ["firmware.lowpass_tau_s=0.5"] and summary["finished"] == 6
    assert summary["vehicle"] == "m365-bench"
    by_case = {r["case"]: r for r in summary["rows"]}
    for r in rows:  # split.csv's figures are summary.json's, which the table prints
        assert float(r["battery_rms_a"]) == by_case[int(r["case"])]["battery_rms_a"]
    table = {line.split()[0]: line for line in printed[1:7]}
    lowpass = by_case[4]
    assert lowpass["strategy"] == "lowpass"
    assert f"{lowpass['battery_rms_a']:8.2f}" in table["lowpass"]
    # the first 3 s stand still: no cut against the no-bank ride's 0 A (it printed 0.0 %)
    assert lowpass["rms_cut_pct"] is None and table["lowpass"].split()[-3:-1] == ["-", "-"]


@pytest.mark.parametrize("out", [False, True], ids=["printed", "kept in --out"])
def test_a_ride_that_hits_a_bug_keeps_its_traceback(out, tmp_path, monkeypatch, capsys) -> None:
    """A bug in a ride was one line, `ZeroDivisionError: division by zero`, and nothing else."""
    from hil import sweep
    from hil.cli import main

    def ride(sc):
        return 1 / 0

    monkeypatch.setattr(sweep, "ride_scenario", ride)
    folder = tmp_path / "split"
    assert main(["split-report", "--duration", "1", "--jobs", "1", "--no-progress",
                 *(["--out", str(folder)] if out else [])]) == 1
    err = capsys.readouterr().err
    line = ("regen-hil: split-report: a ride failed: ZeroDivisionError: division by zero"
            + (f" (traceback in {folder / 'case-0-traceback.txt'})" if out else ""))
    assert err.splitlines()[-1] == line
    traceback = (folder / "case-0-traceback.txt").read_text() if out else err
    assert traceback.startswith("Traceback (most recent call last):\n")
    assert "return 1 / 0" in traceback


@pytest.mark.parametrize("taken, status", [([], 130), ([signal.SIGTERM], 143)])
def test_python_m_split_report_exits_as_the_command_does_when_interrupted(
        monkeypatch, capsys, taken, status) -> None:
    """`python -m hil.split_report` returned 1 for an interrupted report, `regen-hil
    split-report` 128 + the signal: one exit status for both."""
    import hil.split_report as module
    from hil import interrupts

    monkeypatch.setattr(interrupts, "taken", list(taken))
    monkeypatch.setattr(module, "split_report",
                        lambda *a, **k: module.SplitReport([], "interrupted"))
    assert module.main(["--duration", "1"]) == status


def test_the_help_example_rides_its_bank_set_in_the_bank_cases_only(tmp_path, capsys):
    """`--set plant.bank.cell_capacitance_f=80` (split-report's own --help example, README's
    larger bank) was refused, exit 2: the no-bank case rode the bank's --set with the bank
    switched off, which the unread-parameter check refuses. The no-bank case rides without
    the bank; the bank cases ride the larger bank."""
    import json
    import shlex

    from hil.cli import main

    with pytest.raises(SystemExit):
        main(["split-report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    example = shlex.split(text.split("examples: ", 1)[1])
    assert example[:2] == ["regen-hil", "split-report"]
    argv = example[1:]
    argv[argv.index("--duration") + 1] = "2"
    argv[argv.index("--out") + 1] = str(tmp_path / "split")
    assert main([*argv, "--jobs", "1", "--no-progress"]) == 0, capsys.readouterr().err
    rows = {r["strategy"]: r for r in
            json.loads((tmp_path / "split" / "summary.json").read_text())["rows"]}
    # (lowpass_tau_s: the lowpass ride's alone)
    plain = split_report(2.0, modes=("passive",), jobs=1)
    assert rows["no bank"]["battery_rms_a"] == plain.rows[0].rms_a  # the bank's set unread
    assert rows["passive"]["battery_rms_a"] != plain.rows[1].rms_a  # the larger bank ridden


def test_no_cut_is_given_against_a_no_bank_current_below_the_sensors_resolution(tmp_path):
    """m365 stands for its first 2 s: the no-bank ride draws 0 A, and every cut read 0.0 %
    (``peak_cut_pct`` 0.0) where there is nothing to cut. Below one count of the battery
    current sensor the cut is null, printed `-`."""
    import json

    from hil.split_report import current_resolution_a
    from hil.params import default_tree

    assert current_resolution_a(default_tree().firmware) == pytest.approx(3.0 / 66.0)
    report = split_report(2.0, vehicle="m365", modes=("soe_target",), out_dir=tmp_path,
                          jobs=1)
    base, bank = report.rows
    assert base.peak_a < 3.0 / 66.0 and base.rms_a < 3.0 / 66.0
    assert bank.rms_a > 3.0 / 66.0  # the bank case draws a current: a 0 % cut was wrong
    assert [r.peak_cut_pct for r in report.rows] == [r.rms_cut_pct for r in report.rows] == [
        None, None]
    for line in format_table(report.rows).splitlines()[1:]:
        assert line.split()[-3:-1] == ["-", "-"], line
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    assert [(r["peak_cut_pct"], r["rms_cut_pct"]) for r in rows] == [(None, None)] * 2


def test_a_strategys_own_set_rides_in_the_cases_of_the_strategies_that_read_it() -> None:
    """A split strategy's own parameter is read by it alone, and refused as unread elsewhere:
    `--set firmware.dcdc_assist_threshold_a=1` (switched's, dcdc's and soe_target's) rides in
    the switched case and not in the no-bank, passive and lowpass ones, which would refuse it.
    One that none of the report's strategies reads is refused, as a sweep refuses it."""
    from hil.errors import UserError

    report = split_report(2.0, modes=("passive", "switched", "lowpass"), jobs=1,
                          overrides=("firmware.dcdc_assist_threshold_a=1",))
    assert [r.case for r in report.rows] == ["no bank", "passive", "switched", "lowpass"]
    with pytest.raises(UserError, match=r"^--set firmware.lowpass_tau_s=1: firmware.lowpass_tau_"
                                        r"s: read only with firmware.split_mode = 'lowpass'; "
                                        r"this ride's strategy is 'passive'"):
        split_report(2.0, modes=("passive", "switched"), overrides=("firmware.lowpass_tau_s=1",))


def test_summary_json_gives_the_cuts_a_unit_and_meaning_as_every_other_figure(tmp_path):
    """summary.json's metrics had every sweep figure's unit and meaning but the two it adds,
    peak_cut_pct and rms_cut_pct, so a reader of the rows' units found none for the cuts."""
    import json

    split_report(2.0, vehicle="m365", modes=("passive",), out_dir=tmp_path, jobs=1)
    summary = json.loads((tmp_path / "summary.json").read_text())
    keys = set(summary["rows"][0]) - {"case", "strategy", "coupling", "mismatch_notes",
                                      "energy_recovered_basis"}
    assert keys == set(summary["metrics"])
    assert summary["metrics"]["peak_cut_pct"]["unit"] == "%"
    assert summary["metrics"]["rms_cut_pct"]["unit"] == "%"
