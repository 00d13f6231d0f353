"""`regen-hil reproduce STUDY`'s exit status: 1 when any row is out of tolerance, 0 when none is.

The study's rows are given (its ``run`` replaced, as a study module offers it to reproduce), so
each kind of row can sit just inside or just outside its tolerance: a published figure (3 %),
the energy balance (<= 0.1 %) and a yes/no check. A real study takes seconds to minutes
(hev, the cheapest, about 9 s of CPU); the bench study's rows are checked in test_studies.
"""

import csv
import json
import re

import pytest

from hil.cli import main
from hil.studies import hev
from hil.studies.common import BALANCE_NOTE, REFERENCE_TOL, Row, balance_row, check


def rows(figure: float, balance_pct: float, holds: bool) -> list[Row]:
    return [Row("hev", "dry, 60 km/h", "stopping distance", 20.0, figure, "m", REFERENCE_TOL),
            balance_row("hev", "dry, 60 km/h", balance_pct),
            check("hev", "dry, 60 km/h", "the wheel never locks", holds),
            Row("hev", "dry, 60 km/h", "peak slip", None, 0.12, "-", 0.0)]  # reported only


@pytest.mark.parametrize("figure, balance_pct, holds, status, failed", [
    (20.0 * 1.029, 0.1, True, 0, []),          # everything just within tolerance
    (20.0 * 0.971, 0.0, True, 0, []),
    (20.0 * 1.031, 0.0, True, 1, ["stopping distance"]),  # 3.1 % over the published figure
    (20.0 * 0.969, 0.0, True, 1, ["stopping distance"]),  # 3.1 % under it
    (20.0, 0.11, True, 1, ["energy_balance_error_pct"]),
    (20.0, 0.0, False, 1, ["the wheel never locks"]),
], ids=["all-ok-high", "all-ok-low", "figure-over", "figure-under", "balance", "check"])
def test_reproduce_exits_1_when_a_row_is_out_of_tolerance(tmp_path, monkeypatch, capsys, figure,
                                                          balance_pct, holds, status, failed):
    monkeypatch.setattr(hev, "run", lambda *a, **k: rows(figure, balance_pct, holds))
    assert main(["reproduce", "hev", "--out", str(tmp_path), "--no-progress"]) == status
    records = json.loads((tmp_path / "reproduce.json").read_text())["rows"]
    assert [r["quantity"] for r in records if not r["ok"]] == failed
    out = capsys.readouterr().out
    fail_lines = [line for line in out.splitlines() if line.rstrip().endswith("FAIL")]
    assert len(fail_lines) == len(failed)
    assert f"4 rows, {len(failed)} out of tolerance" in out
    # the balance's limit is ours, not a study's: no published figure (it showed 0.1)
    balance = next(r for r in records if r["quantity"] == "energy_balance_error_pct")
    assert balance["published"] is None and balance["tolerance"] == 0.1
    line = next(line for line in out.splitlines() if "energy_balance_error_pct" in line)
    assert line.split("energy_balance_error_pct")[1].split()[:3] == ["-", f"{balance_pct:.6g}", "%"]


def test_reproduce_without_a_terminal_says_how_far_it_is_on_plain_lines(tmp_path, monkeypatch,
                                                                       capsys):
    """Its bar (tqdm, disabled without a terminal) left stderr empty for a study's minute and
    more; now each case and study that finishes is a line, as a sweep's cases are."""
    def run(tree=None, progress=None, traces=None):
        for case in ("dry, 60 km/h", "wet, 60 km/h"):
            progress(case)
        return rows(20.0, 0.0, True)

    monkeypatch.setattr(hev, "run", run)
    assert main(["reproduce", "hev", "--out", str(tmp_path)]) == 0  # capsys: no terminal
    assert capsys.readouterr().err.splitlines() == [
        "regen-hil: hev: dry, 60 km/h finished", "regen-hil: hev: wet, 60 km/h finished",
        "regen-hil: 1 of 1 studies finished"]


