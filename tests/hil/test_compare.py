"""`regen-hil compare A B`: two real rides side by side, read back from what it writes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hil.compare import Ride, compare_rows


def cli(*args):
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture
def here(capsys):
    """``here(*args)``: `regen-hil ARGS` in this process (``hil.cli.main``), returned as ``cli``
    returns it (returncode, stdout, stderr); a process of its own is 0.8 s of imports, and what
    compare prints and writes is the same (test_a_stronger_regen_limit_... runs the command)."""
    from hil.cli import main

    def run(*args):
        capsys.readouterr()
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
        printed = capsys.readouterr()
        return subprocess.CompletedProcess(list(args), code, printed.out, printed.err)

    return run


@pytest.fixture(scope="module")
def rides(tmp_path_factory):
    """Two real `sil` rides (in this process: the folders are what compare reads) of the default
    scenario up to its first stop: the braking from 22 s to 25 s, then a second at rest."""
    from hil.cli import main

    root = tmp_path_factory.mktemp("rides")
    for name, extra in (("a", []), ("b", ["--set", "firmware.max_regen_current_a=25"])):
        assert main(["sil", "--duration", "26", "--out", str(root / name), "--no-progress",
                     "--no-plot",
                     *extra]) == 0
    return root


def test_a_stronger_regen_limit_shows_as_more_energy_recovered(rides, tmp_path):
    out = tmp_path / "cmp"
    done = cli("compare", str(rides / "a"), str(rides / "b"), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "--set firmware.max_regen_current_a=25" in done.stdout  # B's ride is described
    result = json.loads((out / "compare.json").read_text())
    rows = {r["key"]: r for r in result["rows"]}
    summaries = [json.loads((rides / n / "summary.json").read_text()) for n in "ab"]
    for key, row in rows.items():  # the values are the rides' own, the change is B - A
        assert (row["a"], row["b"]) == (summaries[0][key], summaries[1][key])
        assert row["change"] == pytest.approx(row["b"] - row["a"])
    recovered = rows["energy_recovered_wh"]
    assert recovered["change"] > 0
    assert recovered["change_pct"] == pytest.approx(100 * recovered["change"] / recovered["a"])
    assert rows["duration_s"]["change"] == 0
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_ride_compared_with_itself_changes_nothing(rides, tmp_path, here):
    done = here("compare", str(rides / "a"), str(rides / "a"), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    rows = result["rows"]
    assert len(rows) > 10 and all(r["change"] == 0 for r in rows)
    # it said nothing of A and B being one folder (a typo for runs/b looks like no change)
    same = f"A and B are the same folder ({rides / 'a'}): every figure is the same ride's"
    assert result["notes"] == [same] and f"note: {same}" in done.stdout
    import shutil

    shutil.copytree(rides / "a", tmp_path / "copy")  # another folder of the same ride: no note
    done = here("compare", str(rides / "a"), str(tmp_path / "copy"), "--out",
               str(tmp_path / "cmp2"))
    assert done.returncode == 0 and "same folder" not in done.stdout, done.stdout


def test_figures_one_ride_lacks_are_shown_without_a_change():
    a = Ride(Path("a"), {"distance_m": 100.0, "faults": 0, "final_soc_pct": 80.0}, None, ())
    b = Ride(Path("b"), {"distance_m": 150.0, "faults": 3}, None, ())
    rows = {r["key"]: r for r in compare_rows(a, b)}
    assert set(rows) == {"distance_m", "faults", "final_soc_pct"}
    assert rows["distance_m"]["change_pct"] == pytest.approx(50.0)
    assert rows["faults"]["change"] == 3 and rows["faults"]["change_pct"] is None  # from 0
    assert rows["final_soc_pct"]["b"] is None and rows["final_soc_pct"]["change"] is None


@pytest.mark.parametrize("summary, message", [
    (None, "no summary.json in it: not a run folder"),
    ('{"distance_m": 1,\n "faults": }\n', "summary.json:2: not valid JSON"),
    ('{"mode": "sil",\n "distance_m": "far"}\n', "summary.json:2: field distance_m: 'far' is "
                                                  "not a number"),
    ("[1, 2]\n", "expected a JSON object"),
    ('{"status": "completed", "cases": 3, "vary": {}, "rows": []}\n',
     "not the summary of a ride (a sweep's)"),
    # split-report's folder was called a sweep's
    ('{"status": "completed", "cases": 6, "rows": []}\n',
     "not the summary of a ride (a split-report's)"),
    ('{"status": "completed", "recording": "bus.log"}\n', "not the summary of a ride (a replay's)"),
])
def test_a_bad_run_folder_is_one_line_and_writes_nothing(rides, tmp_path, here, summary, message):
    bad = tmp_path / "bad"
    bad.mkdir()
    if summary is not None:
        (bad / "summary.json").write_text(summary)
    out = tmp_path / "cmp"
    done = here("compare", str(rides / "a"), str(bad), "--out", str(out))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and message in done.stderr, done.stderr
    assert str(bad) in done.stderr and not out.exists()


def test_a_run_stopped_before_its_first_row_compares_its_figures_without_a_plot(rides, tmp_path,
                                                                               here):
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    summary = json.loads((rides / "a" / "summary.json").read_text())
    (stopped / "summary.json").write_text(json.dumps({**summary, "status": "interrupted"}))
    (stopped / "signals.csv").write_text("")  # killed before the header
    done = here("compare", str(rides / "a"), str(stopped), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["plot"] is None and not (tmp_path / "cmp" / "compare.png").exists()
    assert "interrupted" in result["b"]["ride"]


def test_a_signals_csv_with_a_header_and_no_rows_is_said_to_cost_the_plot(rides, tmp_path,
                                                                          here):
    """A header and no row (a node killed before its first sample) drew compare.png with A's
    curves alone, B's missing from every panel, and no note saying why."""
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    (stopped / "summary.json").write_text((rides / "b" / "summary.json").read_text())
    header = (rides / "b" / "signals.csv").read_text().splitlines(keepends=True)[0]
    (stopped / "signals.csv").write_text(header)
    done = here("compare", str(rides / "a"), str(stopped), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    line = f"compare.png not written: B's {stopped / 'signals.csv'} has no rows"
    assert result["notes"] == [line] and f"note: {line}" in done.stdout.splitlines()
    assert result["plot"] is None and not (tmp_path / "cmp" / "compare.png").exists()


def test_a_last_row_cut_short_is_left_out_of_the_plot(rides, tmp_path, here):
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "summary.json").write_text((rides / "b" / "summary.json").read_text())
    lines = (rides / "b" / "signals.csv").read_text().splitlines()
    (cut / "signals.csv").write_text("\n".join(lines + [lines[-1][:7]]) + "\n")
    done = here("compare", str(rides / "a"), str(cut), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 0, done.stderr
    assert "not written" not in done.stdout and (tmp_path / "cmp" / "compare.png").is_file()


def test_a_signals_file_that_is_not_text_is_one_line(rides, tmp_path, here):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "summary.json").write_text((rides / "a" / "summary.json").read_text())
    (bad / "signals.csv").write_bytes(b"t_s,speed_mps\n\xff\xfe\x00\n")
    done = here("compare", str(rides / "a"), str(bad), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert f"{bad / 'signals.csv'}:2: not UTF-8 text: byte 0xff at column 1" in done.stderr
    assert not (tmp_path / "cmp").exists()


def test_a_missing_folder_is_named(tmp_path, here):
    done = here("compare", str(tmp_path / "nope"), str(tmp_path / "nope2"))
    assert done.returncode == 2 and done.stderr.strip() == (
        f"regen-hil: error: no such run folder: {tmp_path / 'nope'}")


def test_a_file_given_as_a_run_folder_is_named_as_a_file(rides, tmp_path, here):
    """A run's summary.json (or signals.csv) in the folder's place was "no such run folder",
    as if it did not exist."""
    given = rides / "b" / "summary.json"
    done = here("compare", str(rides / "a"), str(given), "--out", str(tmp_path / "cmp"))
    assert done.returncode == 2 and done.stderr.strip() == (
        f"regen-hil: error: {given}: is a file, not a run folder: give the folder run or sil "
        f"wrote ({rides / 'b'}?)")
    assert not (tmp_path / "cmp").exists()


def folder(root, name, summary_text, signals="t_s,speed_mps\n0,1\n0.01,2\n"):
    """A small run folder, written on the spot (compare reads figures and signals, no ride)."""
    path = root / name
    path.mkdir()
    (path / "summary.json").write_text(summary_text)
    (path / "signals.csv").write_text(signals)
    return path


SUMMARY = '{\n  "mode": "sil",\n  "distance_m": 10.0,\n  "faults": 0\n}\n'


@pytest.mark.parametrize("summary, signals, message", [
    (SUMMARY, "t_s,speed_mps\n0,1\n0.01,fast\n0.02,3\n",
     "signals.csv:3: field speed_mps: 'fast' is not a number"),
    (SUMMARY, "t_s,speed_mps\n0,1\n0.01\n0.02,3\n", "signals.csv:3: 1 fields, the header has 2"),
    ('{\n  "mode": "sil",\n  "distance_m": 10.0,\n  "distance_m": 12.0\n}\n', None,
     "summary.json:4: field distance_m: the key is given twice"),
])
def test_a_bad_cell_or_a_key_given_twice_is_one_line_naming_file_line_and_field(
        tmp_path, capsys, summary, signals, message):
    from hil.cli import main

    a = folder(tmp_path, "a", SUMMARY)
    b = folder(tmp_path, "b", summary, *([signals] if signals else []))
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{b}/{message}" in err, err
    assert not out.exists()


def test_a_figure_that_is_nan_or_infinity_is_null_in_compare_json(tmp_path, capsys, monkeypatch):
    from hil.cli import main

    monkeypatch.setattr("hil.compare.write_plot", lambda *args, **kwargs: None)
    a = folder(tmp_path, "a", SUMMARY)
    b = folder(tmp_path, "b", '{"mode": "sil", "distance_m": NaN, "faults": Infinity}')
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    table = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()
             if line.startswith(("distance_m", "faults"))}
    assert table["distance_m"][2:] == ["10", "-", "-", "-"] and table["faults"][1:] == ["0", "-",
                                                                                      "-", "-"]
    text = (out / "compare.json").read_text()
    rows = {r["key"]: r for r in json.loads(text, parse_constant=pytest.fail)["rows"]}
    assert rows["distance_m"]["b"] is None and rows["faults"]["change"] is None


