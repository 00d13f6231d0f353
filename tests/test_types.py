"""The harness and the plant type-check under the project's ``mypy`` settings ([tool.mypy])."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_hil_and_plant_are_clean_under_mypy(tmp_path):
    # mypy and types-tqdm are `[test]` dependencies: where mypy is missing this fails ("No
    # module named mypy"), without the stubs it fails naming tqdm. A private cache: a cold
    # run takes some seconds and never races another mypy run.
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-error-summary",
         "--cache-dir", str(tmp_path / "mypy-cache"), "hil", "plant"],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
