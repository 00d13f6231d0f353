"""Study-plant phase rides obey the physics a driver expects: drag and rolling resistance
oppose the motion both ways, `allow_rollback` is honoured on every layout, braking never draws
on the battery, a full battery takes no charge, the AWD pedal regenerates before it uses
friction, and a stopped car is at exact zero. Every ride's energy balance closes."""

import csv

import pytest

from hil.scenario import load_scenario
from hil.studies import phase_ride
from firmware.brake_distribution import ideal_split_n
from hil.studies.awd import coast_force_n
from plant.two_axle import motor_force_capacity_n


def _ride(tmp_path, text, *overrides, record_hz=100.0):
    toml = tmp_path / "sc.toml"
    toml.write_text(text)
    scenario = load_scenario(str(toml), tuple(overrides))
    out = tmp_path / ("out_" + "_".join(o.replace("=", "-") for o in overrides))
    out.mkdir()
    summary = phase_ride.ride(scenario, out, record_hz)
    with (out / "signals.csv").open() as f:
        rows = [{k: float(v) if v != "" else None for k, v in r.items()}
                for r in csv.DictReader(f)]
    assert summary["energy_balance_error_pct"] <= 0.1
    return summary, rows, scenario


def _roll(vehicle):
    # 5 m/s up a 5 % grade with both levers released: the car stops, then the grade pulls it back
    return (f'name = "roll"\nvehicle = "{vehicle}"\n[[phase]]\nduration_s = 20\ngrade_pct = 5\n'
            '[set]\n"plant.vehicle.initial_speed_mps" = 5.0\n')


@pytest.mark.parametrize("vehicle", ["awd-regen", "ev-iswara"])
def test_a_car_that_stops_on_a_grade_holds_without_rollback_and_rolls_back_with_it(
        tmp_path, vehicle):
    held, rows, _ = _ride(tmp_path, _roll(vehicle))
    assert min(r["speed_mps"] for r in rows) >= 0.0  # never below zero
    assert held["final_speed_mps"] == 0.0 and rows[-1]["speed_mps"] == 0.0
    rolled, rows_on, _ = _ride(tmp_path, _roll(vehicle), "plant.vehicle.allow_rollback=true")
    assert rolled["final_speed_mps"] < -1.0  # the grade beats rolling resistance
    flows = rolled["energy_flows_wh"]
    # drag and rolling resistance oppose the backward motion too: both are losses
    for name in ("aero", "rolling", "rolling_and_aero"):
        if name in flows:
            assert flows[name] > 0.0, name
    # rolling back, the net force is the grade less rolling resistance and drag: slower than
    # the grade alone would roll it over the time since the stop
    t_stop = next(r["t_s"] for r in rows_on if r["speed_mps"] <= 0.0)
    assert abs(rolled["final_speed_mps"]) < 9.81 * 0.05 * (20.0 - t_stop) * 0.9


def test_awd_aero_flow_stays_a_loss_rolling_backwards_down_a_steep_hill(tmp_path):
    text = ('name = "down"\nvehicle = "awd-regen"\n[[phase]]\nduration_s = 30\ngrade_pct = 20\n'
            '[set]\n"plant.vehicle.initial_speed_mps" = 0.0\n')
    summary, rows, _ = _ride(tmp_path, text, "plant.vehicle.allow_rollback=true")
    assert summary["final_speed_mps"] < -20.0
    assert summary["energy_flows_wh"]["aero"] > 0.0


def test_ev_braking_never_draws_on_the_battery_and_friction_takes_over_at_low_speed(tmp_path):
    scenario = load_scenario("ev-throttle-brake")
    out = tmp_path / "evtb"
    out.mkdir()
    summary = phase_ride.ride(scenario, out, 1000.0)
    assert summary["energy_balance_error_pct"] <= 0.1
    with (out / "signals.csv").open() as f:
        rows = [{k: float(v) for k, v in r.items() if v != ""} for r in csv.DictReader(f)]
    braking = [r for r in rows if r["brake"] > 0.0 and r["throttle"] == 0.0]
    # At rest under the pedal the brake's w / theta regularisation lets the wheel creep
    # (-4e-4 rad/s) and the ideal controller brings a -0.01 A leftover winding current to zero
    # through a slightly negative voltage: 7e-7 W from the battery. Anything a watt-hour meter
    # could see (1 mW) is a draw.
    assert braking and max(r["battery_power_w"] for r in braking) <= 1e-3
    assert min(r["battery_power_w"] for r in braking) < -1000.0  # it does regenerate
    # below the speed where the back-EMF can carry the braking current, friction takes over
    slow = [r for r in braking if 0.5 < r["speed_mps"] < 3.0]
    assert slow and all(r["friction_force_n"] > 1000.0 for r in slow)
    assert rows[-1]["speed_mps"] == 0.0


