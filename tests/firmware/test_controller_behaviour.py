"""Controller behaviour: cruise, coast regen, fade, fold-back, charge limit, split, outputs."""

import math
from typing import TYPE_CHECKING, Callable

import pytest

from firmware import states
from firmware.config import FirmwareConfig

if TYPE_CHECKING:  # the bench fixture comes from conftest.py
    from conftest import Bench

RIDER = FirmwareConfig().rider_cycle_steps


def rolling(bench: "Bench", speed_mps: float = 5.0) -> "Bench":
    bench.start()
    bench.speed_mps = speed_mps
    bench.run(50)
    return bench


def test_cruise_engages_after_five_seconds_of_steady_throttle(bench: "Bench") -> None:
    rolling(bench)
    bench.throttle(0.4)
    assert bench.run_s(4.9).state == states.DRIVE
    assert bench.run_s(0.2).state == states.CRUISE


def test_cruise_holds_after_the_throttle_is_released(bench: "Bench") -> None:
    rolling(bench)
    bench.throttle(0.4)
    bench.run_s(5.2)
    bench.throttle(0.0)
    bench.speed_mps = 4.8  # slowing: the speed loop pushes
    out = bench.run_s(0.5)
    assert out.state == states.CRUISE and out.motor_current_cmd_a > 0.0


def test_cruise_releases_on_the_brake(bench: "Bench") -> None:
    rolling(bench)
    bench.throttle(0.4)
    bench.run_s(5.2)
    bench.throttle(0.0)
    bench.brake(0.3)
    out = bench.run(RIDER)
    assert out.state == states.REGEN and out.motor_current_cmd_a < 0.0
    bench.brake(0.0)
    assert bench.run_s(1.0).state != states.CRUISE


def test_cruise_button_engages_at_the_present_speed(bench: "Bench") -> None:
    rolling(bench)
    bench.cruise_button = True
    assert bench.run(RIDER).state == states.CRUISE


@pytest.mark.parametrize(("level", "expected_a"), [(1, 2.0), (2, 4.0), (3, 7.0)])
def test_coast_regen_at_the_rider_kers_level(bench: "Bench", level: int,
                                            expected_a: float) -> None:
    bench.kers_level = level
    rolling(bench)
    assert bench.run_s(1.0).motor_current_cmd_a == pytest.approx(-expected_a)


def test_kers_level_zero_uses_the_configured_level(make_bench: Callable[..., "Bench"]) -> None:
    bench = rolling(make_bench(kers_level="strong"))
    assert bench.run_s(1.0).motor_current_cmd_a == pytest.approx(-7.0)


def test_coast_regen_ramps_in_no_faster_than_the_attack_rate(instant_bench: "Bench") -> None:
    bench = instant_bench  # the throttle's own ramp-down is not what this pins
    bench.kers_level = 3
    rolling(bench)
    bench.throttle(0.5)
    bench.run(20)
    bench.throttle(0.0)
    previous = bench.run(RIDER).motor_current_cmd_a
    bound = bench.config.coast_regen_attack_a_per_s * bench.config.control_period_s
    for _ in range(500):
        now = bench.step().motor_current_cmd_a
        assert previous - now <= bound + 1e-9
        previous = now
    assert previous == pytest.approx(-7.0)


def test_releasing_the_lever_hands_over_to_coast_regen_without_a_step(bench: "Bench") -> None:
    rolling(bench)
    bench.brake(1.0)
    previous = bench.run(20).motor_current_cmd_a
    bench.brake(0.0)
    release_bound = bench.config.coast_regen_release_a_per_s * bench.config.control_period_s
    # Every step of the hand-over, not one sample: the release reaches the controller through
    # the lever's filter a few periods later, and that is where a step would show.
    for _ in range(round(0.5 / bench.config.control_period_s)):
        now = bench.step().motor_current_cmd_a
        assert now - previous <= release_bound + 1e-9
        previous = now
    assert bench.run_s(1.0).motor_current_cmd_a == pytest.approx(-4.0)