def test_rides_that_count_recovered_energy_differently_are_told_apart(rides, tmp_path, capsys):
    """A folder from before recovered energy was counted at the bus has no basis key: the
    comparison says so instead of showing the change as the firmware's. (In this process: the
    note is in what compare prints; test_a_stronger_regen_limit_... runs the command itself.)"""
    import shutil

    from hil.cli import main

    old = tmp_path / "old"
    shutil.copytree(rides / "a", old)
    summary = json.loads((old / "summary.json").read_text())
    assert summary.pop("energy_recovered_basis") == "motor regeneration onto the DC bus"
    (old / "summary.json").write_text(json.dumps(summary))
    capsys.readouterr()
    assert main(["compare", str(old), str(rides / "b"), "--out", str(tmp_path / "cmp")]) == 0
    assert "note: energy_recovered_wh is counted differently" in capsys.readouterr().out
    assert main(["compare", str(rides / "a"), str(rides / "b"), "--out",
                 str(tmp_path / "cmp2")]) == 0
    assert "counted differently" not in capsys.readouterr().out


def test_rides_of_two_scenario_files_of_one_name_are_told_apart():
    """A scenario file may be named as a built-in is: a file is described with its path (its
    [set] is in it), a built-in by its name alone."""
    from hil.compare import _describe

    def ride(**summary):
        return Ride(Path("x"), {"vehicle": "m365-bench", "mode": "sil", "seed": 1,
                                "status": "completed", **summary}, None, [], None)

    builtin = _describe(ride(scenario="m365-urban", scenario_ref="m365-urban"))
    mine = _describe(ride(scenario="m365-urban", scenario_ref="/home/me/strong.toml"))
    assert builtin.startswith("m365-urban on m365-bench, sil")
    assert mine.startswith("m365-urban (/home/me/strong.toml) on m365-bench") and mine != builtin


