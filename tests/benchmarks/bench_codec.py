"""Benchmark: the codec's integer packing (hil/packing.py) against cantools, as ratios measured
in one run.

    python tests/benchmarks/bench_codec.py [--duration S] [--frames N]

Prints, per project message, one frame's encode + decode as ``Codec.encode`` and
``Codec.decode_signals`` do it (clamping and E2E included) through cantools' Message.encode /
decode and through the packing, then a short SIL ride's wall time with each. Each figure is
the best of ``--repeat`` runs taken in turns, cantools then packing, so that a busy machine
slows both alike. Figures, not assertions: compare them between commits.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

from hil import codec as C
from hil import loops, packing
from hil.harness import make_nodes
from hil.scenario import load_scenario


def cantools_only() -> C.Codec:
    """A codec with every message left to cantools, as before the packing: built as for a DBC
    no layout fits (its per-message plans take the layouts when it is made, so clearing them
    afterwards left encode and decode on the packing)."""
    with mock.patch.object(packing, "layout_of", lambda message: None):
        return C.Codec()


def frame_us(codec: C.Codec, name: str, values: dict[str, float], n: int) -> float:
    frame_id, _ = codec.encode(name, values, 0)
    t = time.perf_counter()
    for i in range(n):
        _, data = codec.encode(name, values, i)
        codec.decode_signals(frame_id, data)
    return 1e6 * (time.perf_counter() - t) / n


def ride_s(codec: C.Codec, duration_s: float) -> tuple[float, int]:
    scenario = load_scenario("m365-urban", duration_s=duration_s)
    plant, firmware, _ = make_nodes(scenario, codec, None, 100.0)
    t = time.perf_counter()
    loops.run_sil(plant, firmware)
    return time.perf_counter() - t, plant.steps_total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds of SIL")
    parser.add_argument("--frames", type=int, default=2000, help="frames per message and run")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each, the best kept")
    args = parser.parse_args()
    fast, slow = C.Codec(), cantools_only()
    print(f"{'encode + decode, one frame':<28}{'cantools':>12}{'packing':>12}{'ratio':>9}")
    total_slow = total_fast = 0.0
    for name, message in fast.messages.items():
        e2e_keys = (f"{name}_CRC", f"{name}_Counter")
        values = {s.name: (s.minimum + s.maximum) / 2 for s in message.signals
                  if s.name not in e2e_keys}
        runs = [(frame_us(slow, name, values, args.frames),
                 frame_us(fast, name, values, args.frames)) for _ in range(args.repeat)]
        slow_us, fast_us = min(r[0] for r in runs), min(r[1] for r in runs)
        total_slow, total_fast = total_slow + slow_us, total_fast + fast_us
        print(f"{name:<28}{slow_us:9.2f} us{fast_us:9.2f} us{fast_us / slow_us:8.2f} x")
    print(f"{'all messages':<28}{total_slow:9.2f} us{total_fast:9.2f} us"
          f"{total_fast / total_slow:8.2f} x")
    rides = [(ride_s(cantools_only(), args.duration), ride_s(C.Codec(), args.duration))
             for _ in range(max(1, args.repeat // 2))]
    slow_s, fast_s = min(r[0][0] for r in rides), min(r[1][0] for r in rides)
    steps = rides[0][0][1]
    print(f"{f'SIL ride, {args.duration:g} s ({steps} steps)':<28}{slow_s:10.2f} s{fast_s:10.2f} s"
          f"{fast_s / slow_s:8.2f} x")


if __name__ == "__main__":
    main()
