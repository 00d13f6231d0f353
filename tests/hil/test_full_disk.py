"""A write that fails while recording (a full disk, simulated here: no root needed): the
recorder says which file, keeps what it wrote before whole and readable, and the run stops at
once with one line instead of riding on unrecorded; whatever raised, the harness still shuts
its buses down and writes the summary."""

import errno
import json
import os

import can
import pytest

from hil import harness
from hil.cli import main
from hil.nodes import COLUMNS
from hil.recorder import BusLog, SignalRecorder
from hil.report import format_seconds, read_table


class FullAfter:
    """A file that takes ``room`` more characters, then part of the write that crosses it, and
    then raises ENOSPC on every write and flush, as a disk that filled up does."""

    def __init__(self, file, room):
        self._file = file
        self.room = room

    def write(self, text):
        if len(text) > self.room:
            self._file.write(text[: self.room])  # part of it reaches the disk
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(text)
        return self._file.write(text)

    def flush(self):
        if self.room == 0:
            self._file.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._file.flush()

    def __getattr__(self, name):
        return getattr(self._file, name)


@pytest.fixture(autouse=True)
def no_plot(monkeypatch):
    monkeypatch.setattr("hil.report.write_plot", lambda *args, **kwargs: None)


def test_a_signals_csv_that_fills_the_disk_keeps_its_whole_rows_and_names_itself(tmp_path):
    path = tmp_path / "signals.csv"
    recorder = SignalRecorder(path, COLUMNS, flush_every=10)
    recorder.file = FullAfter(recorder.file, room=10_000)
    row = [0.01 * i for i in range(len(COLUMNS))]
    with pytest.raises(OSError) as caught:
        for _ in range(10_000):
            recorder.write(row)
    assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(path)
    with pytest.raises(OSError):  # and again: a ride does not go on unrecorded
        recorder.write(row)
    recorder.close()  # closed already: nothing more to raise
    header, col = read_table(path)  # whole rows only (a cut last row would still be read)
    assert header == tuple(COLUMNS) and path.read_text().endswith("\n")
    rows = len(col("t_s"))
    assert rows > 0 and rows % 10 == 0  # what the last flush left


def test_a_bus_log_that_fills_the_disk_keeps_its_whole_frames_and_names_itself(tmp_path):
    path = tmp_path / "bus.log"
    log = BusLog(path, 0.002, False, {}, [])
    log.writer.file = FullAfter(log.writer.file, room=40_000)
    msg = can.Message(arbitration_id=0x110, data=bytes(8), is_extended_id=False, timestamp=1.0)
    with pytest.raises(OSError) as caught:
        for _ in range(10_000):
            log.add(msg)
    assert caught.value.filename == str(path)
    with pytest.raises(OSError):
        log.add(msg)
    log.close()
    assert path.read_text().endswith("\n")
    frames = list(can.LogReader(str(path)))
    assert len(frames) > 0 and len(frames) % 500 == 0


def _bus_log_full_after(room):
    class Full(BusLog):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.writer.file = FullAfter(self.writer.file, room)
    return Full


def test_a_full_disk_stops_the_run_at_once_naming_the_file(tmp_path, monkeypatch, capsys):
    """The bus log fills the disk 0.1 s into a 30 s ride: the ride stops there (it used to go
    on to its end unrecorded, after a traceback from the recorder thread), the summary says
    which file failed, and no temporary file is left."""
    monkeypatch.setattr(harness, "BusLog", _bus_log_full_after(30_000))
    out = tmp_path / "run"
    assert main(["run", "--interface", "virtual", "--duration", "30", "--out", str(out),
                 "--no-progress"]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "Exception in thread" not in captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == f"failed: {out / 'bus.log'}: No space left on device"
    assert summary["status"] in captured.out.splitlines()[0]
    assert 0 < summary["duration_s"] < 10.0
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
    assert len(list(can.LogReader(str(out / "bus.log")))) > 0  # whole frames, readable
    read_table(out / "signals.csv")


def unclosable(recorder):
    """``recorder`` (a class writing ``self.path``) whose close() finds the disk full."""
    class Unclosable(recorder):
        def close(self):
            super().close()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))

    return Unclosable


def kept_buses(monkeypatch):
    """The harness's buses, opened as virtual ones and kept to check they were shut down."""
    buses = []

    def open_bus(*args, **kwargs):
        buses.append(can.Bus(interface="virtual", channel=args[1]))
        return buses[-1]

    monkeypatch.setattr(harness, "open_bus", open_bus)
    return buses


