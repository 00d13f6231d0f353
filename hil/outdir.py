"""Where a command writes: ``--out DIR`` (new or empty) or ``runs/<name>-<timestamp>/``,
checked before anything runs so that bad input leaves no output behind."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Optional

from .errors import UserError


def choose_out_dir(given: Optional[Path], scenario_name: str) -> Path:
    """The output folder to write (not yet created): ``given`` if it is new or empty, else
    ``runs/<name>-<timestamp>``; checked that it can be created there."""
    if given is not None:
        if given.is_symlink() and not given.exists():
            raise UserError(f"--out {given}: a link to nothing ({os.readlink(given)})")
        if given.exists() and not given.is_dir():
            raise UserError(f"--out {given}: exists and is a file; choose a folder")
        if given.is_dir() and any(given.iterdir()):
            raise UserError(f"output folder {given} exists and is not empty; choose another --out")
        check_can_create(given)
        return given
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path("runs") / f"{scenario_name}-{stamp}"
    n = 1
    while path.exists():
        n += 1
        path = Path("runs") / f"{scenario_name}-{stamp}-{n}"
    check_can_create(path)
    return path


def check_can_create(path: Path) -> None:
    """A one-line error, before anything runs, where ``path`` cannot be made a folder: its
    nearest existing ancestor is a file or cannot be written."""
    here = path.absolute()
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise UserError(f"--out {path}: {here} is a file, so no folder can be made below it")
    if not os.access(here, os.W_OK | os.X_OK):
        raise UserError(f"--out {path}: {here} is not writable")
    probe = here / f".regen-hil-probe-{os.getpid()}"
    try:  # access() says yes to root anywhere, and to /proc or a full inode table
        probe.mkdir()
    except OSError as exc:
        raise UserError(f"--out {path}: no folder can be made in {here}: "
                        f"{exc.strerror or exc}") from None
    probe.rmdir()
