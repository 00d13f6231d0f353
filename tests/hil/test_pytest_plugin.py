"""The pytest plugin shipped with the package, used the way a user's test would use it."""

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from firmware import adc, faults, states
from firmware.config import FirmwareConfig
from firmware.controller import Controller
from hil.scenario import load_vehicle
from plant.scooter import Scooter

pytest_plugins = ["pytester"]

README = Path(__file__).resolve().parents[2] / "README.md"


# --- the fixtures, directly (the entry point loads the plugin into this session too) ------------

def test_fw_config_defaults_to_the_bench_preset(fw_config):
    assert isinstance(fw_config, FirmwareConfig)
    assert fw_config == load_vehicle("m365-bench")[1].firmware


@pytest.mark.regen_vehicle("m365")
def test_the_marker_chooses_the_preset_for_config_frames_and_plant(fw_config, frames, plant):
    assert fw_config == load_vehicle("m365")[1].firmware
    assert isinstance(plant, Scooter) and plant.config == load_vehicle("m365")[1].plant
    assert not frames.bank_fitted and frames.adc(battery_v=39.0).supercap_voltage_counts == 0


def test_controller_is_fresh_and_in_init(controller, fw_config):
    assert isinstance(controller, Controller) and controller.config == fw_config
    assert controller.state == states.INIT


def test_plant_is_the_preset_scooter_at_rest_with_seed_1(plant):
    assert plant.seed == 1 and plant.speed_mps == 0.0


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.25, 0.5, 0.9, 1.0])
def test_lever_fractions_read_back_as_given_after_the_deadband(frames, fw_config, fraction):
    c = fw_config
    counts = frames.throttle_counts(fraction)
    assert not adc.lever_fault(counts, c.throttle_valid_min_counts, c.throttle_valid_max_counts)
    reading = adc.lever_counts_to_fraction(counts, c.throttle_idle_counts,
                                           c.throttle_full_counts, c.throttle_deadband)
    assert reading == pytest.approx(fraction, abs=1e-3)


@pytest.mark.parametrize("current_a", [-20.0, -1.5, 0.0, 3.0, 25.0])
def test_currents_read_back_within_one_adc_count(frames, fw_config, current_a):
    c = fw_config
    counts = frames.bus_current_counts(current_a)
    ma = adc.acs712_mv_to_ma(adc.ads1015_counts_to_mv(counts, c.ads1015_full_scale_mv,
                                                      c.ads1015_full_scale_counts),
                             c.bus_current_zero_mv, c.bus_current_sensitivity_mv_per_a,
                             c.bus_current_polarity)
    one_count_a = c.ads1015_full_scale_mv / c.ads1015_full_scale_counts / \
        c.bus_current_sensitivity_mv_per_a
    assert ma / 1000.0 == pytest.approx(current_a, abs=one_count_a)


def test_battery_voltage_reads_back_within_one_adc_count(frames, fw_config):
    c = fw_config
    tap_mv = adc.ads1015_counts_to_mv(frames.battery_voltage_counts(39.0), c.ads1015_full_scale_mv,
                                      c.ads1015_full_scale_counts)
    volts = adc.divider_mv_to_bus_mv(tap_mv, c.battery_divider_top_ohm,
                                     c.battery_divider_bottom_ohm) / 1000.0
    ratio = (c.battery_divider_top_ohm + c.battery_divider_bottom_ohm) / c.battery_divider_bottom_ohm
    assert volts == pytest.approx(39.0, abs=ratio * 3.0 / 1000.0)


def test_counters_wrap_at_15_and_rider_input_comes_every_rider_cycle(frames, fw_config):
    seen = [frames.inputs() for _ in range(40)]
    assert [i.adc.counter for i in seen] == [k % 15 for k in range(40)]
    riders = [k for k, i in enumerate(seen) if i.rider is not None]
    assert riders == list(range(0, 40, fw_config.rider_cycle_steps))
    assert all(i.adc.crc_ok and i.wheel.crc_ok for i in seen)


def test_step_takes_physical_values_and_the_controller_reads_them(controller, frames):
    frames.power_up(controller)
    out = frames.run(controller, 0.5, throttle=0.5, speed_mps=4.0, battery_v=39.0)
    assert out.fault_bits == 0
    assert out.motor_current_cmd_a > 0.0
    assert out.speed_est_mps == pytest.approx(4.0, abs=0.02)


def test_a_negative_speed_rolls_back_hall_reverse_set_at_the_speeds_period(frames):
    """WHEEL_SPEED's HallReverse: a negative speed_mps is that speed backwards (the Hall
    period has no sign); 0 and forward speeds send forward."""
    back, ahead = (frames.inputs(speed_mps=s).wheel for s in (-4.3, 4.3))
    assert back.hall_reverse and not ahead.hall_reverse
    assert back.hall_period_us == ahead.hall_period_us < frames.hall_period_us(0.0)
    assert not frames.inputs(speed_mps=0.0).wheel.hall_reverse


def test_corrupt_and_dropped_frames_reach_the_controller_as_such(controller, frames):
    frames.power_up(controller)
    out = frames.run(controller, 0.05, speed_mps=3.0, corrupt=("adc",))
    assert out.fault_bits & faults.E2E_ERROR
    with pytest.raises(ValueError, match="unknown frame 'esc'"):
        frames.inputs(drop=("esc",))


def test_other_input_fields_pass_through_to_inputs(frames):
    from firmware.io import AdcFrame, Inputs, RiderFrame, TargetFrame, WheelFrame

    target = TargetFrame(counter=7, crc_ok=False, target_speed_mps=3.5, enable=True)
    values = {"target": target, "temperature_c": 61.5,
              "adc_earlier": (AdcFrame(3, True, 1000, 1000, 1000, 1000),),
              "wheel_earlier": (WheelFrame(3, True, 900, 12),),
              "rider_earlier": (RiderFrame(3, True, 662, 662, False, 0),),
              "target_earlier": (target._replace(counter=6),)}
    # every field beyond the three frames the helper builds (a new one needs a value here)
    assert set(values) == set(Inputs._fields) - {"adc", "wheel", "rider"}
    assert all(v != Inputs._field_defaults[f] for f, v in values.items())
    got = frames.inputs(speed_mps=2.0, **values)
    assert {f: getattr(got, f) for f in values} == values
    assert got.adc is not None and got.wheel is not None  # the frames are still built
    with pytest.raises(TypeError):
        frames.inputs(no_such_input=1)


def test_frames_built_before_a_step_go_in_as_those_a_late_step_found_queued(controller,
                                                                           frames):
    """Three SENSOR_ADC and WHEEL_SPEED frames in one step, each with the next counter: a clean
    link (the newest alone jumped by 3 and was rejected at every such step: E2E_ERROR)."""
    frames.power_up(controller)
    ride = {"throttle": 0.5, "speed_mps": 4.0}
    for _ in range(100):
        out = frames.step(controller, adc_earlier=(frames.adc(controller), frames.adc(controller)),
                          wheel_earlier=(frames.wheel(controller, speed_mps=4.0),
                                         frames.wheel(controller, speed_mps=4.0)), **ride)
        assert out.fault_bits == 0
    assert out.motor_current_cmd_a > 5.0


