"""e-ABS in the closed loop: strong lever braking on ice with the front tyre's slip modelled.

The plant's ``plant.tyre_slip`` gives the front (hub-motor) wheel its own speed, so the Hall
sensors see a wheel that can lock while the vehicle slides on. Full lever asks for the maximum
regen, 20 A = 10 N m at the front wheel, far beyond ice's grip (~0.05 x 0.4 x 873 N x 0.109 m
~ 2 N m). The rear mechanical brake is capped at what a locked rear tyre gives on ice
(~0.05 x 0.6 x 873 N ~ 26 N; the lumped rear brake would otherwise give its dry 250 N).

Without e-ABS the wheel locks (true slip 1: the regen fade acts on the firmware's
vehicle-speed estimate, so a locked wheel no longer fades its own regen). With e-ABS the
firmware's reference speed may fall only at the deceleration the applied brakes can give
(``slip_control.plausible_decel_mps2``), a wheel falling below it by the target slip starts a
release; once the wheel has spun back up the reference is re-anchored on it and regen is
reapplied on a ramp (``slip_control.ReleaseReapply``): the slip stays small (mean ~0.06, max
~0.27) and the wheel never locks. (Before that fix the estimate fell at a fixed 7 m/s^2, ~9x
the deceleration on ice, collapsed onto the skidding wheel and e-ABS let go after 0.26 s.)

The rides are read at full rate through ``hil.loops.run_sil``'s ``on_step`` (the plant's true
front-wheel speed and slip are not signals.csv columns).
"""

import math
from pathlib import Path
from typing import NamedTuple

import pytest

from hil import codec as C
from hil import loops
from hil.harness import make_nodes
from hil.scenario import load_scenario

START_MPS = 20.0 / 3.6
PERIOD_S = load_scenario("m365-urban", duration_s=1.0).tree.firmware.control_period_s
BRAKE_AT_S = 1.0
RIDE_S = 12.0  # the ice rides stop at 8.4 s (e-ABS off) and 9.6 s (on)
DRY_RIDE_S = 5.0  # the dry ride stops at 2.6 s


class Sample(NamedTuple):
    t_s: float
    speed_mps: float  # vehicle
    wheel_speed_mps: float  # front wheel rim, w r
    slip: float  # plant's true front slip, negative braking (-1 locked)
    distance_m: float
    estimate_mps: float  # the firmware's vehicle-speed estimate (diagnostics only)
    limiting: bool  # the firmware's e-ABS is limiting regen (diagnostics only)


def ride(tmp_path: Path, name: str, surface: str, abs_enabled: bool,
         rear_brake_n: float, *overrides: str, ride_s: float = RIDE_S) -> list[Sample]:
    lines = [f'name = "{name}"', 'vehicle = "m365-bench"', "seed = 1",
             "[[phase]]", f"duration_s = {BRAKE_AT_S}", "throttle = 0.0", "brake = 0.0",
             "[[phase]]", f"duration_s = {ride_s - BRAKE_AT_S}", "throttle = 0.0", "brake = 1.0",
             "[set]",
             '"plant.tyre_slip.enabled" = true',
             f'"plant.tyre_slip.surface" = "{surface}"',
             f'"plant.vehicle.initial_speed_mps" = {START_MPS!r}',
             f'"plant.brake.max_force_n" = {rear_brake_n!r}',
             '"firmware.cruise_enabled" = false',
             f'"firmware.abs_enabled" = {"true" if abs_enabled else "false"}', *overrides]
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    scenario = load_scenario(str(path))
    assert scenario.tree.firmware.control_period_s == PERIOD_S
    plant, firmware, recorder = make_nodes(scenario, C.Codec(), None, 100.0)
    assert plant.scooter.config.tyre_slip.enabled
    ctl = firmware.controller
    samples: list[Sample] = []

    def each(node) -> None:
        s = node.scooter
        est = getattr(getattr(ctl, "_vehicle_speed", None), "speed_mps", math.nan)
        lim = bool(getattr(getattr(ctl, "_slip", None), "limiting", False))
        samples.append(Sample(node.t_s, s.speed_mps, s.wheel_speed_mps, s.slip, s.distance_m,
                              est, lim))

    loops.run_sil(plant, firmware, on_step=each)
    assert firmware.fault_bits_seen == 0, firmware.fault_bits_seen
    assert plant.scooter.energy.balance_error_pct() <= 0.1
    return samples


