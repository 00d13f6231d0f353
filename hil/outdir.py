"""Where a command writes: ``--out DIR`` (new or empty) or ``runs/<name>-<timestamp>/``,
checked and claimed before anything runs, so that bad input leaves no output behind and two
commands never write into one folder.

The claim is atomic: the folder is made (or found empty) and a marker file in it is created
with ``O_EXCL``, which only one process can do; the folder must then hold nothing else. The
marker stays while the command writes and is removed as the command ends (``release``), with
the folders the claim made where the command left them empty (bad input)."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Optional

from .errors import UserError

#: The marker file a command holds in the folder it writes, while it writes.
CLAIM_FILE = ".regen-hil-writing"

PROBE_PREFIX = ".regen-hil-probe-"

#: The folders claimed by this process: (folder, the folders its claim made, deepest first).
_claims: list[tuple[Path, list[Path]]] = []


def folder_arg(text: str) -> Path:
    """``--out``'s value as a folder (argparse's ``type``). An empty one is refused: ``Path("")``
    is ".", so ``--out ""`` was refused as "output folder . exists and is not empty"."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"{text!r} is an empty folder name: give a folder, or no --out for runs/NAME-TIME/")
    return Path(text)


def choose_out_dir(given: Optional[Path], scenario_name: str) -> Path:
    """The output folder to write, claimed for this process (made where it was new):
    ``given`` if it is new or empty, else ``runs/<name>-<timestamp>``, or with ``-2``, ``-3``
    ... where that is taken. UserError where ``given`` is not empty, is in use by another
    command, or no folder can be made there."""
    if given is not None:
        if given.is_symlink() and not given.exists():
            raise UserError(f"--out {given}: a link to nothing ({os.readlink(given)})")
        if given.exists() and not given.is_dir():
            raise UserError(f"--out {given}: exists and is a file; choose a folder")
        _refuse_not_empty(given)
        check_can_create(given)
        made = _make(given)
        holder = _claim(given, made)
        if holder is not None:
            raise UserError(f"output folder {given} is being written by another command "
                            f"({holder}); choose another --out")
        try:  # written into between the first look and the claim
            _refuse_not_empty(given, claimed=True)
        except UserError:
            _release_last(failed=True)
            raise
        return given
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{scenario_name}-{stamp}"
    check_can_create(base, default=True)
    n = 1
    while True:
        path = base if n == 1 else base.with_name(f"{base.name}-{n}")
        n += 1
        try:
            made = _make(path, new=True)
        except FileExistsError:
            continue
        if _claim(path, made) is None:  # (else another command's --out named it meanwhile)
            if not _others(path):
                return path
            _release_last(failed=False)


def release(failed: bool = False) -> None:
    """End this process's claims: remove each marker and, ``failed`` (the command ended on
    bad input), the folders the claim made that hold nothing."""
    while _claims:
        _release_last(failed)


def _release_last(failed: bool) -> None:
    folder, made = _claims.pop()
    try:
        (folder / CLAIM_FILE).unlink()
    except OSError:
        pass
    if failed:
        for path in made:
            try:
                path.rmdir()  # only where empty
            except OSError:
                break


def take_over(folder: Path) -> Optional[str]:
    """Claim ``folder``, which holds what an earlier command wrote (``sweep --resume``), for
    this process: where a killed command's marker is left (``writer_of``), it is moved aside
    and removed first. Returns that marker's text (None where there was none); UserError
    where a command that still runs holds it.

    Only the marker judged dead is removed: it is renamed (atomic, so one process alone moves
    it) and its inode compared with the one judged; one made meanwhile by another command
    (renamed by mistake) is linked back, exclusively. The claim itself is ``_claim``'s
    ``O_EXCL``."""
    marker = folder / CLAIM_FILE
    dead: Optional[str] = None
    for _ in range(10):  # each pass ends in a claim, a refusal, or another command's move
        found = _writer(folder)
        if found is None:
            holder = _claim(folder, [])
            if holder is None:
                return dead
            continue  # claimed meanwhile: look at who holds it
        text, alive, inode = found
        if alive:
            raise UserError(f"{folder} is being written by another command ({text}); "
                            "resume it once that command has ended")
        aside = folder / f"{CLAIM_FILE}.dead-{os.getpid()}"
        try:
            os.rename(marker, aside)
        except FileNotFoundError:  # moved by another command meanwhile
            continue
        if os.stat(aside).st_ino == inode:
            dead = text
        else:  # another command's, made since the look: give it back
            try:
                os.link(aside, marker)
            except FileExistsError:
                pass
        aside.unlink()
    raise UserError(f"{folder}: its marker {CLAIM_FILE} keeps changing (other commands "
                    "claiming it); try again")


