"""One source for the laws the control loop evaluates: compiled where numba can, Python
where it cannot.

A law decorated with :func:`compiled` is a numba ``njit`` function cached on disk: Python
calls it (one dispatch, the arithmetic in machine code) and the twin's native control
callback calls the same function from compiled code, so the Python loop and the compiled
one evaluate one source. Numba compiles IEEE arithmetic in the order written (no
``fastmath``), so both give the same bits as CPython's floats.

Where numba cannot be imported or cannot compile (no LLVM for the platform), the laws stay
the Python functions they are written as, and the twin says so in one line.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["COMPILED", "compiled", "numba_or_none"]

Function = TypeVar("Function", bound=Callable[..., Any])
_NUMBA: list[Any] = []


def numba_or_none() -> Any:
    """The numba module, or None (said once on stderr) where it cannot be imported."""
    if not _NUMBA:
        try:
            import numba
        except Exception as error:  # ImportError, or LLVM failing to load
            numba = None
            print(f"gantry-twin: numba unavailable ({type(error).__name__}: {error}); "
                  "the loop runs in Python", file=sys.stderr)
        _NUMBA.append(numba)
    return _NUMBA[0]


def _njit() -> Callable[[Any], Any] | None:
    numba = numba_or_none()
    if numba is None:
        return None
    try:
        @numba.njit(cache=True)
        def probe(x: float) -> float:  # compiles (or reads the cache) once per process
            return x + 1.0

        probe(1.0)
    except Exception as error:  # LLVM failing to compile, the cache unreadable
        print(f"gantry-twin: cannot compile with numba ({type(error).__name__}: {error}); "
              "the loop runs in Python", file=sys.stderr)
        return None
    return numba.njit(cache=True)


_JIT = _njit()
COMPILED = _JIT is not None
"""True when the laws are compiled (numba works on this machine)."""


def compiled(function: Function) -> Function:
    """``function`` compiled by numba (lazily, cached on disk), or itself where it cannot be."""
    return function if _JIT is None else _JIT(function)
