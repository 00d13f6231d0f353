import pytest

from plant.config import RiderConfig
from plant.profile import SpeedProfile
from plant.rider import PhaseRider, SpeedFollower

H = 0.001


def _flat(speed_mps):
    return SpeedProfile([0.0, 100.0], [speed_mps, speed_mps])


def test_speed_below_target_opens_the_throttle():
    cmd = SpeedFollower(RiderConfig(), _flat(5.0)).command(0.0, 3.0, H, 0.0)
    assert cmd.throttle > 0.0 and cmd.brake == 0.0


def test_speed_above_target_pulls_the_brake_lever():
    cmd = SpeedFollower(RiderConfig(), _flat(2.0)).command(0.0, 4.0, H, 0.0)
    assert cmd.brake > 0.0 and cmd.throttle == 0.0


def test_small_errors_inside_the_dead_zone_touch_neither():
    cmd = SpeedFollower(RiderConfig(dead_zone=0.05), _flat(5.0)).command(0.0, 4.99, H, 0.0)
    assert cmd.throttle == 0.0 and cmd.brake == 0.0


def test_a_speed_error_too_small_to_notice_leaves_the_levers_where_they_are():
    """A rider does not see 0.1 m/s (the dashboard shows whole km/h): the levers stay still,
    where a PI reacting to every mm/s moved them (and hunted on the firmware's drive/coast
    edge down a slope)."""
    rider = SpeedFollower(RiderConfig(), _flat(5.0))
    held = rider.command(0.0, 3.0, H, 0.0).throttle  # a noticed 2 m/s: the throttle opens
    while rider.correcting:  # until the speed looks right again
        held = rider.command(0.0, 5.0 - 0.5 * RiderConfig().settle_speed_error_mps, H, 0.0).throttle
    for k, speed_mps in enumerate((4.9, 5.1, 4.87, 5.13, 5.0)):
        assert rider.command(k * H, speed_mps, H, 0.0).throttle == held > 0.0


def test_a_noticed_error_is_corrected_until_the_speed_looks_right_again():
    cfg = RiderConfig()
    rider = SpeedFollower(cfg, _flat(5.0))
    assert rider.command(0.0, 5.0 - 0.9 * cfg.notice_speed_error_mps, H, 0.0).throttle == 0.0
    assert rider.command(0.0, 5.0 - 1.1 * cfg.notice_speed_error_mps, H, 0.0).throttle > 0.0
    # Once noticed, a smaller error is still corrected: the throttle keeps opening.
    t1 = rider.command(H, 5.0 - 0.9 * cfg.notice_speed_error_mps, H, 0.0).throttle
    t2 = rider.command(2 * H, 5.0 - 0.9 * cfg.notice_speed_error_mps, H, 0.0).throttle
    assert 0.0 < t1 < t2
    # Back within the settle threshold, the throttle stays where the correction left it.
    t3 = rider.command(3 * H, 5.0 - 0.9 * cfg.settle_speed_error_mps, H, 0.0).throttle
    assert rider.command(4 * H, 5.0 - 0.5 * cfg.notice_speed_error_mps, H, 0.0).throttle == t3


def test_throttle_is_released_for_a_step_before_braking():
    rider = SpeedFollower(RiderConfig(), SpeedProfile([0.0, 1.0, 1.001, 9.0], [5.0, 5.0, 0.0, 0.0]))
    assert rider.command(0.5, 3.0, H, 0.0).throttle > 0.0
    released = rider.command(1.0015, 3.0, H, 0.0)
    assert released.throttle == 0.0 and released.brake == 0.0
    assert rider.command(1.0025, 3.0, H, 0.0).brake > 0.0


def test_integral_does_not_wind_up_while_saturated():
    rider = SpeedFollower(RiderConfig(), _flat(10.0))
    for k in range(20000):
        rider.command(k * H, 0.0, H, 0.0)
    assert rider.integral <= 1.0
    # Once past the target the output reverses within a short time.
    steps = 0
    while rider.command(20.0 + steps * H, 11.0, H, 0.0).brake == 0.0:
        steps += 1
    assert steps * H < 1.5


