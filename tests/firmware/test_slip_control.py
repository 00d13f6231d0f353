"""Slip control (e-ABS): the PI, the release-and-reapply cycle, the reference-speed bound and the
single-wheel vehicle-speed estimate."""

from typing import Optional

import pytest

from firmware.slip_control import (ABS_OFF, ABS_REAPPLY, ABS_RELEASE, ReleaseReapply,
                                   SlipController, VehicleSpeedEstimator, plausible_decel_mps2,
                                   slip_ratio)


@pytest.mark.parametrize("wheel, vehicle, expected", [
    (5.0, 5.0, 0.0),      # rolling
    (4.5, 5.0, 0.1),      # 10 % slip
    (0.0, 5.0, 1.0),      # locked
    (0.0, 0.25, 0.5),     # below eps: measured against eps, not v
    (6.0, 5.0, -0.2),     # driving slip is negative
    (0.0, 0.0, 0.0),      # standstill
])
def test_slip_ratio_table(wheel: float, vehicle: float, expected: float) -> None:
    assert slip_ratio(wheel, vehicle) == pytest.approx(expected)


def test_request_passes_unchanged_while_the_wheel_rolls() -> None:
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    for request in (0.0, 5.0, 12.0, 20.0, 3.0):
        assert sc.update(5.0, 5.0, request, 0.002) == pytest.approx(request)
        assert not sc.limiting


def test_request_above_torque_max_is_clamped() -> None:
    sc = SlipController(kp=1.0, ki=1.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    assert sc.update(5.0, 5.0, 50.0, 0.002) == pytest.approx(20.0)


def test_excess_slip_reduces_the_torque_below_the_request() -> None:
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    sc.update(5.0, 5.0, 20.0, 0.002)
    out = sc.update(3.0, 5.0, 20.0, 0.002)  # slip 0.4
    assert out < 20.0 and sc.limiting


def test_slip_below_target_does_not_limit() -> None:
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    assert sc.update(4.8, 5.0, 15.0, 0.002) == pytest.approx(15.0)  # slip 0.04


def test_slip_at_exactly_the_target_is_not_excess_and_a_rising_request_passes() -> None:
    """Slip equal to target_slip (0.25: wheel 3 m/s, vehicle 4 m/s) is no excess slip: the
    limit still follows the request at once, so a request rising there passes unchanged."""
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.25, torque_min=0.0, torque_max=30.0)
    assert sc.update(4.0, 4.0, 10.0, 0.002) == 10.0
    assert sc.update(3.0, 4.0, 20.0, 0.002) == 20.0
    assert not sc.limiting


def test_torque_min_is_kept_while_slipping() -> None:
    sc = SlipController(kp=1000.0, ki=1e5, target_slip=0.1, torque_min=2.0, torque_max=20.0)
    for _ in range(100):
        out = sc.update(0.0, 5.0, 20.0, 0.002)
    assert out == pytest.approx(2.0)


def test_limit_recovers_to_the_request_when_slip_goes_away() -> None:
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    for _ in range(50):
        sc.update(2.0, 5.0, 20.0, 0.002)
    for _ in range(2000):
        out = sc.update(5.0, 5.0, 20.0, 0.002)
    assert out == pytest.approx(20.0)


def test_integrator_never_winds_above_the_request() -> None:
    sc = SlipController(kp=50.0, ki=500.0, target_slip=0.1, torque_min=0.0, torque_max=20.0)
    for _ in range(1000):
        sc.update(5.0, 5.0, 4.0, 0.002)
    assert sc.limit <= 4.0
    # so excess slip cuts the torque within one step of a request increase
    assert sc.update(2.0, 5.0, 20.0, 0.002) < 4.0


def test_holds_target_slip_on_a_simple_wheel_model() -> None:
    # Wheel inertia J w' = mu_road_torque - T_brake with friction torque saturating at 10
    # (a low-mu road): the controller must settle the slip near its target.
    target = 0.1
    sc = SlipController(kp=20.0, ki=400.0, target_slip=target, torque_min=0.0, torque_max=30.0)
    v, w, dt, inertia = 10.0, 10.0, 0.001, 0.05
    slips = []
    for k in range(3000):
        s = slip_ratio(w, v)
        road = 10.0 * min(1.0, s / 0.1) if s < 0.1 else 10.0 * max(0.6, 1.0 - 2.0 * (s - 0.1))
        torque = sc.update(w, v, 30.0, dt)
        w = max(0.0, w + (road - torque) / inertia * dt)
        if k > 2000:
            slips.append(s)
    assert sum(slips) / len(slips) == pytest.approx(target, abs=0.02)


