"""The lock-step bus log places frames by their own counters, whatever order they arrive in."""

import datetime
import random

import can
import pytest

from hil import codec as C
from hil.nodes import SEND_ORDER, send_schedule
from hil.recorder import BusLog

PERIOD_S = 0.002


def sent_frames(codec, periods):
    """The frames of ``periods`` lock-step periods in send order, as the nodes send them."""
    schedule = send_schedule(codec, PERIOD_S)
    counters = {frame_id: 0 for frame_id in schedule}
    ctrl = codec.ids[C.HIL_CTRL]
    out = [(None, can.Message(arbitration_id=ctrl, data=[0, 0, 1], is_extended_id=False))]
    for period in range(periods):
        for name in SEND_ORDER:
            frame_id = codec.ids[name]
            if period % schedule[frame_id]:
                continue
            length = codec.db.get_message_by_frame_id(frame_id).length
            data = [0x5A, counters[frame_id]] + [period % 256] * (length - 2)
            counters[frame_id] = (counters[frame_id] + 1) % 15
            out.append((period, can.Message(arbitration_id=frame_id, data=data,
                                            is_extended_id=False)))
    out.append((None, can.Message(arbitration_id=ctrl, data=[0, 1, 2], is_extended_id=False)))
    return out


def write_log(path, frames, codec, start_s=0.0):
    log = BusLog(path, PERIOD_S, True, send_schedule(codec, PERIOD_S),
                 [codec.ids[n] for n in SEND_ORDER], start_s=start_s)
    for _, msg in frames:
        log.add(msg)
    log.close()
    return [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in can.LogReader(str(path))]


def shuffled(frames, seed, reach):
    """Frames moved up to ``reach`` places from where they were sent, as a loaded machine's
    multicast loopback delivers them (the first and last HIL_CTRL stay where they are)."""
    rng = random.Random(seed)
    middle = frames[1:-1]
    keyed = sorted(range(len(middle)), key=lambda i: i + rng.uniform(0, reach))
    return [frames[0]] + [middle[i] for i in keyed] + [frames[-1]]


@pytest.mark.parametrize("reach", [2.0, 12.0])
def test_frames_out_of_order_are_logged_as_if_they_had_arrived_in_order(tmp_path, reach):
    codec = C.Codec()
    frames = sent_frames(codec, 400)
    in_order = write_log(tmp_path / "a.log", frames, codec)
    mixed = shuffled(frames, seed=3, reach=reach)
    assert [m for _, m in mixed] != [m for _, m in frames]
    assert write_log(tmp_path / "b.log", mixed, codec) == in_order


def test_each_frame_is_stamped_inside_its_own_period_in_send_order(tmp_path):
    codec = C.Codec()
    frames = sent_frames(codec, 200)
    logged = write_log(tmp_path / "bus.log", shuffled(frames, seed=1, reach=6.0), codec)
    assert len(logged) == len(frames)
    stamps = [t for t, _, _ in logged]
    assert stamps == sorted(stamps)
    sent = [(p, m.arbitration_id, bytes(m.data)) for p, m in frames]
    assert [(i, d) for _, i, d in logged] == [(i, d) for _, i, d in sent]
    for (t, _, _), (period, _, _) in zip(logged, sent):
        if period is not None:
            assert period * PERIOD_S - 1e-6 <= t < (period + 1) * PERIOD_S  # log: 1 us
    assert logged[-1][0] == pytest.approx(199 * PERIOD_S, abs=PERIOD_S)


def test_a_start_time_shifts_every_stamp_and_keeps_the_simulated_spacing(tmp_path):
    """What `run` passes (the wall-clock second it started at): the same log, dated."""
    codec = C.Codec()
    frames = sent_frames(codec, 100)
    from_zero = write_log(tmp_path / "a.log", frames, codec)
    start = 1_797_480_000.0
    dated = write_log(tmp_path / "b.log", frames, codec, start_s=start)
    assert [(i, d) for _, i, d in dated] == [(i, d) for _, i, d in from_zero]
    assert max(abs((t - start) - t0) for (t, _, _), (t0, _, _) in zip(dated, from_zero)) < 1e-6
    assert dated[0][0] >= start


def test_a_frame_later_than_the_reorder_window_is_still_logged_in_time_order(tmp_path):
    codec = C.Codec()
    frames = sent_frames(codec, 100)
    late = frames.pop(5)  # a period-1 frame arriving some 60 periods late
    frames.insert(250, late)
    logged = write_log(tmp_path / "bus.log", frames, codec)
    assert len(logged) == len(frames)
    stamps = [t for t, _, _ in logged]
    assert stamps == sorted(stamps)
    assert (late[1].arbitration_id, bytes(late[1].data)) in [(i, d) for _, i, d in logged]


