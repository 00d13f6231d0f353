"""The go-kart through the main CAN path: plant/scooter.py with the go-kart's gear, motor
envelope, efficiency and constant-voltage battery, under the firmware with the same gear, the
study's torque_envelope drive law and its constant_fraction regeneration law (REFERENCE
section 5)."""

import math

import pytest

from hil.scenario import load_vehicle
from plant.scooter import Scooter

COAST = """
name = "{name}"
vehicle = "gokart-regen"

[[phase]]
duration_s = {duration}
throttle = 0.0

[set]
"plant.vehicle.initial_speed_mps" = 13.7
{extra}
"""

NO_REGEN = '"firmware.coast_fraction" = 0.0'


def coast_file(tmp_path, regen, duration=40.0):
    name = "gokart-coast-from-top-" + ("regen" if regen else "noregen")
    path = tmp_path / f"{name}.toml"
    path.write_text(COAST.format(name=name, duration=duration, extra="" if regen else NO_REGEN))
    return str(path)


def stop_time(signals):
    t, v = signals["t_s"], signals["speed_mps"]
    stopped = (v <= 0.0) & (t > 0.1)
    return float(t[stopped][0]) if stopped.any() else math.inf


@pytest.fixture(scope="module")
def tree():
    return load_vehicle("gokart-regen")[1]


def rolling_kart(tree, speed_mps):
    vehicle = tree.plant.vehicle._replace(initial_speed_mps=speed_mps)
    return Scooter(tree.plant._replace(vehicle=vehicle), 1)


def test_gear_puts_the_hall_sensors_on_the_motor_shaft(tree):
    kart = rolling_kart(tree, 5.0)
    gear = tree.plant.drivetrain.gear_ratio
    for _ in range(1000):
        kart.step(0.0, False, 0.0, 0.0, 0.0, 0.0)
    wheel_revs = kart.distance_m / (2.0 * math.pi * tree.plant.vehicle.wheel_radius_m)
    edges_per_motor_rev = tree.plant.motor.pole_pairs * tree.plant.sensors.hall_edges_per_electrical_rev
    assert kart.hall.edges == pytest.approx(wheel_revs * gear * edges_per_motor_rev, abs=1.0)
    # The firmware knows the same wheel and gear, and reads the motor shaft's Hall edges.
    fw = tree.firmware
    assert (fw.wheel_radius_m, fw.gear_ratio) == (tree.plant.vehicle.wheel_radius_m, gear)
    assert fw.motor_pole_pairs == tree.plant.motor.pole_pairs
    assert fw.drive_law == "torque_envelope" and fw.regen_law == "constant_fraction"
    # Back-EMF per m/s of kart speed: Ke G / r on both sides.
    ke = tree.plant.motor.back_emf_constant_vspr
    assert fw.motor_bemf_v_per_mps * gear == pytest.approx(ke * gear / fw.wheel_radius_m,
                                                           rel=1e-5)


def test_constant_voltage_battery_and_the_study_envelope(tree):
    kart = rolling_kart(tree, 10.0)
    assert kart.battery_voltage_v == 48.0 and kart.soc_pct == pytest.approx(95.0)
    kart.step(1000.0, False, 0.0, 1.0, 0.0, 0.0)  # far beyond T_max / Kt and P_max / w
    kart.step(1000.0, False, 0.0, 1.0, 0.0, 0.0)
    dt = tree.plant.drivetrain
    w = kart.speed_mps * dt.gear_ratio / tree.plant.vehicle.wheel_radius_m
    assert kart.motor_torque_nm * w == pytest.approx(dt.max_power_w, rel=0.02)
    # Efficiency 0.8: the bus delivers T w / eta (plus a little copper).
    bus_w = kart.bus_current_a * kart.bus_voltage_v
    assert bus_w == pytest.approx(dt.max_power_w / dt.motor_efficiency, rel=0.02)
    assert kart.battery_voltage_v == pytest.approx(48.0 - 0.1 * kart.battery_current_a)
    assert kart.energy.balance_error_pct() < 0.1


#: Coast lengths: with regen the kart stands still after 20.7 s on the CAN path, without after
#: 35.1 s; each ride lasts a few seconds past its own stop (a ride that does not stop in time
#: has no stop time, and the comparisons below fail).
COAST_ON_S, COAST_OFF_S = 25.0, 40.0


@pytest.fixture(scope="module")
def coast_regen(sil, tmp_path_factory):
    """(scenario path, ride): the COAST_ON_S coast with regen on the CAN path, ridden once for
    the three tests that read it (each rode its own)."""
    path = coast_file(tmp_path_factory.mktemp("coast"), True, duration=COAST_ON_S)
    return path, sil(path, duration_s=None, record_hz=20)