def test_a_log_that_cannot_be_closed_still_shuts_the_buses_and_writes_the_summary(
        tmp_path, monkeypatch):
    monkeypatch.setattr(harness, "BusLog", unclosable(BusLog))
    buses = kept_buses(monkeypatch)
    out = tmp_path / "run"
    assert main(["run", "--interface", "virtual", "--duration", "1", "--out", str(out),
                 "--no-progress"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == f"failed: {out / 'bus.log'}: No space left on device"
    assert summary["duration_s"] == 1.0  # the ride itself was whole
    assert buses and all(bus._is_shutdown for bus in buses)


def test_a_write_error_naming_no_file_names_the_output_folder(tmp_path, monkeypatch, capsys):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # as a failed write() is

    monkeypatch.setattr(harness, "ride_sil", full)
    out = tmp_path / "run"
    assert main(["sil", "--duration", "1", "--out", str(out), "--no-progress"]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        f"regen-hil: error: writing into {out}/: No space left on device"]


def test_a_rides_disk_full_line_says_how_far_it_recorded_and_no_python_class(
        tmp_path, monkeypatch, capsys):
    """`sil --bus-log` on a disk that fills: the line was `...bus.log: No space left on
    device (OSError)`, which said nothing of what was kept. It gives the ride time of
    signals.csv's last whole row."""
    monkeypatch.setattr(harness, "BusLog", _bus_log_full_after(100_000))
    out = tmp_path / "sil"
    assert main(["sil", "--duration", "30", "--bus-log", "--out", str(out),
                 "--no-progress"]) == 1
    last_s = read_table(out / "signals.csv")[1]("t_s")[-1]
    assert 0 < last_s < 10
    assert capsys.readouterr().err.splitlines() == [
        f"regen-hil: error: {out / 'bus.log'}: No space left on device; recorded up to "
        f"{format_seconds(last_s)} s of the ride"]


def test_a_signals_csv_that_cannot_be_closed_still_shuts_both_node_buses(tmp_path,
                                                                         monkeypatch, capsys):
    """`run --interface virtual`: the nodes' buses were shut down only after signals.csv had
    closed, so a full disk there left them open (python-can: 'VirtualBus was not properly shut
    down')."""
    monkeypatch.setattr(harness, "SignalRecorder", unclosable(SignalRecorder))
    buses = kept_buses(monkeypatch)
    out = tmp_path / "run"
    assert main(["run", "--interface", "virtual", "--duration", "1", "--out", str(out),
                 "--no-progress"]) == 1
    assert len(buses) == 4 and all(bus._is_shutdown for bus in buses)
    last_s = read_table(out / "signals.csv")[1]("t_s")[-1]
    assert capsys.readouterr().err.splitlines()[-1] == (
        f"regen-hil: error: {out / 'signals.csv'}: No space left on device; recorded up to "
        f"{format_seconds(last_s)} s of the ride")


@pytest.mark.parametrize("scenario, plot", [("m365-urban", "hil.report.write_plot"),
                                            ("ev-throttle-brake",
                                             "hil.studies.phase_ride.write_plot_study")],
                         ids=["can-path", "study-plant"])
def test_a_run_png_that_cannot_be_written_is_said_in_the_summary_and_the_printout(
        tmp_path, monkeypatch, capsys, scenario, plot):
    """A disk that fills up with run.png, the last file written: it was dropped without a word
    (exit 0, no note, nothing in summary.json) or, on a study plant, failed the command after
    its summary said completed. The ride and its recordings are whole, so it stays completed
    (exit 0), and summary.json's notes and the printout say which file failed and why."""
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "x.tmp"))

    monkeypatch.setattr(plot, full)
    out = tmp_path / "sil"
    assert main(["sil", "--scenario", scenario, "--duration", "1", "--out", str(out),
                 "--no-progress"]) == 0
    note = f"run.png not written: {out / 'run.png'}: No space left on device"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["notes"][-1] == note
    printed = capsys.readouterr().out.splitlines()
    assert f"  note      {note}" in printed
    assert "run.png" not in printed[-1]  # the wrote line


def test_a_run_png_that_fails_on_a_bug_says_the_exceptions_type(tmp_path, monkeypatch):
    """Only the message was kept: `run.png not written: ...: bad axis`, no word of a bug."""
    def broken(*args, **kwargs):
        raise ValueError("bad axis")

    monkeypatch.setattr("hil.report.write_plot", broken)
    out = tmp_path / "sil"
    assert main(["sil", "--duration", "1", "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["notes"][-1] == f"run.png not written: {out / 'run.png'}: ValueError: bad axis"


@pytest.mark.parametrize("full_log", [_bus_log_full_after(20_000), unclosable(BusLog)],
                         ids=["mid-replay", "at-close"])
def test_a_replay_that_fills_the_disk_says_which_file_in_its_summary(tmp_path, monkeypatch,
                                                                      capsys, full_log):
    """A replay's bus.log that filled the disk ended it with an error line alone: a summary.json
    saying only `failed` where the disk filled mid-replay, none where it filled as the log
    closed. As a run's, the replay's summary names the file, and what it replayed is kept."""
    from hil import replay

    ride = tmp_path / "ride"
    assert main(["sil", "--duration", "2", "--bus-log", "--out", str(ride), "--no-progress",
                 "--no-plot"]) == 0
    monkeypatch.setattr(replay, "BusLog", full_log)
    out = tmp_path / "replay"
    capsys.readouterr()
    assert main(["replay", str(ride / "bus.log"), "--out", str(out), "--no-progress",
                 "--no-plot"]) == 1
    captured = capsys.readouterr()
    status = f"failed: {out / 'bus.log'}: No space left on device"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == status and summary["steps"] > 0
    assert captured.out.splitlines()[0].endswith(status)
    assert "error" not in captured.err and "Traceback" not in captured.err
    assert len(read_table(out / "replay.csv")[1]("t_s")) == summary["steps"]