def test_a_29_bit_frame_takes_its_longer_transmission_time_before_the_next_frame(tmp_path):
    """Two frames of one lock-step period, the first with a 29-bit id: the second is stamped
    one 29-bit frame's transmission time later at 500 kbit/s (8 bytes: 80 + 80 = 160 bits,
    320 us), not an 11-bit frame's (135 bits, 270 us)."""
    from hil.recorder import BITRATE_BPS, frame_bits

    ext, std = 0x18FF0110, 0x110
    log = BusLog(tmp_path / "bus.log", PERIOD_S, True, {ext: 1, std: 1}, [ext, std])
    for period in range(3):
        for frame_id, extended in ((ext, True), (std, False)):
            log.add(can.Message(arbitration_id=frame_id, is_extended_id=extended,
                                data=[0x5A, period, 0, 0, 0, 0, 0, 0]))
    log.close()
    logged = [(m.timestamp, m.arbitration_id, m.is_extended_id)
              for m in can.LogReader(str(tmp_path / "bus.log"))]
    assert [(i, e) for _, i, e in logged] == [(ext, True), (std, False)] * 3
    gap = frame_bits(8, extended=True) / BITRATE_BPS
    assert gap == pytest.approx(320e-6)
    for period in range(3):
        (t_ext, _, _), (t_std, _, _) = logged[2 * period:2 * period + 2]
        assert t_ext == pytest.approx(period * PERIOD_S, abs=1e-6)
        assert t_std - t_ext == pytest.approx(gap, abs=1.5e-6)  # candump -L: 1 us


def test_an_asc_logs_header_is_dated_at_its_first_frame(tmp_path):
    """python-can dated the header when it opened the file (later than a lock-step log's first
    frame, the second the run started) and wrote 5 ms as ".5": a reader adding the events'
    times to the date (can-utils' asc2log) was off by up to a second."""
    codec = C.Codec()
    start_s = 1_000_000_000.005  # long before the file is written
    stamps = write_log(tmp_path / "bus.asc", sent_frames(codec, 3), codec, start_s)
    lines = (tmp_path / "bus.asc").read_text().splitlines()
    date, trigger = lines[0], lines[3]
    assert date.startswith("date ") and trigger.startswith("Begin Triggerblock ")
    read = can.ASCReader._datetime_to_timestamp
    first = datetime.datetime.fromtimestamp(start_s).strftime("%a %b %d %H:%M:%S.005 %Y")
    assert date == f"date {first}" and trigger == f"Begin Triggerblock {first}"
    assert read(date.split(None, 2)[2]) == pytest.approx(start_s, abs=1e-6)
    with can.ASCReader(str(tmp_path / "bus.asc"), relative_timestamp=False) as reader:
        absolute = [m.timestamp for m in reader]
    assert absolute == pytest.approx([start_s + s for s, _, _ in stamps], abs=1e-6)  # as sent


KILLED_WRITER = """
import os, signal, sys
sys.path.insert(0, sys.argv[1])
from test_bus_log import PERIOD_S, SEND_ORDER, BusLog, C, send_schedule, sent_frames
codec = C.Codec()
log = BusLog(sys.argv[2], PERIOD_S, True, send_schedule(codec, PERIOD_S),
             [codec.ids[n] for n in SEND_ORDER], start_s=float(sys.argv[3]))
for _, msg in sent_frames(codec, int(sys.argv[4])):
    log.add(msg)
os.kill(os.getpid(), signal.SIGKILL)  # no clean-up, the file never closed
"""


def test_a_blf_whose_writer_is_killed_keeps_every_frame_to_its_last_flush_with_its_date(
        tmp_path):
    """A BLF writer SIGKILLed mid-ride: python-can writes the header's start time only when it
    closes the file, so its frames read back with times from 0, and it keeps 128 KiB of
    frames (2730) in memory, so the ride's last second or more was lost (here, all of it).
    Now every frame up to the last flush (every 500 frames, as the text logs flush) is in
    the file, read by python-can with the time the recorder stamped it, as a candump log of
    the same frames has it."""
    import os
    import signal
    import subprocess
    import sys

    codec = C.Codec()
    periods, start_s = 600, 1_797_480_000.0
    whole = write_log(tmp_path / "bus.log", sent_frames(codec, periods), codec, start_s)
    path = tmp_path / "bus.blf"
    done = subprocess.run([sys.executable, "-c", KILLED_WRITER, os.path.dirname(__file__),
                           str(path), str(start_s), str(periods)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, done.stderr
    reader = can.BLFReader(str(path))
    assert reader.start_timestamp == start_s
    killed = [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in reader]
    held = 6 * 5  # the reorder window's 6 periods, at most 5 frames each, never written
    assert 1000 <= len(whole) - 500 - held < len(killed) <= len(whole)
    assert [(i, d) for _, i, d in killed] == [(i, d) for _, i, d in whole[:len(killed)]]
    assert max(abs(t - t0) for (t, _, _), (t0, _, _) in zip(killed, whole)) < 1e-6