def test_target_speed_goes_out_as_speed_target_at_its_dbc_cycle(controller, frames):
    """A firmware test of target tracking no longer builds TargetFrames and their alive
    counters by hand (stepping the counter by one per period gave E2E_ERROR)."""
    from firmware import states

    sent = [frames.inputs(target_speed_mps=4.0).target for _ in range(21)]
    every = round(0.020 / frames.config.control_period_s)  # SPEED_TARGET: 20 ms in the DBC
    assert [i for i, t in enumerate(sent) if t is not None] == [0, every, 2 * every]
    assert [t.counter for t in sent if t is not None] == [0, 1, 2]
    assert all(t.enable and t.crc_ok and t.target_speed_mps == 4.0 for t in sent if t)
    assert frames.inputs().target is None  # no target_speed_mps: no SPEED_TARGET
    frames.power_up(controller)
    out = frames.run(controller, 2.0, target_speed_mps=4.0, speed_mps=2.0)
    assert out.state == states.CRUISE and out.motor_current_cmd_a > 0.0 and out.fault_bits == 0
    out = frames.run(controller, 0.2, target_speed_mps=4.0, target_enable=False, speed_mps=2.0)
    # back to the rider, whose throttle is released: coast regeneration
    assert out.state == states.REGEN and out.motor_current_cmd_a < 0.0
    dropped = [frames.inputs(target_speed_mps=4.0, drop="target").target for _ in range(21)]
    assert dropped == [None] * 21
    with pytest.raises(ValueError, match="give target_speed_mps or target, not both"):
        frames.inputs(target_speed_mps=4.0, target=sent[0])


def test_raw_counts_go_into_the_frames_as_given_with_counters_and_crc_kept(frames, fw_config):
    c = fw_config
    first = frames.inputs(speed_mps=4.0, brake_counts=c.brake_full_counts, bus_current_counts=812,
                          battery_voltage_counts=1301, supercap_voltage_counts=17,
                          supercap_current_counts=790)
    assert first.rider.brake_counts == c.brake_full_counts
    assert first.rider.throttle_counts == frames.throttle_counts(0.0)  # the others from values
    assert first.adc[2:] == (812, 1301, 17, 790)
    assert first.wheel.hall_period_us == frames.hall_period_us(4.0)
    second = frames.inputs(hall_period_us=4321, hall_edges=200, throttle_counts=3000)
    assert second.wheel[2:4] == (4321, 200)
    assert second.adc.counter == first.adc.counter + 1 and second.adc.crc_ok
    with pytest.raises(ValueError, match="brake or brake_counts, not both"):
        frames.inputs(brake=0.5, brake_counts=3000)


def test_raw_battery_counts_carry_a_passive_bank_with_them(frames):
    """A passive bank sits at the battery's voltage: with the battery given as counts, the
    bank's reading is the one for the voltage those counts stand for, not the 38 V default."""
    counts = frames.battery_voltage_counts(41.5)
    adc = frames.inputs(battery_voltage_counts=counts).adc
    assert adc.battery_voltage_counts == counts
    assert adc.supercap_voltage_counts == frames.bank_voltage_counts(41.5)
    assert adc.supercap_voltage_counts != frames.bank_voltage_counts(38.0)


def test_raw_readings_are_whole_counts_and_frames_are_not_keywords(controller, frames, fw_config):
    with pytest.raises(ValueError, match=r"brake_counts=3475.9: a raw reading is a whole number"):
        frames.inputs(brake_counts=3475.9)
    with pytest.raises(TypeError, match="unexpected keyword argument 'adc'"):
        frames.inputs(adc=None)
    assert frames.periods() == 0  # refused calls take no period
    out = frames.power_up(controller, brake_counts=fw_config.brake_idle_counts)
    assert out.fault_bits == 0  # raw lever counts at rest instead of the fractions


@pytest.mark.parametrize("values, said", [
    ({"throttle": "0.5"}, "throttle='0.5': a number"),
    ({"speed_mps": None, "battery_v": [38.0]}, r"battery_v=\[38.0\]: a number"),
    ({"target_speed_mps": "4"}, "target_speed_mps='4': a number"),
    ({"brake_counts": None}, "brake_counts=None: a raw reading is a whole number"),
    ({"drop": None}, "drop=None: a frame's name or several"),
    ({"corrupt": 3}, "corrupt=3: a frame's name or several"),
])
def test_a_value_of_the_wrong_type_is_refused_naming_it(controller, frames, values, said):
    """They were TypeErrors from inside the helper ('>' not supported between 'str' and
    'float', 'NoneType' object is not iterable), naming no argument."""
    with pytest.raises(ValueError, match=f"^{said}"):
        frames.step(controller, **values)
    assert frames.periods(controller) == 0


@pytest.mark.parametrize("values,why", [
    ({"throttle_counts": 2500}, "no fault active: the throttle never read at rest"),
    ({"throttle_counts": 0}, "active faults: THROTTLE_FAULT")])
def test_a_power_up_that_never_leaves_init_says_why(controller, frames, values, why):
    with pytest.raises(AssertionError, match=f"still in INIT after 1 s at rest \\({why}"):
        frames.power_up(controller, limit_s=1.0, **values)


def test_a_power_up_into_a_fault_is_an_assertion_naming_the_state_and_faults(fw_config,
                                                                            frames):
    """power_up returned the controller in FAULT (CAN_TIMEOUT) as powered up: it only checked
    that the state was no longer INIT."""
    with pytest.raises(AssertionError, match=r"still in FAULT after 1 s at rest "
                                             r"\(active faults: CAN_TIMEOUT\)"):
        frames.power_up(Controller(fw_config), limit_s=1.0, drop="rider")
    with pytest.raises(AssertionError, match=r"still in FAULT after 1 s at rest \(active faults"):
        frames.power_up(Controller(fw_config), limit_s=1.0, corrupt="adc")
    with pytest.raises(AssertionError, match="powered up into IDLE with faults active: "
                                             "BATTERY_UNDERVOLTAGE$"):
        frames.power_up(Controller(fw_config), battery_v=30.0)


def test_power_up_holds_a_given_brake_and_refuses_an_open_throttle(controller, frames):
    """The brake and throttle given were replaced by 0.0 without a word."""
    out = frames.power_up(controller, brake=1.0)
    assert out.state == states.REGEN and out.brake_light and out.fault_bits == 0
    with pytest.raises(ValueError, match=r"power_up\(throttle=0.5\): the safe-start interlock "
                                         r"clears only with the throttle at rest"):
        frames.power_up(controller, throttle=0.5)


def test_one_frames_helper_drives_several_controllers(fw_config, frames):
    """The alive counters and the period count lived in the helper: the second controller
    powered up moved them on, and the first then saw a jump (E2E_ERROR)."""
    a, b = Controller(fw_config), Controller(fw_config)
    frames.power_up(a)
    frames.power_up(b)
    assert frames.run(a, 0.1, throttle=0.5, speed_mps=3.0).fault_bits == 0
    assert frames.run(b, 0.1, speed_mps=3.0).fault_bits == 0
    assert frames.periods(a) == frames.periods(b) > 50  # its own periods each
    first = frames.inputs(Controller(fw_config))  # a third starts its own sequence
    assert first.adc.counter == 0 and first.rider is not None and frames.periods() == 0


