"""FirmwareConfig: every tunable has a default, a unit and a meaning, and bad values are named."""

import typing
from typing import Any

import pytest

from firmware.config import DOCS, PERIOD_COUNTED_TIMES, FirmwareConfig, validate

ALLOWED_TYPES = (int, float, bool, str, tuple[int, ...])


def test_every_field_has_docs() -> None:
    assert set(FirmwareConfig._fields) == set(DOCS)


def test_docs_entries_are_unit_and_meaning() -> None:
    for name, (unit, meaning) in DOCS.items():
        assert unit and meaning, name


def test_field_types_are_plain_scalars_the_set_layer_can_parse() -> None:
    hints = typing.get_type_hints(FirmwareConfig)
    for name in FirmwareConfig._fields:
        assert hints[name] in ALLOWED_TYPES, name
        assert FirmwareConfig.__annotations__[name] == hints[name], name  # real types, not strings


def test_defaults_have_exactly_the_annotated_type() -> None:
    hints = typing.get_type_hints(FirmwareConfig)
    for name, value in FirmwareConfig()._asdict().items():
        if hints[name] == tuple[int, ...]:
            assert type(value) is tuple and all(type(v) is int for v in value), name
        else:
            assert type(value) is hints[name], name


def test_defaults_are_valid() -> None:
    validate(FirmwareConfig())


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("kers_level", "turbo"),
        ("split_mode", "series"),
        ("control_period_s", 0.0),
        ("throttle_full_counts", 600),
        ("regen_fade_start_speed_mps", 0.5),
        ("battery_regen_cut_end_v", 40.0),
        ("min_regen_current_a", 30.0),
        ("bus_current_polarity", 2),
        ("abs_rear_brake_decel_mps2", -1.0),
        ("abs_road_decel_mps2", -0.1),
        ("abs_decel_margin_mps2", -0.1),
        ("abs_front_load_fraction", 1.0),
        ("abs_reapply_fraction", 1.5),
        ("abs_reapply_rate_a_per_s", 0.0),
        ("abs_release_settle_s", 0.0),
        ("abs_release_settle_s", 0.5),
        ("cruise_min_speed_mps", -5.0),
        ("cruise_min_speed_mps", 0.0),
        ("stall_current_a", 0.0),
        ("target_timeout_s", 0.0),  # a timeout of no period: always timed out
        # a zero-current output the ADC cannot read: every frame latched OVERCURRENT
        ("bus_current_zero_mv", 25000),
        ("bank_current_zero_mv", -1),
        # below cell_count x 3.20 V (an empty Li-ion cell): the old 28 V lay under the 10S
        # pack's empty 32 V, so drive never stopped before the pack was empty
        ("battery_undervoltage_v", 28.0),
        ("battery_undervoltage_recover_v", 32.5),  # below the trip voltage: no hysteresis
        ("throttle_drive_hysteresis_counts", -1),
        # the drive point past full travel (5 % deadband + 2700 counts of 2813): no drive at all
        ("throttle_drive_hysteresis_counts", 2700),
        ("cell_ocv_mv", (3200,)),  # one point is no curve
        ("cell_ocv_mv", (3200, 3700, 3600, 4200)),  # falls: two SOCs for one voltage
        ("cell_ocv_mv", (3700, 3700)),  # flat: no voltage tells SOC
        ("cell_ocv_mv", (0, 4200)),
        # an empty cell above the under-voltage trip (33 V for 10S): the pack reads 0 % while
        # it still drives
        ("cell_ocv_mv", (3400, 3700, 4200)),
    ],
)
def test_validate_names_the_bad_field(field: str, value: Any) -> None:
    with pytest.raises(ValueError, match=field):
        validate(FirmwareConfig()._replace(**{field: value}))


@pytest.mark.parametrize(("field", "value", "says"), [
    ("max_drive_current_a", "25", "must be a number, got '25'"),
    ("motor_pole_pairs", 15.0, "must be an integer, got 15.0"),
    ("ads1015_full_scale_mv", 6144.5, "must be an integer"),
    ("cruise_enabled", 1, "must be true or false"),
    ("motor_pole_pairs", True, "must be an integer"),
    ("split_mode", None, "must be a string"),
    ("cell_ocv_mv", (3200, 3700.5, 4200), "must be a list of integers"),
    ("cell_ocv_mv", 3700, "must be a list of integers"),
    ("ambient_temperature_c", float("nan"), "nan is not a finite number"),
    ("wheel_radius_m", float("inf"), "inf is not a finite number"),
    # an int no float can hold: validate raised math's bare OverflowError, naming no field
    pytest.param("max_drive_current_a", 10**400, "1000.* is not a finite number",
                 id="max_drive_current_a-10**400"),
])
def test_validate_refuses_a_value_of_the_wrong_kind(field: str, value: Any, says: str) -> None:
    """A string failed deep inside a comparison without naming its field, and a float in an
    integer field turned the integer ADC chain into float arithmetic."""
    with pytest.raises(ValueError, match=f"FirmwareConfig.{field}: {says}"):
        validate(FirmwareConfig()._replace(**{field: value}))


