"""How commands stop: SIGTERM and SIGHUP as Ctrl-C, wrap-ups a second signal cannot cut short,
and signals as a stop request for loops that must never be cut into (``StopRequest`` passes one
on to the nodes of this process).

SIGHUP (the terminal closed, an ssh session dropped) is taken as SIGTERM is: by default it
would end the process on the spot, with no report, no summary and its node processes left
running in their own sessions. ``hang_up_on_broken_pipe`` makes a stdout or stderr whose
reader went away (a harness that died) a SIGHUP too, so a node still finishes its files.

All only act in the main thread (a signal handler can only be set there); elsewhere they do
nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterator, Optional, Sequence

#: The signals that stop a command as Ctrl-C does (SIGINT itself included).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


#: The stop signals this process took while its command ran, first first (every handler here
#: notes them): an interrupted command exits with the shell's 128 + the first one's number.
taken: list[int] = []


def _note(signum: int) -> None:
    taken.append(signum)


def interrupted_status(signal_name: Optional[str] = None) -> int:
    """The exit status of a command a stop signal ended: 128 + its number, as a shell reports
    a process that signal killed (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP), so a script tells a
    user's abort from a failure (1). ``signal_name``: that signal (a node's, as it took it);
    else the first this process took, else SIGINT (a KeyboardInterrupt no handler here
    noted)."""
    if signal_name is not None:
        return 128 + signal.Signals[signal_name].value
    return 128 + (taken[0] if taken else signal.SIGINT.value)


def exit_status(status: str) -> int:
    """A ride's or replay's exit status from its summary's status: 0 completed, 128 + the
    signal for "interrupted" (``interrupted_status``), else 1 (failed). A ride that completed
    before a stop signal came (as its plot was drawn: ``report.plot_after``) is 128 + that
    signal too: the status a shell gives an interrupted command, whenever the signal came."""
    if status == "completed":
        return interrupted_status() if taken else 0
    return interrupted_status() if status == "interrupted" else 1


#: Set once the command's exit status is known (``done_with_signals``): nothing restores a
#: handler after that.
_done = False


def done_with_signals() -> None:
    """The process's command has ended and its exit status is known: the stop signals are
    ignored from here to the exit. Python restores the default actions as the interpreter
    shuts down, so a SIGTERM then killed the process (status -15 after it had printed its
    result), and a KeyboardInterrupt meanwhile printed a traceback. For the process's own
    entry only (``cli.main`` of the console script, not a call from a test)."""
    global _done
    if not _main_thread():
        return
    _done = True
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


#: The stop signals a node took before its loops could (``take_stop_signals_early``), passed
#: on by ``signals_request_stop``; None where this process does not take them early.
_early: Optional[list[str]] = None


def take_stop_signals_early() -> None:
    """The first thing a node process does, before its heavy imports (``python -m hil node``):
    Ctrl-C, SIGTERM and SIGHUP from here on are a stop request kept for its loops
    (``signals_request_stop`` passes it on), never a KeyboardInterrupt in the middle of an
    import. Then the signals its harness held back while starting it (``held_back``) come
    through, to be kept alike."""
    global _early
    _early = []

    def keep(signum: int, frame: Any) -> None:
        assert _early is not None
        _note(signum)
        _early.append(signal.Signals(signum).name)

    for sig in STOP_SIGNALS:
        signal.signal(sig, keep)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


@contextlib.contextmanager
def held_back() -> Iterator[None]:
    """The stop signals blocked in this thread meanwhile (a signal that comes is delivered
    after): a process started here inherits the block, so a signal sent to it before it can
    take one waits until it can (``take_stop_signals_early``)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


@contextlib.contextmanager
def _handled(signals: Sequence[int], handler: Any) -> Iterator[None]:
    """``handler`` (a function, SIG_IGN) takes ``signals`` in the block; the previous handlers
    come back after, whatever it raised, unless the command is done (``done_with_signals``)."""
    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        if not _done:
            for sig, old in previous.items():
                signal.signal(sig, old)


def raise_interrupt(signum: int, frame: Any) -> None:
    """A stop signal's handler that stops the command as Ctrl-C does (KeyboardInterrupt),
    noting which signal it was for the exit status."""
    _note(signum)
    raise KeyboardInterrupt