@pytest.mark.parametrize("vehicle,extra", [("ev-speed-pi", ()),
                                           ("awd-regen", ("plant.battery.initial_soc_pct=100",))])
def test_a_full_battery_takes_no_charge_and_the_friction_brake_stops_the_car(tmp_path, vehicle,
                                                                           extra):
    text = (f'name = "full"\nvehicle = "{vehicle}"\n[[phase]]\nduration_s = 15\nbrake = 0.3\n'
            '[set]\n"plant.vehicle.initial_speed_mps" = 25.0\n')
    summary, rows, _ = _ride(tmp_path, text, *extra)
    socs = [r["soc_pct"] for r in rows if r["soc_pct"] is not None]
    assert max(socs) <= 100.0 + 1e-9
    assert summary["final_soc_pct"] <= 100.0 + 1e-9
    assert summary["energy_battery_in_wh"] < 1e-6
    assert summary["final_speed_mps"] == 0.0
    assert summary["energy_flows_wh"]["friction_brake"] > 0.5 * 0.5 * 1000.0 * 25.0 ** 2 / 3600.0


@pytest.mark.parametrize("soc_pct", [100.0, 99.99])
@pytest.mark.parametrize("brake,extra", [
    (0.5, ()),  # the preset: the pedal through the slip PI
    # no slip PI: a pedal within the machine's limit (a harder one locks the wheel)
    (0.1, ("plant.study.brake_slip_control=false",)),
    # the 48 V pack: the back-EMF at 20 m/s is above what the controller can hold
    (0.5, ("plant.battery.model=constant_voltage",)),
])
def test_hev_braking_into_a_full_battery_never_lifts_its_soc_above_100_pct(tmp_path, soc_pct,
                                                                          brake, extra):
    # stopped at 5.1 s by the 0.5 pedal, at 11.9 s by the 0.1 one: a few seconds at rest after
    duration_s = 8 if brake == 0.5 else 15
    text = (f'name = "hev-stop"\nvehicle = "hev-brake"\n[[phase]]\nduration_s = {duration_s}\n'
            f'brake = {brake}\n[set]\n"plant.vehicle.initial_speed_mps" = 20.0\n')
    summary, rows, scenario = _ride(tmp_path, text, f"plant.battery.initial_soc_pct={soc_pct}",
                                    *extra, record_hz=1000.0)  # every 1 ms step
    assert summary["final_speed_mps"] == 0.0
    assert summary["final_soc_pct"] <= 100.0
    assert max(r["soc_pct"] for r in rows[1:]) <= 100.0
    flows = summary["energy_flows_wh"]
    # the chemistry stored at most the room it had
    room_wh = (100.0 - soc_pct) / 100.0 * scenario.tree.plant.battery.energy_capacity_wh
    assert -flows.get("battery", 0.0) <= room_wh * (1.0 + 1e-9)
    if soc_pct == 100.0:  # full from the start: no charge current at all (to rounding) ...
        assert min(r["battery_current_a"] for r in rows[1:]) >= -1e-9
        assert summary["energy_battery_in_wh"] <= 1e-12
        # ... so no generating current either: the friction brake took all the braking
        assert min(r["machine_current_a"] for r in rows[1:]) >= -1e-9
        assert flows.get("motor_copper", 0.0) <= 1e-12
        assert flows["friction_brake"] + flows["tyre_slip"] == pytest.approx(
            -flows["kinetic_change"], rel=1e-6)


