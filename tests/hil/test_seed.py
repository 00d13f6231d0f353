"""`--seed` on sil, run and sweep: the sensor-noise seed. The same seed rides the same ride bit
for bit (in this process, in two node processes, as a sweep case); another seed moves only what
the sensor noise moves, and by no more than noise."""

import csv
import json
import subprocess
import sys

import pytest

from hil.cli import main
from hil.scenario import load_vehicle

# Pull away and brake on a full battery with no bank: the firmware's charge limiter then works
# on the measured (noisy) battery current, so both noise sources reach the loop, the current
# sensors' and the handlebar's.
PHASES = [{"duration_s": 0.5, "throttle": 0.0}, {"duration_s": 1.5, "throttle": 1.0},
          {"duration_s": 1.0, "throttle": 0.0, "brake": 0.6}]
SETTINGS = {"plant.battery.initial_soc_pct": 100, "plant.bank.enabled": False}


def signals(out):
    with (out / "signals.csv").open() as f:
        return list(csv.DictReader(f))


def summary(out):
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def seeded(tmp_path_factory, phase_scenario):
    tmp = tmp_path_factory.mktemp("seed")
    scenario = phase_scenario(tmp, "full-battery-brake", PHASES, SETTINGS)
    ride = ["--scenario", str(scenario), "--no-progress"]
    for seed in (2, 3):
        assert main(["sil", "--seed", str(seed), "--out", str(tmp / f"sil{seed}"), *ride,
                     "--no-plot"]) == 0  # (no test reads a run.png)
    return tmp, ride


@pytest.fixture(scope="module")
def seeded_run(seeded, udp_multicast_channel):
    """The seed-3 ride as two node processes over udp_multicast (skipped without multicast)."""
    tmp, ride = seeded
    result = subprocess.run([sys.executable, "-m", "hil", "run", "--seed", "3",
                             "--out", str(tmp / "run3"), *ride, "--no-plot"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return tmp, ride


def test_run_over_the_bus_with_the_same_seed_writes_the_same_signals(seeded_run):
    tmp, _ = seeded_run
    run, sil = summary(tmp / "run3"), summary(tmp / "sil3")
    assert run["seed"] == sil["seed"] == 3 and run["mode"] == "lockstep"
    assert run["processes"]["plant"] != run["processes"]["firmware"]  # the seed went to both
    assert (tmp / "run3" / "signals.csv").read_bytes() == \
        (tmp / "sil3" / "signals.csv").read_bytes()


#: What the seed must not touch: the clock, the scenario, the firmware's state and faults, and
#: the friction brake's force (the lever's, while the scooter moves: this ride never stops).
UNMOVED = ("t_s", "throttle", "brake", "state", "fault_bits", "supercap_switch", "target_speed_mps",
           "grade_pct", "friction_brake_force_n")


def test_another_seed_moves_only_what_sensor_noise_moves(seeded):
    tmp, _ = seeded
    a, b = signals(tmp / "sil2"), signals(tmp / "sil3")
    assert summary(tmp / "sil2")["seed"] == 2
    assert len(a) == len(b) == 301  # 100 Hz for 3 s, and the end
    for column in UNMOVED:
        assert [r[column] for r in a] == [r[column] for r in b], column
    sensors = load_vehicle("m365-bench")[1].plant.sensors
    sigma_a = sensors.acs712_noise_v / sensors.acs712_sensitivity_vpa  # 0.045 A per reading
    bound = {"motor_current_a": 5 * sigma_a, "motor_current_cmd_a": 5 * sigma_a,
             "battery_current_a": 5 * sigma_a, "bus_current_a": 5 * sigma_a,
             "supercap_current_a": 5 * sigma_a, "supercap_current_cmd_a": 5 * sigma_a,
             "motor_torque_nm": 5 * sigma_a * 0.5, "battery_voltage_v": 0.02,
             "supercap_voltage_v": 0.02, "speed_mps": 0.002, "distance_m": 0.002,
             "accel_mps2": 0.02, "soc_pct": 0.001}
    assert set(bound) | set(UNMOVED) == set(a[0])  # every column is judged
    for column, most in bound.items():
        diff = max(abs(float(x[column]) - float(y[column])) for x, y in zip(a, b))
        assert diff <= most, (column, diff)
    # ... but the noise does reach the loop: the firmware's command follows its readings
    moved = sum(x["motor_current_cmd_a"] != y["motor_current_cmd_a"] for x, y in zip(a, b))
    assert moved >= 20, moved


def test_a_sweep_case_with_a_seed_is_the_sil_ride_with_that_seed(seeded):
    tmp, ride = seeded
    out = tmp / "sweep3"
    assert main(["sweep", "--seed", "3", "--vary", "firmware.kers_level=medium", "--jobs", "1",
                 "--out", str(out), *ride, "--no-plot"]) == 0
    s = summary(out)
    assert s["seed"] == 3
    row = s["rows"][0]
    same, other = summary(tmp / "sil3"), summary(tmp / "sil2")
    keys = ("distance_m", "energy_battery_out_wh", "final_soc_pct")
    assert {k: row[k] for k in keys} == {k: same[k] for k in keys}
    assert all(row[k] != other[k] for k in keys)