@pytest.mark.parametrize("kwargs", [
    dict(kp=-1.0, ki=1.0, target_slip=0.1, torque_min=0.0, torque_max=1.0),
    dict(kp=1.0, ki=1.0, target_slip=0.0, torque_min=0.0, torque_max=1.0),
    dict(kp=1.0, ki=1.0, target_slip=0.1, torque_min=2.0, torque_max=1.0),
])
def test_bad_construction_is_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        SlipController(**kwargs)


@pytest.mark.parametrize("wheels, expected", [
    ([5.0, 5.01, 5.02], 5.02),       # follows a plausible rise (5 m/s^2)
    ([5.0, 5.1, 5.2], 5.0 + 2 * 7.0 * 0.002),  # a faster rise only at max accel (= max decel)
    ([5.0, 4.999, 4.998], 4.998),    # plausible slowing is followed
    ([5.0, 0.0], 5.0 - 7.0 * 0.002),  # locked wheel: falls at max decel
    ([0.0, 0.0], 0.0),
])
def test_vehicle_speed_estimate_table(wheels: list[float], expected: float) -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    for w in wheels:
        out = est.update(w, 0.002)
    assert out == pytest.approx(expected)


@pytest.mark.parametrize("wheels, bound, expected", [
    ([5.0, 0.0], 0.8, 5.0 - 0.8 * 0.002),   # a tighter bound this step
    ([5.0, 0.0], 20.0, 5.0 - 7.0 * 0.002),  # never looser than max_decel_mps2
    ([5.0, 0.0], -1.0, 5.0 - 7.0 * 0.002),  # no bound given: max_decel_mps2
    ([5.0, 5.01], 0.8, 5.01),               # a plausible rise is still followed
])
def test_vehicle_speed_estimate_with_a_step_bound_table(wheels: list[float], bound: float,
                                                        expected: float) -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    for w in wheels:
        out = est.update(w, 0.002, bound)
    assert out == pytest.approx(expected)


def test_vehicle_speed_estimate_moves_at_most_accel_dt_on_one_glitched_reading() -> None:
    # Riding at 3 m/s, one good frame with a 20 us Hall period reads ~380 m/s.
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    for _ in range(100):
        est.update(3.0, 0.002, 0.45)
    assert est.update(380.0, 0.002, 0.45) <= 3.0 + 7.0 * 0.002 + 1e-9
    for _ in range(50):  # 0.1 s later it is back with the wheel
        out = est.update(3.0, 0.002, 0.45)
    assert out == pytest.approx(3.0)


def test_vehicle_speed_estimate_tracks_a_real_launch_from_standstill() -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    for k in range(1500):  # 3 m/s^2 for 3 s
        wheel = 3.0 * k * 0.002
        assert est.update(wheel, 0.002) == pytest.approx(wheel, abs=1e-12)


@pytest.mark.parametrize("accel, expected", [
    (None, 2.0 + 7.0 * 0.002),   # default: the deceleration bound, both ways
    (20.0, 2.0 + 20.0 * 0.002),  # its own bound
])
def test_vehicle_speed_estimate_rise_bound_table(accel: Optional[float], expected: float) -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0, max_accel_mps2=accel)
    est.update(2.0, 0.002)
    assert est.update(50.0, 0.002) == pytest.approx(expected)


def test_vehicle_speed_estimate_takes_the_reading_as_it_is_from_standstill() -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    est.update(0.0, 0.002)
    assert est.update(6.0, 0.002) == 6.0  # powered up rolling: no climb from 0
    assert est.update(60.0, 0.002) == pytest.approx(6.0 + 7.0 * 0.002)  # rolling: bounded
    est.reset()
    assert est.update(6.0, 0.002) == 6.0


@pytest.mark.parametrize("accel", [0.0, -1.0])
def test_vehicle_speed_estimate_refuses_a_rise_bound_that_is_not_positive(accel: float) -> None:
    with pytest.raises(ValueError):
        VehicleSpeedEstimator(max_decel_mps2=7.0, max_accel_mps2=accel)


@pytest.mark.parametrize("anchor, expected", [(3.0, 3.0), (-1.0, 0.0)])
def test_vehicle_speed_estimate_anchor_table(anchor: float, expected: float) -> None:
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    est.update(5.0, 0.002)
    est.anchor(anchor)
    assert est.speed_mps == pytest.approx(expected)


# Scooter numbers: r 0.109 m, m 89 kg, f 0.4; T = 0.5 N m/A x I.
R, M, F = 0.109, 89.0, 0.4


