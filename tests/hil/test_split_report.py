"""The split report: one row per strategy against the no-bank ride."""

import pytest

from hil.split_report import format_table, split_report


def test_split_report_rows_and_the_bank_cuts_rms_current() -> None:
    rows = split_report(6.0, modes=("passive", "soe_target"))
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
