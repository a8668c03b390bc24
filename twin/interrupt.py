"""Clean stops: SIGINT and SIGTERM end the work like a fault named ``interrupted``.

:func:`installed` replaces Python's default handlers (which raise KeyboardInterrupt
anywhere, or end the process without a word) by one that only records the
signal. The control callback checks it every tick and trips the run, so the
motors are zeroed and the data so far kept; loops over runs and experiments stop
after the current one; the command line writes its outputs and exits with
128 + the signal number. A second signal ends the process at once.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

__all__ = ["EXIT_CODES", "Interrupted", "installed", "received", "reset", "signal_name"]

EXIT_CODES = {int(signal.SIGINT): 130, int(signal.SIGTERM): 143}
"""Exit code of a command stopped by each signal (128 + its number)."""
RECEIVED: list[int] = []
"""The signals received since :func:`install` (the runner reads this list each tick)."""


class Interrupted(Exception):  # noqa: N818 (it is what happened, not an error)
    """Raised where work stops between steps; ``partial`` holds what was finished."""

    def __init__(self, signum: int, partial: object = None) -> None:
        super().__init__(f"interrupted by {signal_name(signum)}")
        self.signum = signum
        self.partial = partial


def signal_name(signum: int) -> str:
    """SIGINT, SIGTERM, ..."""
    return signal.Signals(signum).name


def _handle(signum: int, frame: FrameType | None) -> None:
    if RECEIVED:  # the second one: stop now, as the default handler would
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    RECEIVED.append(signum)


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """Records SIGINT and SIGTERM instead of acting on them, for the ``with`` block.

    In a thread other than the main one (signals reach only the main thread)
    nothing is changed.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.signal(signum, _handle) for signum in EXIT_CODES}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def received() -> int | None:
    """The first signal received, or None."""
    return RECEIVED[0] if RECEIVED else None


def reset() -> None:
    """Forgets received signals (tests, or a new command in the same process)."""
    RECEIVED.clear()