def test_output_stays_within_zero_and_one():
    rider = SpeedFollower(RiderConfig(kp_per_mps=50.0), _flat(5.0))
    for v in (0.0, 2.0, 8.0, 20.0):
        cmd = rider.command(0.0, v, H, 0.0)
        assert 0.0 <= cmd.throttle <= 1.0 and 0.0 <= cmd.brake <= 1.0


def test_speed_follower_gives_the_grade_of_the_road_where_the_vehicle_is():
    # A 10 m road rising from 0 to 4 %: at 5 s a rider 2.5 m along it (lagging) is on 1 %.
    rider = SpeedFollower(RiderConfig(), SpeedProfile([0.0, 10.0], [1.0, 1.0], [0.0, 4.0]))
    assert rider.command(5.0, 1.0, H, 2.5).grade_pct == pytest.approx(1.0)
    assert rider.command(5.0, 1.0, H, 5.0).grade_pct == pytest.approx(2.0)


def test_phase_rider_plays_its_phases_in_order_then_idles():
    rider = PhaseRider([(2.0, 0.5, 0.0), (1.0, 0.0, 0.8, 3.0)])
    assert rider.command(1.0, 0.0, H, 0.0)[:2] == (0.5, 0.0)
    assert rider.command(2.5, 0.0, H, 0.0) == (0.0, 0.8, 3.0)
    assert rider.command(3.5, 0.0, H, 0.0)[:2] == (0.0, 0.0)
    assert rider.duration_s == 3.0


def test_a_phase_boundary_on_a_control_period_switches_at_that_period():
    """Durations of whole periods end exactly on their step, whatever the float sums: 0.8 + 2.1 s
    (2.9000000000000004) switched one 2 ms period late, and so did 14 % of random scenarios."""
    import random

    period_s = 0.002
    rng = random.Random(5)
    for _ in range(300):
        durations = [rng.randint(1, 30) / 10 for _ in range(rng.randint(2, 6))]
        rider = PhaseRider([(d, float(i % 2), 0.0, float(i)) for i, d in enumerate(durations)])
        boundary_step = 0
        for i, d in enumerate(durations[:-1]):
            boundary_step += round(d / period_s)
            before = rider.command((boundary_step - 1) * period_s, 0.0, period_s, 0.0)
            at = rider.command(boundary_step * period_s, 0.0, period_s, 0.0)
            assert (before.grade_pct, at.grade_pct) == (float(i), float(i + 1)), durations


def _ride_still(rider, until_s, speed_mps=0.0, interlock=False, t0_s=0.0):
    """The rider's commands each step from ``t0_s`` to ``until_s`` at a speed held still."""
    steps = round((until_s - t0_s) / H)
    said = {"interlock": True} if interlock else {}
    return [rider.command(t0_s + i * H, speed_mps, H, 0.0, **said) for i in range(steps)]


def test_a_rider_told_to_stop_who_has_stopped_lets_go_of_the_throttle():
    """Target 5 m/s with the scooter going nowhere winds the throttle open; when the target
    drops to 0 the rider stood still holding it where the correction left it (0.45 on a
    go-kart ride that never left INIT), for good."""
    rider = SpeedFollower(RiderConfig(), SpeedProfile([0.0, 10.0, 11.0, 20.0],
                                                      [5.0, 5.0, 0.0, 0.0]))
    assert _ride_still(rider, 10.0)[-1].throttle > 0.9
    stopped = _ride_still(rider, 20.0, t0_s=11.0)
    assert all(cmd.throttle == 0.0 for cmd in stopped)


def test_a_rider_told_to_stop_still_moving_keeps_correcting():
    """Only a (nearly) stopped rider lets go: one rolling at 2 m/s towards a 0 target brakes."""
    rider = SpeedFollower(RiderConfig(), _flat(0.0))
    assert _ride_still(rider, 1.0, speed_mps=2.0)[-1].brake > 0.0


