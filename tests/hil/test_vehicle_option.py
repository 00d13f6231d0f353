"""--vehicle: another vehicle in the scenario's place, from the command line, recorded so that
a replay of the ride uses it; and the README's vehicle file, which rides."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli import main
from hil.scenario import load_vehicle

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_vehicle() -> str:
    section = README.read_text(encoding="utf-8").split("### Writing a vehicle file", 1)[1]
    return re.search(r"```toml\n(.*?)```", section, flags=re.S).group(1)


@pytest.fixture(scope="module")
def heavy_ride(tmp_path_factory):
    """`sil --vehicle m365-heavy.toml --bus-log` from the folder holding the README's file."""
    folder = tmp_path_factory.mktemp("heavy")
    (folder / "m365-heavy.toml").write_text(readme_vehicle())
    result = subprocess.run([sys.executable, "-m", "hil", "sil", "--vehicle", "m365-heavy.toml",
                             "--duration", "6", "--bus-log", "--no-progress",
                             "--no-plot", "--out", "run"],
                            cwd=folder, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return folder, result.stdout


def test_the_readme_vehicle_file_loads_as_it_says(tmp_path):
    path = tmp_path / "m365-heavy.toml"
    path.write_text(readme_vehicle())
    name, tree = load_vehicle(str(path))
    assert name == "m365-heavy" and tree.firmware.kers_level == "strong"
    assert tree.plant.vehicle.rider_mass_kg == 110.0 and not tree.plant.bank.enabled
    assert tree.plant.battery.capacity_ah == 7.8


def test_a_ride_on_another_vehicle_names_it_and_keeps_where_it_came_from(heavy_ride):
    folder, stdout = heavy_ride
    summary = json.loads((folder / "run" / "summary.json").read_text())
    assert summary["vehicle"] == "m365-heavy"  # its own name, not the reference
    assert summary["vehicle_ref"] == str(folder / "m365-heavy.toml")
    assert summary["scenario_ref"] == "m365-urban"
    assert stdout.startswith("m365-urban on m365-heavy: completed")


def test_a_replay_of_the_ride_uses_its_vehicle(heavy_ride, tmp_path, monkeypatch):
    """The run's firmware had strong KERS and no bank: replayed into the scenario's own
    m365-bench, its commands would differ."""
    folder, _ = heavy_ride
    monkeypatch.chdir(tmp_path)  # the vehicle's path is pinned, not relative to here
    out = tmp_path / "replay"
    assert main(["replay", str(folder / "run" / "bus.log"), "--check", "--no-progress", "--no-plot",
                 "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["vehicle"] == "m365-heavy"


def test_a_vehicle_is_refused_as_the_scenarios_own_field_would_be(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    body = 'name = "s"\n{}\nprofile = "m365-urban"\n[set]\n"firmware.kers_level" = "strong"\n'
    scenario.write_text(body.format("# the vehicle from the command line"))
    assert main(["sil", "--scenario", str(scenario), "--vehicle", "ev-iswara",
                 "--out", str(tmp_path / "a")]) == 2
    given = capsys.readouterr().err
    scenario.write_text(body.format('vehicle = "ev-iswara"'))
    assert main(["sil", "--scenario", str(scenario), "--out", str(tmp_path / "b")]) == 2
    assert given == capsys.readouterr().err
    assert f"{scenario}:5: firmware.kers_level: a single_wheel-layout ride" in given
    assert not (tmp_path / "a").exists()
    assert main(["run", "--vehicle", "ev-iswara", "--out", str(tmp_path / "c")]) == 2
    assert "error: --vehicle ev-iswara: vehicle 'ev-iswara' has plant.layout = 'single_wheel': " \
        "only 'scooter' layouts ride over CAN" in capsys.readouterr().err  # not m365-urban.toml's


def test_a_sweep_rides_the_vehicle_given(tmp_path):
    out = tmp_path / "sweep"
    assert main(["sweep", "--vehicle", "m365", "--vary", "firmware.kers_level=weak,strong",
                 "--duration", "2", "--jobs", "1", "--no-progress", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["vehicle"] == "m365" and summary["vehicle_ref"] == "m365"
