"""Coast-regen laws selectable by regen_law, and e-ABS in the controller."""

from typing import TYPE_CHECKING, Callable

import pytest

from firmware import regen
from firmware.config import FirmwareConfig, validate

if TYPE_CHECKING:
    from conftest import Bench


@pytest.mark.parametrize("speed, expected_nm", [
    (0.0, 10.0),
    (3.0, 10.0),            # w = 27.5 rad/s: P/w = 12.7 > T_max
    (5.0, 350.0 / (5.0 / 0.109)),  # w = 45.9 rad/s: power-limited, 7.63 N m
])
def test_available_torque_is_the_lower_of_torque_and_power_limits(speed: float,
                                                                  expected_nm: float) -> None:
    assert regen.available_torque_nm(speed, 0.109, 10.0, 350.0) == pytest.approx(expected_nm)


@pytest.mark.parametrize("speed, expected_a", [
    (2.0, 0.0),                                    # below the 2.5 m/s threshold
    (2.5, 0.0),                                    # at it: still off
    (3.0, 0.5 * 10.0 / 0.5),                       # 10 A
    (5.0, 0.5 * 350.0 / (5.0 / 0.109) / 0.5),      # 7.63 A
])
def test_constant_fraction_law_table(speed: float, expected_a: float) -> None:
    got = regen.constant_fraction_regen_a(speed, 0.5, 2.5, 0.109, 10.0, 350.0, 0.5)
    assert got == pytest.approx(expected_a)


@pytest.mark.parametrize("decel, expected_a", [
    (0.5, 0.5 * 89.0 * 0.109 / 0.5),   # LOW: 9.70 A
    (1.0, 1.0 * 89.0 * 0.109 / 0.5),   # HIGH: 19.40 A
    (0.0, 0.0),
    (-1.0, 0.0),
])
def test_target_decel_law_table(decel: float, expected_a: float) -> None:
    assert regen.target_decel_regen_a(decel, 89.0, 0.109, 0.5) == pytest.approx(expected_a)


@pytest.mark.parametrize("law, level, expected_a", [
    ("kers", "low", 4.0),                         # medium KERS level
    ("constant_fraction", "low", 7.63),
    ("target_decel", "low", 9.70),
    ("target_decel", "high", 19.40),
])
def test_controller_coasts_with_the_selected_law(make_bench: Callable[..., "Bench"], law: str,
                                                 level: str, expected_a: float) -> None:
    bench = make_bench(regen_law=law, coast_decel_level=level, battery_charge_current_limit_a=50.0)
    bench.start()
    bench.speed_mps = 5.0
    bench.battery_v = 38.0
    out = bench.run_s(3.0)
    assert -out.motor_current_cmd_a == pytest.approx(expected_a, abs=0.05)


@pytest.mark.parametrize("field, value", [("regen_law", "linear"), ("coast_decel_level", "mid"),
                                          ("coast_fraction", 1.5), ("abs_target_slip", 0.0)])
