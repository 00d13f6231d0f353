"""What a source build ships: the sdist holds what `pytest` needs in its unpacked folder, the
wheel names its licences as an SPDX expression and carries their texts, the drive cycles' own
beside them. Built offline with the setuptools installed here (the `[test]` extra's)."""

import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES_MD = ROOT / "hil" / "data" / "cycles" / "SOURCES.md"
#: What goes into a source build (the rest of a working tree, .venv/, runs/, ..., does not).
TREE = ("pyproject.toml", "MANIFEST.in", "README.md", "LICENSE", "firmware", "plant", "dbc",
        "hil", "tests")
JUNK = shutil.ignore_patterns("__pycache__", "*.py[cod]", "*.egg-info", "build", "dist",
                              ".*cache", ".hypothesis")
BUILD = ("import sys\nfrom setuptools import build_meta as b\n"
         "out = sys.argv[1]  # (build_meta rewrites sys.argv)\n"
         "print('BUILT', b.build_sdist(out), b.build_wheel(out))\n")

def test_the_setuptools_here_is_the_test_extras():
    """It skipped the build below with an older setuptools, though `[test]` asks for 77 or
    newer: a machine set up without the extra passed without building."""
    assert int(version("setuptools").split(".")[0]) >= 77, (
        f"setuptools {version('setuptools')}: needs 77 or newer (pip install -e '.[test]')")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(the sdist's member names below its top folder, the wheel, the build's stderr), built
    from a copy of the tree (a build writes build/ and egg-info where it runs)."""
    src = tmp_path_factory.mktemp("src")
    for name in TREE:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=JUNK)
        elif path.exists():
            shutil.copy(path, src / name)
    out = src / "out"
    done = subprocess.run([sys.executable, "-c", BUILD, str(out)], cwd=src, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    sdist, wheel = done.stdout.split("BUILT ", 1)[1].split()
    with tarfile.open(out / sdist) as tar:
        members = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name}
    return src, members, zipfile.ZipFile(out / wheel), done.stderr


def test_the_sdist_carries_the_tests_and_what_they_read(built):
    """It carried 2 of the 107 test files, and neither README nor a licence."""
    src, members, _, _ = built
    wanted = {p.relative_to(src).as_posix() for top in ("tests", "hil", "dbc", "firmware", "plant")
              for p in (src / top).rglob("*") if p.is_file()}
    assert len([w for w in wanted if w.startswith("tests/") and w.endswith(".py")]) > 100
    assert wanted - members == set()
    assert {"README.md", "LICENSE", "pyproject.toml", "dbc/scooter.dbc"} <= members


def test_the_wheel_names_its_licences_as_an_spdx_expression_and_ships_their_texts(built):
    """`license = { text = "MIT" }` was a table setuptools stops taking in 2027; no LICENSE
    file was in the repository or the wheel."""
    _, _, wheel, stderr = built
    assert "project.license` as a TOML table is deprecated" not in stderr
    names = wheel.namelist()
    meta = wheel.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    expression = re.search(r"^License-Expression: (.+)$", meta, re.M).group(1).split(" AND ")
    assert expression[0] == "MIT" and not re.search(r"^License: ", meta, re.M)
    files = re.findall(r"^License-File: (.+)$", meta, re.M)
    assert "LICENSE" in files
    for file in files:
        assert any(n.endswith(f".dist-info/licenses/{file}") for n in names), file
    mit = wheel.read(next(n for n in names if n.endswith(".dist-info/licenses/LICENSE"))).decode()
    assert mit.startswith("MIT License\n\nCopyright (c) 2026 the regen-hil authors\n")


def test_each_drive_cycle_licence_is_in_the_expression_and_beside_sources_md(built):
    """The cycles came from Apache-2.0, EUPL-1.1 and BSD-3-Clause packages and shipped with
    SOURCES.md alone, none of the texts or notices those licences ask to go with them."""
    _, _, wheel, _ = built
    names = set(wheel.namelist())
    meta = wheel.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    expression = re.search(r"^License-Expression: (.+)$", meta, re.M).group(1)
    text = SOURCES_MD.read_text(encoding="utf-8")
    licences = set(re.findall(r"\| (Apache-2\.0|EUPL-1\.1|BSD-3-Clause) \|", text))
    assert licences == {"Apache-2.0", "EUPL-1.1", "BSD-3-Clause"}
    assert licences <= set(expression.split(" AND "))
    named = set(re.findall(r"`((?:LICENSE|NOTICE)-[\w-]+)`", text))
    assert {"LICENSE-fastsim", "NOTICE-fastsim", "LICENSE-wltp", "LICENSE-carculator-utils"} <= named
    for name in named:
        assert f"hil/data/cycles/{name}" in names, name
        assert any(n.endswith(f".dist-info/licenses/hil/data/cycles/{name}") for n in names), name