@pytest.mark.parametrize("torque_nm, rear, active, expected", [
    (0.0, 0.0, False, 0.25 + 0.2),                       # coasting: road + margin
    (10.0, 0.0, False, 10.0 / (R * M) + 0.45),           # full regen, lever's rear brake off
    (10.0, 2.8, False, 10.0 / (R * M) + 2.8 + 0.45),     # dry: rear brake at full lever
    (2.0, 2.8, True, 2.0 / (R * M) / F + 0.45),          # slipping: the rear has the front's mu
    (5.0, 0.5, True, 5.0 / (R * M) + 0.5 + 0.45),        # rear bound below the mu bound: kept
    (200.0, 2.8, False, 7.0),                            # capped by the vehicle's best
    (-5.0, 0.0, False, 0.45),                            # drive torque is no braking
])
def test_plausible_decel_table(torque_nm: float, rear: float, active: bool,
                               expected: float) -> None:
    got = plausible_decel_mps2(torque_nm, R, M, rear, 0.25, 0.2, F, active, 7.0)
    assert got == pytest.approx(expected)


def test_plausible_decel_is_never_zero() -> None:
    assert plausible_decel_mps2(0.0, R, M, 0.0, 0.0, 0.0, F, True, 7.0) > 0.0


def make_cycle() -> ReleaseReapply:
    return ReleaseReapply(target_slip=0.1, reapply_fraction=0.5, reapply_rate=10.0,
                          settle_s=0.01, max_release_s=0.3)


@pytest.mark.parametrize("rate, accepted", [(0.5, True), (0.0, False)])
def test_cycle_takes_any_positive_reapply_rate(rate: float, accepted: bool) -> None:
    """Any reapply_rate > 0 is a ramp (0.5 N m/s for a brake-torque user), 0 is refused."""
    def build() -> ReleaseReapply:
        return ReleaseReapply(target_slip=0.1, reapply_fraction=0.5, reapply_rate=rate,
                              settle_s=0.01, max_release_s=0.3)
    if accepted:
        assert build().reapply_rate == rate
    else:
        with pytest.raises(ValueError, match="reapply_rate"):
            build()


@pytest.mark.parametrize("request_a", [0.0, 3.0, 12.0, 20.0])
def test_cycle_passes_the_request_while_the_wheel_rolls(request_a: float) -> None:
    rr = make_cycle()
    assert rr.update(5.0, 5.0, request_a, 0.002) == pytest.approx(request_a)
    assert rr.phase == ABS_OFF and not rr.limiting and rr.anchor_mps < 0.0


def test_cycle_releases_on_excess_slip_and_reapplies_after_the_wheel_recovers() -> None:
    rr = make_cycle()
    dt = 0.002
    rr.update(5.0, 5.0, 20.0, dt)
    # (wheel, reference) per step -> expected output and phase
    steps = [
        (4.4, 5.0, 0.0, ABS_RELEASE),    # slip 0.12 > 0.1: release
        (4.3, 4.99, 0.0, ABS_RELEASE),   # current still decaying: wheel falls
        (4.5, 4.98, 0.0, ABS_RELEASE),   # spinning back up
        (4.9, 4.97, 0.0, ABS_RELEASE),
        (4.9, 4.96, 0.0, ABS_RELEASE),   # stopped rising (settling)
        (4.9, 4.95, 0.0, ABS_RELEASE),
        (4.9, 4.94, 0.0, ABS_RELEASE),
        (4.9, 4.93, 0.0, ABS_RELEASE),
        (4.9, 4.92, 10.0, ABS_REAPPLY),  # settled 0.01 s: reapply at 0.5 x 20 A
        (4.9, 4.9, 10.02, ABS_REAPPLY),  # ramp at 10 A/s
    ]
    anchors = []
    for wheel, ref, out_a, phase in steps:
        assert rr.update(wheel, ref, 20.0, dt) == pytest.approx(out_a)
        assert rr.phase == phase and rr.limiting
        anchors.append(rr.anchor_mps)
    assert anchors[-2] == pytest.approx(4.9)  # re-anchor on the recovered wheel, once
    assert [a for a in anchors if a >= 0.0] == [pytest.approx(4.9)]


@pytest.mark.parametrize("wheel, ref, min_speed, phase", [
    (0.0, 0.13, 1.0, ABS_OFF),      # Hall reads 0 near standstill: no lock, no release
    (0.0, 0.13, 0.0, ABS_RELEASE),  # without the gate it would release
    (3.0, 5.0, 1.0, ABS_RELEASE),   # above the gate: a lock
])
def test_cycle_min_speed_gate_table(wheel: float, ref: float, min_speed: float,
                                    phase: int) -> None:
    rr = ReleaseReapply(0.1, 0.5, 10.0, 0.01, 0.3, min_speed_mps=min_speed)
    rr.update(ref, ref, 20.0, 0.002)
    rr.update(wheel, ref, 20.0, 0.002)
    assert rr.phase == phase