#: What a marker that names no process (``pid N``) is called: one a kill cut short between
#: its creation and its pid, or another program's.
NO_PID = "a marker without a process id"
#: A marker that names no process counts as a live writer's for this long after it was made
#: (its writer may be about to write its pid), then as a killed one's.
UNNAMED_MARKER_S = 2.0
#: How much later than its marker a process may seem to have started and still be its
#: writer: /proc's boot time is in whole seconds, and the wall clock may have been set since.
START_SLACK_S = 10.0


def writer_of(folder: Path) -> Optional[tuple[str, bool]]:
    """Who holds ``folder``'s marker, as the marker says (``pid N``, else ``NO_PID``), and
    whether that command still runs: its pid is alive and that process started before the
    marker was made (a later one got the pid of a killed writer); a marker naming no process
    only while it is fresh (``UNNAMED_MARKER_S``). None where the folder has no readable
    marker, or its writer removed it while it was read (it ended as a command ends).

    The marker is opened once: its text and time are the same file's, and a writer that ended
    between the read and the look at its pid is told from a killed one by the marker it
    removed (no link left to the open file), not by a second read."""
    found = _writer(folder)
    return None if found is None else found[:2]


def _writer(folder: Path) -> Optional[tuple[str, bool, int]]:
    """``writer_of``'s answer and the marker's inode (which file it judged)."""
    return marker_writer(folder / CLAIM_FILE)


def marker_writer(marker: Path) -> Optional[tuple[str, bool, int]]:
    """``writer_of``'s answer for the marker file ``marker`` (a folder's, or a node's claim on
    its --report: ``node_report``), and its inode."""
    try:
        with open(marker, "rb") as f:
            text = f.read().decode("utf-8").strip()
            made_s = os.fstat(f.fileno()).st_mtime
            if not (text.startswith("pid ") and text[4:].isdigit()):
                writer: tuple[str, bool] = NO_PID, time.time() - made_s < UNNAMED_MARKER_S
            else:
                pid = int(text[4:])
                started = _started_s(pid)
                writer = text, _alive(pid) and (started is None
                                                or started <= made_s + START_SLACK_S)
            if not writer[1] and os.fstat(f.fileno()).st_nlink == 0:
                return None  # removed meanwhile: its writer ended, and was not killed
            return (*writer, os.fstat(f.fileno()).st_ino)
    except (OSError, UnicodeDecodeError):  # FileNotFoundError among them: no writer
        return None


def marker_says(folder: Path) -> tuple[Optional[str], Optional[str]]:
    """From one reading of ``folder``'s marker (``writer_of``): where a command that still runs
    holds it, the error's clause saying so (``is being written by another command (pid N)``);
    where the command that holds it no longer runs, the clause ``killed_writer`` gives. At most
    one of the two; (None, None) where the folder has no marker."""
    writer = writer_of(folder)
    if writer is None:
        return None, None
    if writer[1]:
        return f"is being written by another command ({writer[0]})", None
    return None, killed_writer(folder, writer[0])


#: How the files a command writes under a temporary name end (``recorder.write_json``,
#: ``report``'s plots): one such left by a kill is unfinished, never part of what it recorded.
TEMP_SUFFIX = ".tmp"


def killed_writer(folder: Path, text: str) -> str:
    """For ``folder`` holding the marker (its text ``text``) of a command that no longer runs
    (killed outright: SIGKILL, the OOM killer, a power cut; it removes its marker however else
    it ends), one clause saying so and what it left, which is whole up to the kill (every file
    is flushed as it goes; a row the kill cut short is the last, and readers leave it out), and
    the temporary files it was writing when killed, which are not."""
    left = sorted(p.name for p in _others(folder))
    temps = [name for name in left if name.endswith(TEMP_SUFFIX)]
    whole = [name for name in left if not name.endswith(TEMP_SUFFIX)]
    what = (f"what it recorded until then is whole in {', '.join(whole)}" if whole
            else "before it wrote anything")
    if temps:
        what += (f" ({', '.join(temps)}: {'a file' if len(temps) == 1 else 'files'} it was "
                 "still writing, unfinished)")
    who = f"its {text} no longer runs" if text != NO_PID else NO_PID
    return f"the command that wrote it was killed ({CLAIM_FILE} left, {who}), {what}"