#: The stop signals the command takes (``terminate_as_interrupt``), for ``stop_raises``.
_command_takes: Optional[Sequence[int]] = None


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM (a CI runner's timeout, ``kill``) and SIGHUP (the terminal closed) stop a
    command as Ctrl-C does: runs and replays close their files and write their summary. The
    previous handlers come back after. A node that takes them early keeps taking them as a
    stop request (``take_stop_signals_early``)."""
    if not _main_thread() or _early is not None:
        yield
        return

    # Ctrl-C too, where Python's own handler takes it (not where it is ignored: a background
    # job of a script), so the exit status can say which signal it was.
    global _command_takes
    takes = [sig for sig in STOP_SIGNALS
             if sig != signal.SIGINT or signal.getsignal(sig) is signal.default_int_handler]
    _command_takes = takes
    try:
        with _handled(takes, raise_interrupt):
            yield
    finally:
        _command_takes = None


@contextlib.contextmanager
def stop_raises() -> Iterator[None]:
    """The stop signals the command takes raise KeyboardInterrupt in the block (noted for the
    exit status), whatever took them around it (a wrap-up's ``no_interrupts``, a ride's stop
    request): for work that a signal may cut short and the caller then says so, such as a
    plot drawn once the recordings are whole. A Ctrl-C the process ignores stays ignored (a
    background job of a script). The previous handlers come back after."""
    if not _main_thread() or _early is not None:
        yield
        return
    takes = _command_takes
    if takes is None:  # not under a command's terminate_as_interrupt (a test's own call)
        takes = [sig for sig in STOP_SIGNALS
                 if sig != signal.SIGINT or signal.getsignal(sig) is not signal.SIG_IGN]
    with _handled(takes, raise_interrupt):
        yield


@contextlib.contextmanager
def no_interrupts() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP ignored for a wrap-up (closing files, writing a summary or report)
    that a second signal must not cut short; the previous handlers come back after."""
    if not _main_thread():
        yield
        return
    with _handled(STOP_SIGNALS, signal.SIG_IGN):
        yield


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """The stop signals that come in the block taken after it, as the handlers before it take
    them (Ctrl-C's KeyboardInterrupt then): for a short write into a library that must not be
    cut half-way (tqdm creating its lock on its first ``write``: a KeyboardInterrupt there
    left it without one, and its own clean-up raised AttributeError in place of the stop),
    while the signal still stops the command. Python runs a handler in the main thread
    whichever thread the kernel gave the signal, so a handler swapped here catches it."""
    if not _main_thread():
        yield
        return
    came: list[int] = []

    def keep(signum: int, frame: Any) -> None:
        came.append(signum)

    previous = {int(sig): signal.signal(sig, keep) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        if came:  # the first, as it would have been taken
            take_as_before(came[0])


def take_as_before(signum: int) -> None:
    """A stop signal that came while something else took it, taken now as this process's
    handler for it takes it: Python's Ctrl-C handler raises KeyboardInterrupt, a signal left
    to its default action ends the process, an ignored one does nothing."""
    __tracebackhide__ = True  # pytest: the KeyboardInterrupt is shown at its caller's line
    handler = signal.getsignal(signum)
    if callable(handler):
        handler(signum, None)
    elif handler == signal.SIG_DFL:
        os.kill(os.getpid(), signum)


@contextlib.contextmanager
def signals_request_stop(request: Callable[[str], None]) -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP call ``request(signal name)`` instead of raising KeyboardInterrupt,
    for a loop that checks a stop flag every so often (a node: every bus wait is at most half a
    second). Nothing is raised, so no signal can land between the loop's end and its wrap-up
    and cut that short; a signal during the wrap-up only asks again. This also takes Ctrl-C
    back where a parent started the process with it ignored. The signals a node took before
    (``take_stop_signals_early``) are requested first. The previous handlers come back
    after."""
    if not _main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        _note(signum)
        request(signal.Signals(signum).name)

    with _handled(STOP_SIGNALS, handler):
        while _early:  # what came before, as a node started
            request(_early.pop(0))
        yield


class StopRequest:
    """The ``request`` for ``signals_request_stop`` where the nodes run in this process (SIL,
    the ``virtual`` interface): each signal sets the ``stop_requested`` flag of every node it
    was told about, so their loops end between two steps and the caller still writes their
    reports. A node told after a request is stopped at once. True once a signal asked."""

    def __init__(self) -> None:
        self.signals: list[str] = []
        self.first_at: Optional[float] = None  # time.monotonic() of the first request
        self._nodes: list[Any] = []

    def __call__(self, signal_name: str) -> None:
        self.signals.append(signal_name)
        if self.first_at is None:
            self.first_at = time.monotonic()
        for node in self._nodes:
            node.stop_requested = True

    def tell(self, *nodes: Any) -> None:
        self._nodes.extend(nodes)
        for node in nodes:
            if self.signals:
                node.stop_requested = True

    def __bool__(self) -> bool:
        return bool(self.signals)


class _HangUpOnBrokenPipe:
    """A text stream (stdout, stderr) that takes its reader going away as a hangup: the first
    write or flush that finds the pipe broken points the stream at /dev/null (nothing else then
    fails on it, exit included) and, where a handler listens for SIGHUP, sends this process
    one, so the command winds down as on a closed terminal."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.broken = False

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._hang_up()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._hang_up()

    def _hang_up(self) -> None:
        if self.broken:
            return
        self.broken = True
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, self._stream.fileno())
        finally:
            os.close(devnull)
        with contextlib.suppress(BrokenPipeError):
            self._stream.flush()  # what it still held, into /dev/null
        if callable(signal.getsignal(signal.SIGHUP)):
            os.kill(os.getpid(), signal.SIGHUP)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def parent_gone(parent_pid: int) -> bool:
    """True once this process's parent is no longer ``parent_pid`` (it died, and this process
    was handed to init): what a child in its own session, or one that reads a pipe its parent's
    death never closes, has to go by."""
    return os.getppid() != parent_pid


#: How often ``end_with_parent``'s watcher looks at the parent pid.
PARENT_CHECK_S = 0.5


def end_with_parent(parent_pid: int) -> None:
    """For a process-pool worker's initializer (``quiet_worker``: ``sweep.run_cases``,
    ``reproduce``'s figure writer): a daemon thread that ends this process within half a
    second of ``parent_pid`` dying. A SIGKILLed parent runs no clean-up, and its spawned
    workers wait on their call queue's pipe for ever (each holds that pipe's write end too, so
    it never closes); once they are gone multiprocessing's resource tracker sees its own pipe
    close and ends as well."""

    def watch() -> None:
        while not parent_gone(parent_pid):
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def start_resource_tracker() -> Any:
    """Start multiprocessing's resource tracker (if it is not running) with SIGHUP blocked, and
    return the signal mask as it was, SIGHUP still blocked: the caller restores it once its
    workers are spawned. The tracker ignores Ctrl-C and SIGTERM but not SIGHUP, which a closing
    terminal sends the whole process group: started with it blocked (the mask is inherited
    across exec, and the tracker unblocks only SIGINT and SIGTERM), a hangup never reaches it
    (one killed mid-pool was relaunched with a warning and a KeyError traceback per lock). It
    unblocks SIGINT and SIGTERM after starting, so it is started before the caller blocks them.

    The tracker is started with its own warnings about what it cleans up silenced
    (``TRACKER_QUIET``, passed as ``-W``, which it takes from this process's ``sys.warnoptions``):
    it only has any when this process was killed outright (SIGKILL: no clean-up ran), and it
    then printed ``resource_tracker: There appear to be N leaked semaphore objects to clean up
    at shutdown`` after the death, on the terminal of a user who already knew; it still cleans
    them up."""
    from multiprocessing import resource_tracker

    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGHUP})
    sys.warnoptions.append(TRACKER_QUIET)
    try:
        resource_tracker.ensure_running()
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        raise
    finally:
        sys.warnoptions.remove(TRACKER_QUIET)
    return held