def test_the_change_of_a_negative_figure_is_a_percentage_of_its_size_with_its_sign_printed():
    """B - A as a percentage of |A|: a negative figure (a net energy flow, a signed current)
    that moves towards zero is a rise, +50 %; the table prints the sign of either change."""
    from hil.compare import format_table

    a = Ride(Path("a"), {"energy_balance_error_pct": -2.0, "distance_m": 100.0}, None, ())
    b = Ride(Path("b"), {"energy_balance_error_pct": -1.0, "distance_m": 50.0}, None, ())
    rows = {r["key"]: r for r in compare_rows(a, b)}
    assert rows["energy_balance_error_pct"]["change"] == 1.0
    assert rows["energy_balance_error_pct"]["change_pct"] == pytest.approx(50.0)
    assert rows["distance_m"]["change_pct"] == pytest.approx(-50.0)
    result = {"a": {"folder": "a", "ride": "A"}, "b": {"folder": "b", "ride": "B"},
              "rows": compare_rows(a, b)}
    table = {line.split()[0]: line.split() for line in format_table(result, Path("cmp"))
             .splitlines() if line.startswith(("distance_m", "energy_balance"))}
    assert table["energy_balance_error_pct"][-2:] == ["+50.0", "%"]
    assert table["distance_m"][-2:] == ["-50.0", "%"]


