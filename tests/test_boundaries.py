"""The layers stay apart, checked on the source (ast), not by convention.

* firmware/ is the embedded core: only ``math``, ``typing``, ``__future__`` and its own modules.
* plant/ is physics only: no bus, file, process or clock, and no controller (firmware/, hil/);
  a study's car takes torques and forces, the laws that command it live in firmware/ and
  hil/studies/. Randomness only through seeded ``random.Random`` generators (sensor noise).
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
ALLOWED = {
    "firmware": {"math", "typing", "__future__", "firmware"},
    "plant": {"math", "random", "bisect", "typing", "__future__", "plant"},
}
FILES = [(pkg, path) for pkg in ALLOWED for path in sorted((ROOT / pkg).glob("*.py"))]


def imported_roots(path: pathlib.Path, package: str) -> set[str]:
    roots: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            roots.add(package if node.level > 0 else (node.module or "").split(".")[0])
    return roots


def test_the_layers_have_their_modules() -> None:
    names = {(pkg, p.stem) for pkg, p in FILES}
    assert {("firmware", n) for n in ("controller", "speed_loop", "regen", "split")} <= names
    assert {("plant", n) for n in ("scooter", "single_wheel", "two_axle", "tyre")} <= names


@pytest.mark.parametrize("package, path", FILES, ids=lambda x: getattr(x, "name", x))
def test_module_imports_only_what_its_layer_allows(package: str, path: pathlib.Path) -> None:
    assert imported_roots(path, package) <= ALLOWED[package]


@pytest.mark.parametrize("path", [p for pkg, p in FILES if pkg == "plant"], ids=lambda p: p.name)
def test_plant_randomness_is_only_seeded_generators(path: pathlib.Path) -> None:
    """``import random`` only as itself, and only ``random.Random(seed)`` used from it."""
    for node in ast.walk(ast.parse(path.read_text())):
        where = f"{path.name}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.ImportFrom) and node.module == "random":
            raise AssertionError(f"{where}: from random import ...")
        if isinstance(node, ast.Import):
            for alias in node.names:
                assert alias.name != "random" or alias.asname is None, f"{where}: random as"
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "random":
            assert node.attr == "Random", f"{where}: random.{node.attr}"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr == "Random":
            assert node.args or node.keywords, f"{where}: random.Random() without a seed"
