"""The control tick in MuJoCo's native control callback (numba ``cfunc``): a built-in
controller's compiled, or the Python tick called from there.

MuJoCo hands its control callback the model and the data only, so the run's context
(an int64 array of counters and addresses, ``CONTROL``) is reached through
``d->userdata[0]`` (the gantry's MJCF reserves it). The callback runs the tick when
``physics_steps`` has marked it due (the first stage of the tick's first step, as the
Python runner's armed hook does) and costs a load and a test at every other stage, where
it writes the realism's stage forces (``twin.plant.stage_forces``) when the run has them.

A Python tick (a user's controller, realism that reads or delays in the tick) is called
through a ctypes function pointer, guarded so that nothing raises into MuJoCo. The
compiled tick is the Python runner's: encoders read, the flat law (``controllers.flat``),
the recording write, MuJoCo's warnings, the supervision (``supervision.supervise``),
the forces held. A fault stops nothing in C: it zeroes the commands, says why in the
context's status, and ``physics_steps`` returns to Python after the step.

Everything is at module level and every address comes in through the context, so
numba caches the callback on disk; only mjData's ``userdata`` field is at a fixed
offset, MuJoCo 4.0.1's (checked against the bindings before a run, see
:func:`available`).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from gantry_twin.controllers.flat import LAWS, flat_law
from gantry_twin.twin.lugre import LUGRE
from gantry_twin.twin.native_kernels import (
    _call_void,
    _doubles,
    _int32s,
    _int64s,
    _load_address,
)
from gantry_twin.twin.plant import STAGE, stage_forces
from gantry_twin.twin.supervision import supervise

from .native_mujoco import CONTEXT, PENDING, STATUS, field_offset

__all__ = ["CONTROL", "PYTHON", "RAISED", "WARNING", "available", "control_callback"]

CONTROL = (*CONTEXT, "tick", "ticks", "law", "python_tick", "loops", "supervised", "encoders",
           "ctrl", "qpos", "yaw_index", "base_index", "warnings", "warning_stride", "warning_count",
           "coefficients", "coefficient_count", "gains", "state", "rows", "meas", "force",
           "yaw", "base", "bounds", "counts", "trip", "stage", "lugre", "qvel", "applied",
           "frictionloss", "nq", "nv", "addend")
"""The native run's int64 context: ``native_mujoco.CONTEXT``, the next tick and the
ticks planned, the law's index in ``controllers.flat.LAWS`` (``PYTHON``: the tick is
the Python one, a C function of no argument at ``python_tick``) and its loops, 1 when
supervised, then
addresses (float64 unless said): the encoders' six readings in sensordata, ctrl, qpos,
the yaw's and base's qpos index (-1: none), mjData's warning counters (int32, their
stride and count), the law's coefficients and their count, its gains (loops x 5) and
state (loops x 2), the set-point rows (ticks x 9), the recording's measurements
(ticks x 6), forces (ticks x 3), yaw and base (ticks), the supervision's bounds and
counts, and the trip's (axis, value); then the stage forces' arrays (``twin.plant.STAGE``,
0: none; ``twin.lugre.LUGRE``), qvel, qfrc_applied, the model's dof_frictionloss,
nq, nv, and three forces added to the law's (``NativeLaw.addend``; 0: none)."""
_C = {name: i for i, name in enumerate(CONTROL)}
assert _C["tick"] == len(CONTEXT)  # native_run.TICK
_TICK, _TICKS, _LAW, _SUPERVISED = _C["tick"], _C["ticks"], _C["law"], _C["supervised"]
_NLOOPS, _PYTHON_TICK = _C["loops"], _C["python_tick"]
_ENCODERS, _CTRL, _QPOS, _YAW, _BASE = (_C["encoders"], _C["ctrl"], _C["qpos"],
                                        _C["yaw_index"], _C["base_index"])
_WARNINGS, _WSTRIDE, _WCOUNT = _C["warnings"], _C["warning_stride"], _C["warning_count"]
_COEFFS, _NCOEFFS, _GAINS, _STATE = (_C["coefficients"], _C["coefficient_count"], _C["gains"],
                                     _C["state"])
_ROWS, _MEAS, _FORCE, _YAW_OUT, _BASE_OUT = (_C["rows"], _C["meas"], _C["force"], _C["yaw"],
                                             _C["base"])