FULL = "t_s,speed_mps,motor_current_a,battery_current_a,supercap_voltage_v,soc_pct\n" \
       "0,1,2,3,40,90\n0.01,2,3,4,40.1,89.9\n"


def test_a_ride_lacking_a_signal_is_plotted_with_the_panels_both_have(tmp_path, capsys,
                                                                      monkeypatch):
    """A study ride's signals.csv may lack a column (no bank, no SOC): compare.png shows the
    signals both rides have, instead of giving up on the plot. (The drawing is stubbed: it
    takes a second; test_a_stronger_regen_limit_... draws a real one.)"""
    from hil.cli import main

    drawn = []

    def draw(a, b, panels, png):
        for ride in (a, b):  # what write_plot reads: each panel's column of each ride
            for name, _label, _scale in panels:
                ride.col(name)
        drawn.append([p[0] for p in panels])
        png.write_bytes(b"png")

    monkeypatch.setattr("hil.compare.write_plot", draw)
    a = folder(tmp_path, "a", SUMMARY, FULL)
    b = folder(tmp_path, "b", SUMMARY, "t_s,speed_mps,motor_current_a,battery_current_a,"
                                       "supercap_voltage_v\n0,1,2,3,40\n0.01,2,3,4,40\n")
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    result = json.loads((out / "compare.json").read_text())
    assert result["plot"] == "compare.png" and "plot_error" not in result, result
    assert drawn == [["speed_mps", "motor_current_a", "battery_current_a", "supercap_voltage_v"]]
    assert "not written" not in printed and "compare.png)" in printed


def test_a_signals_csv_without_a_time_column_is_one_line_naming_it(tmp_path, capsys):
    from hil.cli import main

    a = folder(tmp_path, "a", SUMMARY)
    b = folder(tmp_path, "b", SUMMARY, "time,speed_mps\n0,1\n0.01,2\n")
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{b}/signals.csv:1: no t_s column in the header" in err, err
    assert not out.exists()


def test_two_study_rides_compare_their_battery_current_and_speeds(tmp_path):
    """A study ride's summary gives the battery current's peak and RMS and its top and end
    speed: compare shows them (it left them out)."""
    from hil.cli import main
    from hil.compare import read_ride

    for name, mode in (("low", "LOW"), ("high", "HIGH")):
        assert main(["sil", "--scenario", "awd-throttle-coast", "--duration", "30", "--out",
                     str(tmp_path / name), "--set", f"plant.study.coast_mode={mode}",
                     "--no-progress", "--no-plot"]) == 0
    a, b = read_ride(tmp_path / "low"), read_ride(tmp_path / "high")
    rows = {r["key"]: r for r in compare_rows(a, b)}
    for key in ("battery_peak_a", "battery_rms_a", "max_speed_mps", "final_speed_mps"):
        assert rows[key]["a"] == a.summary[key] and rows[key]["b"] == b.summary[key], key
    assert rows["final_speed_mps"]["change"] < 0  # HIGH coasts down harder


def test_two_study_rides_of_same_named_scenario_files_are_told_apart(tmp_path, here):
    """A study ride's summary.json had no scenario_ref (a scooter ride's has): two scenario
    files of one name in two folders compared as the same scenario, with no note."""
    for folder_name, throttle in (("a", 0.5), ("b", 0.8)):
        (tmp_path / folder_name).mkdir()
        (tmp_path / folder_name / "ride.toml").write_text(
            f'name = "ride"\nvehicle = "ev-speed-pi"\n[[phase]]\nduration_s = 0.5\n'
            f"throttle = {throttle}\n")
        assert here("sil", "--scenario", str(tmp_path / folder_name / "ride.toml"), "--out",
                    str(tmp_path / f"o{folder_name}"), "--no-progress", "--no-plot"
                    ).returncode == 0
    summary = json.loads((tmp_path / "oa" / "summary.json").read_text())
    assert summary["scenario_ref"] == str((tmp_path / "a" / "ride.toml").resolve())
    res = here("compare", str(tmp_path / "oa"), str(tmp_path / "ob"), "--out",
               str(tmp_path / "cmp"))
    assert res.returncode == 0, res.stderr
    assert (f"the rides differ in scenario: A {tmp_path / 'a' / 'ride.toml'}, "
            f"B {tmp_path / 'b' / 'ride.toml'}") in res.stdout + res.stderr


