"""Portability: the firmware core type-checks under ``mypy --strict``."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_firmware_core_is_clean_under_mypy_strict(tmp_path):
    # mypy is a `[test]` dependency: where it is missing this fails ("No module named mypy").
    # A private cache: a cold run takes a few seconds and never races another mypy run.
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-error-summary",
         "--cache-dir", str(tmp_path / "mypy-cache"), "firmware"],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
