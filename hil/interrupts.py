"""How commands stop: SIGTERM as Ctrl-C, and wrap-ups a second signal cannot cut short.

Both only act in the main thread (a signal handler can only be set there); elsewhere they do
nothing.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Any, Iterator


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