@pytest.mark.parametrize("bank_b, shown", [("0", False), ("40", True)])
def test_the_bank_panel_is_left_out_where_neither_ride_has_a_bank(tmp_path, capsys, monkeypatch,
                                                                   bank_b, shown):
    """Two go-kart rides (no bank: its voltage 0 throughout) drew an empty bank-voltage panel;
    one ride with a bank keeps it."""
    from hil.cli import main

    drawn = []
    monkeypatch.setattr("hil.compare.write_plot",
                        lambda a, b, panels, png: drawn.append([p[0] for p in panels]))
    head = "t_s,speed_mps,motor_current_a,battery_current_a,supercap_voltage_v,soc_pct\n"
    a = folder(tmp_path, "a", SUMMARY, head + "0,1,2,3,0,95\n0.01,2,3,4,0,95\n")
    b = folder(tmp_path, "b", SUMMARY, head + f"0,1,2,3,{bank_b},95\n0.01,2,3,4,{bank_b},95\n")
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 0
    assert ("supercap_voltage_v" in drawn[0]) == shown
    assert drawn[0][-1] == "soc_pct" and len(drawn[0]) == 4 + shown


def test_a_ride_without_signals_csv_is_said_to_cost_the_plot(rides, tmp_path, capsys):
    """compare.png was skipped without a word (exit 0, compare.json only)."""
    import shutil

    from hil.cli import main

    bare = tmp_path / "bare"
    shutil.copytree(rides / "b", bare)
    (bare / "signals.csv").unlink()
    capsys.readouterr()
    assert main(["compare", str(rides / "a"), str(bare), "--out", str(tmp_path / "cmp")]) == 0
    line = f"compare.png not written: B's {bare / 'signals.csv'} is missing"
    assert f"note: {line}" in capsys.readouterr().out.splitlines()
    assert json.loads((tmp_path / "cmp" / "compare.json").read_text())["notes"] == [line]


@pytest.mark.parametrize("tail", ["half", "last cell"])
def test_a_signals_csv_cut_short_is_said_with_where_its_curves_stop(rides, tmp_path, capsys,
                                                                   tail):
    """`head -c` of a signals.csv plotted B's curves to 8.9 s of a 40 s ride, nothing said."""
    from hil.cli import main

    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "summary.json").write_text((rides / "b" / "summary.json").read_text())
    lines = (rides / "b" / "signals.csv").read_text().splitlines()[:501]  # to 4.99 s
    last = lines[-1][:lines[-1].index(",") + 3] if tail == "half" else lines[-1][:-1]
    (cut / "signals.csv").write_text("\n".join(lines[:-1] + [last]))
    capsys.readouterr()
    assert main(["compare", str(rides / "a"), str(cut), "--out", str(tmp_path / "cmp")]) == 0
    out = capsys.readouterr().out
    notes = json.loads((tmp_path / "cmp" / "compare.json").read_text())["notes"]
    assert len(notes) == 1 and f"note: {notes[0]}" in out.splitlines()
    path = cut / "signals.csv"
    if tail == "half":
        assert notes[0].startswith(f"{path} is cut short: its last line, 501, has 2 of ")
        assert notes[0].endswith("read up to line 500: its curves stop at 5.0 s of the "
                                 "ride's 26 s")
    else:
        assert notes[0] == (f"{path} is cut short: its last line, 501, has no end of line "
                            "(its last cell may be cut): its curves stop at 5.0 s of the "
                            "ride's 26 s")