@pytest.mark.parametrize("lever", [0.1, 0.2, 1.0])
def test_touching_the_lever_never_regenerates_less_than_coasting(bench: "Bench",
                                                                 lever: float) -> None:
    """KERS strong coasts at 7 A, a light lever asks for less (4 A at its deadband edge):
    braking keeps the coast law's current (the go-kart's half-torque coast is 71 A against a
    lever from 4 A: pressing the pedal stopped the kart later than letting go)."""
    bench.kers_level = 3
    rolling(bench)
    coast = bench.run_s(1.0).motor_current_cmd_a
    assert coast == pytest.approx(-7.0)
    bench.brake(lever)
    for _ in range(round(0.5 / bench.config.control_period_s)):
        assert bench.step().motor_current_cmd_a <= coast + 1e-9
    held = bench.run_s(0.5).motor_current_cmd_a
    if lever == 1.0:  # a full lever still brakes harder (up to the 5 A charge limit: 8 A)
        assert held < coast - 0.5


def test_no_regen_below_the_cutoff_speed(bench: "Bench") -> None:
    rolling(bench, speed_mps=0.9)
    bench.brake(1.0)
    out = bench.run(20)
    assert out.motor_current_cmd_a == 0.0
    assert math.copysign(1.0, out.motor_current_cmd_a) == 1.0  # 0.0, not -0.0
    assert out.brake_light  # the lever still lights it


def test_regen_fades_monotonically_as_the_scooter_slows(bench: "Bench") -> None:
    rolling(bench, speed_mps=3.0)
    bench.brake(0.2)
    bench.run(20)
    magnitudes = []
    for i in range(300):
        bench.speed_mps = 3.0 - 0.01 * i
        magnitudes.append(-bench.run(10).motor_current_cmd_a)
    assert all(b <= a + 1e-9 for a, b in zip(magnitudes, magnitudes[1:]))
    assert magnitudes[-1] == 0.0


def test_no_chatter_when_speed_hovers_around_the_cutoff(bench: "Bench") -> None:
    rolling(bench, speed_mps=1.2)
    bench.brake(0.5)
    bench.run(200)
    currents = []
    for i in range(400):
        bench.speed_mps = 1.2 + (0.01 if i % 2 else -0.01)
        currents.append(bench.step().motor_current_cmd_a)
    steps = [abs(b - a) for a, b in zip(currents, currents[1:])]
    assert max(steps) < 0.5  # a 2 cm/s wobble never switches regen on and off


def test_full_battery_stops_regen_in_passive_mode(bench: "Bench") -> None:
    bench.battery_v = 42.05  # reads at or above 42.0 V despite the ADC's 29 mV step
    rolling(bench)
    bench.brake(1.0)
    assert bench.run(20).motor_current_cmd_a == pytest.approx(0.0, abs=0.01)


def test_regen_folds_back_as_the_battery_fills(bench: "Bench",
                                               make_bench: Callable[..., "Bench"]) -> None:
    """The documented law (config DOCS, regen.voltage_foldback): the battery's share of the
    regen allowance is scaled by a factor 1 at and below ``battery_regen_cut_start_v`` (41 V),
    0 at and above ``battery_regen_cut_end_v`` (42 V), linear between.  The expectation is not
    computed here: the same ride on a firmware whose band is out of reach (100..101 V) gives
    the unscaled allowance at each voltage, and the ratio of the two is the fold-back factor.
    At 6 m/s and full lever the allowance (about 7 A), not the 20 A demand, sets the regen."""
    far = make_bench(battery_regen_cut_start_v=100.0, battery_regen_cut_end_v=101.0)
    for b in (bench, far):
        rolling(b, speed_mps=6.0)
        b.brake(1.0)
        b.run(20)
    points = []  # (voltage the firmware reads, regen, unscaled regen)
    for i in range(37):  # 40.6 .. 42.4 V in 50 mV steps
        for b in (bench, far):
            b.battery_v = 40.6 + 0.05 * i
        regen_a = -bench.run(5).motor_current_cmd_a
        unscaled_a = -far.run(5).motor_current_cmd_a
        points.append((bench.measured_battery_v(), regen_a, unscaled_a))
    assert all(unscaled_a > 5.0 for _, _, unscaled_a in points)  # the allowance binds
    below = [(r, u) for v, r, u in points if v <= 41.0]
    band = [r for v, r, _ in points if 41.0 < v < 42.0]
    above = [r for v, r, _ in points if v >= 42.0]
    assert len(below) >= 7 and len(band) >= 15 and len(above) >= 7
    for regen_a, unscaled_a in below:  # full: no fold-back yet
        assert regen_a == pytest.approx(unscaled_a, rel=1e-9)
    # Falls through the band (the unscaled allowance itself rises with the voltage).
    assert all(b < a for a, b in zip(band, band[1:]))
    assert above == [0.0] * len(above)
    # Linear between the ends: half at the band's middle (the ADC's 29 mV step is 0.03 of it).
    v_mid, regen_mid, unscaled_mid = min(points, key=lambda p: abs(p[0] - 41.5))
    assert abs(v_mid - 41.5) < 0.03
    assert regen_mid / unscaled_mid == pytest.approx(0.5, abs=0.035)


