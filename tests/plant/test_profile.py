import pytest

from plant.profile import SpeedProfile


def test_profile_interpolates_speed_linearly_in_time():
    p = SpeedProfile([0.0, 10.0, 20.0], [0.0, 5.0, 5.0], [0.0, 2.0, -2.0])
    assert p.speed_at(5.0) == pytest.approx(2.5)
    assert p.speed_at(15.0) == pytest.approx(5.0)


def test_profile_lays_its_road_out_by_the_distance_its_target_covers():
    p = SpeedProfile([0.0, 10.0, 20.0], [0.0, 5.0, 5.0], [0.0, 2.0, -2.0])
    assert p.distance_m == pytest.approx((0.0, 25.0, 75.0))
    # Each row's grade at the row's distance, linear between rows in distance (12.5 m is
    # reached at 7.07 s, not at half the segment's time).
    for x, g in zip(p.distance_m, p.grade_pct):
        assert p.grade_at(x) == pytest.approx(g)
    assert p.grade_at(12.5) == pytest.approx(1.0)
    assert p.grade_at(50.0) == pytest.approx(0.0)


def test_profile_holds_its_end_values_outside_its_span():
    p = SpeedProfile([1.0, 2.0], [3.0, 4.0], [1.0, 2.0])
    assert p.speed_at(0.0) == 3.0
    assert p.speed_at(9.0) == 4.0
    assert p.grade_at(-1.0) == 1.0
    assert p.grade_at(1e6) == 2.0


def test_a_grade_changed_while_the_target_stands_still_is_met_where_it_moves_on():
    # Standing at the start while the grade goes 0 -> 3 %: the road from the start is 3 %.
    p = SpeedProfile([0.0, 5.0, 10.0, 20.0], [0.0, 0.0, 5.0, 5.0], [0.0, 3.0, 3.0, 3.0])
    assert p.grade_at(0.0) == 3.0
    assert p.grade_at(-0.1) == 3.0
    # A stop at 25 m while the grade goes 1 -> 4 %: a step there, 4 % beyond it.
    p = SpeedProfile([0.0, 10.0, 12.0, 20.0, 30.0], [5.0, 0.0, 0.0, 5.0, 5.0],
                     [1.0, 1.0, 4.0, 4.0, 4.0])
    assert p.grade_at(24.9) == pytest.approx(1.0)
    assert p.grade_at(25.0) == 4.0
    assert p.grade_at(30.0) == 4.0


def test_profile_duration_is_its_last_time():
    assert SpeedProfile([0.0, 7.5], [0.0, 1.0]).duration_s == 7.5


def test_profile_lookups_backwards_still_interpolate():
    p = SpeedProfile([0.0, 1.0, 2.0, 3.0], [1.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0])
    assert p.speed_at(2.5) == pytest.approx(2.5)
    assert p.speed_at(0.5) == pytest.approx(1.0)
    assert p.grade_at(3.75) == pytest.approx(2.5)  # rows at 0, 1, 2.5 and 5 m
    assert p.grade_at(0.5) == pytest.approx(0.5)


def test_profile_rejects_mismatched_lists_and_negative_speeds():
    with pytest.raises(ValueError, match="speed profile"):
        SpeedProfile([0.0, 1.0], [0.0])
    with pytest.raises(ValueError, match="negative"):
        SpeedProfile([0.0, 1.0], [0.0, -1.0])