def test_a_signals_csv_cut_at_a_lines_end_is_said_with_where_its_curves_stop(rides, tmp_path,
                                                                           capsys):
    """`head -n 500` of a signals.csv: whole rows, so nothing read as cut, and B's curves
    stopped at 5 s of a 26 s ride without a word. A whole ride's file is not flagged (the
    ride compared with itself has no note: an empty `notes`, which compare.json left out)."""
    from hil.cli import main

    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "summary.json").write_text((rides / "b" / "summary.json").read_text())
    lines = (rides / "b" / "signals.csv").read_text().splitlines(keepends=True)[:501]
    (cut / "signals.csv").write_text("".join(lines))
    capsys.readouterr()
    assert main(["compare", str(rides / "a"), str(cut), "--out", str(tmp_path / "cmp")]) == 0
    notes = json.loads((tmp_path / "cmp" / "compare.json").read_text())["notes"]
    assert notes == [f"{cut / 'signals.csv'} ends early: its curves stop at 5.0 s of the ride's "
                     "26 s (rows missing at its end: cut short?)"]
    assert f"note: {notes[0]}" in capsys.readouterr().out.splitlines()
    assert main(["compare", str(rides / "b"), str(rides / "b"), "--out",
                 str(tmp_path / "same")]) == 0
    assert json.loads((tmp_path / "same" / "compare.json").read_text())["notes"] == [
        f"A and B are the same folder ({rides / 'b'}): every figure is the same ride's"]


def test_rides_of_another_length_scenario_vehicle_or_seed_are_said_to_differ(tmp_path, capsys):
    """sil --duration 40 against --duration 30 showed -59.5 % battery energy as if it were
    the change's."""
    from hil.cli import main

    base = {"mode": "sil", "scenario": "m365-urban", "scenario_ref": "m365-urban",
            "vehicle": "m365-bench", "vehicle_ref": "m365-bench", "seed": 1,
            "duration_s": 40.0, "distance_m": 10.0}
    rows = "t_s,speed_mps\n0,1\n{0:g},2\n{1:g},2\n"  # to the ride's end: whole files
    a = folder(tmp_path, "a", json.dumps(base), rows.format(39.99, 40))
    b = folder(tmp_path, "b", json.dumps({**base, "duration_s": 30.0}), rows.format(29.99, 30))
    c = folder(tmp_path, "c", json.dumps({**base, "scenario": "m365-urban-nobank",
                                          "scenario_ref": "m365-urban-nobank",
                                          "vehicle": "m365", "vehicle_ref": "m365", "seed": 2}),
               rows.format(39.99, 40))
    capsys.readouterr()
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "ab")]) == 0
    assert "note: the rides differ in length: A 40 s, B 30 s" in capsys.readouterr().out
    assert main(["compare", str(a), str(c), "--out", str(tmp_path / "ac")]) == 0
    notes = json.loads((tmp_path / "ac" / "compare.json").read_text())["notes"]
    assert [n.split(" (")[0] for n in notes] == [
        "the rides differ in scenario: A m365-urban, B m365-urban-nobank",
        "the rides differ in vehicle: A m365-bench, B m365", "the rides differ in seed: A 1, B 2"]
    assert main(["compare", str(a), str(a), "--out", str(tmp_path / "aa")]) == 0
    assert json.loads((tmp_path / "aa" / "compare.json").read_text())["notes"] == [
        f"A and B are the same folder ({a}): every figure is the same ride's"]


def test_a_ride_without_a_bank_has_no_bank_figures_not_zeros(tmp_path, capsys):
    """A bankless ride's summary holds its bank figures as 0 (bank_enabled false): shown as 0
    and -100 % against a bank ride, where a figure one ride lacks is `-`."""
    from hil.cli import main

    bank = {"mode": "sil", "distance_m": 10.0, "energy_supercap_in_wh": 0.5,
            "energy_supercap_out_wh": 0.4, "max_supercap_voltage_v": 39.7}
    a = folder(tmp_path, "a", json.dumps({**bank, "bank_enabled": True}))
    b = folder(tmp_path, "b", json.dumps({**bank, "bank_enabled": False,
                                          "energy_supercap_in_wh": 0.0,
                                          "energy_supercap_out_wh": 0.0,
                                          "max_supercap_voltage_v": 0.0}))
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 0
    rows = {r["key"]: r for r in json.loads((tmp_path / "cmp" / "compare.json").read_text())[
        "rows"]}
    for key in ("energy_supercap_in_wh", "energy_supercap_out_wh", "max_supercap_voltage_v"):
        assert rows[key]["a"] == bank[key] and rows[key]["b"] is None, key
        assert rows[key]["change"] is None and rows[key]["change_pct"] is None
    line = next(x for x in capsys.readouterr().out.splitlines()
                if x.startswith("max_supercap_voltage_v"))
    assert line.split()[-3:] == ["-", "-", "-"]