def test_history_lists_each_step_of_a_hold_with_its_time_state_and_faults(fw_config, frames):
    """run gave only the last step's outputs: a fault that came and went during a hold, or
    when a state began, could not be seen."""
    controller, other = Controller(fw_config), Controller(fw_config)
    frames.power_up(controller)
    powered = len(frames.history(controller))
    assert powered == frames.periods(controller) and frames.history(other) == []
    frames.run(controller, 0.2, throttle=0.5, speed_mps=4.0)
    frames.run(controller, 0.2, brake=0.5, speed_mps=4.0)
    last = frames.step(controller, speed_mps=4.0)
    steps = frames.history(controller)
    period = fw_config.control_period_s
    assert len(steps) == powered + 201 and steps[-1].outputs == last
    assert [s.t_s for s in steps[:3]] == [0.0, period, 2 * period]
    assert steps[-1].t_s == pytest.approx(200 * period + steps[powered].t_s)
    states_seen = [s.state for s in steps[powered:]]
    drive_to_regen = states_seen.index("REGEN")
    assert set(states_seen[:drive_to_regen]) == {"DRIVE"} and 100 <= drive_to_regen <= 105
    assert all(s.faults == () for s in steps)
    # a fault that clears again within a hold: the last outputs show none, the history shows it
    frames.power_up(other)
    frames.run(other, 0.1, drop="adc")
    end = frames.run(other, 1.0)
    seen = {fault for s in frames.history(other) for fault in s.faults}
    assert end.fault_bits == 0 and seen == {"CAN_TIMEOUT"}


def test_target_frames_to_drop_or_corrupt_need_a_target_speed(frames):
    """Without target_speed_mps no SPEED_TARGET is sent: drop="target" did nothing, silently."""
    for name in ("drop", "corrupt"):
        with pytest.raises(ValueError, match=f"{name}='target' without target_speed_mps"):
            frames.inputs(**{name: ("adc", "target")})
    assert frames.periods() == 0


@pytest.mark.parametrize("seconds", [-5, 0, 0.0, math.nan, math.inf])
def test_a_duration_is_seconds_above_zero(controller, frames, seconds):
    """frames.run(c, -5) ran one period."""
    with pytest.raises(ValueError, match=r"seconds=.*: a duration in seconds, above zero"):
        frames.run(controller, seconds)
    with pytest.raises(ValueError, match=r"limit_s=.*: a duration in seconds, above zero"):
        frames.power_up(controller, limit_s=seconds)
    assert frames.periods(controller) == 0
    assert frames.run(controller, 0.0001).state == states.INIT  # under a period: one period


@pytest.mark.parametrize("seconds,periods", [(0.003, 2), (0.005, 3), (0.007, 4), (0.009, 5),
                                             (0.001, 1)])
def test_a_duration_is_the_nearest_whole_number_of_periods_a_half_rounded_up(controller, frames,
                                                                              seconds, periods):
    """round() took halves to even: 0.005 s at 2 ms was 2 periods and 0.007 s 4."""
    assert frames.config.control_period_s == 0.002
    frames.run(controller, seconds)
    assert frames.periods(controller) == periods


def test_something_that_is_not_a_controller_is_a_type_error_saying_so(frames):
    """frames.step("x") was AttributeError: 'str' object has no attribute 'step' (looked up
    before the frames were built, where the helper's TypeError is)."""
    for call in (lambda: frames.step("x"), lambda: frames.run("x", 0.1),
                 lambda: frames.power_up("x")):
        with pytest.raises(TypeError, match=r"^frames: 'x' is not a controller"):
            call()


class _Slotted:
    """A wrapper of a test's that takes no weak reference."""
    __slots__ = ("inner",)

    def __init__(self, inner):
        self.inner = inner

    def step(self, inputs):
        return self.inner.step(inputs)


def test_a_wrapper_with_a_step_method_is_driven_as_a_controller(fw_config, frames):
    """A @dataclass wrapper (unhashable) or one with __slots__ (no weak reference) was refused
    as "not a controller": the per-controller links were a WeakKeyDictionary."""
    from dataclasses import dataclass

    @dataclass
    class Logged:
        inner: Controller

        def step(self, inputs):
            return self.inner.step(inputs)

    for wrapper in (Logged(Controller(fw_config)), _Slotted(Controller(fw_config))):
        assert frames.power_up(wrapper).state == states.IDLE
        assert frames.run(wrapper, 0.5, throttle=0.5, speed_mps=4.0).motor_current_cmd_a > 0
    twins = [Logged(Controller(fw_config)), Logged(Controller(fw_config))]  # equal, not one
    frames.step(twins[0])
    assert [frames.periods(t) for t in twins] == [1, 0]


def test_a_power_up_limit_shorter_than_the_safe_start_time_is_refused_naming_both(controller,
                                                                                  frames):
    """limit_s=0.1 said "the throttle never read at rest for the safe-start time (raw counts
    given open?)": the limit, not the throttle, was the cause."""
    assert frames.config.safe_start_zero_s == 0.5
    with pytest.raises(ValueError, match=r"power_up\(limit_s=0.1\): shorter than the "
                                         r"firmware's safe_start_zero_s \(0.5 s\)"):
        frames.power_up(controller, limit_s=0.1)
    assert frames.periods(controller) == 0
    assert frames.power_up(controller, limit_s=0.5).state == states.IDLE  # it is enough


def test_a_voltage_goes_out_as_the_nearest_count(controller, frames, fw_config):
    """34.0 V is 1181 counts, read as 33.99 V: a test "at 34 V" never saw the under-voltage
    recover at 34 V. Half a count more gets there."""
    c, volt = fw_config, frames.battery_volts_per_count
    assert frames.battery_voltage_v(1) == volt and 0.02 < volt < 0.04
    assert abs(frames.battery_voltage_v(frames.battery_voltage_counts(34.0)) - 34.0) <= volt / 2
    frames.power_up(controller)
    assert frames.run(controller, 0.5, battery_v=c.battery_undervoltage_v - 1.0).fault_bits \
        & faults.BATTERY_UNDERVOLTAGE
    recover_v = c.battery_undervoltage_recover_v
    assert frames.battery_voltage_v(frames.battery_voltage_counts(recover_v)) < recover_v
    assert frames.run(controller, 1.0, battery_v=recover_v).fault_bits \
        & faults.BATTERY_UNDERVOLTAGE
    assert frames.run(controller, 1.0, battery_v=recover_v + volt / 2).fault_bits == 0


def test_the_regen_law_on_raw_counts(controller, frames, fw_config):
    """At 5 m/s on 38 V: a touch of the lever past its deadband asks for the minimum regen
    current; the full lever for more than the battery may take, so the command is its charge
    limit through the power balance (5 A x 38 V / 23.75 V back-EMF = 8 A); a lever reading
    past its valid range is a brake sensor fault and no regen."""
    c = fw_config
    touch = c.brake_idle_counts + math.ceil(c.brake_deadband * (c.brake_full_counts
                                                                 - c.brake_idle_counts)) + 1
    frames.power_up(controller)
    frames.run(controller, 0.3, speed_mps=5.0)
    out = frames.run(controller, 0.3, speed_mps=5.0, brake_counts=touch)
    assert out.fault_bits == 0
    assert out.motor_current_cmd_a == pytest.approx(-c.min_regen_current_a, abs=0.05)
    out = frames.run(controller, 0.3, speed_mps=5.0, brake_counts=c.brake_full_counts)
    bemf_v = c.motor_bemf_v_per_mps * 5.0
    assert c.max_regen_current_a > c.battery_charge_current_limit_a * 38.0 / bemf_v
    assert out.motor_current_cmd_a == pytest.approx(
        -c.battery_charge_current_limit_a * 38.0 / bemf_v, abs=0.05)
    out = frames.run(controller, 0.1, speed_mps=5.0, brake_counts=c.brake_valid_max_counts + 50)
    assert out.fault_bits & faults.BRAKE_SENSOR_FAULT and out.motor_current_cmd_a == 0.0


