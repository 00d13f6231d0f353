"""How far a ride (run, sil, replay) is: a bar on a terminal, plain lines without one."""

import fcntl
import io
import os
import pty
import struct
import sys
import termios
import threading

import pytest

from hil.cli import main


def ride_lines(err, verb="ridden"):
    return [line for line in err.splitlines() if line.endswith(f"sim s {verb}")]


def test_a_ride_without_a_terminal_says_how_far_it_is_on_plain_lines(tmp_path, capsys):
    """tqdm disables itself where stderr is no terminal, so `sil | cat`, nohup or CI showed
    nothing for the whole ride, where a sweep printed `N of M` lines; now a line per 10 %."""
    assert main(["sil", "--duration", "2", "--out", str(tmp_path / "sil")]) == 0  # capsys
    assert ride_lines(capsys.readouterr().err) == [
        f"regen-hil: {s / 10:.1f} of 2.0 sim s ridden" for s in range(2, 21, 2)]
    assert main(["sil", "--duration", "2", "--out", str(tmp_path / "quiet"),
                 "--no-progress", "--no-plot"]) == 0
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("command", [["sil"], ["run"], ["run", "--mode", "realtime"]],
                         ids=["sil", "run", "run-realtime"])
def test_a_ride_of_steps_no_multiple_of_its_progress_stride_says_it_rode_them_all(
        tmp_path, capsys, command):
    """1.01 s is 505 steps, reported every 2: the last line said 0.9 of 1.0 sim s, the last
    PROGRESS 504 505 (a bar left short of its end)."""
    assert main([*command, "--duration", "1.01", "--out", str(tmp_path / "ride"),
                 "--no-plot"]) == 0
    assert ride_lines(capsys.readouterr().err)[-1] == "regen-hil: 1.0 of 1.0 sim s ridden"


def test_a_replay_without_a_terminal_says_how_far_it_is_on_plain_lines(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["sil", "--duration", "1", "--bus-log", "--out", str(run), "--no-progress",
                 "--no-plot"]) == 0
    capsys.readouterr()
    assert main(["replay", str(run / "bus.log"), "--out", str(tmp_path / "replay")]) == 0
    lines = ride_lines(capsys.readouterr().err, "replayed")
    assert len(lines) == 10 and lines[0] == "regen-hil: 0.1 of 1.0 sim s replayed"
    assert lines[-1] == "regen-hil: 1.0 of 1.0 sim s replayed"


def test_a_terminal_of_no_columns_still_gets_a_bar(tmp_path, monkeypatch):
    """A pty that gives 0 columns and 0 lines (`script -qc` without a terminal of its own):
    tqdm drew the bar as an empty line (its nrows came out -1, so it drew nothing)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 0, 0, 0, 0))
    seen = bytearray()

    def drain():  # the pty's buffer is a few KiB: read it as the ride writes
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the slave side closed
                return
            if not chunk:
                return
            seen.extend(chunk)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    terminal = io.TextIOWrapper(io.FileIO(slave, "w"), write_through=True)
    monkeypatch.setattr(sys, "stderr", terminal)
    try:
        assert main(["sil", "--duration", "1", "--out", str(tmp_path / "sil")]) == 0
    finally:
        monkeypatch.undo()
        terminal.close()
    reader.join(timeout=10)
    os.close(master)
    text = seen.decode("utf-8", "replace")
    assert "riding:" in text and "/1.0 sim s" in text
