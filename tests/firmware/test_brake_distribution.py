"""Curve-I series brake distribution against hand-computed cases.

Vehicle for the hand calculations: m = 2000 kg, CG a = 1.2 m behind the front axle,
b = 1.8 m ahead of the rear, hg = 0.6 m, g = 9.81 m/s^2.
Front share = (b + z hg) / (a + b), z = F / (m g).
"""

import pytest

from firmware import brake_distribution as bd

M, A, B, HG = 2000.0, 1.2, 1.8, 0.6


def split(total_n: float, cap_f: float, cap_r: float) -> bd.AxleForces:
    return bd.distribute(total_n, M, A, B, HG, cap_f, cap_r)


@pytest.mark.parametrize("decel, front_n, rear_n", [
    # LOW coast mode 0.5 m/s^2: F = 1000 N, z = 0.050968, share = 1.830581 / 3 = 0.610194
    (0.5, 610.19, 389.81),
    # HIGH coast mode 1.0 m/s^2: F = 2000 N, z = 0.101937, share = 1.861162 / 3 = 0.620387
    (1.0, 1240.77, 759.23),
    (0.0, 0.0, 0.0),
])
def test_coast_modes_follow_curve_i_on_regen_only(decel: float, front_n: float,
                                                   rear_n: float) -> None:
    out = split(bd.force_for_decel_n(decel, M), 3000.0, 3000.0)
    assert out.case == bd.CASE_REGEN_ONLY
    assert out.front_regen_n == pytest.approx(front_n, abs=0.01)
    assert out.rear_regen_n == pytest.approx(rear_n, abs=0.01)
    assert out.front_friction_n == 0.0 and out.rear_friction_n == 0.0


# 10000 N: z = 0.509684, share = 2.105810 / 3 = 0.701937 -> F_FI 7019.37, F_RI 2980.63
@pytest.mark.parametrize("cap_f, cap_r, expected", [
    (8000.0, 3000.0, (7019.37, 0.0, 2980.63, 0.0, bd.CASE_REGEN_ONLY)),
    (8000.0, 2000.0, (7019.37, 0.0, 2000.0, 980.63, bd.CASE_REAR_FRICTION)),
    (5000.0, 5000.0, (5000.0, 2019.37, 2980.63, 0.0, bd.CASE_FRONT_FRICTION)),
    # neither covers: friction 10000 - 3000 - 2000 = 5000 N, front 0.692 of it
    (3000.0, 2000.0, (3000.0, 3460.0, 2000.0, 1540.0, bd.CASE_BOTH_FRICTION)),
    (0.0, 0.0, (0.0, 6920.0, 0.0, 3080.0, bd.CASE_BOTH_FRICTION)),
])
def test_decision_tree_cases(cap_f: float, cap_r: float,
                             expected: tuple[float, float, float, float, int]) -> None:
    out = split(10000.0, cap_f, cap_r)
    assert out.case == expected[4]
    for got, want in zip(out[:4], expected[:4]):
        assert got == pytest.approx(want, abs=0.01)


@pytest.mark.parametrize("total_n", [500.0, 5000.0, 12000.0, 30000.0])
def test_forces_always_sum_to_the_demand(total_n: float) -> None:
    out = split(total_n, 2500.0, 1500.0)
    assert sum(out[:4]) == pytest.approx(total_n)


def test_friction_is_used_only_beyond_motor_capacity() -> None:
    out = split(10000.0, 8000.0, 2000.0)
    assert out.front_friction_n == 0.0
    assert out.rear_regen_n == 2000.0


def test_rear_axle_gets_nothing_once_it_would_lift() -> None:
    # z hg >= a at z >= 2: everything on the front
    front, rear = bd.ideal_split_n(50000.0, M, A, B, HG)
    assert front == pytest.approx(50000.0) and rear == pytest.approx(0.0)


def test_negative_demand_is_no_braking() -> None:
    assert sum(split(-100.0, 1000.0, 1000.0)[:4]) == 0.0


def test_motors_that_can_brake_exactly_their_axles_ideal_shares_need_no_friction() -> None:
    front_n, rear_n = bd.ideal_split_n(10000.0, M, A, B, HG)
    out = split(10000.0, front_n, rear_n)
    assert out == (front_n, 0.0, rear_n, 0.0, bd.CASE_REGEN_ONLY)


def test_a_motor_reporting_a_negative_capacity_brakes_nothing() -> None:
    front_n, rear_n = bd.ideal_split_n(10000.0, M, A, B, HG)
    out = split(10000.0, 8000.0, -50.0)
    assert out == (front_n, 0.0, 0.0, rear_n, bd.CASE_REAR_FRICTION)


def test_the_decision_tree_cases_are_the_documented_codes_1_to_4() -> None:
    assert [bd.CASE_REGEN_ONLY, bd.CASE_REAR_FRICTION, bd.CASE_FRONT_FRICTION,
            bd.CASE_BOTH_FRICTION] == [1, 2, 3, 4]
