import pytest

from plant.config import BankConfig, PlantConfig, VehicleConfig
from plant.profile import SpeedProfile
from plant.rider import SpeedFollower
from plant.scooter import Scooter
from plant.sensors import HALL_PERIOD_MAX_US

PHASE_LIMIT_A = 32.0


def _cycle(t_s):
    """(motor_cmd_a, bank_cmd_a, brake, grade_pct): drive uphill, coast, regen downhill, brake."""
    if t_s < 15.0:
        return 25.0, 8.0, 0.0, 3.0
    if t_s < 20.0:
        return 0.0, 0.0, 0.0, 0.0
    if t_s < 25.0:
        return 32.0, 10.0, 0.0, 0.0
    if t_s < 29.0:
        return -15.0, -15.0, 0.0, -2.0
    return 0.0, 0.0, 0.6, 0.0


def _ride(config, seed=1, t_end_s=40.0, switch=True):
    s = Scooter(config, seed)
    for k in range(int(round(t_end_s / config.step_s))):
        cmd, bank_cmd, brake, grade = _cycle(k * config.step_s)
        s.step(cmd, switch, bank_cmd, 0.0, brake, grade)
    return s


def _readings(seed, steps=3000):
    s = Scooter(PlantConfig(), seed)
    out = []
    for k in range(steps):
        s.step(20.0, True, 0.0, 0.4, 0.0, 0.0)
        out.append(s.sensors())
    return out


@pytest.mark.parametrize("coupling", ["passive", "dcdc"])
def test_energy_balance_closes_over_a_drive_regen_brake_cycle_with_grade(coupling):
    s = _ride(PlantConfig(bank=BankConfig(coupling=coupling)))
    e = s.energy
    assert e.brake_j > 0.0 and e.battery_in_j > 0.0 and e.supercap_in_j > 0.0
    assert e.balance_error_pct() <= 0.1


def test_energy_balance_closes_without_a_bank():
    s = _ride(PlantConfig(bank=BankConfig(enabled=False)))
    assert s.energy.balance_error_pct() <= 0.1


def test_same_seed_gives_identical_runs():
    assert _readings(7) == _readings(7)


def test_different_seeds_give_different_noise():
    assert _readings(7) != _readings(8)


def test_recovered_energy_is_what_the_motor_returns_to_the_bus_not_the_bank_charging():
    """The passive bank charges from the battery while the motor drives: that is energy moved
    from one store to the other, not recovered. Only regeneration onto the bus counts."""
    s = Scooter(PlantConfig(bank=BankConfig(initial_voltage_v=30.0)), 0)
    for _ in range(4000):  # drive: the battery tops the bank up
        s.step(20.0, True, 0.0, 0.5, 0.0, 0.0)
    e = s.energy
    assert e.supercap_in_j > 1.0 and e.battery_in_j == 0.0
    assert e.regen_bus_j == 0.0
    regen_j = 0.0
    for _ in range(1000):  # regenerate: the motor pushes current back onto the bus
        s.step(-15.0, True, 0.0, 0.0, 0.0, 0.0)
        assert s.bus_current_a < 0.0
        regen_j -= s.bus_current_a * s.bus_voltage_v * s.step_s
    assert e.regen_bus_j == pytest.approx(regen_j, rel=1e-9)
    assert regen_j > 1.0


def test_driving_speeds_the_scooter_up_and_draws_from_the_battery():
    s = Scooter(PlantConfig(), 0)
    for _ in range(3000):
        s.step(20.0, True, 0.0, 0.5, 0.0, 0.0)
    assert s.speed_mps > 1.0
    assert s.battery_current_a > 0.0 and s.motor_torque_nm > 0.0
    assert s.soc_pct < 80.0


def test_passive_bank_shares_a_drive_current_peak():
    s = Scooter(PlantConfig(), 0)
    for _ in range(2000):
        s.step(32.0, True, 0.0, 1.0, 0.0, 0.0)
    assert s.supercap_current_a > 0.0
    assert s.bus_current_a == pytest.approx(s.battery_current_a + s.supercap_current_a, rel=1e-9)


def test_open_switch_disconnects_the_passive_bank():
    s = Scooter(PlantConfig(), 0)
    v0 = s.supercap_internal_voltage_v
    for _ in range(2000):
        s.step(32.0, False, 0.0, 1.0, 0.0, 0.0)
    assert s.supercap_current_a == 0.0
    assert s.supercap_internal_voltage_v == pytest.approx(v0, abs=1e-3)
    assert s.bus_current_a == pytest.approx(s.battery_current_a, rel=1e-9)


def test_dcdc_bank_follows_its_current_command():
    s = Scooter(PlantConfig(bank=BankConfig(coupling="dcdc", initial_voltage_v=50.0)), 0)
    for _ in range(100):
        s.step(0.0, False, 5.0, 0.0, 0.0, 0.0)
    assert s.supercap_current_a > 0.0
    assert s.battery_current_a == pytest.approx(-5.0, rel=1e-6)