def test_cycle_ends_a_release_after_max_release_s() -> None:
    rr = make_cycle()
    rr.update(5.0, 5.0, 20.0, 0.002)
    rr.update(4.0, 5.0, 20.0, 0.002)
    wheel = 4.0
    for _ in range(149):  # the wheel keeps falling: no recovery seen
        wheel -= 0.001
        assert rr.update(wheel, 5.0, 20.0, 0.002) == 0.0
    assert rr.update(wheel - 0.001, 5.0, 20.0, 0.002) == pytest.approx(10.0)
    assert rr.phase == ABS_REAPPLY and rr.anchor_mps == pytest.approx(wheel - 0.001)


def test_a_wheel_that_stops_falling_but_never_spins_up_stays_released_to_max_release_s(
        ) -> None:
    """A wheel held at 2 m/s under a 5 m/s reference after the release: it never rose, so no
    recovery was seen and settle_s does not end the release; only max_release_s does."""
    rr = make_cycle()
    rr.update(5.0, 5.0, 20.0, 0.002)
    rr.update(2.0, 5.0, 20.0, 0.002)
    for _ in range(149):
        assert rr.update(2.0, 5.0, 20.0, 0.002) == 0.0 and rr.phase == ABS_RELEASE
    assert rr.update(2.0, 5.0, 20.0, 0.002) == pytest.approx(10.0)


@pytest.mark.parametrize("request_a, steps, phase, out_a", [
    (20.0, 100, ABS_REAPPLY, 12.0),  # 10 A + 10 A/s x 0.2 s
    (11.0, 100, ABS_OFF, 11.0),      # the ramp reached the request: handed back
    (8.0, 1, ABS_OFF, 8.0),          # request below the restart level
    (0.0, 1, ABS_OFF, 0.0),          # lever released
])
def test_cycle_reapply_table(request_a: float, steps: int, phase: int, out_a: float) -> None:
    rr = make_cycle()
    rr.update(5.0, 5.0, 20.0, 0.002)
    rr.update(4.0, 5.0, 20.0, 0.002)   # release (memory 20 A)
    rr.update(4.5, 5.0, 20.0, 0.002)   # rising
    for _ in range(6):
        rr.update(4.5, 4.5, 20.0, 0.002)  # settled: reapply at 10 A
    assert rr.phase == ABS_REAPPLY
    for _ in range(steps):
        out = rr.update(4.5, 4.5, request_a, 0.002)
    assert rr.phase == phase and out == pytest.approx(out_a, abs=0.03)


def test_a_new_lock_during_reapply_remembers_the_ramp_level() -> None:
    rr = make_cycle()
    rr.update(5.0, 5.0, 20.0, 0.002)
    rr.update(4.0, 5.0, 20.0, 0.002)
    rr.update(4.5, 5.0, 20.0, 0.002)
    for _ in range(6):
        rr.update(4.5, 4.5, 20.0, 0.002)
    level = rr.level
    assert rr.update(3.9, 4.5, 20.0, 0.002) == 0.0
    assert rr.phase == ABS_RELEASE and rr.memory == pytest.approx(level)


def test_cycle_holds_the_slip_on_a_flat_friction_wheel_model() -> None:
    # Ice-like tyre: the friction torque saturates at 2 (flat above 2 % slip), the request is 5x
    # that; the vehicle slows by the tyre force alone. No lock, small mean slip.
    rr = ReleaseReapply(target_slip=0.1, reapply_fraction=0.5, reapply_rate=5.0,
                        settle_s=0.01, max_release_s=0.3)
    est = VehicleSpeedEstimator(max_decel_mps2=7.0)
    v, w, dt, inertia, radius, mass = 5.0, 5.0, 0.001, 0.05, 0.1, 50.0
    torque, slips = 0.0, []
    for _ in range(3000):
        s = slip_ratio(w, v)
        road = 2.0 * min(1.0, s / 0.02)
        bound = torque / (radius * mass) / 0.5 + 0.2
        ref = est.update(w, dt, bound)
        torque = rr.update(w, ref, 10.0, dt)
        if rr.anchor_mps >= 0.0:
            est.anchor(rr.anchor_mps)
        w = max(0.0, w + (road - torque) * radius / inertia * dt)
        v = max(0.0, v - road / radius / mass * dt)
        slips.append(s)
    assert max(slips) < 0.3
    assert sum(slips) / len(slips) < 0.1


@pytest.mark.parametrize("kwargs", [
    dict(target_slip=0.0, reapply_fraction=0.5, reapply_rate=1.0, settle_s=0.01,
         max_release_s=0.3),
    dict(target_slip=0.1, reapply_fraction=1.5, reapply_rate=1.0, settle_s=0.01,
         max_release_s=0.3),
    dict(target_slip=0.1, reapply_fraction=0.5, reapply_rate=0.0, settle_s=0.01,
         max_release_s=0.3),
    dict(target_slip=0.1, reapply_fraction=0.5, reapply_rate=1.0, settle_s=0.5,
         max_release_s=0.3),
])
def test_bad_cycle_construction_is_rejected(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        ReleaseReapply(**kwargs)
