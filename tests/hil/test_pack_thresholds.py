"""Each vehicle preset's firmware under-voltage protection against its own plant pack."""

from __future__ import annotations

import pytest

from hil.scenario import load_vehicle
from plant.battery import ocv_v

PRESETS = ("m365", "m365-bench", "gokart-regen")


def _pack_ocv_v(tree, soc_frac: float) -> float:
    b = tree.plant.battery
    if b.model == "constant_voltage":
        return b.constant_ocv_v
    return ocv_v(soc_frac, tuple(v * b.series_cells for v in b.cell_ocv_v))


@pytest.mark.parametrize("preset", PRESETS)
def test_drive_stops_before_the_pack_is_empty_and_comes_back_only_once_charged(preset):
    """The firmware's cut-off (on the open-circuit voltage: terminal + I R) lies above the
    plant's empty pack and below a pack a tenth full, and its recovery voltage above it: the
    M365's 28 V lay under its empty 32 V, so a ride drained the pack past empty."""
    _, tree = load_vehicle(preset)
    fw = tree.firmware
    empty_v, tenth_v, full_v = (_pack_ocv_v(tree, x) for x in (0.0, 0.1, 1.0))
    if tree.plant.battery.model == "constant_voltage":  # no OCV(SOC): it must never trip
        assert fw.battery_undervoltage_recover_v < full_v
        return
    assert empty_v < fw.battery_undervoltage_v < fw.battery_undervoltage_recover_v < tenth_v