def _brake_on_the_plant(battery_ocv_v: float) -> list[tuple[float, float]]:
    """Full lever from 6 m/s on the real plant (no bank, so the battery takes all of the regen;
    a constant-voltage battery behind 10 mOhm, so its voltage stays where it is put): the
    battery's (terminal voltage, charge current) over 0.4 s after the first 50 ms of braking."""
    from firmware.controller import Controller
    from firmware.io import AdcFrame, Inputs, RiderFrame, WheelFrame
    from plant.config import BankConfig, BatteryConfig, PlantConfig, VehicleConfig
    from plant.scooter import Scooter

    fw = FirmwareConfig()
    plant_config = PlantConfig(
        vehicle=VehicleConfig(initial_speed_mps=6.0),
        battery=BatteryConfig(model="constant_voltage", constant_ocv_v=battery_ocv_v,
                              internal_resistance_ohm=0.01),
        bank=BankConfig(enabled=False))
    controller, scooter = Controller(fw), Scooter(plant_config, 1)
    substeps = round(fw.control_period_s / plant_config.step_s)
    counters = [0, 0, 0]

    def counter(i: int) -> int:
        counters[i] = (counters[i] + 1) % 15
        return counters[i]

    armed_k = round(0.6 / fw.control_period_s)  # past the INIT interlock
    samples = []
    for k in range(armed_k + round(0.45 / fw.control_period_s)):
        brake = 1.0 if k >= armed_k else 0.0
        scooter.brake = brake
        r = scooter.sensors()
        rider = (RiderFrame(counter(2), True, r.throttle_counts, r.brake_counts, False, 0)
                 if k % fw.rider_cycle_steps == 0 else None)
        out = controller.step(Inputs(
            adc=AdcFrame(counter(0), True, r.bus_current_counts, r.battery_voltage_counts,
                         r.supercap_voltage_counts, r.supercap_current_counts),
            wheel=WheelFrame(counter(1), True, r.hall_period_us, r.hall_edges), rider=rider))
        for _ in range(substeps):
            scooter.step(out.motor_current_cmd_a, out.supercap_switch_closed,
                         out.supercap_current_cmd_a, 0.0, brake, 0.0)
        if k >= armed_k + round(0.05 / fw.control_period_s):
            assert out.state == states.REGEN
            samples.append((scooter.battery_voltage_v, -scooter.battery_current_a))
    return samples


def test_the_battery_charge_current_the_plant_sees_stays_within_the_folded_back_limit() -> None:
    """What the battery actually takes (the plant's current, after its motor and inverter
    losses, not the firmware's power-balance estimate) against the documented limit:
    ``battery_charge_current_limit_a`` (5 A) times the fold-back factor, 1 below 41 V, 1/2 at
    41.5 V, 0 at and above 42 V.  Below the band the regen is not held back either: the
    battery takes most of the 5 A (what the losses leave of it)."""
    peak: dict[float, float] = {}
    for ocv_v in (40.0, 40.6, 41.25, 41.5, 41.75, 42.3):
        samples = _brake_on_the_plant(ocv_v)
        assert all(abs(v - ocv_v) < 0.1 for v, _ in samples)  # the voltage stayed put
        peak[ocv_v] = max(charge_a for _, charge_a in samples)
        assert peak[ocv_v] <= 5.0 + 0.1
    assert 3.5 < peak[40.0] and 3.5 < peak[40.6]  # full allowance below the band
    # Half the limit in the band's middle: at most that, and not much less (2.15 A here: the
    # losses take about a tenth, as below the band).
    assert 1.6 < peak[41.5] <= 2.5 + 0.15
    assert peak[42.3] <= 0.05  # none above its top
    band = [peak[v] for v in (40.6, 41.25, 41.5, 41.75, 42.3)]
    assert all(b < a for a, b in zip(band, band[1:]))


