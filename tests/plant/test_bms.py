"""The scooter's ecm pack has a BMS: its discharge FET cuts it off empty, the FET's body diode
still taking charge; regeneration is never blocked, as on the stock pack, whose BMS opens
only the charger path (plant/bms.py, plant/scooter.py)."""

import pytest

from plant.config import BankConfig, BatteryConfig, PlantConfig, VehicleConfig
from plant.scooter import Scooter

SPEED_MPS = 5.0


def _scooter(soc_pct, bank=False, capacity_ah=4.4, coupling="passive"):
    config = PlantConfig(vehicle=VehicleConfig(initial_speed_mps=SPEED_MPS),
                         battery=BatteryConfig(initial_soc_pct=soc_pct, capacity_ah=capacity_ah),
                         bank=BankConfig(enabled=bank, coupling=coupling))
    return Scooter(config, seed=1)


def _ride(s, motor_a, seconds, switch=True, bank_a=0.0, grade_pct=0.0, log=None):
    for _ in range(round(seconds / s.step_s)):
        s.step(motor_a, switch, bank_a, 0.0, 0.0, grade_pct)
        if log is not None:
            log.append((s.soc_pct, s.battery_current_a, s.bus_voltage_v, s.bus_current_a,
                        s.motor_current_a))
    return s


def test_an_empty_pack_opens_its_discharge_fet_and_the_inverter_draws_nothing():
    """20 A of drive from 0.001 % SOC (0.16 A s left, 10 steps of the draw): the SOC stopped
    at -0.2 % without a BMS. The step that would take it below empty is not drawn: the SOC
    stays at or above 0 (within one step's draw of it), no current flows with the discharge
    FET open, the inverter draws no power (nothing else on the bus: no division by its zero
    conductance) and the ledger still closes."""
    s = _scooter(0.001)
    log = []
    _ride(s, 20.0, 2.0, log=log)
    draw_pct = max(i for _, i, *_ in log) * s.step_s / s.battery.capacity_as * 100.0
    assert all(soc >= 0.0 for soc, *_ in log)
    assert s.soc_pct < draw_pct
    assert s.bms.discharge_open and s.bms.first_open_t_s < 0.1
    assert s.bms.discharge_open_s == pytest.approx(2.0 - s.bms.first_open_t_s, abs=2e-3)
    tail = log[-1000:]
    assert all(i == 0.0 and abs(bus_a) < 1e-9 for _, i, _, bus_a, _ in tail)
    assert abs(s.motor_current_a) < 0.1  # the drive let go: it had nothing to draw from
    assert s.energy.balance_error_pct() <= 0.1


def test_an_empty_pack_still_takes_charge_through_the_discharge_fets_body_diode():
    """Regen into the cut-off pack: it charges, the bus sits one diode drop above the cells'
    terminals (E + drop + R |i|) and the diode's heat drop x |i| x h is booked as the pack's."""
    s = _scooter(0.001)
    _ride(s, 20.0, 0.5)
    assert s.bms.discharge_open
    loss0 = s.energy.battery_loss_j
    e_b, r_b = s.battery.thevenin()
    s.step(-10.0, True, 0.0, 0.0, 0.0, 0.0)
    i = s.battery_current_a
    assert i < -1.0 and s.bms.discharge_open
    drop = s.config.battery.bms_diode_drop_v
    assert s.bus_voltage_v == pytest.approx(e_b + drop - r_b * i, rel=1e-9)
    assert s.battery_voltage_v == s.bus_voltage_v  # the pack's terminals: the bus side
    cell_loss_j = (s.config.battery.r0_ohm * i * i * s.step_s)  # R0 alone, R1's below it
    assert s.energy.battery_loss_j - loss0 > cell_loss_j + drop * -i * s.step_s * 0.999
    in0 = s.energy.battery_in_j
    s.step(-10.0, True, 0.0, 0.0, 0.0, 0.0)  # the bus gives the cells' share and the diode's
    assert s.energy.battery_in_j - in0 == pytest.approx(
        -s.bus_voltage_v * s.battery_current_a * s.step_s, rel=1e-3)
    _ride(s, -10.0, 1.0)
    assert s.soc_pct > 0.01 and s.energy.balance_error_pct() <= 0.1


def test_the_discharge_fet_closes_again_once_the_pack_is_charged_past_its_release():
    """A small pack (36 A s) cut off empty, then charged: drive comes back (the FET closed)
    only once the SOC is bms_release_pct back above 0, not the moment any charge went in."""
    s = _scooter(0.01, capacity_ah=0.01)
    _ride(s, 20.0, 0.5)
    assert s.bms.discharge_open
    log = []
    release = s.config.battery.bms_release_pct
    while s.bms.discharge_open:
        _ride(s, -10.0, 0.01, log=log)
        assert len(log) < 10000
    assert release <= s.soc_pct < release + 0.1
    assert all(soc < release for soc, *_ in log[:-10])
    _ride(s, 20.0, 0.005)  # 0.1 A s of the 0.72 left
    assert s.battery_current_a > 10.0 and s.bms.openings == 1


def test_a_full_pack_still_takes_regen_the_firmware_alone_must_stop_it():
    """The stock BMS opens only the charger path, so regen into a 100 % pack is not blocked:
    the pack charges past full (the firmware's fold-back is what prevents it), the BMS never
    opens, and the ledger closes."""
    s = _scooter(100.0)
    _ride(s, -15.0, 2.0, grade_pct=-5.0)
    assert s.soc_pct > 100.0 and s.battery_current_a < -1.0
    assert s.bms.openings == 0 and s.energy.regen_bus_j > 100.0
    assert s.energy.balance_error_pct() <= 0.1


def test_with_the_pack_cut_off_the_ionistor_bank_carries_the_bus():
    """The bench's passive bank in parallel: with the discharge FET open the drive goes on,
    the bank alone delivering the bus current, until the bank sags; the ledger closes."""
    s = _scooter(0.001, bank=True)
    log = []
    _ride(s, 15.0, 0.2, log=log)
    assert s.bms.discharge_open
    assert s.battery_current_a == 0.0 and s.bus_current_a > 5.0
    assert s.supercap_current_a == pytest.approx(s.bus_current_a, rel=1e-6)
    assert all(soc >= 0.0 for soc, *_ in log)
    assert s.energy.balance_error_pct() <= 0.1


def test_with_the_pack_cut_off_a_dcdc_bank_stops():
    """In dcdc coupling the converter regulates against the pack's bus: cut off, it stops
    (no current source on a bus with nothing stiff), the drive draws nothing."""
    s = _scooter(0.001, bank=True, coupling="dcdc")
    _ride(s, 15.0, 0.5, bank_a=8.0)
    assert s.bms.discharge_open and s.supercap_current_a == 0.0 and s.battery_current_a == 0.0
    assert abs(s.bus_current_a) < 1e-9 and s.energy.balance_error_pct() <= 0.1


def test_a_pack_within_its_limits_never_opens_a_fet():
    s = _scooter(50.0, bank=True)
    _ride(s, 20.0, 1.0)
    _ride(s, -10.0, 1.0)
    assert s.bms.openings == 0 and s.bms.first_open_t_s is None