def test_disabled_bank_reads_zero_volts_and_zero_amps():
    s = Scooter(PlantConfig(bank=BankConfig(enabled=False),
                            sensors=PlantConfig().sensors._replace(acs712_noise_v=0.0)), 0)
    for _ in range(100):
        s.step(10.0, True, 5.0, 0.0, 0.0, 0.0)
    r = s.sensors()
    assert r.supercap_voltage_counts == 0
    assert r.supercap_current_counts == 833  # the ACS712's zero-current output
    assert s.supercap_voltage_v == 0.0 and s.supercap_current_a == 0.0


def test_motor_current_never_exceeds_the_phase_limit():
    s = Scooter(PlantConfig(), 0)
    peak = 0.0
    for k in range(5000):
        s.step(200.0 if k < 2500 else -200.0, True, 0.0, 1.0, 0.0, 0.0)
        peak = max(peak, abs(s.motor_current_a))
    assert peak <= PHASE_LIMIT_A + 1e-9


def test_drive_current_on_the_bus_respects_the_battery_side_limit():
    s = Scooter(PlantConfig(), 0)
    for _ in range(20000):
        s.step(32.0, True, 0.0, 1.0, 0.0, 0.0)
    assert s.speed_mps > 4.0
    assert s.bus_current_a <= 17.0 * 1.01


def test_standstill_reads_hall_period_65535():
    s = Scooter(PlantConfig(), 0)
    for _ in range(100):
        s.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    assert s.sensors().hall_period_us == HALL_PERIOD_MAX_US


def test_hall_period_at_a_constant_5_mps_is_1522_us():
    cfg = PlantConfig(vehicle=VehicleConfig(initial_speed_mps=5.0, rolling_resistance=0.0,
                                            drag_area_m2=0.0))
    s = Scooter(cfg, 0)
    for _ in range(200):
        s.step(0.0, True, 0.0, 0.0, 0.0, 0.0)
    assert s.speed_mps == 5.0
    assert abs(s.sensors().hall_period_us - 1522) <= 1


def test_mechanical_brake_stops_the_scooter_without_reversing_it():
    cfg = PlantConfig(vehicle=VehicleConfig(initial_speed_mps=5.0))
    s = Scooter(cfg, 0)
    speeds = []
    for _ in range(5000):
        s.step(0.0, True, 0.0, 0.0, 1.0, 0.0)
        speeds.append(s.speed_mps)
    assert min(speeds) == 0.0 and speeds[-1] == 0.0


def test_rider_follows_a_step_profile_within_a_few_tenths_of_a_mps():
    cfg = PlantConfig()
    profile = SpeedProfile([0.0, 1.0, 1.001, 20.0, 20.001, 35.0], [0.0, 0.0, 5.0, 5.0, 3.0, 3.0])
    rider = SpeedFollower(cfg.rider, profile)
    s = Scooter(cfg, 3)
    worst = 0.0
    for k in range(35000):
        t = k * cfg.step_s
        cmd = rider.command(t, s.speed_mps, cfg.step_s, s.distance_m)
        # A stand-in for the firmware: throttle to motor current, lever to the mechanical brake.
        s.step(cmd.throttle * PHASE_LIMIT_A, True, 0.0, cmd.throttle, cmd.brake, cmd.grade_pct)
        if 12.0 <= t < 20.0 or 28.0 <= t < 35.0:
            worst = max(worst, abs(s.speed_mps - profile.speed_at(t)))
    assert worst < 0.3


def test_dcdc_discharge_stops_at_half_rated_voltage_and_the_ledger_still_closes():
    s = Scooter(PlantConfig(bank=BankConfig(coupling="dcdc", initial_voltage_v=30.0)), 0)
    for _ in range(5000):
        s.step(32.0, False, 20.0, 1.0, 0.0, 0.0)
    assert 26.5 < s.supercap_internal_voltage_v <= 27.0
    assert s.supercap_current_a == 0.0
    assert s.energy.dcdc_loss_j > 0.0
    assert s.energy.balance_error_pct() <= 0.1


def test_dcdc_charging_stops_at_rated_voltage():
    s = Scooter(PlantConfig(bank=BankConfig(coupling="dcdc", initial_voltage_v=53.0)), 0)
    for _ in range(5000):
        s.step(0.0, False, -20.0, 0.0, 0.0, 0.0)
    assert 54.0 <= s.supercap_internal_voltage_v < 54.05
    assert s.supercap_current_a == 0.0


def test_an_idle_scooter_without_a_bank_draws_no_current_and_balances_exactly():
    """Nothing on the bus but the battery, and no load: the node's root I_src / G is
    (E / R) / (1 / R), an ulp off E for about a fifth of pack resistances, so the battery
    drew 1e-14 A into nothing and a ride that never moved (m365-coast's first 1.5 s with
    plant.bank.enabled=false and R0 0.2, R1 0.03) reported a 100 % energy balance error."""
    from plant.config import BatteryConfig

    cfg = PlantConfig(bank=BankConfig(enabled=False),
                      battery=BatteryConfig(r0_ohm=0.2, r1_ohm=0.03))
    s = Scooter(cfg, 1)
    for _ in range(1500):
        s.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
        assert s.battery_current_a == 0.0
    assert s.bus_voltage_v == s.battery.open_circuit_v()
    assert s.energy.battery_chemical_j == 0.0
    assert s.energy.balance_error_pct() == 0.0
