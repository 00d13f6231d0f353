"""Where a scooter-layout vehicle's firmware does not fit its plant: the notes that say so.

A firmware set for another pack, wheel or sensor is a legitimate HIL test (what does it do with
a 13S pack, a bigger wheel?), so none of this is refused: each mismatch is one line in the
summary's notes, naming both values and what follows from them. The study layouts have no
scooter firmware, so nothing here applies to them.
"""

from __future__ import annotations

from typing import Any, Optional

from firmware.soc import soc_from_cell_ocv_pct
from plant.battery import ocv_v
from plant.sensors import acs712_front_end

#: Relative difference below which two values of one quantity are the same (float noise).
SAME = 1e-9

#: Largest difference (mV) between the firmware's OCV table and the plant's at one of the
#: firmware's points that is still the same curve: the firmware's table is whole mV, so a plant
#: table in volts rounds to it within half of one.
OCV_SAME_MV = 1.0


def _g(value: float) -> str:
    return f"{value:.4g}"


def _differs(a: float, b: float) -> bool:
    return abs(a - b) > SAME * max(abs(a), abs(b))


def pack_rest_v(battery: Any, soc_pct: float) -> float:
    """The plant's pack at rest at ``soc_pct``: the ecm pack's cells on their OCV table, or the
    constant-voltage source's own voltage."""
    if battery.model == "constant_voltage":
        return float(battery.constant_ocv_v)
    return battery.series_cells * ocv_v(soc_pct / 100.0, battery.cell_ocv_v)


def _pack(battery: Any) -> str:
    """The pack, with its verb: "the pack's 13 cells (...) rest", "the ... pack (...) rests"."""
    if battery.model == "constant_voltage":
        return "the constant-voltage pack (plant.battery.constant_ocv_v) rests"
    return f"the pack's {battery.series_cells} cells (plant.battery.series_cells) rest"


def _pack_notes(fw: Any, battery: Any) -> list[str]:
    notes = []
    start_v = pack_rest_v(battery, battery.initial_soc_pct)
    full_v = pack_rest_v(battery, 100.0)
    at = ("" if battery.model == "constant_voltage"
          else f" at its initial {_g(battery.initial_soc_pct)} % SOC")
    if start_v > fw.battery_overvoltage_v:
        notes.append(f"{_pack(battery)} at {start_v:.1f} V{at}, over the firmware's "
                     f"{_g(fw.battery_overvoltage_v)} V over-voltage "
                     "(firmware.battery_overvoltage_v): no regen")
    if full_v < fw.battery_undervoltage_v:
        full = "" if battery.model == "constant_voltage" else " even full"
        notes.append(f"{_pack(battery)} at {full_v:.1f} V{full}, under the firmware's "
                     f"{_g(fw.battery_undervoltage_v)} V under-voltage cut-off "
                     "(firmware.battery_undervoltage_v): no drive")
    if battery.model != "constant_voltage" and battery.series_cells != fw.cell_count:
        notes.append(f"firmware.cell_count {fw.cell_count} for the pack's "
                     f"{battery.series_cells} cells (plant.battery.series_cells): its SOC "
                     f"estimate reads each cell at {battery.series_cells / fw.cell_count:.3g} x "
                     "its voltage")
    return notes


def _ocv_note(fw: Any, battery: Any) -> Optional[str]:
    """The firmware's OCV table (whole mV at its own points) against the plant's cells' (V at
    the plant's points), compared at the firmware's points: where they differ by more than
    ``OCV_SAME_MV``, the SOC the firmware reads from the plant's resting cell, at its initial
    SOC and at worst. A constant-voltage pack has no OCV curve to compare."""
    if battery.model == "constant_voltage":
        return None
    table_mv, plant_v = fw.cell_ocv_mv, battery.cell_ocv_v
    last = len(table_mv) - 1
    points = [(k * 100.0 / last, mv, 1000.0 * ocv_v(k / last, plant_v))
              for k, mv in enumerate(table_mv)]
    differ = [p for p in points if abs(p[1] - p[2]) > OCV_SAME_MV]
    if not differ:
        return None
    soc, own_mv, plant_mv = max(differ, key=lambda p: abs(p[1] - p[2]))

    def read_pct(soc_pct: float) -> float:
        return soc_from_cell_ocv_pct(1000.0 * ocv_v(soc_pct / 100.0, plant_v), table_mv)

    # The error is linear between the plant's points and the SOCs where the plant's cell is at
    # one of the firmware's points: its largest is at one of them.
    plant_mv_table = [1000.0 * v for v in plant_v]
    corners = {k * 100.0 / (len(plant_v) - 1) for k in range(len(plant_v))} | {
        soc_from_cell_ocv_pct(mv, plant_mv_table) for mv in table_mv}
    worst = max(sorted(corners), key=lambda c: abs(read_pct(c) - c))
    start = battery.initial_soc_pct
    return (f"firmware.cell_ocv_mv for plant.battery.cell_ocv_v: {len(differ)} of its "
            f"{len(table_mv)} points {'differs' if len(differ) == 1 else 'differ'} by more than "
            f"{OCV_SAME_MV:g} mV, the most {own_mv} mV for the plant's {plant_mv:.0f} mV at "
            f"{_g(soc)} % SOC: its SOC "
            f"estimate reads the pack's initial {_g(start)} % as {read_pct(start):.3g} % "
            f"(at worst {read_pct(worst):.3g} % where it is {worst:.3g} %)")