def test_a_rider_lets_go_of_the_throttle_while_the_scooter_waits_for_it_then_rides():
    """A firmware in INIT waits for the throttle to read zero (its safe-start interlock); a
    rider who opened it for a target rising from t = 0 held it open, and it never cleared."""
    rider = SpeedFollower(RiderConfig(), SpeedProfile([0.0, 10.0], [0.0, 5.0]))
    waiting = _ride_still(rider, 1.0, interlock=True)
    assert all(cmd.throttle == 0.0 for cmd in waiting)
    assert rider.integral <= 0.0  # no throttle wound up while waiting
    assert rider.command(1.0, 0.0, H, 0.0).throttle > 0.0


def _ride_in_cruise(rider, until_s, speed_mps, t0_s=0.0):
    """The rider's throttle each step from ``t0_s`` to ``until_s``, cruise holding the speed."""
    steps = round((until_s - t0_s) / H)
    return [rider.command(t0_s + i * H, speed_mps, H, 0.0, cruise=True).throttle
            for i in range(steps)]


def test_a_rider_held_by_cruise_below_its_target_lets_go_and_twists_again():
    """Cruise holding 5 m/s against a 6 m/s target: the rider at full throttle held it open
    for good, and cruise, which releases only on a throttle opening further, kept the speed."""
    cfg = RiderConfig()
    rider = SpeedFollower(cfg, _flat(6.0))
    throttle = _ride_in_cruise(rider, cfg.cruise_reaction_s + cfg.cruise_let_go_s + 0.5, 5.0)
    closed = [i for i, t in enumerate(throttle) if t == 0.0]
    assert throttle[0] > 0.9  # wide open before it reacts
    assert closed, "never let go"
    assert closed[0] * H == pytest.approx(cfg.cruise_reaction_s, abs=2 * H)
    assert len(closed) * H == pytest.approx(cfg.cruise_let_go_s, abs=2 * H)
    assert closed == list(range(closed[0], closed[-1] + 1))  # one let-go, then
    assert throttle[closed[-1] + 1] > 0.9  # twisted wide open again at once


def test_a_rider_cruising_at_its_target_or_driving_below_it_keeps_the_throttle():
    """Only cruise holding it too slow makes the rider let go: cruising at the speed it wants,
    or below it with cruise off, the throttle stays open."""
    rider = SpeedFollower(RiderConfig(), _flat(6.0))
    for i in range(1000):  # a correction opens the throttle ...
        rider.command(i * H, 3.0, H, 0.0)
    while rider.correcting:  # ... until the speed looks right, and cruise takes over
        rider.command(1.0, 6.0, H, 0.0, cruise=True)
    assert min(_ride_in_cruise(rider, 5.0, 6.0, t0_s=1.0)) > 0.0
    driving = SpeedFollower(RiderConfig(), _flat(6.0))
    assert min(driving.command(i * H, 5.0, H, 0.0).throttle for i in range(3000)) > 0.9


def test_a_rider_told_to_stand_still_brakes_a_backward_roll():
    """Rolling back down a hill (``allow_rollback``) with the target at 0 is a speed to brake
    away, as a forward one: judged by the signed speed the rider counted as stopped and rolled
    on with the levers released."""
    rider = SpeedFollower(RiderConfig(), _flat(0.0))
    cmd = rider.command(0.0, -3.0, H, 0.0)
    assert cmd.brake > 0.0 and cmd.throttle == 0.0
    forward = SpeedFollower(RiderConfig(), _flat(0.0)).command(0.0, 3.0, H, 0.0)
    assert cmd == forward  # the same lever as for the same speed forwards
    # Behind a target above 0 it still drives forwards out of the roll.
    behind = SpeedFollower(RiderConfig(), _flat(2.0)).command(0.0, -1.0, H, 0.0)
    assert behind.throttle > 0.0 and behind.brake == 0.0

