"""The output folder a command writes is claimed atomically: two commands started together
never write into one folder and both say they wrote it."""

import subprocess
import sys
from pathlib import Path

import pytest

from hil import outdir
from hil.errors import UserError
from hil.outdir import choose_out_dir


@pytest.fixture(autouse=True)
def released():
    yield
    outdir.release()


def sil(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hil", "sil", "--duration", "0.05",
                           "--no-progress", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


@pytest.mark.parametrize("exists", [False, True])
def test_a_folder_claimed_by_one_command_is_refused_to_the_next(tmp_path, exists):
    """The race of two rides into one --out: each looked, saw nothing, and both wrote (the
    second's summary.json won); the first to claim it now has it, the other gets one line."""
    out = tmp_path / "same"
    if exists:
        out.mkdir()
    assert choose_out_dir(out, "x") == out  # the first command, still writing
    with pytest.raises(UserError, match="being written by another command"):
        choose_out_dir(out, "x")
    done = sil("--out", str(out))
    assert done.returncode == 2 and "being written by another command" in done.stderr
    assert not (out / "summary.json").exists()


def test_two_automatic_folders_in_one_second_are_two_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(outdir.time, "strftime", lambda fmt: "20260101-000000")
    first, second = choose_out_dir(None, "ride"), choose_out_dir(None, "ride")
    assert (first, second) == (tmp_path.joinpath("runs/ride-20260101-000000").relative_to(
        tmp_path), tmp_path.joinpath("runs/ride-20260101-000000-2").relative_to(tmp_path))
    assert first.is_dir() and second.is_dir()


def test_a_finished_ride_leaves_no_claim_behind_and_a_refused_one_no_folder(tmp_path):
    out = tmp_path / "a"
    assert sil("--out", str(out)).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["run.png", "signals.csv", "summary.json"]
    done = sil("--out", str(out))
    assert done.returncode == 2 and "is not empty" in done.stderr
    done = sil("--set", "firmware.no_such=1", cwd=tmp_path)  # refused after the claim? none
    assert done.returncode == 2 and not (tmp_path / "runs").exists()
    done = subprocess.run([sys.executable, "-m", "hil", "sweep", "--duration", "0.05",
                           "--vary", "firmware.max_regen_current_a=1,nan", "--no-progress"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2 and not (tmp_path / "runs").exists(), done.stderr


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_folder_left_by_a_killed_run_is_named_so_by_compare_and_by_out(tmp_path, capsys):
    """A run SIGKILLed mid-ride leaves its recordings and its claim marker, no summary.json:
    `compare` called it `not a run folder` and `--out` `not empty` (or, marker alone, `being
    written by another command`). Both now say its run was killed and what it left."""
    from hil.cli import main

    left = tmp_path / "killed"
    left.mkdir()
    (left / "signals.csv").write_text("t_s,speed_mps\n0.01,1\n0.02,1.1\n")
    (left / "bus.log").write_text("(1.000000) can0 110#00\n")
    pid = _dead_pid()
    (left / outdir.CLAIM_FILE).write_text(f"pid {pid}\n")
    killed = (f"the command that wrote it was killed (.regen-hil-writing left, its pid {pid} "
              "no longer runs), what it recorded until then is whole in bus.log, signals.csv")
    assert main(["compare", str(left), str(left), "--out", str(tmp_path / "cmp")]) == 2
    assert capsys.readouterr().err == (
        f"regen-hil: error: {left}: no summary.json in it: {killed}\n")
    done = sil("--out", str(left))
    assert done.returncode == 2
    assert done.stderr == f"regen-hil: error: output folder {left}: {killed}; choose another --out\n"
    empty = tmp_path / "marker-only"
    empty.mkdir()
    (empty / outdir.CLAIM_FILE).write_text(f"pid {pid}\n")
    done = sil("--out", str(empty))
    assert done.returncode == 2 and done.stderr.endswith(
        f"its pid {pid} no longer runs), before it wrote anything; choose another --out\n")
    assert sorted(p.name for p in empty.iterdir()) == [outdir.CLAIM_FILE]


@pytest.fixture(scope="module")
def ride(tmp_path_factory):
    """A whole sil ride's folder (run.png, signals.csv, summary.json)."""
    out = tmp_path_factory.mktemp("ride") / "ride"
    assert sil("--out", str(out)).returncode == 0
    return out


def _left_by_a_kill(ride, folder, marker):
    """``ride``'s files in ``folder`` as a kill while it drew run.png leaves them: its
    summary.json whole, a 0-byte run.png.tmp, the marker (its text ``marker``) behind."""
    folder.mkdir()
    for name in ("signals.csv", "summary.json"):
        (folder / name).write_bytes((ride / name).read_bytes())
    (folder / "run.png.tmp").write_bytes(b"")
    (folder / outdir.CLAIM_FILE).write_text(marker)
    return folder


def test_a_run_killed_while_drawing_its_plot_is_compared_with_a_note_and_refused_as_out(
        ride, tmp_path, capsys):
    """A run SIGKILLed while it wrote run.png left summary.json and a 0-byte run.png.tmp: the
    rerun called the .tmp whole, and compare took the folder with no word of the kill. Then
    compare refused it for good, though its summary.json is whole: it now reads it, saying
    the command that wrote it was killed."""
    from hil.cli import main

    pid = _dead_pid()
    left = _left_by_a_kill(ride, tmp_path / "killed", f"pid {pid}\n")
    killed = (f"the command that wrote it was killed (.regen-hil-writing left, its pid {pid} "
              "no longer runs), what it recorded until then is whole in signals.csv, "
              "summary.json (run.png.tmp: a file it was still writing, unfinished)")
    assert main(["compare", str(left), str(ride), "--out", str(tmp_path / "cmp")]) == 0
    assert f"note: {left}: {killed}\n" in capsys.readouterr().out
    notes = __import__("json").loads((tmp_path / "cmp" / "compare.json").read_text())["notes"]
    assert f"{left}: {killed}" in notes
    done = sil("--out", str(left))
    assert done.returncode == 2
    assert done.stderr == f"regen-hil: error: output folder {left}: {killed}; choose another --out\n"


@pytest.mark.parametrize("marker", ["", "garbage\n", "reused"])
def test_a_stale_marker_naming_no_live_writer_is_a_killed_ones(ride, tmp_path, capsys, marker):
    """A marker that does not read ``pid N`` (a kill between its creation and its pid), or
    names a pid a process started since has taken, counted as a live writer: compare refused
    a folder with a whole summary.json for good, and --out called it being written."""
    import os
    import time

    from hil.cli import main

    sleeper = None
    if marker == "reused":  # a live process the pid now belongs to, started after the marker
        sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        marker = f"pid {sleeper.pid}\n"
    try:
        left = _left_by_a_kill(ride, tmp_path / "killed", marker)
        an_hour_ago = time.time() - 3600
        os.utime(left / outdir.CLAIM_FILE, (an_hour_ago, an_hour_ago))
        who = (f"its pid {sleeper.pid} no longer runs" if sleeper
               else "a marker without a process id")
        assert main(["compare", str(left), str(ride), "--out", str(tmp_path / "cmp")]) == 0
        assert (f"note: {left}: the command that wrote it was killed (.regen-hil-writing left, "
                f"{who}), what it recorded") in capsys.readouterr().out
        done = sil("--out", str(left))
        assert done.returncode == 2 and done.stderr.startswith(
            f"regen-hil: error: output folder {left}: the command that wrote it was killed "
            f"(.regen-hil-writing left, {who})"), done.stderr
    finally:
        if sleeper is not None:
            sleeper.kill()
            sleeper.wait()


def test_a_fresh_marker_naming_no_process_is_a_writer_about_to_write_its_pid(ride, tmp_path,
                                                                          capsys, monkeypatch):
    """Between the marker's creation and its pid a writer runs: a marker that new (here: any
    marker of the last 10 minutes) is its."""
    from hil.cli import main

    monkeypatch.setattr(outdir, "UNNAMED_MARKER_S", 600.0)
    left = _left_by_a_kill(ride, tmp_path / "new", "")
    assert main(["compare", str(left), str(ride), "--out", str(tmp_path / "cmp")]) == 2
    assert capsys.readouterr().err == (
        f"regen-hil: error: {left}: is being written by another command (a marker without a "
        "process id): compare it once that command has ended\n")


def test_a_folder_another_live_command_writes_is_named_busy_not_merely_not_empty(tmp_path,
                                                                                   capsys):
    """While a live run wrote DIR (its marker and files there), `--out DIR` said `exists and
    is not empty` and compare read the half-written folder."""
    from hil.cli import main

    busy = tmp_path / "busy"
    assert choose_out_dir(busy, "x") == busy  # this process: still writing
    (busy / "signals.csv").write_text("t_s\n0.01\n")
    (busy / "summary.json").write_text("{}\n")
    done = sil("--out", str(busy))
    assert done.returncode == 2
    assert done.stderr == (f"regen-hil: error: output folder {busy} is being written by another "
                           f"command (pid {__import__('os').getpid()}); choose another --out\n")
    assert main(["compare", str(busy), str(busy), "--out", str(tmp_path / "cmp")]) == 2
    assert "is being written by another command" in capsys.readouterr().err


def _ends_as_looked_at(monkeypatch, marker):
    """The writer of ``marker`` ends between the marker's read and the look at its pid: it
    removes its marker, then exits (its pid is dead by the time it is looked at)."""
    alive = outdir._alive

    def ending(pid):
        marker.unlink(missing_ok=True)
        return alive(pid)

    monkeypatch.setattr(outdir, "_alive", ending)


def test_a_command_that_ends_while_its_folder_is_looked_at_is_not_called_killed(
        ride, tmp_path, capsys, monkeypatch):
    """A run ending just as `--out DIR` read its marker (it removed the marker, then exited):
    the pid it named was dead, so DIR was refused as a killed command's, though the run
    ended whole. Both --out and compare now tell it from a kill by the marker it removed: DIR
    is a finished run's, not empty, and compared without a note of a kill."""
    from hil.cli import main

    for name in ("out", "compare"):
        left = _left_by_a_kill(ride, tmp_path / name, f"pid {_dead_pid()}\n")
        (left / "run.png.tmp").rename(left / "run.png")
        _ends_as_looked_at(monkeypatch, left / outdir.CLAIM_FILE)
        if name == "out":
            with pytest.raises(UserError) as error:
                choose_out_dir(left, "x")
            assert str(error.value) == (f"output folder {left} exists and is not empty; "
                                        "choose another --out")
        else:
            assert main(["compare", str(left), str(ride), "--out", str(tmp_path / "cmp")]) == 0
            assert "killed" not in capsys.readouterr().out


def test_a_command_that_ends_between_the_claim_and_the_read_of_its_marker_is_not_busy(
        tmp_path, monkeypatch):
    """Another command held the marker as this one tried to claim the folder and ended (its
    marker removed) before this one read it: --out was refused as being written by another
    command (`its marker cannot be read`). The folder is free then, and claimed."""
    real_open = outdir.os.open
    held = []

    def taken_once(path, flags, *args):
        if flags & outdir.os.O_EXCL and not held:
            held.append(path)  # the other command's marker: there now, gone when read
            raise FileExistsError(17, "File exists", str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(outdir.os, "open", taken_once)
    out = tmp_path / "out"
    assert choose_out_dir(out, "x") == out and held
    assert (out / outdir.CLAIM_FILE).read_text() == f"pid {outdir.os.getpid()}\n"


def test_an_unwritable_default_folder_is_named_as_the_default_not_as_an_out(tmp_path,
                                                                            monkeypatch):
    """With no --out in a read-only working folder the error read "--out runs/...: not
    writable", though no --out was given."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(outdir.time, "strftime", lambda fmt: "20260101-000000")
    monkeypatch.setattr(outdir.os, "access", lambda path, mode: False)  # (root may write anywhere)
    with pytest.raises(UserError) as err:
        choose_out_dir(None, "ride")
    assert str(err.value) == (f"the default output folder runs/ride-20260101-000000: {tmp_path} "
                              "is not writable (give --out)")
    with pytest.raises(UserError, match=r"^--out o: .* is not writable$"):
        choose_out_dir(Path("o"), "ride")


@pytest.mark.parametrize("out", [(), ("--out", "ride")])
def test_a_working_folder_removed_meanwhile_is_named_so(tmp_path, out):
    """In a working folder removed from under the shell (`rm -r` in another one) the error
    was `[Errno 2] No such file or directory`, exit 1: neither the folder nor what to do."""
    gone = tmp_path / "gone"
    gone.mkdir()
    done = subprocess.run(["sh", "-c", 'cd "$1" && rmdir "$1" && shift && exec "$@"', "sh",
                           str(gone), sys.executable, "-m", "hil", "sil", "--duration", "0.05",
                           "--no-progress", *out], capture_output=True, text=True, timeout=120)
    said = "the default output folder runs/m365-urban-" if not out else "--out ride"
    assert done.returncode == 2 and done.stderr.startswith(f"regen-hil: error: {said}")
    assert done.stderr.strip().endswith(
        ": the working folder no longer exists (cd into one that does, or give an absolute path)")
    assert len(done.stderr.strip().splitlines()) == 1 and not tmp_path.joinpath("gone").exists()


@pytest.mark.parametrize("option, fragment", [
    ("--out", "argument --out: '' is an empty folder name"),  # was "output folder . exists"
    ("--scenario", "scenario '': an empty name"),  # was "scenario : a folder, not a file"
])
def test_an_empty_out_or_scenario_is_refused_as_empty(tmp_path, option, fragment):
    (tmp_path / "x").write_text("the working folder is not empty")
    done = sil(option, "", cwd=tmp_path)
    assert done.returncode == 2 and fragment in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]
