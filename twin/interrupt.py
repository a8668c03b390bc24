"""Clean stops: SIGINT and SIGTERM end the work like a fault named ``interrupted``,
and no wait is unbounded.

:func:`installed` replaces Python's default handlers (which raise KeyboardInterrupt
anywhere, or end the process without a word) by one that records the signal.
The control callback checks it every tick and trips the run, so the motors are
zeroed and the data so far kept; loops over runs and experiments stop after the
current one; the command line writes its outputs and exits with 128 + the
signal number. A second signal ends the process at once.

Code that checks nothing (a user's controller that sleeps or loops, at import
or in a tick) is stopped by a deadline: ``GRACE_S`` after the first signal,
:class:`Stopped` is raised in the main thread wherever it is, unless outputs
are being written (:func:`shielded`) or the signal was seen already
(:func:`received`: the code that asked stops by itself). The same SIGALRM watchdog, ticking every
``WATCHDOG_PERIOD_S``, asks the probes of running simulations (:func:`watching`)
whether their tick is stuck: no per-tick cost, one timer per run.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType

__all__ = ["DEFAULT_TICK_TIMEOUT_S", "EXIT_CODES", "GRACE_S", "WATCHDOG_PERIOD_S",
           "ControllerTimeout", "Interrupted", "Stopped", "installed", "received", "reset",
           "shielded", "signal_name", "stall_probe", "tick_timeout", "tick_timeout_s",
           "watching"]

EXIT_CODES = {int(signal.SIGINT): 130, int(signal.SIGTERM): 143}
"""Exit code of a command stopped by each signal (128 + its number)."""
RECEIVED: list[int] = []
"""The signals received since :func:`install` (the runner reads this list each tick)."""
GRACE_S = 0.75
"""How long after the first signal code that checks none is left running, s."""
WATCHDOG_PERIOD_S = 0.2
"""Period of the SIGALRM watchdog while a deadline or a probe is armed, s."""
DEFAULT_TICK_TIMEOUT_S = 5.0
"""Longest wall time one control tick (a controller's update or reset) may take, s."""

Probe = Callable[[float], None]
"""Called with time.monotonic() from the watchdog; raises to stop what it watches."""

_PROBES: list[Probe] = []
_STATE = {"deadline": None, "shield": 0}  # deadline: monotonic s, or None
_TICK_TIMEOUT: contextvars.ContextVar[float | None] = contextvars.ContextVar(
    "tick_timeout", default=DEFAULT_TICK_TIMEOUT_S)


class Interrupted(Exception):  # noqa: N818 (it is what happened, not an error)
    """Raised where work stops between steps; ``partial`` holds what was finished."""

    def __init__(self, signum: int, partial: object = None) -> None:
        super().__init__(f"interrupted by {signal_name(signum)}")
        self.signum = signum
        self.partial = partial


class Stopped(BaseException):
    """Raised by the deadline in code that did not stop within ``GRACE_S`` of a signal.

    A BaseException, so a user's ``except Exception`` does not swallow it; the
    runner turns it into the fault ``interrupted``.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by {signal_name(signum)}")
        self.signum = signum


def signal_name(signum: int) -> str:
    """SIGINT, SIGTERM, ..."""
    return signal.Signals(signum).name


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _rearm() -> None:
    """A periodic SIGALRM while anything needs watching; none otherwise."""
    needed = _STATE["deadline"] is not None or bool(_PROBES)
    period = WATCHDOG_PERIOD_S if needed else 0.0
    signal.setitimer(signal.ITIMER_REAL, period, period)


def _alarm(signum: int, frame: FrameType | None) -> None:
    now = time.monotonic()
    deadline = _STATE["deadline"]
    if deadline is None and not _PROBES:
        _rearm()  # the deadline was acknowledged meanwhile: nothing left to watch
    if deadline is not None and now >= deadline:
        _STATE["deadline"] = None
        _rearm()
        if not _STATE["shield"] and RECEIVED:
            raise Stopped(RECEIVED[0])
    for probe in list(_PROBES):
        probe(now)


def _handle(signum: int, frame: FrameType | None) -> None:
    if RECEIVED:  # the second one: stop now, as the default handler would
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    RECEIVED.append(signum)
    if signal.getsignal(signal.SIGALRM) is _alarm:
        _STATE["deadline"] = time.monotonic() + GRACE_S
        _rearm()


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """Records SIGINT and SIGTERM instead of acting on them, for the ``with`` block,
    and arms the deadline that stops code which checks no signal.

    In a thread other than the main one (signals reach only the main thread)
    nothing is changed.
    """
    if not _in_main_thread():
        yield
        return
    previous = {signum: signal.signal(signum, _handle) for signum in EXIT_CODES}
    previous[int(signal.SIGALRM)] = signal.signal(signal.SIGALRM, _alarm)
    try:
        yield
    finally:
        _STATE["deadline"] = None
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextlib.contextmanager
def shielded() -> Iterator[None]:
    """Outputs being written: the deadline does not cut them (they are finished work)."""
    _STATE["shield"] += 1
    try:
        yield
    finally:
        _STATE["shield"] -= 1


@contextlib.contextmanager
def watching(probe: Probe) -> Iterator[bool]:
    """Calls ``probe`` every ``WATCHDOG_PERIOD_S`` during the block; yields whether it can.

    Only in the main thread under :func:`installed`, or where SIGALRM has its
    default action (a library user's script): elsewhere nothing is watched.
    """
    current = signal.getsignal(signal.SIGALRM) if _in_main_thread() else None
    own = current is _alarm
    if not (own or current == signal.SIG_DFL):
        yield False
        return
    if not own:
        signal.signal(signal.SIGALRM, _alarm)
    _PROBES.append(probe)
    _rearm()
    try:
        yield True
    finally:
        _PROBES.remove(probe)
        _rearm()
        if not own:
            signal.signal(signal.SIGALRM, signal.SIG_DFL)


class ControllerTimeout(BaseException):
    """Raised by the watchdog into a controller call that takes longer than the limit (a
    BaseException: no ``except Exception`` in the controller's code swallows it)."""


def stall_probe(counter: list[int], limit: float, describe: Callable[[int], str],
                from_start: bool = True) -> Probe:
    """A watchdog probe: :class:`ControllerTimeout` when ``counter[0]`` (calls or ticks
    done, advanced by the watched code) stays put more than ``limit`` s of wall time;
    ``describe(counter[0])`` says what is stuck. No cost to the watched code.

    ``from_start`` False: while ``counter[0]`` is 0 nothing of the controller has
    started (a counter advanced as each call begins), so the setup before its first
    call (python-control's import, a linear model) is not the controller's time."""
    seen = [-1, time.monotonic(), time.monotonic()]  # count, since, last call

    def probe(now: float) -> None:
        if now - seen[2] > 4 * WATCHDOG_PERIOD_S or (not from_start and counter[0] == 0):
            seen[1] = now  # starved or stopped, or not the controller's time yet
        seen[2] = now
        if counter[0] != seen[0]:
            seen[0], seen[1] = counter[0], now
        elif now - seen[1] > limit:
            raise ControllerTimeout(f"{describe(counter[0])} took more than {limit:g} s "
                                    "(--tick-timeout)")

    return probe


def tick_timeout_s() -> float | None:
    """The tick limit in force (``--tick-timeout``), s; None: unbounded."""
    return _TICK_TIMEOUT.get()


@contextlib.contextmanager
def tick_timeout(seconds: float | None) -> Iterator[None]:
    """Sets the tick limit of every simulation in the block, s (None: unbounded)."""
    token = _TICK_TIMEOUT.set(seconds)
    try:
        yield
    finally:
        _TICK_TIMEOUT.reset(token)


def received() -> int | None:
    """The first signal received, or None.

    Asking is acknowledging: code that checks the signal stops by itself, so the
    deadline is called off (what follows is the writing of the finished work).
    """
    if not RECEIVED:
        return None
    _STATE["deadline"] = None
    return RECEIVED[0]


def reset() -> None:
    """Forgets received signals (tests, or a new command in the same process)."""
    RECEIVED.clear()
    _STATE["deadline"] = None