def test_awd_pedal_regenerates_up_to_the_motors_capacity_before_friction(tmp_path):
    text = ('name = "stop"\nvehicle = "awd-regen"\n[[phase]]\nduration_s = 15\nbrake = {b}\n'
            '[set]\n"plant.vehicle.initial_speed_mps" = 30.0\n')
    gentle, _, _ = _ride(tmp_path, text.format(b=0.3))
    flows = gentle["energy_flows_wh"]
    assert flows.get("friction_brake", 0.0) == 0.0  # 0.3 g is within the two motors' capacity
    assert gentle["energy_battery_in_wh"] > 150.0
    (tmp_path / "hard").mkdir()
    hard, rows, scenario = _ride(tmp_path / "hard", text.format(b=1.0), record_hz=1000.0)
    assert hard["energy_flows_wh"]["friction_brake"] > 0.0
    # wherever friction acts, each motor regenerates its curve-I share or, if that is beyond
    # it, its whole capacity: friction only beyond the motors' capacity (REFERENCE 4)
    tree = scenario.tree
    m = tree.plant.vehicle.mass_kg + tree.plant.vehicle.rider_mass_kg
    ax = tree.plant.axles
    prev = rows[0]
    checked = 0
    for r in rows[1:]:
        if r["friction_force_n"] and r["friction_force_n"] > 0.0 and prev["speed_mps"] > 1.0:
            v = prev["speed_mps"]
            cap = motor_force_capacity_n(tree, v)
            demand = m * 9.81 + min(coast_force_n(tree, tree.plant.study.coast_mode, v), cap)
            front, rear = ideal_split_n(demand, m, ax.cg_to_front_m, ax.cg_to_rear_m,
                                        ax.cg_height_m, 9.81)
            assert min(front, cap) + min(rear, cap) > cap  # both motors regenerate
            assert -r["drive_force_n"] == pytest.approx(min(front, cap) + min(rear, cap),
                                                        rel=1e-4)
            assert r["friction_force_n"] - r["drive_force_n"] == pytest.approx(demand, rel=1e-4)
            checked += 1
        prev = r
    assert checked > 100


def test_a_stopped_study_car_is_at_exact_zero_and_slip_is_positive_braking(tmp_path):
    text = ('name = "hev"\nvehicle = "hev-brake"\n[[phase]]\nduration_s = 8\nbrake = 0.5\n'
            '[set]\n"plant.vehicle.initial_speed_mps" = 16.66\n')
    summary, rows, _ = _ride(tmp_path, text)
    assert summary["final_speed_mps"] == 0.0
    stopped = [r for r in rows if r["t_s"] > 7.0]
    assert all(r["speed_mps"] == 0.0 and r["wheel_speed_radps"] == 0.0 for r in stopped)
    braking = [r for r in rows if r["t_s"] > 1.0 and r["speed_mps"] > 2.0]
    # REFERENCE: lambda = (V - w R) / max(V, w R), positive while braking
    assert braking and all(r["slip"] > 0.0 for r in braking)
    # the machine's generated current (the HEV study's figure of interest) is recorded
    assert min(r["machine_current_a"] for r in braking) < -10.0
    assert all(r["battery_power_w"] <= 0.0 for r in braking)


@pytest.mark.parametrize("vehicle, rollback", [("ev-speed-pi", "false"), ("ev-iswara", "true"),
                                               ("hev-brake", "false"), ("awd-regen", "true")])
def test_documented_signs_hold_exactly(tmp_path, vehicle, rollback):
    # Throttle, coast, pedal, then up a grade the car rolls back down (with rollback): the
    # friction force is >= 0 and the SOC <= 100 % in every row, not only to rounding
    # (friction_force_n was -1.8e-12 with no brake at all, -2.5e-274 under a decayed pressure).
    text = (f'vehicle = "{vehicle}"\n[[phase]]\nduration_s = 5\nthrottle = 0.5\n'
            '[[phase]]\nduration_s = 3\n[[phase]]\nduration_s = 4\nbrake = 0.3\n'
            '[[phase]]\nduration_s = 4\nthrottle = 0.2\ngrade_pct = 20\n'
            f'[[phase]]\nduration_s = 4\nbrake = 0.02\ngrade_pct = 20\n'
            f'[set]\n"plant.vehicle.allow_rollback" = {rollback}\n')
    _, rows, _ = _ride(tmp_path, text)
    rows = rows[1:]  # the t = 0 row has no forces yet
    assert min(r["friction_force_n"] for r in rows) >= 0.0
    assert max(r["soc_pct"] for r in rows) <= 100.0
    assert max(r["friction_force_n"] for r in rows) > 0.0


def test_balance_closes_with_the_levers_swapped_every_step(tmp_path):
    # full throttle and full brake in turn, one 5 ms step each, from 10 m/s: the machine's
    # back-EMF taken at a speed extrapolated from the step before ran the wrong way at every
    # reversal, and the electrical and mechanical sides parted by 1.25 % of the energy moved
    phases = "".join(f"[[phase]]\nduration_s = 0.005\nthrottle = {i % 2}\nbrake = {1 - i % 2}\n"
                     for i in range(40))
    text = ('name = "pump"\nvehicle = "ev-speed-pi"\n' + phases
            + '[set]\n"plant.vehicle.initial_speed_mps" = 10.0\n')
    summary, rows, _ = _ride(tmp_path, text)  # asserts the house bound, 0.1 %
    assert rows[-1]["t_s"] == pytest.approx(0.2)