def test_a_plot_that_fails_on_a_bug_names_the_exceptions_type(tmp_path, capsys, monkeypatch):
    """The note said "compare.png not written: bad panel", with nothing to say it was a bug."""
    from hil.cli import main

    def draw(a, b, panels, png):
        raise ValueError("bad panel")

    monkeypatch.setattr("hil.compare.write_plot", draw)
    a, b = folder(tmp_path, "a", SUMMARY), folder(tmp_path, "b", SUMMARY)
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 0
    assert json.loads((out / "compare.json").read_text())["plot_error"] == "ValueError: bad panel"
    assert "compare.png not written: ValueError: bad panel" in capsys.readouterr().out


def test_each_input_message_that_timed_out_in_either_ride_is_a_row_after_the_fault_steps():
    """A WHEEL_SPEED cut in B: compare showed only the fault steps moving, not which input it
    was; a summary from before input_timeouts has none ("-"), one without the message 0."""
    a = Ride(Path("a"), {"faults": 0, "frames_lost": 0, "input_timeouts": {}}, None, ())
    b = Ride(Path("b"), {"faults": 9, "frames_lost": 0, "input_timeouts": {
        "WHEEL_SPEED": {"count": 2, "first_t_s": 0.604, "longest_gap_s": 0.012},
        "SENSOR_ADC": {"count": 1, "first_t_s": 1.0, "longest_gap_s": 0.006}}}, None, ())
    rows = compare_rows(a, b)
    keys = [r["key"] for r in rows]
    assert keys == ["faults", "input_timeouts.WHEEL_SPEED", "input_timeouts.SENSOR_ADC",
                    "frames_lost"]
    assert (rows[1]["a"], rows[1]["b"], rows[1]["change"]) == (0, 2, 2)
    assert rows[1]["meaning"] == "times WHEEL_SPEED timed out"
    old = Ride(Path("old"), {"faults": 0}, None, ())
    assert [(r["a"], r["b"]) for r in compare_rows(old, b)[1:3]] == [(None, 2), (None, 1)]


def test_each_input_message_either_rides_firmware_never_heard_is_a_row_after_the_timeouts():
    """RIDER_INPUT never heard in B (its firmware never armed): compare showed fault steps 0
    in both, as if nothing differed; a summary from before inputs_never_heard has none ("-"),
    one without the message 0."""
    a = Ride(Path("a"), {"faults": 0, "frames_lost": 0, "input_timeouts": {},
                         "inputs_never_heard": []}, None, ())
    b = Ride(Path("b"), {"faults": 0, "frames_lost": 0, "input_timeouts": {
        "WHEEL_SPEED": {"count": 1, "first_t_s": 0.604, "longest_gap_s": 0.012}},
        "inputs_never_heard": ["RIDER_INPUT"]}, None, ())
    rows = compare_rows(a, b)
    assert [r["key"] for r in rows] == ["faults", "input_timeouts.WHEEL_SPEED",
                                        "inputs_never_heard.RIDER_INPUT", "frames_lost"]
    assert (rows[2]["a"], rows[2]["b"], rows[2]["change"]) == (0, 1, 1)
    assert rows[2]["meaning"] == "RIDER_INPUT never heard (1: never)"
    old = Ride(Path("old"), {"faults": 0}, None, ())
    assert [(r["a"], r["b"]) for r in compare_rows(old, b)[2:3]] == [(None, 1)]
    assert [r["key"] for r in compare_rows(a, a)] == ["faults", "frames_lost"]


@pytest.mark.parametrize("field, value, named", [
    ("input_timeouts", '{"WHEEL_SPEED": {"count": "two"}}', "input_timeouts.WHEEL_SPEED"),
    ("inputs_never_heard", '"RIDER_INPUT"', "inputs_never_heard"),  # no list of names
])
def test_a_malformed_input_timeouts_or_never_heard_list_is_one_line_naming_its_line(
        tmp_path, capsys, field, value, named):
    from hil.cli import main

    a = folder(tmp_path, "a", SUMMARY)
    b = folder(tmp_path, "b", '{\n  "mode": "sil",\n  "faults": 3,\n  "' + field + '": '
               + value + '\n}\n')
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{b}/summary.json:4: field {named}" in err
    assert not out.exists()
