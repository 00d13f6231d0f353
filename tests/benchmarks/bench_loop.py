"""Benchmark: where a lock-step step's time goes, as ratios measured in one run.

    python tests/benchmarks/bench_loop.py [--duration S] [--repeat N]

Prints the cost of one control step in SIL (plant + firmware + DBC codec, no bus: the best of
``--repeat`` rides, in wall time and in this process's CPU time, which a machine shared with
other work disturbs less, so compare that between commits) and over each
bus, each as a ratio to SIL (whole ride, then past its start and stop: a ride of one step gives
those, node processes starting and the bus probed and drained), and the codec's encode cost with cantools' own range check against
the clamp-then-encode the codec uses. Figures, not assertions: compare them between commits.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hil import codec as C
from hil.harness import make_nodes, run_hil
from hil import loops
from hil.bus import private_channel
from hil.scenario import Scenario, load_scenario


def per_step_us(seconds: float, steps: int) -> float:
    return 1e6 * seconds / max(1, steps)


def bench_codec(n: int = 20000) -> tuple[float, float]:
    codec = C.Codec()
    msg = codec.messages[C.SENSOR_ADC]
    values = {"SENSOR_ADC_CRC": 0, "SENSOR_ADC_Counter": 3, "BusCurrentRaw": 833,
              "BatteryVoltageRaw": 1459, "SupercapVoltageRaw": 1500, "SupercapCurrentRaw": 900}
    t = time.perf_counter()
    for _ in range(n):
        msg.encode(values, scaling=True, strict=True)
    strict = per_step_us(time.perf_counter() - t, n)
    t = time.perf_counter()
    for _ in range(n):
        codec.sensor_adc((833, 1459, 1500, 900), 3)
    ours = per_step_us(time.perf_counter() - t, n)
    return strict, ours


def sil_step_us(scenario: Scenario) -> tuple[float, float]:
    """One SIL ride's (wall, CPU) time per control step, in us."""
    plant, firmware, _ = make_nodes(scenario, C.Codec(), None, 100.0)
    t, cpu = time.perf_counter(), time.process_time()
    loops.run_sil(plant, firmware)
    return (per_step_us(time.perf_counter() - t, plant.steps_total),
            per_step_us(time.process_time() - cpu, plant.steps_total))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="SIL rides, the best kept")
    args = parser.parse_args()
    scenario = load_scenario("m365-urban", duration_s=args.duration)

    sil_us, cpu_us = min(sil_step_us(scenario) for _ in range(max(1, args.repeat)))
    print(f"{'SIL (no bus)':<42}{sil_us:9.1f} us/step   1.00 x")
    print(f"{'  its CPU time (this process)':<42}{cpu_us:9.1f} us/step {cpu_us / sil_us:6.2f} x")
    one_step = load_scenario("m365-urban",
                             duration_s=scenario.tree.firmware.control_period_s)
    for interface in ("virtual", "udp_multicast"):
        with tempfile.TemporaryDirectory() as tmp:
            summary = run_hil(scenario, "m365-urban", interface, private_channel(interface),
                              "lockstep", Path(tmp))
        with tempfile.TemporaryDirectory() as tmp:  # the ride's start and stop alone
            overhead_s = run_hil(one_step, "m365-urban", interface, private_channel(interface),
                                 "lockstep", Path(tmp))["wall_s"]
        us = per_step_us(summary["wall_s"], summary["steps"])
        steps_us = per_step_us(max(0.0, summary["wall_s"] - overhead_s), summary["steps"] - 1)
        where = "threads" if interface == "virtual" else "two processes"
        print(f"{'lock-step ' + interface + ' (' + where + ')':<42}{us:9.1f} us/step "
              f"{us / sil_us:6.2f} x   ({summary['realtime_factor']} x real time)")
        print(f"{'  its steps, past start and stop':<42}{steps_us:9.1f} us/step "
              f"{steps_us / sil_us:6.2f} x   (start and stop: a 1-step ride, "
              f"{overhead_s:.2f} s)")
    strict, ours = bench_codec()
    print(f"{'encode SENSOR_ADC, cantools strict':<42}{strict:9.1f} us       1.00 x")
    print(f"{'encode SENSOR_ADC, clamp + E2E':<42}{ours:9.1f} us   {ours / strict:6.2f} x")


if __name__ == "__main__":
    main()
