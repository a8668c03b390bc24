"""Compiled kernels that call MuJoCo's C functions (imported through
``native_mujoco.kernels``, which says so when numba cannot compile them).

Everything is at module level, so numba caches it on disk: pointers and C
addresses come in as integers at every call, never as constants.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .lugre import lugre_carry, lugre_start
from .native_mujoco import PENDING, STATUS, SUBSTEP, SUBSTEPS

__all__ = ["lugre_steps", "physics_steps"]

_BYTES = ir.IntType(8).as_pointer()
_DOUBLES = ir.DoubleType().as_pointer()


@intrinsic
def _doubles(typingctx, address):  # type: ignore[no-untyped-def]
    """The float64 pointer at integer ``address``."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.inttoptr(args[0], _DOUBLES)
    return types.CPointer(types.float64)(types.intp), codegen


@intrinsic
def _int64s(typingctx, address):  # type: ignore[no-untyped-def]
    """The int64 pointer at integer ``address``."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.inttoptr(args[0], ir.IntType(64).as_pointer())
    return types.CPointer(types.int64)(types.intp), codegen


@intrinsic
def _int32s(typingctx, address):  # type: ignore[no-untyped-def]
    """The int32 pointer at integer ``address``."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.inttoptr(args[0], ir.IntType(32).as_pointer())
    return types.CPointer(types.int32)(types.intp), codegen


@intrinsic
def _load_address(typingctx, address):  # type: ignore[no-untyped-def]
    """The pointer stored at ``address`` (a field of mjData), as an integer."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))
    return types.intp(types.intp), codegen


@intrinsic
def _call_model_data(typingctx, function, model, data):  # type: ignore[no-untyped-def]
    """``function(m, d)``: mj_step and the like."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        kind = ir.FunctionType(ir.VoidType(), [_BYTES, _BYTES])
        builder.call(builder.inttoptr(args[0], kind.as_pointer()),
                     [builder.inttoptr(args[1], _BYTES), builder.inttoptr(args[2], _BYTES)])
        return context.get_dummy_value()
    return types.void(types.intp, types.intp, types.intp), codegen


@intrinsic
def _call_void(typingctx, function):  # type: ignore[no-untyped-def]
    """``function()``: a C function of no argument (a ctypes callback into Python)."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        kind = ir.FunctionType(ir.VoidType(), [])
        builder.call(builder.inttoptr(args[0], kind.as_pointer()), [])
        return context.get_dummy_value()
    return types.void(types.intp), codegen


@intrinsic
def _call_get_state(typingctx, function, model, data, state, spec):  # type: ignore[no-untyped-def]
    """``mj_getState(m, d, state, spec)``."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        kind = ir.FunctionType(ir.VoidType(), [_BYTES, _BYTES, _DOUBLES, ir.IntType(32)])
        builder.call(builder.inttoptr(args[0], kind.as_pointer()),
                     [builder.inttoptr(args[1], _BYTES), builder.inttoptr(args[2], _BYTES),
                      builder.inttoptr(args[3], _DOUBLES), builder.trunc(args[4], ir.IntType(32))])
        return context.get_dummy_value()
    return types.void(types.intp, types.intp, types.intp, types.intp, types.int64), codegen


@numba.njit(cache=True)
def _arm(context: np.ndarray, substeps: int) -> None:  # pragma: no cover (compiled)
    """A step starts: the control tick is due at its first stage when it is the tick's
    first step (``substeps`` steps per tick; 0: no tick)."""
    if substeps:
        if context[SUBSTEP] == 0:
            context[PENDING] = 1
        context[SUBSTEP] = (context[SUBSTEP] + 1) % substeps


@numba.njit(cache=True)
def physics_steps(functions: np.ndarray, pointers: np.ndarray, steps: int, sliding: np.ndarray,
                  checks: np.ndarray, context: np.ndarray) -> int:  # pragma: no cover (compiled)
    """Up to ``steps`` physics steps in C: the exact Coulomb law's hot path, the control
    tick's arming, the stop on a tick's fault.

    With the exact law on (``pointers[2]`` nonzero), each step saves the state, steps,
    and tests what ``IdealCoulomb.step`` tests: a sliding joint whose velocity changed
    sign, a stuck joint held beyond c_c. When ``context`` counts steps per tick, the
    first step of every tick marks the tick due (the native control callback runs it at
    that step's first stage). Returns the index of the first step that holds an event
    or whose tick faulted (the state is the step's end, the saved state its start, for
    the Python law to resolve), or ``steps``.

    Args:
      functions: C addresses of mj_getState and mj_step.
      pointers: mjModel, mjData, the saved-state buffer (0: no friction law), the state
        spec, qvel, and the address of mjData's efc_force field.
      sliding: (dof, sign) of each sliding joint. checks: (efc row, c_c) of each stuck one.
      context: ``native_mujoco.CONTEXT`` first.
    """
    get_state, step = functions[0], functions[1]
    model, data, saved, spec, qvel, efc_field = (pointers[0], pointers[1], pointers[2],
                                                 pointers[3], pointers[4], pointers[5])
    velocity = _doubles(qvel)
    substeps = context[SUBSTEPS]
    for i in range(steps):
        _arm(context, substeps)
        if saved:
            _call_get_state(get_state, model, data, saved, spec)
        _call_model_data(step, model, data)
        if context[STATUS]:
            return i
        for j in range(sliding.shape[0]):
            if velocity[np.intp(sliding[j, 0])] * sliding[j, 1] < 0.0:
                return i
        if checks.shape[0]:
            force = _doubles(_load_address(efc_field))
            for j in range(checks.shape[0]):
                limit = checks[j, 1]
                if not -limit <= force[np.intp(checks[j, 0])] <= limit:
                    return i
    return steps


@numba.njit(cache=True)
def lugre_steps(functions: np.ndarray, pointers: np.ndarray, steps: int, lugre: np.ndarray,
                qpos: np.ndarray, qvel: np.ndarray, dofs: np.ndarray,
                context: np.ndarray) -> int:  # pragma: no cover (compiled)
    """Up to ``steps`` physics steps under LuGre friction (``twin.lugre.LuGreFriction.step``
    in C), arming the control tick as :func:`physics_steps` does; returns the index of the
    first step whose tick faulted, or ``steps``.

    Args:
      functions: the C address of mj_step. pointers: mjModel, mjData.
      lugre: the friction's array (``twin.lugre.LUGRE``). qpos, qvel: mjData's.
      dofs: the joints' dof indices. context: ``native_mujoco.CONTEXT`` first.
    """
    step, model, data = functions[0], pointers[0], pointers[1]
    substeps = context[SUBSTEPS]
    for i in range(steps):
        _arm(context, substeps)
        lugre_start(lugre, qpos)
        _call_model_data(step, model, data)
        lugre_carry(lugre, qpos, qvel, dofs)
        if context[STATUS]:
            return i
    return steps