def test_coasting_with_regen_stops_sooner_and_ends_with_more_soc(sil, tmp_path, coast_regen):
    on_path, on = coast_regen
    off_path = coast_file(tmp_path, False, duration=COAST_OFF_S)
    off = sil(off_path, duration_s=None, record_hz=20)
    for run in (on, off):
        assert run.summary["status"] == "completed" and run.summary["faults"] == 0
        assert run.summary["energy_balance_error_pct"] <= 0.1
    t_on, t_off = stop_time(on.signals), stop_time(off.signals)
    assert t_on < t_off < COAST_OFF_S
    assert on.signals["soc_pct"][-1] > off.signals["soc_pct"][-1]
    assert off.summary["energy_recovered_wh"] == 0.0 < on.summary["energy_recovered_wh"]
    # The firmware applies the study's -0.5 T_max(w): at 13.7 m/s the motor is on its power
    # envelope, so the regen torque is 0.5 P_max / w.
    fw = on.signals
    i = int((fw["t_s"] >= 1.0).argmax())
    w = fw["speed_mps"][i] * 6.1935 / 0.15
    assert -fw["motor_torque_nm"][i] == pytest.approx(0.5 * 1800.0 / w, rel=0.03)
    # The study's own equations agree on the times to rest (it does not model the winding).
    from hil.scenario import load_scenario
    from hil.studies import gokart

    for path, t_can in ((on_path, t_on), (off_path, t_off)):
        study = gokart.run_scenario(load_scenario(path, (), None, None))
        assert study.stop_time_s == pytest.approx(t_can, abs=0.5)


BRAKE = """
name = "gokart-brake-{pedal}"
vehicle = "gokart-regen"

[[phase]]
duration_s = {duration}
brake = {pedal}

[set]
"plant.vehicle.initial_speed_mps" = 13.7
"""


#: Brake ride lengths: the study's equations put the kart at rest after 14.0 s (25 % pedal) and
#: 8.3 s (full pedal); each ride lasts about three seconds more (one that does not stop in time
#: has no stop time, and the test fails).
BRAKE_S = {0.25: 17.0, 1.0: 11.0}


@pytest.mark.parametrize("pedal", [0.25, 1.0])
def test_the_brake_pedal_adds_friction_to_the_coast_regen(sil, tmp_path, coast_regen, pedal):
    """The study's pedal is a friction brake on top of the -0.5 T_max(w) that a released
    throttle regenerates: the CAN path stops sooner than coasting, keeps the coast law's
    torque while braking, and agrees with the study's own equations (the firmware arms
    0.6 s in, the study at once). Before, the lever's own regen map replaced the coast law,
    so a 25 % pedal (36 A) stopped the kart later than letting go (71 A)."""
    from hil.scenario import load_scenario
    from hil.studies import gokart

    path = tmp_path / f"brake-{pedal}.toml"
    path.write_text(BRAKE.format(pedal=pedal, duration=BRAKE_S[pedal]))
    run = sil(str(path), duration_s=None, record_hz=20)
    assert run.summary["status"] == "completed" and run.summary["faults"] == 0
    assert run.summary["energy_balance_error_pct"] <= 0.1
    _, coast = coast_regen
    t_brake = stop_time(run.signals)
    assert t_brake < stop_time(coast.signals)
    study = gokart.run_scenario(load_scenario(str(path), (), None, None))
    assert study.stop_time_s == pytest.approx(t_brake, abs=0.5)
    fw = run.signals  # at 13.7 m/s, on the power envelope: 0.5 P_max / w
    i = int((fw["t_s"] >= 1.0).argmax())
    w = fw["speed_mps"][i] * 6.1935 / 0.15
    assert -fw["motor_torque_nm"][i] == pytest.approx(0.5 * 1800.0 / w, rel=0.03)


def test_full_throttle_commands_the_studys_full_torque(sil, tmp_path):
    """T_max = 9.971 N m is 142.4 A at Kt 0.07: the firmware commands it and the motor makes
    it until the power envelope takes over (ESC_CMD used to carry at most 100 A, 7 N m)."""
    path = tmp_path / "full.toml"
    path.write_text('vehicle = "gokart-regen"\n[[phase]]\nduration_s = 1\n'
                    '[[phase]]\nduration_s = 2\nthrottle = 1.0\n')
    run = sil(str(path), duration_s=None, record_hz=100)
    assert run.summary["faults"] == 0
    assert run.signals["motor_current_a"].max() == pytest.approx(142.443, abs=0.1)
    assert run.signals["motor_torque_nm"].max() == pytest.approx(9.971, abs=0.01)
    # a [[phase]] ride has no target to track: its summary gives the speeds reached instead
    from hil.report import format_summary

    text = format_summary(run.summary, run.out_dir)
    top, end = run.summary["max_speed_mps"], run.summary["final_speed_mps"]
    recorded = run.signals["speed_mps"].max()  # at 100 Hz: the last step's is past its last row
    assert recorded <= top < recorded + 0.05 and end <= top
    assert f"top speed {top:.3f} m/s, at the end {end:.3f} m/s" in text
    assert "speed error" not in text