def _speed_note(fw: Any, plant: Any) -> Optional[str]:
    """The firmware's speed from the Hall edges against the road's: its wheel, gear, pole
    pairs and edges per electrical revolution against the plant's."""
    pairs = [("wheel_radius_m", fw.wheel_radius_m, "plant.vehicle.wheel_radius_m",
              plant.vehicle.wheel_radius_m, 1),
             ("gear_ratio", fw.gear_ratio, "plant.drivetrain.gear_ratio",
              plant.drivetrain.gear_ratio, -1),
             ("motor_pole_pairs", fw.motor_pole_pairs, "plant.motor.pole_pairs",
              plant.motor.pole_pairs, -1),
             ("hall_edges_per_erev", fw.hall_edges_per_erev,
              "plant.sensors.hall_edges_per_electrical_rev",
              plant.sensors.hall_edges_per_electrical_rev, -1)]
    differ = [p for p in pairs if _differs(p[1], p[3])]
    if not differ:
        return None
    ratio = 1.0
    for _name, own, _plant_name, theirs, power in pairs:
        ratio *= (own / theirs) ** power  # travel per edge: r / (G p e)
    what = ", ".join(f"firmware.{name} {_g(own)} for {plant_name} {_g(theirs)}"
                     for name, own, plant_name, theirs, _p in differ)
    return (f"{what}: the firmware reads the speed as {ratio:.3g} x the road's (its speed "
            "limits, cruise, speed target and regen fade act at other speeds)")


def _bank_note(fw: Any, bank: Any) -> Optional[str]:
    """The bank the firmware is set for against the plant's: its rated voltage (the window its
    strategies keep the bank in and its state of energy, every strategy's) and, under the
    ``soe_target`` strategy that alone reads it, its capacitance."""
    notes = []
    rated_v = bank.series_cells * bank.cell_rated_voltage_v
    if _differs(fw.bank_rated_voltage_v, rated_v):
        notes.append(f"firmware.bank_rated_voltage_v {_g(fw.bank_rated_voltage_v)} V for the "
                     f"bank's rated {_g(rated_v)} V (plant.bank.series_cells x "
                     "cell_rated_voltage_v): its state of energy and its strategies' window "
                     f"(half rated to rated) are {_g(fw.bank_rated_voltage_v / 2)} to "
                     f"{_g(fw.bank_rated_voltage_v)} V")
    capacitance_f = bank.cell_capacitance_f / bank.series_cells
    if fw.split_mode == "soe_target" and _differs(fw.bank_capacitance_f, capacitance_f):
        notes.append(f"firmware.bank_capacitance_f {_g(fw.bank_capacitance_f)} F for the bank's "
                     f"{_g(capacitance_f)} F (plant.bank.cell_capacitance_f / series_cells): its "
                     "state-of-energy target leaves the bank room for "
                     f"{_g(capacitance_f / fw.bank_capacitance_f)} x the energy it plans for "
                     "the next stop")
    return "; ".join(notes) or None


def _divider_note(what: str, fw_top: float, fw_bottom: float, top: float, bottom: float,
                  section: str) -> Optional[str]:
    if not (_differs(fw_top, top) or _differs(fw_bottom, bottom)):
        return None
    ratio = (fw_top + fw_bottom) / fw_bottom * bottom / (top + bottom)
    return (f"firmware.{section}_divider_top_ohm/bottom_ohm {_g(fw_top)}/{_g(fw_bottom)} ohm for "
            f"plant.sensors.{section}_divider_top_ohm/bottom_ohm {_g(top)}/{_g(bottom)} ohm: "
            f"the firmware reads the {what} voltage as {ratio:.3g} x its own")


def _acs712(sensors: Any) -> tuple[float, float, str]:
    """The plant's ACS712 as the ADC sees it (ratiometric, ``acs712_front_end``): its
    sensitivity (V/A) and zero (V) at the plant's supply, and ``" at the 3.3 V supply
    (plant.sensors.supply_v)"`` where that is not the 5 V its fields are given at."""
    gain, zero_v = acs712_front_end(sensors)
    at = ("" if not _differs(sensors.supply_v, 5.0)
          else f" at the {_g(sensors.supply_v)} V supply (plant.sensors.supply_v)")
    return gain, zero_v, at


