"""plant/ is physics only: no bus, file, process or clock, and no controller (firmware/, hil/).

A study's car takes torques and forces; the laws that command it live in firmware/ and
hil/studies/. Randomness is allowed (sensor noise) but only seeded, through ``random.Random``.
"""

import ast
import pathlib

import pytest

PLANT = pathlib.Path(__file__).resolve().parents[2] / "plant"
ALLOWED = {"math", "random", "bisect", "typing", "__future__", "plant"}
FILES = sorted(PLANT.glob("*.py"))


def imported_roots(path: pathlib.Path) -> set[str]:
    roots: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            roots.add("plant" if node.level > 0 else (node.module or "").split(".")[0])
    return roots


def test_the_plant_has_its_parts_and_the_study_cars() -> None:
    names = {p.stem for p in FILES}
    assert {"scooter", "single_wheel", "two_axle", "tyre", "wheel", "dc_machine"} <= names


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_module_imports_only_the_standard_library_it_needs(path: pathlib.Path) -> None:
    assert imported_roots(path) <= ALLOWED


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_randomness_is_only_seeded_generators(path: pathlib.Path) -> None:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "random":
            assert node.attr == "Random", f"{path.name}:{node.lineno}: random.{node.attr}"