def test_charge_current_limiter_reduces_regen_when_the_battery_takes_too_much(
        bench: "Bench") -> None:
    rolling(bench, speed_mps=6.0)
    bench.brake(1.0)
    first = -bench.run(RIDER).motor_current_cmd_a
    bench.bus_a = -8.0  # measured: the battery charges at 8 A, beyond the 5 A limit
    later = [-bench.run(10).motor_current_cmd_a for _ in range(20)]
    assert later[-1] < first
    assert all(b <= a + 1e-9 for a, b in zip(later, later[1:]))


def test_dcdc_lets_a_full_battery_regenerate_into_the_bank(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="dcdc")
    bench.battery_v = 42.0
    bench.bank_v = 40.0
    rolling(bench)
    bench.brake(1.0)
    out = bench.run(20)
    assert out.motor_current_cmd_a < -4.0
    assert not out.supercap_switch_closed
    assert out.supercap_current_cmd_a < 0.0  # bank charging


def test_dcdc_sends_the_excess_regen_to_the_bank(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="dcdc")
    bench.bank_v = 40.0
    rolling(bench)
    bench.brake(1.0)
    bench.bus_a = -12.0  # regen current arriving on the bus
    out = bench.run(20)
    # the battery may take 5 A; the bank takes the remaining 7 A (or more, from the estimate)
    assert out.supercap_current_cmd_a <= -7.0 + 0.05