def test_gokart_regen_over_udp_multicast(hil_run, sil, tmp_path):
    path = coast_file(tmp_path, True, duration=4.0)
    run = hil_run(path, duration_s=None, record_hz=20)
    assert run.summary["status"] == "completed"
    assert run.summary["frames_lost"] == 0 and run.summary["faults"] == 0
    assert run.signals["speed_mps"][-1] < 13.7 - 3.0  # regen adds ~0.5 m/s^2 to the road load
    assert run.signals["battery_current_a"].min() < -10.0  # charging
    same = sil(path, duration_s=None, record_hz=20)
    assert (same.out_dir / "signals.csv").read_bytes() == (run.out_dir / "signals.csv").read_bytes()


#: How long the 30 % throttle is held on the CAN path. The published 7.2 m/s is the steady speed
#: the study reads at 100 s; measured on this path the speed is within 0.05 % of its 100 s value
#: from 60 s on (0.034 % below it at 60 s, 7.0785 against 7.0808 m/s), so 60 s reads the same
#: figure: 1.69 % under 7.2 m/s (1.66 % at 70 s), 1.37 % under the study (1.37 %).
SETTLED_S = 60.0


def test_thirty_percent_throttle_reaches_the_published_speed_on_the_can_path(tree):
    """REFERENCE section 5: 30 % throttle for 100 s from rest, 95 % SOC: 7.2 m/s (3 %), a steady
    speed, held here until it has settled (SETTLED_S). The firmware drives 0.3 T_max(w): at
    7.2 m/s the motor is on its power envelope."""
    from hil.studies import gokart

    res = gokart.can_path_ride(tree, 0.3, duration_s=SETTLED_S)
    s = res.summary
    assert s["status"] == "completed" and s["faults"] == 0 and s["frames_lost"] == 0
    assert s["energy_balance_error_pct"] <= 0.1
    assert res.speed_mps == pytest.approx(7.2, rel=0.03)
    # Beside the study's own equations over the same time: the firmware's 1 % throttle deadband
    # makes 30 % pedal 29.3 % torque, a little less speed.
    study = gokart.simulate(tree, [gokart.Phase(SETTLED_S, 0.3)]).speed_mps
    assert res.speed_mps < study
    assert res.speed_mps == pytest.approx(study, rel=0.02)
    assert 90.0 < res.soc_pct < 95.0


HILL = """
name = "gokart-downhill"
vehicle = "gokart-regen"

[[phase]]
duration_s = 10
grade_pct = -10.0

[set]
"plant.vehicle.initial_speed_mps" = 3.5
{extra}
"""


def test_coast_regen_on_a_downhill_resumes_only_above_its_band(sil, tmp_path):
    """Down -10 % the law's -0.5 T_max(w) outbrakes the grade: at its 2.5 m/s threshold it
    switched off and on every ~0.1 s (state 1 <-> 3, 0 <-> -40 A at 2.51 m/s). With the
    0.5 m/s re-enable band (``coast_fraction_resume_band_mps``) it resumes only above 3.0 m/s:
    a few slow cycles between 2.5 and 3.0 m/s; a band of 0 is the bare threshold's chatter."""
    runs = {}
    for band in ("", '"firmware.coast_fraction_resume_band_mps" = 0.0'):
        path = tmp_path / f"hill{len(runs)}.toml"
        path.write_text(HILL.format(extra=band))
        run = sil(str(path), duration_s=None, record_hz=100)
        assert run.summary["status"] == "completed" and run.summary["faults"] == 0
        state = run.signals["state"]
        runs[band] = (int((state[1:] != state[:-1]).sum()), run.signals)
    (banded, signals), (bare, _) = runs[""], runs[next(k for k in runs if k)]
    assert bare > 40 and banded <= 12
    late = signals["t_s"] > 3.0  # past the first slow-down to the threshold
    assert 2.4 < signals["speed_mps"][late].min() and signals["speed_mps"][late].max() < 3.1


def test_a_profile_rising_from_the_start_rides_once_the_interlock_clears(sil, tmp_path):
    """A target rising from t = 0 had the rider open the throttle before the firmware's 0.5 s
    safe-start interlock cleared, and hold it open: the go-kart waited in INIT for the whole
    ride. The rider lets go while the firmware says INIT, and the ride goes."""
    (tmp_path / "up.csv").write_text("t_s,speed_mps,grade_pct\n0,0,0\n10,5,0\n")
    (tmp_path / "up.toml").write_text('name = "up"\nvehicle = "gokart-regen"\n'
                                      'profile = "up.csv"\n')
    run = sil(str(tmp_path / "up.toml"), duration_s=3.0)
    assert run.summary["interlock_s"] == pytest.approx(0.5, abs=0.05)
    assert run.summary["distance_m"] > 1.0 and not run.summary["notes"]