def _current_sensors(bank: bool) -> list[str]:
    return ["bus", "bank"] if bank else ["bus"]


def _current_note(fw: Any, sensors: Any, bank: bool) -> Optional[str]:
    gain, _zero, at = _acs712(sensors)
    own = gain * 1000.0
    differ = [(f"{name}_current_sensitivity_mv_per_a",
               getattr(fw, f"{name}_current_sensitivity_mv_per_a"))
              for name in _current_sensors(bank)]
    differ = [(name, value) for name, value in differ if _differs(value, own)]
    if not differ:
        return None
    return "; ".join(f"firmware.{name} {_g(value)} for plant.sensors.acs712_sensitivity_vpa "
                     f"{_g(sensors.acs712_sensitivity_vpa)} (V/A){at}: the firmware reads that "
                     f"current as {own / value:.3g} x its own" for name, value in differ)


def _zero_note(fw: Any, sensors: Any, bank: bool) -> Optional[str]:
    """The firmware's zero-current output against the plant's ACS712's: a zero within one
    ADS1015 count of the plant's is the ADC's resolution, not a note."""
    _gain, zero_v, at = _acs712(sensors)
    count_v = sensors.adc_full_scale_v / sensors.adc_full_scale_counts
    notes = []
    for name in _current_sensors(bank):
        zero_mv = getattr(fw, f"{name}_current_zero_mv")
        if abs(zero_mv / 1000.0 - zero_v) <= count_v * (1.0 + SAME):
            continue
        reads_a = (getattr(fw, f"{name}_current_polarity") * (zero_v * 1000.0 - zero_mv)
                   / getattr(fw, f"{name}_current_sensitivity_mv_per_a"))
        notes.append(f"firmware.{name}_current_zero_mv {zero_mv} for plant.sensors.acs712_zero_v "
                     f"{_g(sensors.acs712_zero_v)} V{at}: the firmware reads a {name} current "
                     f"of {reads_a:+.3g} A ({'discharging' if reads_a > 0.0 else 'charging'}) "
                     "where none flows")
    return "; ".join(notes) or None


def _adc_ceiling(sensors: Any) -> tuple[float, str]:
    """The highest voltage the ADS1015 reads (its VDD, or its highest code's), and its field."""
    full, fsr = sensors.adc_full_scale_counts, sensors.adc_full_scale_v
    scale_v = fsr * (full - 1) / full  # the highest code's voltage
    return ((sensors.supply_v, "plant.sensors.supply_v") if sensors.supply_v < scale_v
            else (scale_v, "plant.sensors.adc_full_scale_v"))


def _range_note(section: str, sensors: Any, limits: list[tuple[str, float, bool]]
                ) -> Optional[str]:
    """The currents the plant's ACS712 puts inside what the ADC reads (0 V to its ceiling)
    against the currents the plant carries and the firmware acts on: ``(field, A, either
    way)``, on the discharge side only where not either way. One count past an end is the
    ADC's resolution, not a note."""
    gain, zero_v, at = _acs712(sensors)
    ceiling_v, limit = _adc_ceiling(sensors)
    slack_a = sensors.adc_full_scale_v / sensors.adc_full_scale_counts / gain
    high_a, low_a = (ceiling_v - zero_v) / gain, -zero_v / gain
    past = []
    for field, amps, either in limits:
        sides = [side for side, out in (("discharge", amps > high_a + slack_a),
                                        ("charge", either and -amps < low_a - slack_a)) if out]
        if not sides:
            continue
        if field == "firmware.overcurrent_a":
            past.append(f"{field} {_g(amps)} A is past it: OVERCURRENT cannot set on "
                        f"{' or '.join(sides)}")
        else:
            ends = " and ".join(f"{high_a:.3g} A of discharge" if side == "discharge" else
                                f"{-low_a:.3g} A of charge" for side in sides)
            past.append(f"{field} {_g(amps)} A is past it: the {section} current reads as "
                        f"{ends} at most")
    if not past:
        return None
    return (f"plant.sensors.acs712_sensitivity_vpa/zero_v {_g(sensors.acs712_sensitivity_vpa)} "
            f"V/A / {_g(sensors.acs712_zero_v)} V{at} put {low_a:.3g} to {high_a:.3g} A of "
            f"{section} current on the 0 to {ceiling_v:.3g} V the ADC reads ({limit}): "
            + "; ".join(past))


