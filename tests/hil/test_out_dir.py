"""The output folder a command writes is claimed atomically: two commands started together
never write into one folder and both say they wrote it."""

import subprocess
import sys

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


def test_a_run_killed_while_drawing_its_plot_is_refused_with_its_temporary_file_unfinished(
        tmp_path, capsys):
    """A run SIGKILLed while it wrote run.png left summary.json and a 0-byte run.png.tmp: the
    rerun called the .tmp whole, and compare took the folder with no word of the kill."""
    from hil.cli import main

    left = tmp_path / "killed"
    left.mkdir()
    for name in ("signals.csv", "summary.json", "bus.log"):
        (left / name).write_text("{}\n" if name == "summary.json" else "t_s\n0.01\n")
    (left / "run.png.tmp").write_bytes(b"")
    pid = _dead_pid()
    (left / outdir.CLAIM_FILE).write_text(f"pid {pid}\n")
    killed = (f"the command that wrote it was killed (.regen-hil-writing left, its pid {pid} "
              "no longer runs), what it recorded until then is whole in bus.log, signals.csv, "
              "summary.json (run.png.tmp: a file it was still writing, unfinished)")
    assert main(["compare", str(left), str(left), "--out", str(tmp_path / "cmp")]) == 2
    assert capsys.readouterr().err == f"regen-hil: error: {left}: {killed}\n"
    done = sil("--out", str(left))
    assert done.returncode == 2
    assert done.stderr == f"regen-hil: error: output folder {left}: {killed}; choose another --out\n"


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
