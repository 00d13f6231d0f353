"""How commands stop: SIGTERM as Ctrl-C, wrap-ups a second signal cannot cut short, and
signals as a stop request for loops that must never be cut into (``StopRequest`` passes one
on to the nodes of this process).

All only act in the main thread (a signal handler can only be set there); elsewhere they do
nothing.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from typing import Any, Callable, Iterator, Optional


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM (a CI runner's timeout, ``kill``) stops a command as Ctrl-C does: runs and
    replays close their files and write their summary. The previous handler comes back after."""
    if not _main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def no_interrupts() -> Iterator[None]:
    """Ctrl-C and SIGTERM ignored for a wrap-up (closing files, writing a summary or report)
    that a second signal must not cut short; the previous handlers come back after."""
    if not _main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def signals_request_stop(request: Callable[[str], None]) -> Iterator[None]:
    """Ctrl-C and SIGTERM call ``request(signal name)`` instead of raising KeyboardInterrupt,
    for a loop that checks a stop flag every so often (a node: every bus wait is at most half a
    second). Nothing is raised, so no signal can land between the loop's end and its wrap-up
    and cut that short; a signal during the wrap-up only asks again. This also takes Ctrl-C
    back where a parent started the process with it ignored. The previous handlers come back
    after."""
    if not _main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        request(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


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
