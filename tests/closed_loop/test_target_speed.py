"""Target-speed tracking from SPEED_TARGET frames, on the real plant."""

from typing import TYPE_CHECKING, Callable

from firmware import states

if TYPE_CHECKING:
    from conftest import PlantLoop


def test_tracks_commanded_speeds_within_a_centimetre_per_second(
        plant_loop: Callable[..., "PlantLoop"]) -> None:
    loop = plant_loop()
    loop.run_s(0.6)  # safe start
    errors: list[float] = []
    for target in (3.0, 5.0, 4.0, 6.0):
        loop.target = (target, True)
        loop.run_s(6.0)  # settle
        loop.run_s(2.0, lambda lp, out: errors.append(abs(lp.scooter.speed_mps - target)))
    mean_error = sum(errors) / len(errors)
    assert mean_error <= 0.01, mean_error


def test_brake_overrides_the_target_and_disengages(plant_loop: Callable[..., "PlantLoop"]) -> None:
    loop = plant_loop()
    loop.run_s(0.6)
    loop.target = (5.0, True)
    assert loop.run_s(6.0).state == states.CRUISE
    loop.brake = 0.5
    out = loop.run_s(0.2)
    assert out.state == states.REGEN and out.motor_current_cmd_a < 0.0


def test_disable_hands_control_back_to_the_rider(plant_loop: Callable[..., "PlantLoop"]) -> None:
    loop = plant_loop()
    loop.run_s(0.6)
    loop.target = (5.0, True)
    loop.run_s(5.0)
    loop.target = (5.0, False)
    out = loop.run_s(0.1)
    assert out.state != states.CRUISE and out.motor_current_cmd_a <= 0.0


def test_target_above_the_limit_is_held_below_it(plant_loop: Callable[..., "PlantLoop"]) -> None:
    loop = plant_loop()
    loop.run_s(0.6)
    loop.target = (12.0, True)
    loop.run_s(10.0)
    assert loop.scooter.speed_mps <= loop.config.speed_limit_mps


def test_losing_the_target_frame_while_enabled_is_a_can_timeout(
        plant_loop: Callable[..., "PlantLoop"]) -> None:
    from firmware import faults, states
    loop = plant_loop()
    loop.run_s(0.6)
    loop.target = (4.0, True)
    loop.run_s(2.0)
    loop.target = None  # the sender goes quiet
    seen = 0
    for _ in range(100):  # 0.2 s: one CAN timeout, then the rider's levers after a re-arm
        out = loop.step()
        if seen & faults.CAN_TIMEOUT:
            assert out.motor_current_cmd_a <= 0.0  # the speed loop no longer drives
        seen |= out.fault_bits
    assert seen & faults.CAN_TIMEOUT and out.state == states.INIT
