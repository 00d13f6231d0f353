"""A node's link counters (``LinkStats``: the plant's and firmware's ``link`` in their reports,
``e2e_errors`` in summary.json) count each E2E error once, at its frame, as ``dbc frames
--stats`` counts the same frames."""

from hil import codec as C
from hil.cli import main
from hil.nodes import LinkStats

CODEC = C.Codec()
SIGNALS = {"SupercapSwitch": 1, "BrakeLight": 0, "MotorCurrentCmd": 1.0, "SupercapCurrentCmd": 0.0}


def esc_cmds():
    """20 ESC_CMD frames, 2 ms apart: the one of counter 5 fails its CRC, the one of counter 12
    is lost (not sent). One CRC error and one counter jump."""
    out = []
    for k in range(21):
        if k == 12:
            continue
        ident, data = CODEC.encode(C.ESC_CMD, SIGNALS, k)
        if k == 5:
            data = bytes([data[0] ^ 0xFF]) + data[1:]
        out.append((k * 0.002, ident, data))
    return out


def test_a_corrupt_frame_is_one_crc_error_not_a_jump_at_the_next_frame_too(tmp_path, capsys):
    stats = LinkStats()
    for _, ident, data in esc_cmds():
        stats.seen(ident, C.ESC_CMD, CODEC.decode(ident, data))
    assert (stats.crc_errors, stats.counter_jumps, stats.e2e_errors) == (1, 1, 2)

    log = tmp_path / "bus.log"
    log.write_text("".join(f"({t:.6f}) can0 {ident:03X}#{data.hex().upper()} R\n"
                           for t, ident, data in esc_cmds()))
    assert main(["dbc", "frames", "--stats", "--message", C.ESC_CMD, str(log)]) == 0
    header, row = [line.split() for line in capsys.readouterr().out.splitlines()[:2]]
    assert row[0] == C.ESC_CMD
    # the header's "CRC errors" is two words: the row's last four cells are CRC, jumps, ...
    assert row[-4:-2] == [str(stats.crc_errors), str(stats.counter_jumps)]


def test_frames_lost_after_a_corrupt_one_are_still_a_jump():
    """The counter may step over the frames that failed their CRC, not over more."""
    stats = LinkStats()
    for k in (0, 1, 2, 3, 6, 7):  # 3 fails its CRC, 4 and 5 are lost
        ident, data = CODEC.encode(C.ESC_CMD, SIGNALS, k)
        if k == 3:
            data = bytes([data[0] ^ 0xFF]) + data[1:]
        stats.seen(ident, C.ESC_CMD, CODEC.decode(ident, data))
    assert (stats.crc_errors, stats.counter_jumps) == (1, 1)


def test_a_link_line_says_one_count_in_the_singular():
    """`1 E2E errors (1 CRC failures, ...)`: the counts of one now read as one."""
    from hil.report import lockstep_link_problem

    codec = CODEC
    stats = LinkStats()
    frame_id, data = codec.wheel_speed(65535, 0, 0)
    stats.seen(frame_id, "WHEEL_SPEED", codec.decode(frame_id, bytes([data[0] ^ 1]) + data[1:]))
    assert stats.lockstep_problem().startswith(
        "1 E2E error (1 CRC failure, 0 alive-counter jumps) in lock-step: ")
    assert lockstep_link_problem("lockstep", "completed", 1, 1).startswith(
        "1 frame lost and 1 E2E error in lock-step: ")