def _started_s(pid: int) -> Optional[float]:
    """When process ``pid`` started, in seconds since the epoch (Linux's /proc: the boot time
    and the process's start in clock ticks after it); None where that is not known."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        boot = next(int(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime "))
        ticks = int(stat.rsplit(")", 1)[1].split()[19])  # field 22, starttime
        return boot + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's
        return True
    return True


def _others(folder: Path) -> list[Path]:
    """What ``folder`` holds but this mechanism's own marker, another command's passing
    probe (``check_can_create``) and a dead marker being moved aside (``take_over``)."""
    return [p for p in folder.iterdir()
            if p.name != CLAIM_FILE and not p.name.startswith((PROBE_PREFIX, CLAIM_FILE + "."))]


def clear(folder: Path) -> None:
    """Remove what a command wrote into ``folder`` (files and folders), keeping its marker:
    a command that fails before its output means anything leaves none (the folder as given)."""
    import shutil

    for item in _others(folder):
        shutil.rmtree(item) if item.is_dir() else item.unlink()


def _refuse_not_empty(folder: Path, claimed: bool = False) -> None:
    """UserError where ``folder`` holds anything (``claimed``: the marker is this process's)."""
    if not folder.is_dir():
        return
    busy, killed = marker_says(folder)
    if killed is not None:
        raise UserError(f"output folder {folder}: {killed}; choose another --out"
                        f"{_resume_hint(folder)}")
    if busy is not None and not claimed:
        raise UserError(f"output folder {folder} {busy}; choose another --out")
    if _others(folder):
        raise UserError(f"output folder {folder} exists and is not empty; choose another --out"
                        f"{_resume_hint(folder)}")


def _resume_hint(folder: Path) -> str:
    """Where ``folder`` holds a sweep that did not complete (its summary.json has the sweep's
    ``definition``, written as it starts), the clause saying how to finish it; else ""."""
    import json

    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return ""
    if not isinstance(summary, dict) or not isinstance(summary.get("definition"), dict) \
            or summary.get("status") == "completed":
        return ""
    return f", or finish the sweep it holds with `regen-hil sweep --resume {folder}`"


def _make(folder: Path, new: bool = False) -> list[Path]:
    """Make ``folder`` and its missing parents; the ones made, deepest first. ``new``: the
    folder itself must not exist (FileExistsError)."""
    missing = [d for d in (folder, *folder.parents) if not d.exists()]
    folder.parent.mkdir(parents=True, exist_ok=True)
    try:
        folder.mkdir()
    except FileExistsError:
        if new or not folder.is_dir():
            raise
        missing = [d for d in missing if d != folder]  # made meanwhile: not this one's
    return missing


def _claim(folder: Path, made: list[Path]) -> Optional[str]:
    """Create ``folder``'s marker, exclusively; None where this process now holds it, else who
    does (as the marker says)."""
    marker = folder / CLAIM_FILE
    while True:
        try:
            fd = os.open(marker, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            break
        except FileExistsError:
            try:
                return marker.read_text().strip() or NO_PID
            except FileNotFoundError:  # its command ended meanwhile: not busy, claim again
                continue
            except OSError:
                return "its marker cannot be read"
    try:
        os.write(fd, f"pid {os.getpid()}\n".encode())
    finally:
        os.close(fd)
    _claims.append((folder, made))
    return None


def check_can_create(path: Path, default: bool = False, said: Optional[str] = None) -> None:
    """A one-line error, before anything runs, where ``path`` cannot be made a folder: its
    nearest existing ancestor is a file or cannot be written. ``default``: ``path`` is the
    default output folder (no --out was given), said so, with what to do; ``said``: what the
    error names instead of ``--out PATH`` (a node's ``--report FILE``, in folder ``path``)."""
    said, fix = ((f"the default output folder {path}", " (give --out)") if default else
                 (said or f"--out {path}", ""))
    try:
        here = path.absolute()
    except FileNotFoundError:  # os.getcwd(): the working folder was removed from under us
        raise UserError(f"{said}: the working folder no longer exists (cd into one that does, "
                        "or give an absolute path)") from None
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise UserError(f"{said}: {here} is a file, so no folder can be made below it{fix}")
    if not os.access(here, os.W_OK | os.X_OK):
        raise UserError(f"{said}: {here} is not writable{fix}")
    probe = here / f"{PROBE_PREFIX}{os.getpid()}"
    try:  # access() says yes to root anywhere, and to /proc or a full inode table
        probe.mkdir()
    except OSError as exc:
        raise UserError(f"{said}: no folder can be made in {here}: "
                        f"{exc.strerror or exc}{fix}") from None
    probe.rmdir()