#: The ``-W`` option the resource tracker is started with: its UserWarnings (``resource_tracker:
#: ...``) ignored, in its own module only.
TRACKER_QUIET = "ignore:resource_tracker:UserWarning:multiprocessing.resource_tracker"


#: The stop signals a process-pool worker ignores (``quiet_worker``): the parent takes Ctrl-C and
#: SIGHUP, which reach the whole process group, and stops its workers itself.
WORKER_IGNORES = frozenset({signal.SIGINT, signal.SIGHUP})


@contextlib.contextmanager
def spawning_workers() -> Iterator[None]:
    """Around creating a process pool and submitting to it (its workers are spawned there):
    multiprocessing's resource tracker is started first, with SIGHUP blocked for good
    (``start_resource_tracker``), and the workers are spawned with Ctrl-C and SIGHUP blocked,
    as the signal mask is inherited across exec, until their initializer (``quiet_worker``)
    ignores them: one that came to a worker still starting printed a KeyboardInterrupt
    traceback, or ended it. One that reaches this process meanwhile waits until the mask is
    restored, and is taken then."""
    held = start_resource_tracker()
    try:
        signal.pthread_sigmask(signal.SIG_BLOCK, WORKER_IGNORES)
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def quiet_worker(parent_pid: int) -> None:
    """A process-pool worker's initializer, for a pool spawned in ``spawning_workers``: Ctrl-C
    and SIGHUP ignored from here on (one that came meanwhile, pending, is dropped with them),
    and the worker ends with its parent, one SIGKILLed included (``end_with_parent``)."""
    end_with_parent(parent_pid)
    for sig in WORKER_IGNORES:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, WORKER_IGNORES)


def hang_up_on_broken_pipe() -> None:
    """stdout and stderr as ``_HangUpOnBrokenPipe``: for a node, whose stdout (READY, PROGRESS)
    and stderr are pipes to the harness that started it. If that harness dies, the node takes
    it as SIGHUP (a stop request: it closes its files and writes its report) instead of failing
    on a broken pipe mid-ride."""
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is not None and not isinstance(stream, _HangUpOnBrokenPipe):
            setattr(sys, name, _HangUpOnBrokenPipe(stream))