def test_bad_regen_law_settings_are_rejected(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        validate(FirmwareConfig()._replace(**{field: value}))


def test_e_abs_cuts_regen_when_the_wheel_decelerates_implausibly(
        make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(battery_charge_current_limit_a=50.0)
    bench.start()
    bench.speed_mps = 6.0
    bench.brake(1.0)
    full = -bench.run_s(0.5).motor_current_cmd_a
    assert full == pytest.approx(20.0, abs=0.1)
    # the wheel slows at 40 m/s^2: far beyond the 7 m/s^2 a scooter can do, so it is locking
    outs = []
    for _ in range(50):
        bench.speed_mps = max(2.5, bench.speed_mps - 40.0 * 0.002)
        outs.append(-bench.step().motor_current_cmd_a)
    assert min(outs) < 0.5 * full


def test_e_abs_leaves_plausible_braking_alone(make_bench: Callable[..., "Bench"]) -> None:
    bench = make_bench(battery_charge_current_limit_a=50.0)
    bench.start()
    bench.speed_mps = 6.0
    bench.brake(1.0)
    bench.run_s(0.5)
    for _ in range(200):
        bench.speed_mps -= 3.0 * 0.002
        out = bench.step()
    assert -out.motor_current_cmd_a == pytest.approx(20.0, abs=0.1)


@pytest.mark.parametrize("abs_enabled", [False, True])
def test_a_locked_wheel_does_not_fade_its_own_regen(make_bench: Callable[..., "Bench"],
                                                    abs_enabled: bool) -> None:
    # The wheel drops from 6 m/s to 1.3 m/s (inside the fade band) within 0.1 s: the vehicle
    # cannot, so the fade, acting on the vehicle-speed estimate, must not act yet.  Without
    # e-ABS the full regen stays on; with it, e-ABS (not the fade) cuts it.
    bench = make_bench(battery_charge_current_limit_a=50.0, abs_enabled=abs_enabled)
    bench.start()
    bench.speed_mps = 6.0
    bench.brake(1.0)
    assert -bench.run_s(0.5).motor_current_cmd_a == pytest.approx(20.0, abs=0.1)
    outs = []
    for _ in range(100):
        bench.speed_mps = max(1.3, bench.speed_mps - 50.0 * 0.002)
        outs.append(-bench.step().motor_current_cmd_a)
    if abs_enabled:
        assert min(outs) == pytest.approx(0.0, abs=0.01)
    else:
        assert min(outs) == pytest.approx(20.0, abs=0.1)


def test_a_negative_constant_fraction_resume_band_is_refused() -> None:
    with pytest.raises(ValueError, match=r"coast_fraction_resume_band_mps.*must be >= 0"):
        validate(FirmwareConfig()._replace(coast_fraction_resume_band_mps=-0.1))
    validate(FirmwareConfig()._replace(coast_fraction_resume_band_mps=0.0))


def test_a_release_after_driving_regenerates_above_the_fraction_law_threshold(
        make_bench: Callable[..., "Bench"]) -> None:
    """The resume band holds a coast that has faded out (a downhill at the threshold); a rider
    who then drives and lets go at 2.8 m/s, inside the band, gets the study's -0.5 T_max(w)
    released above 2.5 m/s (the band had kept it off until 3.0 m/s)."""
    bench = make_bench(regen_law="constant_fraction", battery_charge_current_limit_a=50.0)
    bench.start()
    bench.battery_v = 38.0
    bench.speed_mps = 5.0
    assert bench.run_s(1.0).motor_current_cmd_a < -1.0  # coasting above the threshold
    bench.speed_mps = 2.4
    assert bench.run_s(1.0).motor_current_cmd_a == 0.0  # faded out
    bench.speed_mps = 2.8
    assert bench.run_s(1.0).motor_current_cmd_a == 0.0  # inside the band: stays off
    bench.throttle(0.5)
    assert bench.run_s(0.5).motor_current_cmd_a > 0.0
    bench.throttle(0.0)
    assert bench.run_s(1.0).motor_current_cmd_a < -1.0  # a new release, above 2.5 m/s


def _measured_speed_mps(make_bench: Callable[..., "Bench"], speed_mps: float) -> float:
    """The speed the controller reads (unfiltered) for a bench speed: a gate threshold set to it
    is met exactly."""
    bench = make_bench(speed_filter_tau_s=0.0)
    bench.start()
    bench.speed_mps = speed_mps
    return bench.run_s(0.1).speed_est_mps


@pytest.mark.parametrize("law, off_field, on_field", [
    ("kers", "coast_regen_off_speed_mps", "coast_regen_on_speed_mps"),
    ("constant_fraction", "coast_fraction_min_speed_mps", None),
])
def test_both_coast_gates_switch_off_at_their_off_speed_exactly(
        make_bench: Callable[..., "Bench"], law: str, off_field: str,
        on_field: "str | None") -> None:
    """One edge rule for the KERS coast gate and the constant_fraction law's resume band: a
    coast that slows to the off speed exactly is switched off, and back inside the band it stays
    off (the KERS gate used to stay on at its off speed, the fraction law's switched off)."""
    off_bench_mps, on_bench_mps = (1.4, 1.7) if law == "kers" else (2.5, 3.0)
    off_mps = _measured_speed_mps(make_bench, off_bench_mps)
    on_mps = _measured_speed_mps(make_bench, on_bench_mps)
    inside_mps = (off_mps + on_mps) / 2.0
    thresholds = ({off_field: off_mps, on_field: on_mps} if on_field is not None else
                  {off_field: off_mps, "coast_fraction_resume_band_mps": on_mps - off_mps})
    bench = make_bench(regen_law=law, speed_filter_tau_s=0.0, battery_charge_current_limit_a=50.0,
                       kers_level="strong", **thresholds)
    bench.start()
    bench.speed_mps = 5.0
    assert bench.run_s(2.0).motor_current_cmd_a < -1.0  # coasting above the band
    bench.speed_mps = off_bench_mps
    assert bench.run_s(0.5).speed_est_mps == off_mps
    bench.speed_mps = inside_mps
    out = bench.run_s(1.0)
    assert off_mps < out.speed_est_mps < on_mps
    assert out.motor_current_cmd_a == 0.0


def test_a_brake_pull_after_driving_starts_afresh_not_where_an_e_abs_cycle_stopped(
        make_bench: Callable[..., "Bench"]) -> None:
    """A wheel lock, its release and the reapply begun, then the lever let go and the throttle
    opened: the e-ABS cycle ends there (no regen asked: "the brake released"). It used to stay
    in its reapply while the scooter drove, so the next pull, on a rolling wheel, crept up
    from the reapply level at abs_reapply_rate_a_per_s instead of braking as a first pull
    does."""
    def ride(lock: bool) -> list[float]:
        bench = make_bench(battery_charge_current_limit_a=50.0)
        bench.start()
        bench.speed_mps = 6.0
        bench.brake(1.0)
        assert -bench.run_s(0.5).motor_current_cmd_a == pytest.approx(20.0, abs=0.1)
        if lock:
            for _ in range(30):  # 40 m/s^2: the front wheel locking
                bench.speed_mps = max(2.5, bench.speed_mps - 40.0 * 0.002)
                bench.step()
        bench.speed_mps = 5.5  # rolling with the scooter again
        reapplying = -bench.run_s(0.1).motor_current_cmd_a
        assert (reapplying < 15.0) is lock
        bench.brake(0.0)
        bench.throttle(0.5)
        assert bench.run_s(0.5).motor_current_cmd_a > 0.0
        bench.throttle(0.0)
        bench.brake(1.0)
        return [-bench.step().motor_current_cmd_a for _ in range(50)]

    assert ride(lock=True) == pytest.approx(ride(lock=False), abs=1e-9)
