"""Benchmark: what a ride's memory grows with, as figures measured in one run.

    python tests/benchmarks/bench_memory.py [--duration S]

Rides the default scenario in SIL (``regen-hil sil``, each in its own process) for ``S`` and
for four times ``S`` simulated seconds and prints each one's peak resident memory, and the
growth per simulated minute between them. Then reads the longer ride's signals.csv as run.png
does (``hil.report.read_table`` and the plotted columns) and prints its peak Python allocation
against a baseline measured alike: the same file held as rows of cell strings (``csv.reader``),
as the reader did before it packed each column into an array of doubles. Last, the same
file read as replay reads a bench CSV (``hil.recordings.bench_rows``, every field checked):
its peak Python allocation against the table it keeps. Figures, not assertions: compare them
between commits.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from hil.recordings import bench_rows
from hil.report import read_table

PLOTTED = ("t_s", "speed_mps", "target_speed_mps", "motor_current_a", "battery_current_a",
           "supercap_current_a", "battery_voltage_v", "supercap_voltage_v", "soc_pct",
           "grade_pct", "distance_m")


def ride_peak_mb(duration_s: float, out: Path) -> float:
    """Peak resident memory of one ``regen-hil sil`` ride in its own process, MB."""
    proc = subprocess.Popen([sys.executable, "-m", "hil", "sil", "--duration", str(duration_s),
                             "--no-progress", "--out", str(out)], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"the {duration_s:g} s ride failed ({proc.returncode})")
    return usage.ru_maxrss / 1024.0  # KB on Linux


def peak_alloc_mb(work) -> tuple[float, float]:
    """(peak Python allocation in MB, seconds) of ``work()``, under tracemalloc."""
    tracemalloc.start()
    t = time.perf_counter()
    work()
    seconds = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return peak, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--duration", type=float, default=30.0,
                        help="simulated seconds of the shorter ride (the longer: four times)")
    args = parser.parse_args()
    short_s, long_s = args.duration, 4 * args.duration
    with tempfile.TemporaryDirectory() as tmp:
        short = ride_peak_mb(short_s, Path(tmp) / "short")
        long = ride_peak_mb(long_s, Path(tmp) / "long")
        per_min = (long - short) / (long_s - short_s) * 60.0
        print(f"{'sil ride, peak resident memory':<44}{short:8.1f} MB at {short_s:g} s, "
              f"{long:.1f} MB at {long_s:g} s: {per_min:.2f} MB per simulated minute")
        signals = Path(tmp) / "long" / "signals.csv"

        def rows() -> None:
            with signals.open(newline="") as f:
                held = list(csv.reader(f))
            assert held

        def table() -> None:
            _, col = read_table(signals)
            assert col is not None
            [col(name) for name in PLOTTED]

        base, base_s = peak_alloc_mb(rows)
        ours, ours_s = peak_alloc_mb(table)
        size = signals.stat().st_size / 1e6
        print(f"{'signals.csv as rows of strings (baseline)':<44}{base:8.1f} MB peak   1.00 x"
              f"   ({size:.1f} MB file, {base_s:.2f} s traced)")
        print(f"{'read_table + the plotted columns':<44}{ours:8.1f} MB peak "
              f"{ours / base:6.2f} x   ({ours_s:.2f} s traced)")
        tracemalloc.start()
        t = time.perf_counter()
        kept_table = bench_rows(signals, period_s=0.002)
        replay_s = time.perf_counter() - t
        kept, peak = (n / 1e6 for n in tracemalloc.get_traced_memory())
        tracemalloc.stop()
        assert kept_table
        print(f"{'replay bench_rows: the table kept':<44}{kept:8.1f} MB")
        print(f"{'replay bench_rows: peak while reading':<44}{peak:8.1f} MB peak "
              f"{peak / kept:6.2f} x the table   ({replay_s:.2f} s traced)")


if __name__ == "__main__":
    main()
