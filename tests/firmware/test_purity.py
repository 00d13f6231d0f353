"""firmware/ stays portable: no I/O or dynamic code (its imports: tests/test_boundaries.py)."""

import ast
import pathlib

import pytest

FIRMWARE = pathlib.Path(__file__).resolve().parents[2] / "firmware"
FILES = sorted(FIRMWARE.glob("*.py"))


def test_there_are_firmware_modules() -> None:
    assert len(FILES) >= 10


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_module_does_not_call_builtins_with_side_effects(path: pathlib.Path) -> None:
    forbidden = {"open", "print", "input", "eval", "exec", "__import__"}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in forbidden, f"{path.name}:{node.lineno}"
