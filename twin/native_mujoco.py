"""MuJoCo's C functions and mjData's moving fields, reached from numba-compiled code.

Compiled code calls MuJoCo through the C addresses of the wheel's own
``libmujoco`` (the library the bindings use, so the same code runs), with
pointers passed as integers: nothing is baked into the compiled code, so it
is cached on disk like the native timer.

A raw ``mj_step`` has no bindings around it: a Python ``mjcb_control`` that
raises under it reaches ``mju_error``, and MuJoCo's default handler ends the
process. :func:`python_hook_installed` tells the callers to keep the bindings'
``mj_step`` while one is installed.

Arrays MuJoCo allocates in its arena (``efc_force``, ...) move at every step;
their pointer is read at its field's offset in mjData each time
(:func:`field_offset`, found once per process by searching the struct for the
pointer the bindings report, and checked on a second state).
"""

from __future__ import annotations

import ctypes
import functools
import os
import sys
from collections.abc import Callable
from types import ModuleType

import mujoco

from .native import numba_or_none

__all__ = ["CONTEXT", "PENDING", "STATUS", "SUBSTEP", "SUBSTEPS", "field_offset", "kernels",
           "mujoco_function", "native_compiles", "python_hook_installed", "say_once"]

CONTEXT = ("pending", "substep", "substeps", "status")
"""The first words of a native run's int64 context (``twin.native_control`` adds the
rest): the control tick is due at the next callback, the physics step within the tick,
steps per tick (0: none, only physics is stepped), and why the callback stopped (0: it
did not)."""
PENDING, SUBSTEP, SUBSTEPS, STATUS = range(len(CONTEXT))

_SCAN_POINTERS = 1 << 16
"""Most pointer-sized words of mjData searched for a field (efc_force's is at 158 KiB in 4.0)."""


@functools.cache
def _library() -> ctypes.CDLL:
    folder = os.path.dirname(mujoco.__file__)
    return ctypes.CDLL(os.path.join(folder, f"libmujoco.so.{mujoco.__version__}"))


def mujoco_function(name: str) -> int:
    """The C address of MuJoCo's function ``name`` in the library the bindings load."""
    return int(ctypes.cast(getattr(_library(), name), ctypes.c_void_p).value or 0)


_HOOKS = ("control", "passive", "sensor", "act_dyn", "act_gain", "act_bias", "contactfilter")
"""MuJoCo's callbacks an ``mj_step`` may call (``mjcb_time`` is the twin's own, native)."""


def python_hook_installed() -> bool:
    """True while a Python (not native) callback is installed that ``mj_step`` calls."""
    for name in _HOOKS:
        hook = getattr(mujoco, f"get_mjcb_{name}")()
        if hook is not None and not isinstance(hook, ctypes._CFuncPtr):
            return True
    return False


def _first_word(data: mujoco.MjData, value: int) -> int | None:
    """Offset of the first pointer-sized word of mjData equal to ``value``. Read word by
    word and never past the hit: the struct's size is not exported, and a word beyond its
    end may be unmapped."""
    start = data._address
    for word in range(_SCAN_POINTERS):
        if ctypes.c_uint64.from_address(start + 8 * word).value == value:
            # A zero-size array points where the next one starts: the field listed first
            # owns it, and the scan meets it first.
            return 8 * word
    return None


@functools.cache
def _offset(field: str, model_xml: str) -> int | None:
    model = mujoco.MjModel.from_xml_string(model_xml)
    offsets = set()
    for _ in range(2):  # two states, two arenas: the offset must hold for both
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        array = getattr(data, field)
        if array.size == 0:
            return None
        offsets.add(_first_word(data, array.ctypes.data))
    return offsets.pop() if len(offsets) == 1 else None


_PROBE = """<mujoco><size nuserdata="1"/><worldbody>
<body><joint name="a" type="slide"/><geom size=".1"/></body>
<body pos="1 0 0"><joint name="b" type="slide"/><geom size=".1"/></body></worldbody>
<equality><joint joint1="a"/><joint joint1="b"/></equality></mujoco>"""


def field_offset(field: str) -> int | None:
    """Byte offset in mjData of the pointer to arena array ``field`` (``efc_force``), or
    None where it cannot be found unambiguously (the caller then stays in Python) or
    not now: the search steps a probe model, which a Python callback would see."""
    if python_hook_installed():
        return None
    return _offset(field, _PROBE)


def kernels() -> ModuleType | None:
    """``twin.native_kernels`` (numba imported, its functions compiled or read from the
    cache), or None, said once, where numba cannot compile."""
    if numba_or_none() is None:
        return None
    try:
        from . import native_kernels
    except Exception as error:  # LLVM or the cache failed: the Python step stays
        _cannot_compile(error)
        return None
    return native_kernels


def native_compiles(first_call: Callable[[], object]) -> bool:
    """Runs a kernel's first call (numba compiles it, or reads it from the cache, there);
    False, said once, where that fails."""
    try:
        first_call()
    except Exception as error:
        _cannot_compile(error)
        return False
    return True


def _cannot_compile(error: Exception) -> None:
    say_once(f"gantry-twin: cannot compile the native step ({type(error).__name__}); "
              "the friction law steps in Python")


@functools.cache
def say_once(message: str) -> None:
    """Prints ``message`` on stderr, once per process."""
    print(message, file=sys.stderr)