def _saturation_note(what: str, highest_v: float, top: float, bottom: float, section: str,
                     sensors: Any) -> Optional[str]:
    """The plant's own divider against its ADC: a store whose highest voltage (the pack full, the
    bank at its rating) puts the tap past what the ADS1015 reads (its VDD, or its full scale)
    reads as that ceiling, so the firmware never sees the store's voltage above it. A reading
    short by one count is the ADC's resolution, not a note (a 48 V pack through 2200/256 ohm
    reads one count under its own, 47.98 V)."""
    tap_v = highest_v * bottom / (top + bottom)
    full, fsr = sensors.adc_full_scale_counts, sensors.adc_full_scale_v
    ceiling_v, limit = _adc_ceiling(sensors)
    if round(tap_v * full / fsr) - round(ceiling_v * full / fsr) <= 1:
        return None
    return (f"plant.sensors.{section}_divider_top_ohm/bottom_ohm {_g(top)}/{_g(bottom)} ohm put "
            f"{what} {highest_v:.1f} V at {tap_v:.2f} V on the ADC, over the {ceiling_v:.3g} V "
            f"it reads ({limit}): the firmware reads the {section} voltage as "
            f"{ceiling_v * (top + bottom) / bottom:.1f} V at most")


def mismatch_notes(tree: Any, plant: Any = None) -> list[str]:
    """One line for each way the scooter layout's firmware does not fit its plant (none for a
    study layout): the pack's voltage against the firmware's battery thresholds, cell count and
    OCV table, the speed the firmware reads from the Hall edges, the voltages and currents it
    reads (dividers, current-sensor sensitivity, zero and range, the ADC's ceiling).
    ``plant``: another plant for the tree's firmware (a replay's: the recording's)."""
    plant, fw = tree.plant if plant is None else plant, tree.firmware
    if plant.layout != "scooter":
        return []
    s = plant.sensors
    notes = [*_pack_notes(fw, plant.battery), _ocv_note(fw, plant.battery),
             _speed_note(fw, plant),
             _divider_note("battery", fw.battery_divider_top_ohm, fw.battery_divider_bottom_ohm,
                           s.battery_divider_top_ohm, s.battery_divider_bottom_ohm, "battery"),
             _bank_note(fw, plant.bank) if plant.bank.enabled else None,
             _divider_note("bank", fw.bank_divider_top_ohm, fw.bank_divider_bottom_ohm,
                           s.bank_divider_top_ohm, s.bank_divider_bottom_ohm, "bank")
             if plant.bank.enabled else None,
             _current_note(fw, s, plant.bank.enabled),
             _zero_note(fw, s, plant.bank.enabled),
             _range_note("bus", s, [("plant.inverter.battery_current_limit_a",
                                     plant.inverter.battery_current_limit_a, False),
                                    ("firmware.overcurrent_a", fw.overcurrent_a, True)]),
             _range_note("bank", s, [("firmware.overcurrent_a", fw.overcurrent_a, True)])
             if plant.bank.enabled else None,
             _saturation_note("the pack's full" if plant.battery.model != "constant_voltage"
                              else "the pack's", pack_rest_v(plant.battery, 100.0),
                              s.battery_divider_top_ohm, s.battery_divider_bottom_ohm,
                              "battery", s),
             _saturation_note("the bank's rated",
                              plant.bank.series_cells * plant.bank.cell_rated_voltage_v,
                              s.bank_divider_top_ohm, s.bank_divider_bottom_ohm, "bank", s)
             if plant.bank.enabled else None]
    return [n for n in notes if n]


#: Case ids a line of :func:`by_case` lists before it counts the rest (a 2000-case sweep's
#: note of half its cases is one line, not a thousand ids).
IDS_SHOWN = 12


def _ids(numbers: list[int]) -> str:
    """Case numbers in runs: ``0-3, 7, 9, 10, 12-15``, the first ``IDS_SHOWN`` runs, then how many
    cases in all."""
    runs: list[list[int]] = []
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    shown = ", ".join(f"{a}" if a == b else f"{a}, {b}" if b == a + 1 else f"{a}-{b}"
                      for a, b in runs[:IDS_SHOWN])
    if len(runs) > IDS_SHOWN:
        shown += f", ... ({len(numbers)} cases in all)"
    return shown


def by_case(notes: list[tuple[int, list[str]]]) -> list[str]:
    """A run of cases' mismatch notes (``(case number, its notes)``, in case order: a sweep's,
    split-report's) as one line per distinct note, with the cases it applies to: ``cases 1,
    3-5: NOTE``, or ``every case: NOTE`` where all have it; ``[]`` where none has one."""
    cases: dict[str, list[int]] = {}
    for number, own in notes:
        for note in own:
            cases.setdefault(note, []).append(number)
    return [f"every case: {note}" if len(numbers) == len(notes) else
            f"case{'s' if len(numbers) > 1 else ''} {_ids(numbers)}: {note}"
            for note, numbers in cases.items()]