def test_the_records_say_which_rows_are_judged_how_and_the_table_shows_notes_and_marks(
        tmp_path, monkeypatch, capsys):
    """A row without a published figure carried tolerance 0.0 where the table printed "-"; the
    balance's absolute 0.1 (%) sat in the column of the relative 0.03s with nothing to tell
    them apart; a computed reference (a cycle's length) and an approximate one ("about 15 %",
    shown as "-") looked like published figures, and the notes were in the CSV only; a
    yes/no check was a "published" 1 within 0 % "relative"."""
    given = [Row("hev", "c", "cycle length driven", 11990.4, 11990.0, "m", REFERENCE_TOL,
                 "the cycle's own length", reference="computed"),
             Row("hev", "c", "recovery", 15.0, 5.2, "%", 0.0, "about 15 %",
                 reference="approximate"),
             *rows(20.0, 0.0, True)]
    monkeypatch.setattr(hev, "run", lambda *a, **k: given)
    assert main(["reproduce", "hev", "--out", str(tmp_path), "--no-progress"]) == 0
    records = {r["quantity"]: r
               for r in json.loads((tmp_path / "reproduce.json").read_text())["rows"]}
    assert [(q, r["tolerance"], r["tolerance_kind"], r["reference"], r["ok"])
            for q, r in records.items()] == [
        ("cycle length driven", 0.03, "relative", "computed", True),
        ("recovery", None, None, "approximate", True),
        ("stopping distance", 0.03, "relative", "published", True),
        ("energy_balance_error_pct", 0.1, "absolute", None, True),
        ("the wheel never locks", 0.0, "exact", "check", True),  # a check, not a figure
        ("peak slip", None, None, None, True)]
    csv_lines = (tmp_path / "reproduce.csv").read_text().splitlines()
    assert csv_lines[0].split(",")[9:11] == ["tolerance", "tolerance_kind"]
    assert csv_lines[-1].split(",")[9:11] == ["", ""]  # peak slip: not judged
    by_quantity = {r["quantity"]: r for r in csv.DictReader(csv_lines)}
    assert [by_quantity["the wheel never locks"][k] for k in ("reference", "tolerance_kind")] \
        == ["check", "exact"]
    out = capsys.readouterr().out
    table = out.split("== hev (hev-brake) ==\n", 1)[1].split("\n\n", 1)[0].splitlines()
    cells = {c[1]: c for c in (re.split(r"\s{2,}", line) for line in table[1:7])}
    assert cells["cycle length driven"][2] == "11990.4 c"
    assert cells["recovery"][2:4] == ["~15", "5.2"]
    assert cells["recovery"][-3:] == ["-", "[2]", "ok"]  # tolerance: none, not judged
    assert cells["the wheel never locks"][2:5] == ["1 y/n", "1", "bool"]
    assert cells["the wheel never locks"][-2:] == ["exact", "ok"]
    assert table[7:] == ["  [1] the cycle's own length", "  [2] about 15 %",
                         "  [3] " + BALANCE_NOTE,
                         "  c: computed here (e.g. a cycle's length), not a published figure",
                         "  ~: an approximate published figure, shown, not judged",
                         "  y/n: a yes/no check of what the study states (1 = holds, 0 = does "
                         "not), not a published figure; it must hold"]


def test_reproduce_runs_several_studies_in_the_order_given_each_once(tmp_path, monkeypatch,
                                                                    capsys):
    """`reproduce hev gokart` was refused ("unrecognized arguments"); several studies run in
    the order given, a study named twice once, one table each, and the exit status is all's."""
    from hil.studies import gokart

    ran = []

    def fake(study, figure):
        def run(*a, **k):
            ran.append(study)
            return [Row(study, "c", "figure", 20.0, figure, "m", REFERENCE_TOL)]
        return run

    monkeypatch.setattr(hev, "run", fake("hev", 20.0))
    monkeypatch.setattr(gokart, "run", fake("gokart", 30.0))  # out of tolerance
    status = main(["reproduce", "gokart", "hev-brake", "gokart", "--out", str(tmp_path),
                   "--no-progress"])
    assert status == 1 and ran == ["gokart", "hev"]
    out = capsys.readouterr().out
    assert out.index("== gokart (gokart-regen) ==") < out.index("== hev (hev-brake) ==")
    assert out.count("== gokart") == 1 and "2 rows, 1 out of tolerance" in out
    data = json.loads((tmp_path / "reproduce.json").read_text())
    assert data["studies"] == ["gokart", "hev"] and data["complete"]
    assert main(["reproduce", "hev", "--out", str(tmp_path / "one"), "--no-progress"]) == 0


def test_studies_named_on_both_sides_of_an_option_all_run_in_the_order_given(tmp_path,
                                                                             monkeypatch):
    """`reproduce gokart --out DIR hev` was refused ("unrecognized arguments: hev"): argparse
    ends a list of positionals at the first option; the names after it are more studies."""
    from hil.studies import gokart

    ran = []
    for module, study in ((gokart, "gokart"), (hev, "hev")):
        monkeypatch.setattr(module, "run", lambda *a, _s=study, **k: ran.append(_s) or [
            Row(_s, "c", "figure", 20.0, 20.0, "m", REFERENCE_TOL)])
    assert main(["reproduce", "hev", "--out", str(tmp_path), "gokart", "--no-progress"]) == 0
    assert ran == ["hev", "gokart"]