def test_a_misspelt_value_is_named_with_what_the_helper_takes(controller, frames):
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'throtle' "
                                        r"\(did you mean 'throttle'\?"):
        frames.run(controller, 0.01, throtle=0.5)
    with pytest.raises(TypeError, match="'brake_count' .*did you mean 'brake_counts'"):
        frames.inputs(brake_count=3000)


def test_drop_and_corrupt_take_one_frame_name_as_a_string(frames):
    got = frames.inputs(drop="wheel", corrupt="adc")
    assert got.wheel is None and got.adc is not None and not got.adc.crc_ok
    assert got.rider is not None and got.rider.crc_ok


def test_the_kers_level_is_taken_by_name_or_code_and_refused_otherwise(controller, frames):
    """The config spells it "strong", the frame carries 3: the name crashed inside the
    controller with a bare TypeError."""
    assert frames.rider(kers_level="strong").kers_level == frames.rider(kers_level=3).kers_level
    frames.power_up(controller)
    assert frames.step(controller, kers_level="weak").fault_bits == 0
    for bad in ("turbo", 7, 2.0):
        with pytest.raises(ValueError, match="kers_level .*: expected 0..3 or weak, medium, strong"):
            frames.rider(kers_level=bad)


def test_a_tuple_parameter_may_be_given_as_a_tuple_in_the_mapping_form(sil):
    from hil.pytest_plugin import _override_list

    table = (3.0, 3.5, 3.7, 3.9, 4.0, 4.2)
    assert _override_list({"plant.battery.cell_ocv_v": table, "firmware.cruise_enabled": False}) \
        == ("plant.battery.cell_ocv_v=3.0,3.5,3.7,3.9,4.0,4.2", "firmware.cruise_enabled=false")
    ride = sil("m365-urban", duration_s=0.5, overrides={"plant.battery.cell_ocv_v": list(table)})
    assert ride.status == "completed"


def test_sil_returns_the_summary_and_the_signals_as_columns(sil):
    ride = sil("m365-urban", duration_s=5, overrides=["firmware.kers_level=strong"])
    assert ride.status == "completed" and ride.summary["duration_s"] == pytest.approx(5.0)
    assert ride.summary["overrides"] == ["firmware.kers_level=strong"]
    speed = ride.signals["speed_mps"]
    assert len(speed) == len(ride.signals["t_s"]) == 501 and speed.max() > 0.5  # and 5.0
    assert (ride.out_dir / "summary.json").is_file()


def test_hil_run_is_two_processes_over_udp_multicast_and_matches_sil(hil_run, sil):
    hil = hil_run("m365-urban", duration_s=3)
    s = hil.summary
    assert s["status"] == "completed" and s["interface"] == "udp_multicast"
    assert s["processes"]["plant"] != s["processes"]["firmware"]
    assert s["frames_lost"] == 0 and s["e2e_errors"] == 0
    same = sil("m365-urban", duration_s=3)
    for name, column in same.signals.items():
        np.testing.assert_array_equal(hil.signals[name], column, err_msg=name)


def test_hil_run_skips_where_no_multicast_works(hil_run, monkeypatch):
    from hil import bus

    monkeypatch.setattr(bus, "multicast_problem", lambda *args, **kwargs: "no route to host")
    monkeypatch.delenv("REGEN_HIL_REQUIRE_BUS", raising=False)  # (.ci/run sets it)
    with pytest.raises(pytest.skip.Exception, match="no udp_multicast bus here"):
        hil_run("m365-urban", duration_s=1)


def test_hil_run_fails_where_no_multicast_works_and_the_bus_is_required(hil_run, monkeypatch):
    """CI sets REGEN_HIL_REQUIRE_BUS=1: on a machine without multicast every HIL test was
    skipped, and the suite passed without one."""
    from hil import bus

    monkeypatch.setattr(bus, "multicast_problem", lambda *args, **kwargs: "no route to host")
    monkeypatch.setenv("REGEN_HIL_REQUIRE_BUS", "1")
    with pytest.raises(BaseException) as raised:  # (a skip too: it must not be one)
        hil_run("m365-urban", duration_s=1)
    assert raised.type is pytest.fail.Exception
    assert raised.match(r"no udp_multicast bus here: .*no route to host.*REGEN_HIL_REQUIRE_BUS=1")


def test_bad_arguments_are_refused_before_riding(sil, hil_run, replay):
    from hil.errors import UserError

    with pytest.raises(UserError, match="mode='lock-step': choose lockstep or realtime"):
        hil_run("m365-urban", duration_s=1, mode="lock-step")
    with pytest.raises(UserError, match="record_hz=0: must be above 0"):
        sil("m365-urban", duration_s=1, record_hz=0)
    with pytest.raises(UserError, match=r"record_hz=30: .* use 500/N Hz \(e.g. 29.4118 or 31.25\)"):
        sil("m365-urban", duration_s=1, record_hz=30)
    with pytest.raises(TypeError, match=r"^sil\(\) got an unexpected keyword argument 'duration'"):
        sil("m365-urban", duration=1)
    with pytest.raises(TypeError, match=r"^replay\(\) got an unexpected keyword argument "
                                        r"'scenaro'"):
        replay("bus.log", scenaro="m365-urban")
    # overrides may be a mapping; a bad value is named as the test wrote it
    with pytest.raises(UserError, match=r"^overrides\['firmware.kers_level'\]='bogus': "):
        sil("m365-urban", duration_s=1, overrides={"firmware.kers_level": "bogus"})


@pytest.mark.parametrize("given, said", [
    ({"duration_s": 0}, "duration_s=0: duration must be a positive number of seconds"),
    ({"duration_s": 1e9}, "duration_s=1000000000.0: at plant.step_s 0.001 s this ride is "
                          "1e+12 plant steps, more than the 1e+08 any real ride needs (an "
                          "1800 s cycle at 1 ms is 1.8e+06): give a shorter duration_s"),
    ({"seed": -1}, "seed=-1: must be 0 or more"),
    # sil rode seed 1.5 (summary.json's seed, which --seed cannot take); hil_run's nodes failed
    # on it; seed='1' was a TypeError from inside hil/scenario.py
    ({"seed": 1.5}, "seed=1.5: must be a whole number, 0 or more"),
    ({"seed": "1"}, "seed='1': must be a whole number, 0 or more"),
    ({"overrides": {"firmware.kers_level": 3}},
     "overrides['firmware.kers_level']=3: firmware.kers_level: '3' is not one of"),
    ({"overrides": ["firmware.kers_level=strong", "firmware.kers_level=3"]},
     "overrides[1]='firmware.kers_level=3': firmware.kers_level: '3' is not one of"),
    ({"overrides": ["firmware.kers_level"]},
     "overrides[0]='firmware.kers_level': expected NAME=VALUE"),
    # these were TypeErrors from inside hil/ ('NoneType' object is not iterable, ...)
    ({"overrides": None}, "overrides=None: a list of 'NAME=VALUE' texts or a {name: value} dict"),
    ({"overrides": ["firmware.kers_level=strong", 3]}, "overrides[1]=3: expected a 'NAME=VALUE'"),
    ({"scenario": None}, "scenario=None: a built-in's name or a path"),
    ({"scenario": {"vehicle": "m365"}}, "scenario={'vehicle': 'm365'}: a built-in's name"),
    ({"record_hz": "50"}, "record_hz='50': must be a number of Hz"),
])
def test_an_argument_refused_is_named_as_the_test_wrote_it(sil, hil_run, given, said):
    """They were named as the command line spells them: --duration 0, --seed -1,
    --set firmware.kers_level=3."""
    from hil.errors import UserError

    for run in (sil, hil_run):  # refused before the bus is looked for
        with pytest.raises(UserError) as refused:
            run(**{"scenario": "m365-urban", "duration_s": 1, **given})
        assert str(refused.value).startswith(said), str(refused.value)
        assert "--" not in str(refused.value)