def test_dcdc_bank_assists_acceleration(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(split_mode="dcdc")
    bench.bank_v = 45.0
    rolling(bench, speed_mps=2.0)
    bench.throttle(1.0)
    bench.bus_a = 15.0
    assert bench.run(20).supercap_current_cmd_a == pytest.approx(10.0, abs=0.05)


def test_passive_mode_keeps_the_switch_closed(bench: "Bench") -> None:
    out = rolling(bench).run(5)
    assert out.supercap_switch_closed and out.supercap_current_cmd_a == 0.0


def test_full_throttle_at_the_speed_limit_gives_no_drive(bench: "Bench") -> None:
    rolling(bench, speed_mps=6.944)
    bench.throttle(1.0)
    assert bench.run(50).motor_current_cmd_a == pytest.approx(0.0, abs=0.5)


def test_downhill_above_the_limit_regenerates(bench: "Bench") -> None:
    rolling(bench, speed_mps=7.5)
    bench.throttle(1.0)
    assert bench.run(50).motor_current_cmd_a < 0.0


def test_brake_light_on_strong_coast_regen_off_on_weak(bench: "Bench") -> None:
    bench.kers_level = 3
    rolling(bench)
    assert bench.run_s(1.0).brake_light
    bench.kers_level = 1
    assert not bench.run_s(1.0).brake_light


def test_the_brake_light_has_hysteresis_between_its_on_and_off_currents(
        make_bench: Callable[..., "Bench"]) -> None:
    """Coast regen of 2.5 A, between the 2 A off and 3 A on thresholds: a light that is on
    stays on, one that is off stays off (no flicker around one threshold)."""
    lit = make_bench(coast_regen_weak_a=2.5)
    lit.kers_level = 2  # medium, 4 A: on
    rolling(lit)
    assert lit.run_s(1.0).brake_light
    lit.kers_level = 1  # weak, 2.5 A
    out = lit.run_s(1.0)
    assert -out.motor_current_cmd_a == pytest.approx(2.5) and out.brake_light
    dark = make_bench(coast_regen_weak_a=2.5)
    dark.kers_level = 1
    rolling(dark)
    out = dark.run_s(1.0)
    assert -out.motor_current_cmd_a == pytest.approx(2.5) and not out.brake_light


@pytest.mark.parametrize("start_level, lit", [(2, True), (1, False)])
def test_the_brake_light_needs_a_regen_above_its_thresholds_not_at_them(
        make_bench: Callable[..., "Bench"], start_level: int, lit: bool) -> None:
    """Coast regen of exactly brake_light_regen_off_a (weak) from a lit light (medium) turns
    it off; exactly brake_light_regen_on_a (weak) from a dark one leaves it dark: both
    thresholds are strict."""
    c = make_bench().config
    level_a = c.brake_light_regen_off_a if lit else c.brake_light_regen_on_a
    bench = make_bench(coast_regen_weak_a=level_a)
    bench.kers_level = start_level
    rolling(bench)
    assert bench.run_s(1.0).brake_light is lit
    bench.kers_level = 1
    out = bench.run_s(1.0)
    assert -out.motor_current_cmd_a == level_a and not out.brake_light


def test_a_brake_light_set_below_1_a_stays_dark_while_driving(
        make_bench: Callable[..., "Bench"]) -> None:
    """Thresholds below 1 A (a sensitive light): driving, no regen at all, leaves it dark; a
    coast regen of 0.6 A lights it."""
    bench = make_bench(brake_light_regen_on_a=0.5, brake_light_regen_off_a=0.2,
                       coast_regen_weak_a=0.6)
    bench.kers_level = 1
    bench.start()
    bench.speed_mps = 3.0
    bench.throttle(0.5)
    out = bench.run_s(0.5)
    assert out.motor_current_cmd_a > 0.0 and not out.brake_light
    bench.throttle(0.0)
    out = bench.run_s(1.0)
    assert -out.motor_current_cmd_a == pytest.approx(0.6) and out.brake_light


def test_speed_estimate_from_the_hall_period(bench: "Bench") -> None:
    out = rolling(bench, speed_mps=5.0).run(100)
    assert out.speed_est_mps == pytest.approx(5.0, abs=0.005)


def test_soc_estimate_of_a_resting_pack(bench: "Bench") -> None:
    bench.battery_v = 37.4  # 3.74 V a cell: 50 % on the M365 cells' curve
    out = bench.run(10)
    assert out.soc_est_pct == pytest.approx(50.0, abs=1.0)


def test_the_soc_sag_correction_takes_the_battery_current_bus_less_bank(
        make_bench: Callable[..., "Bench"]) -> None:
    """The battery's current is the bus current less the bank's: 10 A on the bus alone and
    10 A into a charging bank with none on the bus both load the battery by 10 A, and both
    estimate the same SOC, above that of the pack at rest."""
    loaded, charging, resting = make_bench(), make_bench(), make_bench()
    loaded.bus_a = 10.0
    charging.bank_a = -10.0
    socs = [b.run(10).soc_est_pct for b in (loaded, charging, resting)]
    assert socs[0] == socs[1] > socs[2] + 1.0


def test_bank_soe_output(bench: "Bench") -> None:
    bench.bank_v = 54.0
    assert bench.run(3).bank_soe_pct == pytest.approx(100.0, abs=0.2)


def test_reset_returns_to_power_up(bench: "Bench") -> None:
    rolling(bench).throttle(0.5)
    bench.run(20)
    bench.controller.reset()
    assert bench.controller.state == states.INIT
    out = bench.step()  # one frame is not yet a timeout; throttle open keeps INIT
    assert out.state == states.INIT and out.motor_current_cmd_a == 0.0


def test_lowpass_never_charges_the_bank_from_a_battery_at_the_bus_current_limit(
        make_bench: Callable[..., "Bench"]) -> None:
    """A full-throttle start on the stock controller's 17 A input limit: the motor gets less
    than its command, so the command's bus-current estimate (18.8 A here) overstates what the
    bus draws. The low-pass followed that estimate up to 18.7 A; when the throttle eased
    (estimate below 17 A) with the bus still at its 17 A limit, the filter's tail, above the
    demand, charged the bank from the battery: 17 + 1.4 A out of the battery (17.7 A on the
    first 60 s of m365-urban with lowpass_tau_s = 0.5)."""
    bench = make_bench(split_mode="lowpass", lowpass_tau_s=0.5)
    bench.bank_v = 45.0
    rolling(bench, speed_mps=6.0)
    bench.bus_a = 17.0  # what the inverter's limit lets through, at any throttle here
    bench.throttle(1.0)
    bench.run_s(3.0)  # six filter time constants: the battery's share has settled
    bench.throttle(0.85)
    for _ in range(500):
        out = bench.run(1)
        battery_a = bench.bus_a - out.supercap_current_cmd_a
        assert battery_a <= 17.0 + 0.05, battery_a


def test_each_state_code_is_its_index_in_names() -> None:
    """FW_STATUS carries the state code and its value table names the codes by states.NAMES."""
    assert [getattr(states, name) for name in states.NAMES] == list(range(len(states.NAMES)))