_BOUNDS, _COUNTS, _TRIP = _C["bounds"], _C["counts"], _C["trip"]
_STAGE, _LUGRE, _QVEL, _APPLIED, _FRICTIONLOSS, _NQ, _NV = (
    _C["stage"], _C["lugre"], _C["qvel"], _C["applied"], _C["frictionloss"], _C["nq"], _C["nv"])
_ADDEND = _C["addend"]

WARNING, RAISED = 7, 8
"""The status of a tick that found a MuJoCo warning raised (1-6: ``supervision.TRIPS``),
and of a Python tick that raised (what it raised is the runner's to raise again)."""
PYTHON = -1
"""The ``law`` of a run whose tick is Python's (a user's controller, realism in the tick)."""
USERDATA_OFFSET = 160800
"""Byte offset of mjData's ``userdata`` pointer in MuJoCo 4.0.1 (``available`` checks it)."""


@numba.njit(cache=True)
def control_tick(context: np.ndarray) -> None:  # pragma: no cover (compiled)
    """One control tick of the run ``context`` describes (see the module)."""
    k, n = context[_TICK], context[_TICKS]
    meas = numba.carray(_doubles(context[_MEAS]), (n, 6))[k]
    encoders = numba.carray(_doubles(context[_ENCODERS]), 6)
    for i in range(6):
        meas[i] = encoders[i]
    ref = numba.carray(_doubles(context[_ROWS]), (n, 9))[k]
    force = numba.carray(_doubles(context[_FORCE]), (n, 3))[k]
    f1, f2, fy = flat_law(context[_LAW],
                          numba.carray(_doubles(context[_COEFFS]), context[_NCOEFFS]),
                          numba.carray(_doubles(context[_GAINS]), (context[_NLOOPS], 5)),
                          numba.carray(_doubles(context[_STATE]), (context[_NLOOPS], 2)), ref,
                          meas)
    if context[_ADDEND]:
        addend = numba.carray(_doubles(context[_ADDEND]), 3)
        f1, f2, fy = f1 + addend[0], f2 + addend[1], fy + addend[2]
    force[0], force[1], force[2] = f1, f2, fy
    qpos = _doubles(context[_QPOS])
    numba.carray(_doubles(context[_YAW_OUT]), n)[k] = qpos[context[_YAW]]
    if context[_BASE] >= 0:
        numba.carray(_doubles(context[_BASE_OUT]), n)[k] = qpos[context[_BASE]]
    context[_TICK] = k + 1
    ctrl = _doubles(context[_CTRL])
    warnings = _int32s(context[_WARNINGS])
    status = 0
    for w in range(context[_WCOUNT]):
        if warnings[w * context[_WSTRIDE]] != 0:
            status = WARNING
    if status == 0 and context[_SUPERVISED]:
        code, axis, value = supervise(numba.carray(_doubles(context[_BOUNDS]), 9),
                                      numba.carray(_doubles(context[_COUNTS]), 6), ref, meas,
                                      force)
        if code:
            status = code
            trip = _doubles(context[_TRIP])
            trip[0], trip[1] = axis, value
    if status:
        ctrl[0] = ctrl[1] = ctrl[2] = 0.0  # every axis of the gantry stops together
        context[STATUS] = status
    else:
        ctrl[0], ctrl[1], ctrl[2] = f1, f2, fy


@numba.cfunc(types.void(types.intp, types.intp), cache=True)
def control_callback(model: int, data: int) -> None:  # pragma: no cover (compiled)
    """MuJoCo's ``mjcb_control``: the stage forces at every stage, the tick when it is due."""
    userdata = _load_address(data + USERDATA_OFFSET)
    context = numba.carray(_int64s(_int64s(userdata)[0]), len(CONTROL))
    if context[_STAGE]:
        nq, nv = context[_NQ], context[_NV]
        stage_forces(numba.carray(_doubles(context[_STAGE]), len(STAGE)),
                     numba.carray(_doubles(context[_LUGRE]), len(LUGRE)),
                     numba.carray(_doubles(context[_QPOS]), nq),
                     numba.carray(_doubles(context[_QVEL]), nv),
                     numba.carray(_doubles(context[_APPLIED]), nv),
                     numba.carray(_doubles(context[_FRICTIONLOSS]), nv))
    if context[PENDING]:
        context[PENDING] = 0
        if context[_LAW] == PYTHON:
            _call_void(context[_PYTHON_TICK])
        else:
            control_tick(context)


def available() -> bool:
    """True when mjData's ``userdata`` pointer is where the callback reads it."""
    return field_offset("userdata") == USERDATA_OFFSET and len(LAWS) > 0