def test_replay_names_its_arguments_as_the_test_wrote_them(replay, tmp_path):
    from hil.errors import UserError

    (tmp_path / "bench.csv").write_text(BENCH_ROWS)
    with pytest.raises(UserError, match=r"^overrides\['plant.battery.capacity_ah'\]=3: a "
                                        "replay runs the firmware alone"):
        replay(tmp_path / "bench.csv", overrides={"plant.battery.capacity_ah": 3})
    with pytest.raises(UserError, match=r"^vehicle='nosuch': unknown vehicle 'nosuch'"):
        replay(tmp_path / "bench.csv", vehicle="nosuch")
    # these were TypeErrors from inside pathlib and hil/scenario.py
    for given, said in [({"recording": None}, "recording=None: a bus log's or bench CSV's path"),
                        ({"vehicle": 3}, "vehicle=3: a built-in's name or a path"),
                        ({"scenario": 3}, "scenario=3: a built-in's name or a path"),
                        ({"overrides": None}, "overrides=None: a list of 'NAME=VALUE'")]:
        with pytest.raises(UserError) as refused:
            replay(**{"recording": tmp_path / "bench.csv", **given})
        assert str(refused.value).startswith(said), str(refused.value)


@pytest.mark.parametrize("duration_s, said", [
    (0, "duration_s=0: duration must be a positive number of seconds"),
    (-1, "duration_s=-1: duration must be a positive number of seconds"),
    (math.nan, "duration_s=nan: duration must be a positive number of seconds"),
    ("1", "duration_s='1': duration must be a positive number of seconds"),
    (0.001, "duration_s=0.001: shorter than one step of this replay (0.002 s, "),
])
def test_a_replay_duration_is_refused_as_the_command_line_refuses_it(replay, tmp_path,
                                                                      duration_s, said):
    """It went to the replay unchecked: 0, -1 and 0.001 replayed one command and said
    "completed", nan and '1' raised a ValueError and a TypeError from inside hil/replay.py."""
    from hil.errors import UserError

    (tmp_path / "bench.csv").write_text(BENCH_ROWS)
    with pytest.raises(UserError) as refused:
        replay(tmp_path / "bench.csv", duration_s=duration_s)
    assert str(refused.value).startswith(said), str(refused.value)


def test_a_study_preset_rides_its_study_plant_in_sil_and_is_refused_on_the_bus(sil, hil_run,
                                                                            replay, tmp_path):
    from hil.errors import UserError

    ride = sil("ev-throttle-brake", duration_s=0.5)
    assert ride.summary["layout"] == "single_wheel" and ride.status == "completed"
    assert ride.signals["speed_mps"][-1] > 0.0
    for run in (lambda: hil_run("ev-throttle-brake", duration_s=1),
                lambda: replay(tmp_path / "bench.csv", scenario="ev-throttle-brake")):
        with pytest.raises(UserError, match="only 'scooter' layouts ride over CAN"):
            run()


def test_a_scenario_or_vehicle_path_may_be_a_pathlib_path(sil, hil_run, replay, tmp_path):
    """sil(Path(...) / "brake.toml") was TypeError: argument of type 'PosixPath' is not
    iterable, from inside hil/scenario.py; hil_run's and replay's scenario and vehicle too."""
    from hil.errors import UserError
    from hil.scenario import DATA

    scenarios, vehicles = DATA / "scenarios", DATA / "vehicles"
    ride = sil(scenarios / "m365-urban.toml", duration_s=0.5)
    assert ride.status == "completed" and ride.summary["scenario"] == "m365-urban"
    assert len(ride.signals["t_s"]) == 51  # 0.5 s at 100 Hz, and its end
    with pytest.raises(UserError, match="only 'scooter' layouts ride over CAN"):  # not TypeError
        hil_run(scenarios / "ev-throttle-brake.toml", duration_s=1)
    (tmp_path / "bench.csv").write_text(BENCH_ROWS)
    got = replay(tmp_path / "bench.csv", scenario=scenarios / "m365-urban-nobank.toml",
                 vehicle=vehicles / "m365-bench.toml")
    assert got.status == "completed" and got.summary["scenario"] == "m365-urban-nobank"
    assert got.summary["vehicle"] == "m365-bench"


def test_a_failed_run_without_signals_says_how_it_ended(hil_run, monkeypatch):
    from hil import harness

    monkeypatch.setattr(harness, "run_hil", lambda *args, **kwargs: {
        "status": "failed: plant node exited early: boom"})
    with pytest.raises(AssertionError, match="wrote no signals.csv: failed: plant node exited "
                                             "early: boom"):
        hil_run("m365-urban", duration_s=1)


BENCH_ROWS = ("t_s,bus_current_a,battery_voltage_v,supercap_voltage_v,supercap_current_a,"
              "speed_mps,throttle,brake\n") + "".join(f"{k * 0.002:.3f},0,38.5,38.5,0,0,0,0\n"
                                                       for k in range(50))


def test_replay_uses_the_scenario_and_overrides_of_the_run_beside_the_recording(replay,
                                                                                 tmp_path):
    """As `regen-hil replay`: a run folder's summary.json names the firmware the recording
    came from; overrides given to replay apply on top; a scenario given is used as it is."""
    import json

    (tmp_path / "bench.csv").write_text(BENCH_ROWS)
    (tmp_path / "summary.json").write_text(json.dumps({
        "scenario_ref": "m365-urban-nobank", "overrides": ["firmware.max_drive_current_a=5"]}))
    got = replay(tmp_path / "bench.csv", overrides={"firmware.kers_level": "strong"})
    assert got.summary["scenario"] == "m365-urban-nobank" and got.summary["vehicle"] == "m365"
    assert got.summary["overrides"] == ["firmware.max_drive_current_a=5",
                                        "firmware.kers_level=strong"]
    assert got.summary["steps"] == 50 and got.status == "completed"
    named = replay(tmp_path / "bench.csv", scenario="m365-urban")
    assert named.summary["vehicle"] == "m365-bench" and named.summary["overrides"] == []


def test_replay_rides_the_vehicle_the_run_beside_the_recording_rode(replay, tmp_path):
    """A run ridden with --vehicle keeps it as vehicle_ref: its recording replays into that
    vehicle's firmware, as `regen-hil replay` does; vehicle= rides another."""
    import json

    (tmp_path / "bench.csv").write_text(BENCH_ROWS)
    (tmp_path / "summary.json").write_text(json.dumps({
        "scenario_ref": "m365-urban", "vehicle_ref": "m365", "overrides": []}))
    got = replay(tmp_path / "bench.csv")
    assert got.summary["scenario"] == "m365-urban" and got.summary["vehicle_ref"] == "m365"
    other = replay(tmp_path / "bench.csv", vehicle="m365-bench")
    assert other.summary["vehicle_ref"] == "m365-bench"


# --- as a user's own project would: pytester, the ini option, the README's examples -----------

def test_a_failed_assertion_on_the_outputs_says_the_state_and_faults_by_name(pytester):
    """Outputs' tuple repr, cut in its middle by pytest, lost ``state=3, f...16``: a regen
    command of 0 A did not say the battery over-voltage that cut it."""
    pytester.makepyfile("""
        def test_regen_over_full_battery(controller, frames):
            frames.power_up(controller)
            frames.run(controller, 0.3, speed_mps=5.0)
            out = frames.run(controller, 0.6, speed_mps=5.0, brake=1.0, battery_v=43.5)
            assert out.motor_current_cmd_a < 0
    """)
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*where 0.0 = Outputs(state=states.REGEN, "
                                 "fault_bits=faults.BATTERY_OVERVOLTAGE, motor_current_cmd_a=0.0*"])


