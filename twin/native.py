"""Native callbacks MuJoCo calls without Python: compiled with numba, cached on disk.

MuJoCo's Python bindings install a default ``mjcb_time`` (a clock read) with
every ``MjData``, so the profiler's timers run at every stage of every step:
about 2.5 us of a 25 us RK4 step of the twin. ``set_mjcb_time(None)`` does
not remove it; a native timer that returns zero does, and nothing in the twin
reads ``data.timer``. MuJoCo calls a native callback directly (the bindings
take a ctypes function pointer as the raw C callback), and ``mjcb_time`` is
one per process, so installing it once is enough.

Where numba cannot compile (no numba, no LLVM for the platform), the twin
runs on with MuJoCo's timers and says so in one line.
"""

from __future__ import annotations

import sys
from typing import Any

import mujoco

from gantry_twin.models.compiled import numba_or_none

__all__ = ["install_zero_timer", "numba_or_none"]

_STATE: dict[str, Any] = {}


def _zero_timer() -> Any:
    numba = numba_or_none()
    if numba is None:
        return None
    try:
        @numba.cfunc("float64()", cache=True)
        def zero() -> float:
            return 0.0
    except Exception as error:  # compilation or the cache failed: timers stay on
        print(f"gantry-twin: cannot compile the native timer ({type(error).__name__}); "
              "MuJoCo's timers stay on", file=sys.stderr)
        return None
    return zero


def install_zero_timer() -> bool:
    """Installs the zero-returning ``mjcb_time`` (once per process); False if it cannot."""
    if "timer" not in _STATE:
        timer = _STATE["timer"] = _zero_timer()
        if timer is not None:  # a new MjData keeps it: once is enough
            mujoco.set_mjcb_time(timer.ctypes)
    return _STATE["timer"] is not None
