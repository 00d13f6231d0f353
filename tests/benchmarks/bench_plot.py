"""Benchmark: what run.png costs a short ride, as ratios measured in one run.

    python tests/benchmarks/bench_plot.py [--duration S] [--repeat R]

Rides `regen-hil sil --duration S` in this process with its plot and with ``--no-plot``, in
turns, R times each, and prints the best wall time of each and their ratio (the first ride
also pays matplotlib's import, so it is ridden once before the timed ones). Figures, not
assertions.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

from hil.cli import main


def ride(folder: Path, plot: bool) -> float:
    args = ["sil", "--duration", str(ARGS.duration), "--no-progress", "--out", str(folder)]
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(args + ([] if plot else ["--no-plot"])) == 0
    return time.perf_counter() - start


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s (default 5)")
    parser.add_argument("--repeat", type=int, default=3, help="rides of each (default 3)")
    ARGS = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        ride(root / "warm", True)
        times: dict[bool, list[float]] = {True: [], False: []}
        for k in range(ARGS.repeat):
            for plot in (True, False):
                times[plot].append(ride(root / f"{plot}-{k}", plot))
    drawn, plain = min(times[True]), min(times[False])
    print(f"sil ride, {ARGS.duration:g} s        wall (best of {ARGS.repeat})   ratio")
    print(f"with run.png              {drawn:8.2f} s          1.00 x")
    print(f"--no-plot                 {plain:8.2f} s          {plain / drawn:.2f} x")
    print(f"run.png's share           {drawn - plain:8.2f} s")