def test_the_outputs_repr_rebuilds_them():
    from firmware.io import Outputs

    out = Outputs(motor_current_cmd_a=0.0, supercap_switch_closed=True, supercap_current_cmd_a=0.0,
                  brake_light=False, state=states.FAULT,
                  fault_bits=faults.CAN_TIMEOUT | faults.BATTERY_OVERVOLTAGE, last_fault_code=1,
                  speed_est_mps=4.0, soc_est_pct=58.4, bank_soe_pct=32.7)
    assert repr(out).startswith("Outputs(state=states.FAULT, "
                                "fault_bits=faults.CAN_TIMEOUT | faults.BATTERY_OVERVOLTAGE, ")
    assert eval(repr(out), {"Outputs": Outputs, "faults": faults, "states": states}) == out
    odd = out._replace(state=9, fault_bits=0)
    assert repr(odd).startswith("Outputs(state=9, fault_bits=0, motor_current_cmd_a=")


def test_a_controller_says_its_state_and_faults(controller, frames):
    """It was ``<firmware.controller.Controller object at 0x...>``: a failed
    ``assert controller.state == states.DRIVE`` said ``1 == 2`` and no more."""
    assert repr(controller) == "<Controller state=states.INIT, fault_bits=0>"
    frames.power_up(controller)
    frames.run(controller, 0.1, drop="adc")
    assert repr(controller) == "<Controller state=states.FAULT, fault_bits=faults.CAN_TIMEOUT>"


def test_the_ini_option_chooses_the_preset_and_the_marker_wins(pytester):
    pytester.makeini("[pytest]\nregen_hil_vehicle = m365\n")
    pytester.makepyfile("""
        import pytest

        def test_ini(frames):
            assert not frames.bank_fitted

        @pytest.mark.regen_vehicle("m365-bench")
        def test_marker(frames):
            assert frames.bank_fitted
    """)
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=2)


def test_a_vehicle_file_named_in_the_ini_is_read_beside_the_ini(pytester, monkeypatch):
    """pytest run from a subfolder (``cd tests && pytest``, an IDE) read the ini's relative
    vehicle path from there: unknown vehicle 'vehicles/mine.toml'."""
    from hil.scenario import DATA

    vehicle = DATA / "vehicles" / "m365.toml"
    (pytester.path / "vehicles").mkdir()
    (pytester.path / "vehicles" / "mine.toml").write_text(vehicle.read_text(encoding="utf-8"))
    pytester.makeini("[pytest]\nregen_hil_vehicle = vehicles/mine.toml\n")
    (pytester.path / "tests").mkdir()
    (pytester.path / "tests" / "test_mine.py").write_text(
        "def test_mine(frames):\n    assert not frames.bank_fitted\n")
    monkeypatch.chdir(pytester.path / "tests")
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=1)


def test_a_vehicle_the_ini_names_that_is_not_there_stops_the_run_once(pytester):
    """Each test errored with "unknown vehicle '/tmp/.../nope.toml'", naming neither the ini
    file nor its option."""
    pytester.makeini("[pytest]\nregen_hil_vehicle = vehicles/nope.toml\n")
    pytester.makepyfile("def test_a(frames):\n    pass\n\ndef test_b(controller):\n    pass\n")
    result = pytester.runpytest("-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    lines = [line for line in result.stderr.lines if line.strip()]
    ini = pytester.path / "tox.ini"  # (pytester's makeini)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"ERROR: {ini}: regen_hil_vehicle = vehicles/nope.toml: unknown "
                               f"vehicle 'vehicles/nope.toml': no file "
                               f"{pytester.path / 'vehicles' / 'nope.toml'} (the built-ins"), lines[0]
    assert "passed" not in result.stdout.str() and "error" not in result.stdout.str()


@pytest.mark.parametrize("where", ["ini", "-o"])
def test_a_misspelt_vehicle_in_the_ini_gets_the_did_you_mean_the_marker_gets(pytester, where):
    """-o regen_hil_vehicle=m365x said "unknown vehicle '/tmp/.../m365x': no such file", with
    no "did you mean m365?", where the marker said both."""
    pytester.makepyfile("def test_a(frames):\n    pass\n")
    if where == "ini":
        pytester.makeini("[pytest]\nregen_hil_vehicle = m365x\n")
        result = pytester.runpytest("-p", "no:cacheprovider")
        source = f"{pytester.path / 'tox.ini'}: regen_hil_vehicle = m365x"
    else:
        pytester.makeini("[pytest]\n")
        result = pytester.runpytest("-p", "no:cacheprovider", "-o", "regen_hil_vehicle=m365x")
        source = "-o regen_hil_vehicle=m365x"
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    lines = [line for line in result.stderr.lines if line.strip()]
    assert lines == [f"ERROR: {source}: unknown vehicle 'm365x': no built-in of that name and "
                     f"no file {pytester.path / 'm365x'} (did you mean m365? the built-ins are "
                     "awd-regen, ev-iswara, ev-speed-pi, gokart-regen, hev-brake, m365, "
                     "m365-bench)"]


BAD_FIRMWARE = ('name = "bad"\n\n[firmware]\nkers_level = "strong"\n'
                'battery_undervoltage_recover_v = 50.0\n')
BAD_PLANT = 'name = "bad-plant"\n\n[plant.battery]\ncapacity_ah = -4.0\n'


def _cli_refusal(path):
    """What `regen-hil sil --vehicle PATH` says of a vehicle file (its one-line error)."""
    from hil.errors import UserError
    from hil.scenario import load_scenario

    with pytest.raises(UserError) as refused:
        load_scenario("m365-urban", vehicle=str(path))
    return str(refused.value)


def _setup_errors(result):
    """{test name: the lines of its "ERROR at setup of" section} of a pytest run's report."""
    sections, name = {}, None
    for line in result.stdout.lines:
        header = re.match(r"^_+ ERROR at setup of (\w+) _+$", line)
        if header:
            name = header.group(1)
            sections[name] = []
        elif re.match(r"^(=+|_+) ", line):
            name = None
        elif name is not None and line.strip():
            sections[name].append(line)
    return sections


def test_a_vehicle_the_ini_names_with_a_value_out_of_range_stops_the_run_as_the_cli_does(
        pytester):
    """Only the CLI checked a vehicle file's values: fw_config handed out recover_v = 50 V and
    the controller failed with a traceback ending in firmware/config.py's bare ValueError."""
    (pytester.path / "bad.toml").write_text(BAD_FIRMWARE)
    pytester.makeini("[pytest]\nregen_hil_vehicle = bad.toml\n")
    pytester.makepyfile("def test_a(fw_config):\n    pass\n\ndef test_b(controller):\n    pass\n")
    result = pytester.runpytest("-p", "no:cacheprovider")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    lines = [line for line in result.stderr.lines if line.strip()]
    refusal = _cli_refusal(pytester.path / "bad.toml")
    assert refusal.startswith(f"{pytester.path / 'bad.toml'}:5: firmware."
                              "battery_undervoltage_recover_v = 50.0: must be in")
    assert lines == [f"ERROR: {pytester.path / 'tox.ini'}: regen_hil_vehicle = bad.toml: "
                     f"{refusal}"]


