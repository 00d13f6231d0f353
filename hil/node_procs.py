"""The node processes of a run or a replay: start them, wait until they are ready, stop them
in order, and say how each one ended.

Each node is ``python -m hil node ROLE ...`` in its own session (a Ctrl-C reaches the harness
alone, which then stops the nodes itself). Its stdout lines (READY, PROGRESS) go to one queue;
its stderr is read as it comes, so a chatty node can never block on a full pipe, and the last
lines are kept for the error message and the summary.

Stopping asks first and insists after: SIGINT (the node closes its files and writes its
report), then SIGTERM, then SIGUSR1 (the node prints every thread's stack to stderr, kept in
``exits()``) and SIGKILL. A node that had to be killed is named with its stack in the summary.
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Optional

from .interrupts import held_back, no_interrupts
from .loops import HARNESS_PID_ENV

READY = "READY"
#: Seconds a node gets after SIGINT, then after SIGTERM, before it is killed. Nodes write their
#: report within a tenth of a second; the rest is room for a machine that is busy.
STOP_GRACE_S = (10.0, 5.0)
STDERR_LINES_KEPT = 40


class NodeInterrupted(RuntimeError):
    """A node stopped by a signal of its own (Ctrl-C or SIGTERM to it, not to the run)."""


class NodesNotStarted(OSError):
    """A node process could not be started (an executable that cannot be run, no memory for a
    fork): nothing was ridden or replayed, so the run or replay leaves no output
    (``harness.run_hil``, ``replay.replay`` clear their folder; the CLI's error line names the
    cause)."""


def _own_packages_first() -> dict[str, str]:
    """PYTHONPATH for a node, so that it imports this process's packages: where they came
    from the folder that ``python -m`` (or ``-c``) put first on sys.path, the working folder
    of a source tree, that folder goes first (-P keeps it off a node's path, which then found
    an installed copy, or none); nothing otherwise."""
    root = Path(__file__).resolve().parents[1]  # the folder holding hil/ and its siblings
    if sys.flags.safe_path or not sys.path or Path(sys.path[0] or ".").resolve() != root:
        return {}
    return {"PYTHONPATH": os.pathsep.join(p for p in (str(root), os.environ.get("PYTHONPATH"))
                                          if p)}


class NodeProcesses:
    def __init__(self, grace_s: tuple[float, float] = STOP_GRACE_S) -> None:
        self.grace_s = grace_s
        self.procs: dict[str, subprocess.Popen[str]] = {}
        #: (role, line) from every node's stdout; (role, "") once that node's stdout ends.
        self.lines: "queue.Queue[tuple[str, str]]" = queue.Queue()
        self._stderr: dict[str, collections.deque[str]] = {}
        self._readers: dict[str, threading.Thread] = {}
        self._stopped_by: dict[str, str] = {}
        self._stderr_lock = threading.Lock()
        self._reports: dict[str, Path] = {}  # each spawned node's --report

    def spawn(self, role: str, args: list[str]) -> subprocess.Popen[str]:
        """``regen-hil node ROLE ARGS...`` as a child process."""
        # -P: the working directory is not put on sys.path, so a folder there named like one
        # of the project's packages (dbc/, plant/) cannot stand in for it.
        proc = self.start(role, [sys.executable, "-P", "-m", "hil", "node", role, *args],
                          held=True, env=_own_packages_first())
        if "--report" in args:
            self._reports[role] = Path(args[args.index("--report") + 1])
        return proc

    def start(self, role: str, cmd: list[str], held: bool = False,
              env: Optional[dict[str, str]] = None) -> subprocess.Popen[str]:
        """Any command as the node ``role`` (``spawn`` is the usual way); ``held``: a node that
        unblocks the stop signals itself, once it can take them; ``env``: variables set on top
        of this process's. NodesNotStarted where it cannot be started."""
        # Text that is not UTF-8 (a C driver's message) must not stop a reader: a pipe nobody
        # drains would block the node.
        # Its own session (a Ctrl-C reaches it through the harness, in order), so it learns
        # of a harness that died by its parent pid (loops.harness_gone).
        env = {**os.environ, **(env or {}), HARNESS_PID_ENV: str(os.getpid())}
        # A node starts with the stop signals blocked: one sent before it can take it as a stop
        # request waits until it can (interrupts.take_stop_signals_early), rather than end it
        # with a KeyboardInterrupt traceback from whatever it was importing.
        with held_back() if held else contextlib.nullcontext():
            try:
                proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        encoding="utf-8", errors="replace", bufsize=1,
                                        start_new_session=True, env=env)
            except OSError as exc:
                raise NodesNotStarted(exc.errno, f"cannot start a node process: "
                                      f"{exc.strerror or exc}", exc.filename) from exc
            self.procs[role] = proc
        self._stderr[role] = collections.deque(maxlen=STDERR_LINES_KEPT)
        threading.Thread(target=self._read_stdout, args=(role, proc), daemon=True).start()
        reader = threading.Thread(target=self._read_stderr, args=(role, proc), daemon=True)
        reader.start()
        self._readers[role] = reader
        return proc

    def _read_stdout(self, role: str, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.lines.put((role, line.rstrip("\n")))
        self.lines.put((role, ""))

    def _read_stderr(self, role: str, proc: subprocess.Popen[str]) -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            with self._stderr_lock:
                self._stderr[role].append(line.rstrip("\n"))

    def await_ready(self, limit_s: float = 60.0) -> None:
        """Until every node has printed its READY line; RuntimeError if one exits first or
        ``limit_s`` passes. Lines other than READY stay unread."""
        ready: set[str] = set()
        deadline = time.monotonic() + limit_s
        while ready != set(self.procs):
            try:
                role, line = self.lines.get(timeout=max(0.1, deadline - time.monotonic()))
            except queue.Empty:
                raise RuntimeError(f"the nodes did not become ready within {limit_s:g} s") from None
            if line.startswith(READY):
                ready.add(role)
            elif line == "":  # its stdout ended: it is exiting (give it a moment to)
                try:
                    self.procs[role].wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    continue
                raise RuntimeError(f"{role} node exited early: {self.last_error(role)}")
            elif time.monotonic() > deadline:
                raise RuntimeError(f"the nodes did not become ready within {limit_s:g} s")

    def stop(self, then: Optional[Callable[[], None]] = None) -> None:
        """Ask each running node to stop as on Ctrl-C (it then writes its files), then insist:
        SIGTERM to those still running ``grace_s[0]`` later, a stack dump and SIGKILL
        ``grace_s[1]`` after that. The deadlines are shared, so a stuck node does not delay
        another's; a second Ctrl-C meanwhile does not cut this short (a node would be left).
        ``then`` is called once the first request is sent (the harness's HIL_CTRL STOP)."""
        with no_interrupts():
            self._signal_running(signal.SIGINT)
            if then is not None:
                then()
            if self._still_running_after(self.grace_s[0]):
                self._signal_running(signal.SIGTERM)
                if self._still_running_after(self.grace_s[1]):
                    self._signal_running(signal.SIGUSR1)  # its stack to stderr, for exits()
                    self._still_running_after(1.0)
                    self._signal_running(signal.SIGKILL)
                    self._still_running_after(5.0)

    def _signal_running(self, sig: signal.Signals) -> None:
        for role, proc in self.procs.items():
            if proc.poll() is None:
                self._signal(role, sig)

    def _still_running_after(self, timeout_s: float) -> bool:
        """Wait until every node has exited or ``timeout_s`` has passed; whether one runs."""
        deadline = time.monotonic() + timeout_s
        for proc in self.procs.values():
            if not _wait(proc, max(0.0, deadline - time.monotonic())):
                return True
        return False

    def _signal(self, role: str, sig: signal.Signals) -> None:
        self.procs[role].send_signal(sig)
        self._stopped_by[role] = sig.name

    def check(self, role: str, report_dir: Path, when: str = "") -> None:
        """Raise ``ended`` at once where the node ``role`` has exited meanwhile: what a loop
        that waits for that node's frames calls every so often (the harness's ride, replay's
        link loop), so a node that died (SIGKILL, the OOM killer) is named then, not by a
        link timeout 10 s later."""
        if self.procs[role].poll() is not None:
            raise self.ended(role, report_dir, when)

    def ended(self, role: str, report_dir: Path, when: str = "") -> RuntimeError:
        """Why the node ``role`` exited non-zero: interrupted where its report (``role``.json
        in ``report_dir``) says so and it exited as a node a signal stopped does (a signal to
        it alone), else failed, with its error line (``last_error``)."""
        try:
            status = json.loads((report_dir / f"{role}.json").read_text()).get("status")
        except (OSError, ValueError, AttributeError):
            status = None
        if status == "interrupted" and (self.procs[role].returncode or 0) > 0:
            return NodeInterrupted(f"the {role} node was interrupted{when} (a signal to it)")
        return RuntimeError(f"{role} node failed{when}: {self.last_error(role)}")

    def stderr_lines(self, role: str) -> list[str]:
        """The last lines the node wrote to stderr (all of them once it has exited)."""
        if self.procs[role].poll() is not None:
            self._readers[role].join(timeout=2.0)
        with self._stderr_lock:
            return list(self._stderr[role])

    def last_error(self, role: str) -> str:
        """The line that says why the node failed: the signal that killed it, else a
        traceback's exception line, else the CLI's own error line, else the last line of
        stderr, else its exit status."""
        code = self.procs[role].returncode
        if code is not None and code < 0:
            return f"killed by {_signal_name(-code)}"
        lines = [line.rstrip() for line in self.stderr_lines(role) if line.strip()]
        tracebacks = [i for i, line in enumerate(lines) if line.startswith("Traceback (")]
        if tracebacks:
            after = [line for line in lines[tracebacks[-1] + 1:] if not line[0].isspace()]
            if after:
                return after[0]
        own = [line for line in lines if line.startswith("regen-hil: ")]
        if own:
            return own[-1]
        return lines[-1].strip() if lines else f"exit status {code}"

    def drop_killed_claims(self) -> None:
        """Remove the claim on its report (``node_report``) that a node killed outright (SIGKILL,
        the OOM killer) left: only the node held it, in the harness's own folder."""
        from .recorder import temp_path

        for role, report in self._reports.items():
            if self.procs[role].poll() is not None:
                temp_path(report).unlink(missing_ok=True)

    def exits(self) -> dict[str, dict[str, Any]]:
        """How each node ended: pid, exit status, the last signal the harness sent it (None
        when it stopped on HIL_CTRL STOP or by itself) and, if it did not exit with 0 and wrote
        to stderr, the end of that."""
        out: dict[str, dict[str, Any]] = {}
        for role, proc in self.procs.items():
            code: Optional[int] = proc.poll()
            entry: dict[str, Any] = {"pid": proc.pid, "exit_status": code,
                                     "stopped_by": self._stopped_by.get(role)}
            tail = self.stderr_lines(role)[-20:] if code not in (None, 0) else []
            if tail:
                entry["stderr_tail"] = tail
            out[role] = entry
        return out


def _wait(proc: subprocess.Popen[str], timeout_s: float) -> bool:
    try:
        proc.wait(timeout=timeout_s)
        return True
    except subprocess.TimeoutExpired:
        return False


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"