@pytest.fixture(scope="module")
def ice(tmp_path_factory: pytest.TempPathFactory) -> dict[bool, list[Sample]]:
    tmp = tmp_path_factory.mktemp("eabs")
    return {on: ride(tmp, f"ice-abs-{'on' if on else 'off'}", "ice", on, 26.0)
            for on in (False, True)}


def braking(samples: list[Sample]) -> list[Sample]:
    """Lever on, vehicle still above the regen fade (2 m/s)."""
    return [s for s in samples if s.t_s >= BRAKE_AT_S and s.speed_mps > 2.0]


def seconds(samples: list[Sample]) -> float:
    """Time covered by ``samples`` taken one per control period."""
    return len(samples) * PERIOD_S


def stop(samples: list[Sample]) -> Sample:
    stopped = [s for s in samples if s.t_s > BRAKE_AT_S and s.speed_mps == 0.0]
    assert stopped, "did not stop"
    return stopped[0]


def stopping_distance_m(samples: list[Sample]) -> float:
    at_brake = next(s for s in samples if s.t_s >= BRAKE_AT_S)
    return stop(samples).distance_m - at_brake.distance_m


def summary(samples: list[Sample]) -> str:
    b = braking(samples)
    return (f"mean |slip| {sum(abs(s.slip) for s in b) / len(b):.3f}, "
            f"max {max(abs(s.slip) for s in b):.3f}, "
            f"|slip| > 0.5 for {seconds([s for s in b if abs(s.slip) > 0.5]):.2f} s, "
            f"stop after {stopping_distance_m(samples):.1f} m")


def test_without_eabs_the_front_wheel_locks_on_ice(ice: dict[bool, list[Sample]]) -> None:
    b = braking(ice[False])
    # Wheel far below the vehicle for a long time (it locks: the regen fade acts on the
    # vehicle-speed estimate, which without e-ABS follows the wheel down).
    skidding_s = seconds([s for s in b if s.wheel_speed_mps < 0.5 * s.speed_mps])
    assert skidding_s > 1.0, summary(ice[False])
    assert max(abs(s.slip) for s in b) > 0.6
    assert not any(s.limiting for s in ice[False])


def test_both_rides_stop(ice: dict[bool, list[Sample]]) -> None:
    for on in (False, True):
        assert stop(ice[on]).t_s < RIDE_S - 1.0
        assert 5.0 < stopping_distance_m(ice[on]) < 40.0


def test_eabs_engages_when_the_wheel_starts_to_lock(ice: dict[bool, list[Sample]]) -> None:
    assert any(s.limiting for s in braking(ice[True]))


def test_with_eabs_the_slip_stays_near_the_target_on_ice(ice: dict[bool, list[Sample]]) -> None:
    b = braking(ice[True])
    mean_slip = sum(abs(s.slip) for s in b) / len(b)
    assert mean_slip < 0.2, summary(ice[True])
    assert max(abs(s.slip) for s in b) < 0.5, summary(ice[True])
    assert sum(1 for s in b if s.wheel_speed_mps < 0.5 * s.speed_mps) == 0, summary(ice[True])


def test_on_dry_asphalt_the_same_lever_neither_slips_nor_triggers_eabs(tmp_path: Path) -> None:
    samples = ride(tmp_path, "dry-abs-on", "dry", True, 250.0, ride_s=DRY_RIDE_S)
    b = braking(samples)
    assert max(abs(s.slip) for s in b) < 0.05
    assert not any(s.limiting for s in b)
    assert stopping_distance_m(samples) < 8.0