def test_a_markers_vehicle_that_cannot_be_ridden_fails_that_tests_setup_in_one_line(pytester):
    """A bad plant value failed inside the plant fixture with a bare ValueError; an unknown
    vehicle or a marker without one gave a setup traceback; each now one line naming the
    marker and the test, the others tests unharmed."""
    (pytester.path / "tests").mkdir()
    (pytester.path / "tests" / "bad_plant.toml").write_text(BAD_PLANT)
    (pytester.path / "tests" / "bad.toml").write_text(BAD_FIRMWARE)
    (pytester.path / "tests" / "test_v.py").write_text(
        "import pytest\n\n"
        "@pytest.mark.regen_vehicle('bad_plant.toml')\ndef test_plant(plant):\n    pass\n\n"
        "@pytest.mark.regen_vehicle('bad.toml')\ndef test_firmware(controller):\n    pass\n\n"
        "@pytest.mark.regen_vehicle('nosuch')\ndef test_unknown(fw_config):\n    pass\n\n"
        "@pytest.mark.regen_vehicle()\ndef test_none(frames):\n    pass\n\n"
        "def test_fine(controller):\n    pass\n")
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1, errors=4)
    tests = pytester.path / "tests"
    on = "@pytest.mark.regen_vehicle({}) on tests/test_v.py::{}: "
    assert _setup_errors(result) == {
        "test_plant": [on.format("'bad_plant.toml'", "test_plant")
                       + _cli_refusal(tests / "bad_plant.toml")],
        "test_firmware": [on.format("'bad.toml'", "test_firmware")
                          + _cli_refusal(tests / "bad.toml")],
        "test_unknown": [on.format("'nosuch'", "test_unknown") + "unknown vehicle 'nosuch': no "
                         f"built-in of that name and no file {tests / 'nosuch'} (the built-ins "
                         "are awd-regen, ev-iswara, ev-speed-pi, gokart-regen, hev-brake, m365, "
                         "m365-bench)"],
        "test_none": [on.format("", "test_none") + "takes one vehicle, a preset's name or a "
                      "TOML path"]}
    assert _cli_refusal(tests / "bad_plant.toml").endswith(
        "bad_plant.toml:4: plant.battery.capacity_ah must be > 0, got -4.0")


def test_a_study_preset_has_no_firmware_fixtures_and_says_what_rides_it(pytester):
    """A study preset named by the marker or the ini gave the test a scooter plant and a
    working controller of its [firmware] table, though its rides have no firmware node."""
    pytester.makeini("[pytest]\nregen_hil_vehicle = awd-regen\n")
    (pytester.path / "tests").mkdir()
    (pytester.path / "tests" / "test_v.py").write_text(
        "import pytest\n\n"
        "@pytest.mark.regen_vehicle('hev-brake')\ndef test_plant(plant):\n    pass\n\n"
        "@pytest.mark.regen_vehicle('hev-brake')\ndef test_frames(controller, frames):\n"
        "    pass\n\n"
        "def test_ini(fw_config):\n    pass\n\n"
        "@pytest.mark.regen_vehicle('gokart-regen')\ndef test_gokart(controller, frames):\n"
        "    frames.step(controller)\n\n"
        "def test_sil(sil):\n    assert sil('hev-coast-brake', duration_s=0.5).status == "
        "'completed'\n")
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, errors=3)
    marker = "@pytest.mark.regen_vehicle('hev-brake') on tests/test_v.py::{}: "
    why = ("vehicle {!r} rides its own {} study plant with no firmware node, so it has no "
           "fw_config, controller, frames or plant (those take a scooter-layout preset such as "
           "m365-bench); ride it with the sil fixture, sil({!r}), or its study with "
           "`regen-hil reproduce`")
    hev = why.format("hev-brake", "single_wheel", "hev-coast-brake")
    assert _setup_errors(result) == {
        "test_plant": [marker.format("test_plant") + hev],
        "test_frames": [marker.format("test_frames") + hev],
        "test_ini": [f"{pytester.path / 'tox.ini'}: regen_hil_vehicle = awd-regen: "
                     + why.format("awd-regen", "two_axle", "awd-throttle-coast")]}


def test_a_frames_helper_that_refuses_shows_the_tests_line_and_the_message(pytester):
    """A failure inside power_up, run, step or inputs printed some 40 lines of the plugin's
    source before the message."""
    pytester.makepyfile("""
        def test_open_throttle(controller, frames):
            frames.power_up(controller, throttle=0.5)

        def test_misspelt(controller, frames):
            frames.power_up(controller)
            frames.run(controller, 0.1, throtle=0.5)

        def test_stuck(controller, frames):
            frames.power_up(controller, throttle_counts=3000)

        def test_not_a_controller(frames):
            frames.step("x")
    """)
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(failed=4)
    report = result.stdout.str()
    assert "pytest_plugin.py" not in report and "def power_up" not in report, report
    for line, error in [("frames.power_up(controller, throttle=0.5)", "ValueError: power_up"),
                        ("frames.run(controller, 0.1, throtle=0.5)", "TypeError: frames: "
                         "unexpected keyword argument 'throtle'"),
                        ("frames.power_up(controller, throttle_counts=3000)",
                         "AssertionError: controller still in INIT"),
                        ('frames.step("x")', "TypeError: frames: 'x' is not a controller")]:
        assert re.search(rf"^>\s+{re.escape(line)}\nE\s+{re.escape(error)}", report, re.M), \
            (line, report)


def test_a_markers_vehicle_file_is_read_beside_the_test_file(pytester, monkeypatch):
    """It was read from the working folder (the ini's beside the ini): the test passed from
    one folder and failed from another."""
    from hil.scenario import DATA

    (pytester.path / "tests" / "vehicles").mkdir(parents=True)
    (pytester.path / "tests" / "vehicles" / "mine.toml").write_text(
        (DATA / "vehicles" / "m365.toml").read_text(encoding="utf-8"))
    (pytester.path / "tests" / "test_mine.py").write_text(
        "import pytest\n\n@pytest.mark.regen_vehicle('vehicles/mine.toml')\n"
        "def test_mine(frames):\n    assert not frames.bank_fitted\n")
    for folder in (pytester.path, pytester.path / "tests"):
        monkeypatch.chdir(folder)
        pytester.runpytest("-p", "no:cacheprovider", pytester.path).assert_outcomes(passed=1)


def _pytest_in(folder, *args):
    """pytest on ``folder``'s tests, as a user runs it (not pytester.run: it puts its folder
    on PYTHONPATH)."""
    return subprocess.run([sys.executable, *args, "-p", "no:cacheprovider", "tests"],
                          cwd=folder, capture_output=True, text=True, timeout=120)


def _one_line(run):
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert run.returncode == pytest.ExitCode.USAGE_ERROR and len(lines) == 1, run.stderr
    return lines[0]


def test_the_shadowing_error_gives_the_fix_that_applies_under_importlib(pytester):
    """It always said "run pytest --import-mode=importlib, not python -m pytest", also to a
    run in that mode already, where the ini's pythonpath or `python -m` put the folder first."""
    pytester.mkpydir("firmware")
    (pytester.path / "tests").mkdir()
    (pytester.path / "tests" / "test_y.py").write_text("def test_y(controller):\n    pass\n")
    shadows = f"ERROR: {pytester.path / 'firmware'} shadows regen-hil's firmware package"

    line = _one_line(_pytest_in(pytester.path, "-m", "pytest", "--import-mode=importlib"))
    assert line.startswith(shadows), line
    assert "`python -m pytest` puts the current folder first: run plain `pytest` or " \
           "`python -P -m pytest`" in line and "--import-mode" not in line, line
    ini = pytester.makeini("[pytest]\npythonpath = .\n")
    line = _one_line(_pytest_in(pytester.path, "-P", "-m", "pytest", "--import-mode=importlib"))
    assert line.startswith(shadows), line
    assert f"take {pytester.path} out of the pythonpath in {ini} (see" in line, line


