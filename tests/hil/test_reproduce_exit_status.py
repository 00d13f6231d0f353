"""`regen-hil reproduce STUDY`'s exit status: 1 when any row is out of tolerance, 0 when none is.

The study's rows are given (its ``run`` replaced, as a study module offers it to reproduce), so
each kind of row can sit just inside or just outside its tolerance: a published figure (3 %),
the energy balance (<= 0.1 %) and a yes/no check. A real study takes seconds to minutes
(hev, the cheapest, about 9 s of CPU); the bench study's rows are checked in test_studies.
"""

import json

import pytest

from hil.cli import main
from hil.studies import hev
from hil.studies.common import REFERENCE_TOL, Row, balance_row, check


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
