"""Benchmark: the harness's bus recorder, per frame, as ratios measured in one run.

    python tests/benchmarks/bench_recorder.py [--duration S] [--frames N] [--repeat R]

The recorder thread (``harness._Recorder``) takes each frame off its udp_multicast socket
(python-can's recv) and into the bus log (``BusLog.add``, which places it in its period and
has python-can's writer format it). Prints, per frame: python-can's udp_multicast recv (the
baseline, 1.00 x) and send, ``BusLog.add`` for each log format (lock-step, the frames of a SIL
ride of ``--duration`` s, ``close`` included), and then the recorder itself
(``harness._Recorder``, its thread's CPU time) on those frames sent by another process at a
lock-step run's rate, waking for each frame as it comes and taking what came every
``RECORDER_BATCH_S``, as a run does. Each figure is the best of ``--repeat`` runs (the recorder's
of two). A recorder that falls behind for longer than its socket's receive buffer holds loses
frames (summary.json's ``bus_log_dropped``). Figures, not assertions: compare them between
commits.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can

from hil import codec as C
from hil import loops
from hil.bus import open_bus, private_channel
from hil.harness import RECORDER_BATCH_S, _Recorder, make_nodes
from hil.nodes import SEND_ORDER, send_schedule
from hil.recorder import LOG_FILES, BusLog
from hil.scenario import load_scenario


def ride_frames(duration_s: float) -> tuple[list[tuple[int, bytes]], float]:
    """The frames of a SIL ride (id, data), in sending order, and its control period."""
    scenario = load_scenario("m365-urban", duration_s=duration_s)
    plant, firmware, _ = make_nodes(scenario, C.Codec(), None, 100.0)
    frames: list[tuple[int, bytes]] = []
    loops.run_sil(plant, firmware, on_frame=lambda i, d: frames.append((i, bytes(d))))
    return frames, scenario.tree.firmware.control_period_s


def add_us(frames: list[tuple[int, bytes]], period_s: float, fmt: str, folder: Path) -> float:
    """``BusLog.add`` per frame (and its ``close``), frames as a udp_multicast bus gives them."""
    codec = C.Codec()
    msgs = [can.Message(timestamp=1.7e9 + k * 1e-4, arbitration_id=i, data=bytearray(d),
                        is_extended_id=False, channel="ff15::1") for k, (i, d) in enumerate(frames)]
    log = BusLog(folder / LOG_FILES[fmt], period_s, True, send_schedule(codec, period_s),
                 [codec.ids[n] for n in SEND_ORDER], start_s=1.7e9)
    t = time.perf_counter()
    for msg in msgs:
        log.add(msg)
    log.close()
    return 1e6 * (time.perf_counter() - t) / len(msgs)


def udp_us(n: int) -> tuple[float, float]:
    """python-can's udp_multicast send and recv per frame: ``n`` frames sent, then read (fewer
    than the receive buffer holds)."""
    channel = private_channel("udp_multicast")
    tx, rx = open_bus("udp_multicast", channel), open_bus("udp_multicast", channel)
    try:
        msg = can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=False)
        t = time.perf_counter()
        for _ in range(n):
            tx.send(msg)
        send = time.perf_counter() - t
        got = 0
        t = time.perf_counter()
        while got < n and rx.recv(timeout=1.0) is not None:
            got += 1
        recv = time.perf_counter() - t
        return 1e6 * send / n, 1e6 * recv / max(1, got)
    finally:
        tx.shutdown()
        rx.shutdown()


SENDER = """
import sys, time, can
from hil.bus import open_bus
channel, rate_hz = sys.argv[1], float(sys.argv[2])
frames = [(int(i), bytes.fromhex(d)) for i, d in (line.split() for line in sys.stdin)]
tx = open_bus("udp_multicast", channel)
start = time.perf_counter()
for k, (frame_id, data) in enumerate(frames):
    while time.perf_counter() < start + k / rate_hz:
        time.sleep(0.0002)
    tx.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
tx.shutdown()
"""


class TimedRecorder(_Recorder):
    def run(self) -> None:
        cpu = time.thread_time()
        super().run()
        self.cpu_s = time.thread_time() - cpu


def recorder_us(frames: list[tuple[int, bytes]], period_s: float, rate_hz: float,
                batch_s: float, folder: Path) -> tuple[float, int]:
    """The recorder thread's CPU time per frame (and the frames it logged) while another
    process sends ``frames`` at ``rate_hz``."""
    codec = C.Codec()
    channel = private_channel("udp_multicast")
    bus = open_bus("udp_multicast", channel)
    log = BusLog(folder / "bus.log", period_s, True, send_schedule(codec, period_s),
                 [codec.ids[n] for n in SEND_ORDER], start_s=1.7e9)
    recorder = TimedRecorder(bus, log, batch_s)
    recorder.start()
    try:
        subprocess.run([sys.executable, "-c", SENDER, channel, repr(rate_hz)], check=True,
                       text=True, input="".join(f"{i} {d.hex()}\n" for i, d in frames))
        recorder.drain_and_stop()
    finally:
        log.close()
        bus.shutdown()
    return 1e6 * recorder.cpu_s / max(1, log.frames), log.frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds of SIL")
    parser.add_argument("--frames", type=int, default=4000, help="udp frames per run")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each, the best kept")
    args = parser.parse_args()
    frames, period_s = ride_frames(args.duration)
    rate_hz = len(frames) / args.duration  # a lock-step run's frames per simulated second
    udp = [udp_us(args.frames) for _ in range(args.repeat)]
    send, recv = min(u[0] for u in udp), min(u[1] for u in udp)
    print(f"{'per frame':<52}{'':>10}{'ratio':>9}")
    print(f"{'udp_multicast recv (python-can), baseline':<52}{recv:7.2f} us{1.0:8.2f} x")
    print(f"{'udp_multicast send (python-can)':<52}{send:7.2f} us{send / recv:8.2f} x")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in LOG_FILES:
            add = min(add_us(frames, period_s, fmt, Path(tmp)) for _ in range(args.repeat))
            print(f"{f'BusLog.add, lock-step, {fmt}':<52}{add:7.2f} us{add / recv:8.2f} x")
        for what, batch_s in (("each frame as it comes", 0.0),
                              (f"every {RECORDER_BATCH_S * 1000:g} ms (a run's)", RECORDER_BATCH_S)):
            runs = [recorder_us(frames, period_s, rate_hz, batch_s, Path(tmp))
                    for _ in range(max(1, min(2, args.repeat)))]
            cpu = min(r[0] for r in runs)
            print(f"{f'recorder thread, candump, {what}':<52}{cpu:7.2f} us{cpu / recv:8.2f} x"
                  f"   ({100e-6 * cpu * rate_hz:.1f} % of a core at {rate_hz:.0f} frames/s; "
                  f"{runs[0][1]} of {len(frames)} logged)")


if __name__ == "__main__":
    main()