def test_a_refused_value_is_shown_with_the_values_of_the_fields_its_rule_names() -> None:
    """Lowering max_regen_current_a to 8 A was refused as ``target_max_regen_a: must be in
    [0, max_regen_current_a]``, which left the user to look up that field's default (10 A)."""
    with pytest.raises(ValueError) as refused:
        validate(FirmwareConfig()._replace(max_regen_current_a=8.0, coast_regen_strong_a=7.0))
    assert str(refused.value) == ("FirmwareConfig.target_max_regen_a = 10.0: must be in "
                                  "[0, max_regen_current_a] (max_regen_current_a = 8.0)")
    with pytest.raises(ValueError) as refused:  # a value the message shows is not repeated
        validate(FirmwareConfig()._replace(kers_level="max"))
    assert str(refused.value).startswith("FirmwareConfig.kers_level: 'max' is not one of")


@pytest.mark.parametrize("field", PERIOD_COUNTED_TIMES)
@pytest.mark.parametrize("period_s", [0.002, 0.005])
def test_a_time_counted_in_periods_that_rounds_to_none_is_refused(field: str,
                                                                   period_s: float) -> None:
    """stall_time_s = 0.0009 at 2 ms rounded to 0 periods: MOTOR_STALL every step; a cruise
    delay as short engaged at once. Half a period is one, the shortest time there is."""
    c = FirmwareConfig(control_period_s=period_s)
    with pytest.raises(ValueError) as refused:
        validate(c._replace(**{field: 0.45 * period_s}))
    assert str(refused.value).startswith(f"FirmwareConfig.{field} = {0.45 * period_s!r}: is "
                                         "counted in whole control periods")
    assert str(refused.value).endswith(f"(control_period_s = {period_s!r})")
    validate(c._replace(**{field: 0.5 * period_s}))


def test_the_current_sensors_arithmetic_stays_in_32_bits() -> None:
    """The ACS712 conversion forms (output - zero) x 1000 x 2: a full scale the dividers and
    the ADS1015 chain allow can still take it past int32."""
    from firmware.config import INT32_MAX

    big = FirmwareConfig()._replace(ads1015_full_scale_mv=1_100_000, ads1015_full_scale_counts=1,
                                    battery_divider_top_ohm=1, battery_divider_bottom_ohm=1,
                                    bank_divider_top_ohm=1, bank_divider_bottom_ohm=1)
    assert 2 * 1_100_000 * 1000 > INT32_MAX
    with pytest.raises(ValueError, match="bus current's 32-bit arithmetic"):
        validate(big)
    validate(big._replace(ads1015_full_scale_mv=1_000_000))


def test_a_controller_needs_a_config() -> None:
    from firmware.controller import Controller

    with pytest.raises(TypeError, match="expected a FirmwareConfig, got NoneType"):
        Controller(None)  # type: ignore[arg-type]


def test_a_controllers_config_cannot_be_replaced() -> None:
    """The constants derived from the config are computed once: a new config would have run
    with the old ones, so it needs a new Controller."""
    from firmware.controller import Controller

    config = FirmwareConfig()
    controller = Controller(config)
    with pytest.raises(AttributeError):
        controller.config = config._replace(wheel_radius_m=0.2)  # type: ignore[misc]
    assert controller.config is config


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("control_period_s", 0.002),
        ("rider_cycle_steps", 5),
        ("wheel_radius_m", 0.109),
        ("motor_pole_pairs", 15),
        ("hall_edges_per_erev", 6),
        ("ads1015_full_scale_mv", 6144),
        ("ads1015_full_scale_counts", 2048),
        ("bus_current_sensitivity_mv_per_a", 66),
        ("bank_current_zero_mv", 2500),
        ("battery_divider_top_ohm", 2200),
        ("battery_divider_bottom_ohm", 256),
        ("bank_divider_bottom_ohm", 200),
        ("throttle_idle_counts", 662),
        ("brake_full_counts", 3475),
        ("max_drive_current_a", 25.0),
        ("max_regen_current_a", 20.0),
        ("min_regen_current_a", 4.0),
        ("battery_regen_cut_start_v", 41.0),
        ("battery_regen_cut_end_v", 42.0),
        ("battery_charge_current_limit_a", 5.0),
        ("speed_limit_mps", 6.944),
        ("cruise_engage_delay_s", 5.0),
        ("cell_count", 10),
        ("bank_rated_voltage_v", 54.0),
        ("bank_capacitance_f", 1.0),
        ("split_mode", "passive"),
        ("kers_level", "medium"),
    ],
)
def test_bench_defaults(field: str, value: object) -> None:
    assert getattr(FirmwareConfig(), field) == value


