"""`regen-hil list`: every built-in, once, with figures worked out from its data."""

import re
import shutil
from pathlib import Path

import pytest

from hil.cli import main
from hil.scenario import builtin_names, load_scenario, load_vehicle
from hil.studies import STUDIES


def listed(capsys, *kind):
    assert main(["list", *kind]) == 0
    return capsys.readouterr().out


def rows(text, heading):
    """{name: rest of line} of the block under ``heading``."""
    block = text.split(f"{heading} (", 1)[1].split("\n\n", 1)[0].splitlines()[1:]
    out = {}
    for line in block:
        name, rest = re.match(r"  (\S+(?: \(default\))?)\s+(.*)", line).groups()
        out[name] = rest
    return out


def test_every_built_in_is_listed_once_with_what_it_is(capsys):
    text = listed(capsys)
    for heading, names in (("scenarios", builtin_names("scenarios")),
                           ("vehicles", builtin_names("vehicles")),
                           ("profiles", builtin_names("profiles")), ("studies", STUDIES)):
        found = rows(text, heading)
        assert sorted(n.removesuffix(" (default)") for n in found) == sorted(names), heading
        for name, rest in found.items():
            assert re.search(r"\S\s{2,}\S.{15,}$", rest), (heading, name, rest)  # what it is
    assert "m365-urban (default)" in rows(text, "scenarios")
    assert "m365-bench (default)" in rows(text, "vehicles")


def test_the_figures_come_from_the_data(capsys):
    """UDDS: 11.99 km and 91.25 km/h are the cycle's published length and top speed."""
    udds = rows(listed(capsys, "profiles"), "profiles")["udds"]
    assert udds.startswith("1369 s, 11.99 km, top 91.3 km/h"), udds
    scenarios = rows(listed(capsys, "scenarios"), "scenarios")
    for name, rest in scenarios.items():
        s = load_scenario(name.removesuffix(" (default)"))
        assert rest.startswith(f"{s.vehicle}, {s.duration_s:g} s, "), (name, rest)
    assert scenarios["gokart-coast-brake"].startswith("gokart-regen, 144 s, 4 phases")
    vehicles = rows(listed(capsys, "vehicles"), "vehicles")
    assert re.match(r"scooter, 14 kg \+ 75 kg rider\s+The stock scooter", vehicles["m365"])
    assert re.match(r"scooter, 150 kg\s+Electric go-kart", vehicles["gokart-regen"])  # no "+ 0 kg"


def test_one_kind_lists_that_kind_only(capsys):
    text = listed(capsys, "vehicles")
    assert text.startswith("vehicles (") and "scenarios (" not in text and "\n\n" not in text


def test_an_unknown_kind_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["list", "cars"])
    assert exc.value.code == 2
    assert "invalid choice: 'cars'" in capsys.readouterr().err


def test_path_prints_each_built_ins_installed_file_to_copy_and_edit(capsys, tmp_path):
    """The README's way to change a preset is to copy its file, which after a plain install
    is somewhere in site-packages."""
    assert main(["list", "vehicles", "--path"]) == 0
    paths = [Path(line) for line in capsys.readouterr().out.splitlines()]
    assert sorted(p.stem for p in paths) == sorted(builtin_names("vehicles"))
    assert all(p.is_absolute() and p.suffix == ".toml" for p in paths)
    copy = tmp_path / "mine.toml"
    shutil.copy(next(p for p in paths if p.stem == "m365"), copy)
    assert load_vehicle(str(copy))[1] == load_vehicle("m365")[1]
    assert main(["list", "--path"]) == 0
    every = capsys.readouterr().out.splitlines()
    assert len(every) == sum(len(builtin_names(k)) for k in ("scenarios", "vehicles", "profiles"))
    assert all(Path(line).is_file() for line in every)


def test_studies_have_no_file_to_print(capsys):
    assert main(["list", "studies", "--path"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "a study is code, not a file" in err


@pytest.mark.parametrize("args", [["list", "--path"], ["params"], ["--version"]])
def test_a_closed_standard_output_is_one_line_not_a_traceback(args):
    """`regen-hil list --path >&-`: Python's sys.stdout is None, and every command ended in
    an AttributeError traceback at its last flush (a ride after it had run), --version and
    --help in exit status 0 with nothing printed."""
    import subprocess
    import sys

    proc = subprocess.run(["sh", "-c", '"$0" -m hil "$@" >&-', sys.executable, *args],
                          stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.startswith("regen-hil: error: standard output is closed")
    assert proc.stderr.count("\n") == 1, proc.stderr
