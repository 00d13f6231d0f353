"""A node's ``--report FILE``: claimed as the node starts, written as it ends.

Two nodes given one ``--report`` (a firmware and a plant, or two of one role on different
channels) each found no such file as they started, both rode, and the second to end replaced
the first's report: one ride's counters lost without a word. So a node claims its report before
it rides, as a plant takes its signals.csv: it creates the report's temporary file
(``FILE.tmp``, the name ``recorder.write_json`` writes it under) exclusively, ``O_EXCL``, which
only one process can do, with its pid in it (``pid N``, as an output folder's marker). The
second node is refused there, before it writes anything. At the end ``write_json`` writes the
report into that file and renames it to FILE (atomic: no reader, crash or full disk ever leaves
half a report, and a failed write removes the temporary); a node that ends without writing it
(a failure before its end) removes its claim (``ReportClaim.release``). One killed outright leaves
its ``FILE.tmp``: the next node given FILE says so (its pid no longer runs)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import UserError
from .outdir import NO_PID, marker_writer
from .recorder import temp_path, write_json


def report_exists(report: Path) -> UserError:
    """The refusal of a ``--report`` that is there already (a previous ride's)."""
    return UserError(f"--report {report}: exists (a previous ride's report?); choose another "
                     "--report or remove it")


class ReportClaim:
    """This node's claim on its ``--report``, taken as it is made (``claim_report``); ``write``
    writes the report, and leaving it as a context (or ``release``) removes the claim where
    the report was not written."""

    def __init__(self, report: Path) -> None:
        claim_report(report)
        self.report = report
        self.held = True

    def write(self, data: Any) -> None:
        """The report, written into the claim and renamed to ``--report`` (``write_json``,
        which removes the claim where the write fails)."""
        self.held = False
        write_json(self.report, data)

    def release(self) -> None:
        if self.held:
            self.held = False
            temp_path(self.report).unlink(missing_ok=True)

    def __enter__(self) -> "ReportClaim":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim_report(report: Path) -> None:
    """Claim ``report`` for this node (its folder exists): UserError where another node holds
    it, one killed outright left its claim, or the report exists (written meanwhile by a node
    that has ended: it was looked for before this claim)."""
    claim = temp_path(report)
    for _ in range(10):  # each pass claims, refuses, or finds a holder that ended meanwhile
        try:
            fd = os.open(claim, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            break
        except FileExistsError:
            holder = marker_writer(claim)
            if holder is None:  # its node ended (and removed it) as it was read: try again
                continue
            text, alive, _ = holder
            if alive:
                raise UserError(f"--report {report}: another node is writing it ({text}, "
                                f"{claim.name} its claim); give each node its own --report"
                                ) from None
            who = f"its {text} no longer runs" if text != NO_PID else NO_PID
            raise UserError(f"--report {report}: {claim} is the claim of a node killed before "
                            f"it wrote this report ({who}); remove it or choose another "
                            "--report") from None
        except OSError as exc:
            raise UserError(f"--report {report}: cannot claim it ({claim}: "
                            f"{exc.strerror or exc})") from None
    else:
        raise UserError(f"--report {report}: its claim {claim.name} keeps changing (other "
                        "nodes claiming it); try again")
    try:
        os.write(fd, f"pid {os.getpid()}\n".encode())
    except OSError as exc:  # a full disk: no claim left behind
        os.close(fd)
        claim.unlink(missing_ok=True)
        raise UserError(f"--report {report}: cannot claim it ({claim}: "
                        f"{exc.strerror or exc})") from None
    os.close(fd)
    if report.exists() or report.is_symlink():  # written after it was looked for
        claim.unlink(missing_ok=True)
        raise report_exists(report)