def test_charge_limit_keeps_a_margin_below_the_bms_trip() -> None:
    assert FirmwareConfig().battery_charge_current_limit_a < 6.0


@pytest.mark.parametrize(("field", "calibration"), [
    ("throttle_full_counts", dict(throttle_full_counts=5000, throttle_valid_max_counts=6000)),
    ("brake_full_counts", dict(brake_full_counts=4096, brake_valid_max_counts=4096)),
    ("throttle_idle_counts", dict(throttle_idle_counts=-300, throttle_valid_min_counts=-400)),
    ("brake_idle_counts", dict(brake_idle_counts=-1, brake_valid_min_counts=-1)),
])
def test_a_lever_calibrated_past_the_handlebar_adc_is_refused(field: str,
                                                              calibration: dict[str, int]) -> None:
    """RIDER_INPUT's counts are the ESP32's 12-bit 0..4095: a full travel at 5000 counts rode
    with full throttle at 79 % of max_drive_current_a, an idle below 0 read a released
    throttle as 25 % travel (the firmware waited in INIT for it to read zero)."""
    with pytest.raises(ValueError) as refused:
        validate(FirmwareConfig()._replace(**calibration))
    assert str(refused.value).startswith(f"FirmwareConfig.{field} = ")
    assert "12-bit ADC gives, 0..4095" in str(refused.value)
    edge = 4095 if "full" in field else 0  # the ADC's own ends are readings it gives
    validate(FirmwareConfig()._replace(**{k: edge for k in calibration}))


@pytest.mark.parametrize(("store", "readable_v"), [("battery", 58.94), ("bank", 73.73)])
def test_an_over_voltage_trip_beyond_what_the_adc_reads_is_refused(store: str,
                                                                   readable_v: float) -> None:
    """The divider and the ADS1015's 6.144 V full scale read the battery up to 58.94 V (6.144 x
    2456 / 256) and the bank up to 73.73 V: battery_overvoltage_v = 60 was accepted and the
    over-voltage fault could never set."""
    field = f"{store}_overvoltage_v"
    with pytest.raises(ValueError) as refused:
        validate(FirmwareConfig()._replace(**{field: readable_v + 0.01}))
    assert str(refused.value).startswith(f"FirmwareConfig.{field} = {readable_v + 0.01!r}: "
                                         f"must be below {readable_v:.2f} V, the most the ADC")
    validate(FirmwareConfig()._replace(**{field: readable_v - 0.01}))
    # a larger divider ratio reads higher, and the same trip is then fine
    validate(FirmwareConfig()._replace(**{field: readable_v + 0.01,
                                          f"{store}_divider_bottom_ohm": 150}))


def test_the_hall_period_field_maximum_is_wheel_speeds_in_the_dbc() -> None:
    """The firmware cannot import hil: its HallPeriod maximum is its own constant, which must
    be the DBC's (16 bits, the standstill value the sender gives)."""
    import cantools

    from firmware.io import HALL_PERIOD_MAX_US
    from hil.codec import DBC_PATH

    signal = cantools.database.load_file(str(DBC_PATH)).get_message_by_name(
        "WHEEL_SPEED").get_signal_by_name("HallPeriod")
    assert signal.maximum == HALL_PERIOD_MAX_US == 2**signal.length - 1


def test_a_standstill_period_no_wheel_speed_frame_carries_is_refused() -> None:
    """HallPeriod tops out at 65535 (no edge for 65.5 ms or more): at 65536 us the standstill
    never came, and a stopped m365 wheel read 7.61 mm per edge / 65.535 ms = 0.116 m/s."""
    with pytest.raises(ValueError) as refused:
        validate(FirmwareConfig(hall_standstill_period_us=65536))
    assert str(refused.value) == (
        "FirmwareConfig.hall_standstill_period_us = 65536: must be at most 65535, the largest "
        "period WHEEL_SPEED's 16-bit HallPeriod carries (its standstill): above it no frame "
        "reads standstill and a stopped wheel reads 0.116 m/s")
    validate(FirmwareConfig(hall_standstill_period_us=65535))


