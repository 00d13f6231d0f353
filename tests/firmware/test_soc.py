"""SOC estimate from the 10S Li-ion open-circuit voltage."""

import pytest

from firmware import soc
from plant.config import CELL_OCV_V

TABLE = soc.M365_CELL_OCV_MV


@pytest.mark.parametrize(
    ("pack_v", "soc_pct"),
    # the table's points (3.62 V a cell at 30 %, 3.97 V at 80 %), half way between two
    # (3.65 V: 35 %), and its ends held beyond them
    [(30.0, 0.0), (32.0, 0.0), (36.2, 30.0), (36.5, 35.0), (39.7, 80.0), (42.0, 100.0),
     (43.0, 100.0)],
)
def test_soc_from_resting_pack_voltage(pack_v: float, soc_pct: float) -> None:
    assert soc.soc_from_pack_pct(pack_v, 0.0, 10, 0.15, TABLE) == pytest.approx(soc_pct)


def test_a_table_of_any_length_spans_0_to_100_pct() -> None:
    """Three points are 0, 50 and 100 %; a flat stretch reads as its lowest SOC."""
    assert soc.soc_from_cell_ocv_pct(3600, (3200, 3600, 4200)) == pytest.approx(50.0)
    assert soc.soc_from_cell_ocv_pct(3900, (3200, 3600, 4200)) == pytest.approx(75.0)
    assert soc.soc_from_cell_ocv_pct(3600, (3200, 3600, 3600, 4200)) == pytest.approx(100 / 3)


def test_the_shipped_table_is_the_plant_pack_curve_point_for_point() -> None:
    """M365_CELL_OCV_MV is calibrated to the cells the plant models: every point in mV."""
    assert TABLE == tuple(round(v * 1000.0) for v in CELL_OCV_V)


def test_soc_table_is_monotone() -> None:
    values = [soc.soc_from_cell_ocv_pct(3000 + i, TABLE) for i in range(1400)]
    assert all(b >= a for a, b in zip(values, values[1:]))


def test_load_sag_is_corrected_by_the_internal_resistance() -> None:
    # 10 A through 0.15 ohm sags 1.5 V: the estimate is that of the resting voltage.
    assert soc.soc_from_pack_pct(35.0, 10.0, 10, 0.15, TABLE) == pytest.approx(
        soc.soc_from_pack_pct(36.5, 0.0, 10, 0.15, TABLE))


def test_soc_filter_starts_at_the_first_sample_then_follows_slowly() -> None:
    f = soc.SocFilter()
    assert f.update(50.0, 5.0, 0.002) == 50.0
    after = f.update(100.0, 5.0, 0.002)
    assert 50.0 < after < 50.1


def test_soc_filter_step_is_period_over_tau_plus_period() -> None:
    """The first-order filter moves by period / (tau + period) of the gap each sample: a third
    of it at tau 1 s and period 0.5 s."""
    f = soc.SocFilter()
    f.update(50.0, 1.0, 0.5)
    assert f.update(80.0, 1.0, 0.5) == pytest.approx(60.0)