def test_a_users_hil_package_mixed_with_our_modules_stops_the_run(pytester):
    """An editable install's finder loads hil.pytest_plugin from ours under a user's `hil`
    (`python -m pytest`: the current folder first): `import hil` gave theirs, the plugin's
    modules ours, without a word. Their package's __path__ leading on to ours mixes the two
    the same way (installed normally, pytest finds no hil.pytest_plugin there at all)."""
    import hil.pytest_plugin

    ours = Path(hil.pytest_plugin.__file__).parent
    (pytester.path / "hil").mkdir()
    (pytester.path / "hil" / "__init__.py").write_text(f"__path__.append({str(ours)!r})\n")
    (pytester.path / "tests").mkdir()
    (pytester.path / "tests" / "test_y.py").write_text(
        "def test_y(controller, frames):\n    frames.power_up(controller)\n")
    line = _one_line(_pytest_in(pytester.path, "-m", "pytest"))
    assert line == (f"ERROR: {pytester.path / 'hil'} shadows regen-hil's hil package ({ours}): "
                    "`import hil` gives yours while the plugin's modules are ours; `python -m "
                    "pytest` puts the current folder first: run plain `pytest` or `python -P -m "
                    "pytest` (see regen-hil's README, 'Writing tests with the plugin')"), line
    result = _pytest_in(pytester.path, "-P", "-m", "pytest")
    assert result.returncode == 0 and "1 passed" in result.stdout, result.stdout + result.stderr


def test_a_users_package_that_shadows_ours_stops_the_run_naming_its_folder(pytester):
    """A project with a firmware/ package of its own, run as `python -m pytest` (the current
    folder first on sys.path), failed each test with an ImportError from inside hil/params.py;
    the README's way round it passes, and a project that asks for none of our fixtures is left
    alone."""
    pytester.mkpydir("firmware")
    pytester.makeconftest("")
    (pytester.path / "tests").mkdir()
    test = pytester.path / "tests" / "test_y.py"
    test.write_text("def test_y(controller, frames):\n    frames.power_up(controller)\n")

    def run(*args):
        return _pytest_in(pytester.path, *args)

    shadowed = run("-m", "pytest")
    assert shadowed.returncode == pytest.ExitCode.USAGE_ERROR, shadowed.stdout
    lines = [line for line in shadowed.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"ERROR: {pytester.path / 'firmware'} shadows regen-hil's "
                               "firmware package"), lines[0]
    assert "--import-mode=importlib" in lines[0]
    result = run("-P", "-m", "pytest", "--import-mode=importlib")
    assert result.returncode == 0 and "1 passed" in result.stdout, result.stdout
    test.write_text("def test_y():\n    pass\n")
    result = run("-m", "pytest")
    assert result.returncode == 0 and "1 passed" in result.stdout, result.stdout + result.stderr


def test_a_module_fixture_may_ride_once_for_all_its_tests(pytester):
    """A closed-loop tester rides once per module and checks several things of that ride; as
    function-scoped fixtures sil, hil_run and replay failed such a fixture with ScopeMismatch."""
    pytester.makepyfile("""
        import pytest

        @pytest.fixture(scope="module")
        def ride(sil):
            return sil("m365-urban", duration_s=0.5)

        @pytest.fixture(scope="module")
        def runs(hil_run, replay):
            return hil_run, replay

        def test_it_completed(ride):
            assert ride.status == "completed"

        def test_it_is_the_same_ride(ride, runs):
            assert ride.summary["duration_s"] == pytest.approx(0.5)
    """)
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=2)


@pytest.mark.parametrize("fixture", ["sil", "hil_run"])
def test_ctrl_c_during_a_ride_stops_the_test_run(pytester, request, fixture):
    """Ctrl-C mid-ride stopped the ride (its files closed, its nodes stopped), and then the
    fixture gave the test the interrupted ride as a result: the test went on, the next ones
    ran, and the run passed with exit status 0."""
    if fixture == "hil_run":
        request.getfixturevalue("udp_multicast_channel")  # skipped where there is no bus
    pytester.makepyfile(f"""
        import os
        import signal
        import threading

        def test_ride({fixture}):
            signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
            threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT)).start()
            {fixture}("m365-urban", duration_s=None)

        def test_after():
            pass
    """)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-v")
    assert result.ret == pytest.ExitCode.INTERRUPTED, result.stdout.str()
    result.stdout.fnmatch_lines(["*KeyboardInterrupt*"])
    assert "test_after" not in result.stdout.str()


def test_pytest_fixtures_shows_each_fixture_with_how_to_call_it_and_what_it_gives(pytester):
    result = pytester.runpytest("--fixtures", "-p", "no:cacheprovider")
    text = result.stdout.str()
    section = text.split("fixtures defined from hil.pytest_plugin", 1)[1].split("\n---", 1)[0]
    docs = dict(re.findall(r"^(\w+)(?: \[\w+ scope\])? -- .*\n((?:    .*\n)+)", section,
                           flags=re.M))
    assert set(docs) == {"regen_vehicle", "fw_config", "controller", "frames", "plant", "sil",
                         "hil_run", "replay"}
    assert "regen_hil_vehicle" in docs["regen_vehicle"] and "frames.run(" in docs["frames"]
    for name, gives in (("sil", "RunResult"), ("hil_run", "RunResult"), ("replay", "ReplayResult")):
        doc = " ".join(docs[name].split())
        assert f"{name}(" in doc and f"-> {gives}" in doc and ".out_dir" in doc, name


def _readme_examples():
    text = README.read_text(encoding="utf-8")
    section = text.split("## Writing tests with the plugin", 1)
    assert len(section) == 2, "README lost its 'Writing tests with the plugin' section"
    body = section[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


def test_the_readme_examples_pass(pytester):
    examples = _readme_examples()
    assert len(examples) >= 2
    pytester.makepyfile(**{f"test_example_{n}": code for n, code in enumerate(examples)})
    # In a pytest of its own, as in a user's project (in this process it took twice as long).
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=sum(code.count("\ndef test_") + code.startswith("def test_")
                                      for code in examples))


def test_power_up_at_rest_works_on_the_go_kart_without_a_battery_voltage(pytester):
    """The frames' battery voltage defaulted to 38 V, the 10S scooters' rest: a 13S go-kart's
    controller then saw a pack under its 43.2 V under-voltage and power_up failed on
    BATTERY_UNDERVOLTAGE unless the test gave battery_v."""
    pytester.makepyfile(
        "import pytest\n\n"
        "@pytest.mark.regen_vehicle('gokart-regen')\n"
        "def test_kart(controller, frames):\n"
        "    assert frames.resting_battery_v == pytest.approx(13 * 3.8)\n"
        "    frames.power_up(controller)\n"
        "    assert frames.run(controller, 0.5, throttle=0.5, speed_mps=4.0)"
        ".motor_current_cmd_a > 0\n\n"
        "def test_scooter(controller, frames):\n"
        "    assert frames.resting_battery_v == pytest.approx(38.0)\n"
        "    frames.power_up(controller)\n")
    pytester.runpytest("-p", "no:cacheprovider").assert_outcomes(passed=2)