@pytest.mark.parametrize(("overrides", "shortest_us", "threshold"), [
    # the m365's 7.610 mm per Hall edge: 25366 us is 0.3000 m/s, the stall check's "not turning"
    ({}, 25366, "0.3 m/s (stall_speed_mps"),
    # no stall check: regen (and e-ABS) start above regen_fade_end_speed_mps
    (dict(stall_time_s=0.0), 7610, "1 m/s (regen_fade_end_speed_mps"),
    # the go-kart: 6.341 mm per edge on its geared motor shaft, stall check at 0.3 m/s
    (dict(wheel_radius_m=0.15, gear_ratio=6.1935, motor_pole_pairs=4), 21135,
     "0.3 m/s (stall_speed_mps"),
])
def test_a_standstill_speed_a_law_acts_at_is_refused(overrides: dict[str, Any], shortest_us: int,
                                                     threshold: str) -> None:
    """Every period at or above hall_standstill_period_us reads 0 m/s: at 1 us every wheel
    stood still, so the firmware never regenerated, nor limited the speed. The wheel's travel
    per Hall edge over that period must be a speed no law tells from standstill."""
    config = FirmwareConfig()._replace(**overrides)
    for period_us in (1, shortest_us - 1):
        with pytest.raises(ValueError) as refused:
            validate(config._replace(hall_standstill_period_us=period_us))
        assert str(refused.value).startswith("FirmwareConfig.hall_standstill_period_us")
        assert (f": must be at least {shortest_us} us, the Hall period at {threshold}, the lowest "
                f"speed a firmware law tells from standstill)") in str(refused.value)
    validate(config._replace(hall_standstill_period_us=shortest_us))


def test_a_law_threshold_under_the_standstill_speed_says_the_period_cannot_reach_it() -> None:
    """A stall check at 0.1 m/s needs 76097 us on the m365: past what WHEEL_SPEED carries."""
    with pytest.raises(ValueError) as refused:
        validate(FirmwareConfig(stall_speed_mps=0.1))
    assert "must be at least 76097 us" in str(refused.value)
    assert "above the 65535 us WHEEL_SPEED carries: raise stall_speed_mps" in str(refused.value)
    validate(FirmwareConfig(stall_speed_mps=0.1, stall_time_s=0.0))  # no stall check: no limit


@pytest.mark.parametrize(("overrides", "sensor", "readable_a"), [
    # counts 1 (3 mV) read (3 - 2500) / 66 = -37.83 A: the default 35 A trips with 2.8 A to spare
    ({}, "bus", 37.83),
    # a 100 mV/A bank sensor reads 24.97 A at most (and 36.4 A discharging)
    (dict(bank_current_sensitivity_mv_per_a=100), "bank", 24.97),
    # a zero near the top: 6138 mV (count 2046) reads (6138 - 4000) / 66 = 32.39 A discharging
    (dict(bus_current_zero_mv=4000), "bus", 32.39),
    # the go-kart's 20 mV/A sensors: 124.85 A charging, 181.9 A discharging
    (dict(bus_current_sensitivity_mv_per_a=20, bank_current_sensitivity_mv_per_a=20), "bus",
     124.85),
])
def test_an_over_current_trip_beyond_what_the_sensors_read_is_refused(
        overrides: dict[str, Any], sensor: str, readable_a: float) -> None:
    """OVERCURRENT compares |current| with overcurrent_a, but the reading saturates where the
    ACS712's output leaves the ADS1015's range (its rails are a range fault): a trip above the
    most a sensor reads, either way, could never set (the go-kart test firmware's 200 A on
    66 mV/A sensors)."""
    config = FirmwareConfig()._replace(**overrides)
    with pytest.raises(ValueError) as refused:
        validate(config._replace(overcurrent_a=readable_a + 0.01))
    assert str(refused.value).startswith(
        f"FirmwareConfig.overcurrent_a = {readable_a + 0.01!r}: must be below {readable_a:.2f} A, "
        f"the most the {sensor} current sensor reads in both directions")
    assert "OVERCURRENT never sets" in str(refused.value)
    validate(config._replace(overcurrent_a=readable_a - 0.01))
