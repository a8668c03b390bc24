"""The closed loop run natively: physics and friction law compiled, the tick in the
native control callback, compiled for a built-in controller, Python's for the rest.

:func:`plan` decides for the compiled tick: the controller has a flat law
(``controllers.flat``) and the twin's realism and the injection add nothing in the tick
(no encoder noise, no drive, no injected fault). :func:`plan_python` for the Python tick
(a user's controller, realism in the tick). Both need the forces at every integrator
stage compiled, if any (``twin.plant.stage_forces``: the built-in phenomena under LuGre
or soft friction; a registered phenomenon's or an injected force keeps the runner's
Python hook), the exact friction law with its compiled step, LuGre's, or none, and numba.
Then :class:`NativeRun` steps a chunk of ticks in one call
(``native_kernels.physics_steps``) with ``native_control.control_callback`` installed,
and raises the runner's :class:`~gantry_twin.twin.supervision.Trip` for a fault (or
what the Python tick raised), so a native run ends the way the Python loop's does.
"""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from gantry_twin.controllers.base import Controller, NativeLaw
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.models.compiled import COMPILED

from . import interrupt
from .friction import IdealCoulomb
from .lugre import LUGRE, LuGreFriction
from .machine import GantryTwin
from .native_mujoco import (
    CONTEXT,
    STATUS,
    SUBSTEPS,
    kernels,
    mujoco_function,
    native_compiles,
    python_hook_installed,
    say_once,
)
from .supervision import Fault, Supervisor, Trip, warning_fault

__all__ = ["TICK", "NativeRun", "plan", "plan_python", "warm_up"]

_EMPTY = np.zeros((0, 2))
TICK = len(CONTEXT)
"""The context's word counting the ticks done (``native_control.CONTROL``)."""


@dataclasses.dataclass
class NativeRun:
    """A run's context and the arrays it points at (kept alive here), and its stepper."""

    twin: GantryTwin
    callback: Any
    """The native ``mjcb_control`` (a ctypes function pointer)."""
    context: np.ndarray
    arrays: dict[str, np.ndarray]
    supervisor: Supervisor | None
    dt: float
    substeps: int
    python: Any = None
    """The Python tick's guarded ctypes function (None: the compiled tick runs)."""
    raised: list[BaseException] = dataclasses.field(default_factory=list)
    """What the Python tick raised, for the runner to raise again."""
    plain: tuple[Any, np.ndarray, np.ndarray] | None = None
    """``physics_steps`` and its arguments without a friction law, made at the first step."""

    def step(self, ticks: int, done: list[int]) -> None:
        """Advances ``ticks`` control periods; ``done[0]`` the ticks recorded. Raises
        :class:`Trip` for a tick's fault or a signal received, or what a Python tick
        raised."""
        context, steps = self.context, ticks * self.substeps
        friction = self.twin.friction
        if (isinstance(friction, IdealCoulomb) and friction.compiled) or isinstance(
                friction, LuGreFriction):
            friction.native_steps(steps, context)
        else:
            if self.plain is None:
                self.plain = _plain(self.twin)
            kernel, functions, pointers = self.plain
            kernel(functions, pointers, steps, _EMPTY, _EMPTY, context)
        if self.python is not None:  # the Python tick counts, records and checks itself
            if self.raised:
                raise self.raised[0]
            return
        k = done[0] = int(context[TICK])
        if context[STATUS]:
            raise Trip(self._fault(int(context[STATUS]), k - 1))
        if interrupt.RECEIVED:
            signum = interrupt.received()  # seen: the deadline is called off
            name = interrupt.signal_name(signum or interrupt.RECEIVED[0])
            raise Trip(Fault(f"interrupted by {name}", (k - 1) * self.dt, "interrupted"))

    def _fault(self, status: int, k: int) -> Fault:
        from .native_control import WARNING

        if status == WARNING or self.supervisor is None:
            return warning_fault(self.twin, k * self.dt)
        axis, value = self.arrays["trip"]
        return self.supervisor.fault(k, status, int(axis), float(value))

    def recorded(self, k: int) -> dict[str, np.ndarray]:
        """The first ``k`` ticks' measurements (k, 6), forces (k, 3), yaw and base (k,)."""
        a = self.arrays
        return {"meas": a["meas"][:k], "force": a["force"][:k], "yaw": a["yaw"][:k],
                "base": a["base"][:k]}

    def close(self) -> None:
        """Takes the context's address out of the twin's data."""
        self.twin.data.userdata.view(np.int64)[0] = 0


def _plain(twin: GantryTwin) -> tuple[Any, np.ndarray, np.ndarray]:
    """``physics_steps`` without a friction law: mj_step alone."""
    module = kernels()
    functions = np.array([mujoco_function("mj_getState"), mujoco_function("mj_step")],
                         dtype=np.intp)
    pointers = np.array([twin.model._address, twin.data._address, 0, 0, 0, 0], dtype=np.intp)
    return module.physics_steps, functions, pointers  # type: ignore[union-attr]


def _physics_ready(twin: GantryTwin) -> bool:
    friction = twin.friction
    if friction is None or isinstance(friction, LuGreFriction) or (
            isinstance(friction, IdealCoulomb) and friction.free_running):
        return kernels() is not None
    return isinstance(friction, IdealCoulomb) and friction.compiled


def warm_up(controller: Controller) -> None:
    """Compiles (or reads from numba's cache) a built-in controller's flat law for the
    arrays its ``update`` passes, on copies: a first tick is then not the compiler's
    seconds (the tick timeout watches it)."""
    native = getattr(controller, "native", None)
    law = native() if callable(native) else None
    if COMPILED and isinstance(law, NativeLaw):
        law.law(law.coefficients, law.gains, law.state.copy(), np.zeros(9), np.zeros(6))


def _native_control(twin: GantryTwin) -> Any:
    """``twin.native_control`` where a native run can step ``twin``, else None."""
    if (not COMPILED or python_hook_installed() or twin.model.nuserdata < 1
            or not _physics_ready(twin)):
        return None
    try:
        from . import native_control
    except Exception as error:  # numba or LLVM failing: the Python loop runs it
        say_once(f"gantry-twin: cannot compile the native control loop "
                 f"({type(error).__name__}); the loop runs in Python")
        return None
    return native_control if native_control.available() else None


def _install(run: NativeRun, native_control: Any) -> NativeRun | None:
    callback = native_control.control_callback
    if not native_compiles(lambda: callback.ctypes):
        run.close()
        return None
    run.callback = callback.ctypes
    return run


Stage = tuple[np.ndarray, np.ndarray] | None
"""The compiled stage forces' arrays (``twin.plant.AxisForces.native``), or None."""


def _stage_words(twin: GantryTwin, stage: Stage, context: np.ndarray, nc: Any) -> None:
    if stage is None:
        return
    data, model = twin.data, twin.model
    assert len(stage[1]) == len(LUGRE)
    words = {"stage": stage[0].ctypes.data, "lugre": stage[1].ctypes.data,
             "qpos": data.qpos.ctypes.data, "qvel": data.qvel.ctypes.data,
             "applied": data.qfrc_applied.ctypes.data,
             "frictionloss": model.dof_frictionloss.ctypes.data, "nq": model.nq, "nv": model.nv}
    for name, value in words.items():
        context[nc.CONTROL.index(name)] = value


def plan(twin: GantryTwin, controller: Controller, reference: Reference,
         per_tick: bool, supervisor: Supervisor | None, dt: float, substeps: int,
         stage: Stage = None) -> NativeRun | None:
    """The native run of ``controller`` on ``twin`` along ``reference``, or None
    where the compiled tick cannot run it (``per_tick``: realism or an injection acts
    in the tick); ``stage``: the compiled stage forces' arrays."""
    native = getattr(controller, "native", None)
    law = native() if callable(native) else None
    if not isinstance(law, NativeLaw) or per_tick:
        return None
    native_control = _native_control(twin)
    if native_control is None or law.law not in native_control.LAWS:
        return None
    run = _build(twin, law, reference.row_array(), supervisor, dt, substeps, native_control)
    _stage_words(twin, stage, run.context, native_control)
    return _install(run, native_control)


_TICK_FUNCTION = ctypes.CFUNCTYPE(None)


def plan_python(twin: GantryTwin, tick: Callable[[], None], dt: float, substeps: int,
                stage: Stage = None) -> NativeRun | None:
    """A native run whose tick is ``tick``, Python's, called from the native control
    callback once per control period, with the compiled ``stage`` forces; None where it
    cannot be (the Python hook runs).

    ``tick`` is guarded: whatever it raises is kept (the run's ``raised``), the motors
    are stopped and the step ends; nothing raises into MuJoCo.
    """
    native_control = _native_control(twin)
    if native_control is None:
        return None
    context = np.zeros(len(native_control.CONTROL), dtype=np.int64)
    run = NativeRun(twin, None, context, {}, None, dt, substeps)
    ctrl = twin.data.ctrl

    def guarded() -> None:
        try:
            tick()
        except BaseException as error:
            run.raised.append(error)
            ctrl[:] = 0.0
            context[STATUS] = native_control.RAISED

    run.python = _TICK_FUNCTION(guarded)
    context[native_control.CONTROL.index("law")] = native_control.PYTHON
    context[native_control.CONTROL.index("python_tick")] = ctypes.cast(
        run.python, ctypes.c_void_p).value
    context[SUBSTEPS] = substeps
    _stage_words(twin, stage, context, native_control)
    twin.data.userdata.view(np.int64)[0] = context.ctypes.data
    return _install(run, native_control)


def _build(twin: GantryTwin, law: NativeLaw, rows: np.ndarray,
           supervisor: Supervisor | None, dt: float, substeps: int, nc: Any) -> NativeRun:
    n, data = len(rows), twin.data
    start = twin.encoder_slice.start or 0
    arrays = {"rows": np.ascontiguousarray(rows, dtype=np.float64).reshape(n, 9),
              "meas": np.zeros((n, 6)), "force": np.zeros((n, 3)), "yaw": np.zeros(n),
              "base": np.zeros(n), "trip": np.zeros(2),
              "bounds": supervisor.bounds if supervisor is not None else np.zeros(9),
              "counts": supervisor.counts if supervisor is not None else np.zeros(6)}
    warnings = data.warning.number
    words = {"ticks": n, "law": nc.LAWS.index(law.law), "loops": len(law.gains),
             "supervised": int(supervisor is not None),
             "encoders": data.sensordata.ctypes.data + 8 * start, "ctrl": data.ctrl.ctypes.data,
             "qpos": data.qpos.ctypes.data, "yaw_index": twin.yaw_index,
             "base_index": -1 if twin.base_index is None else twin.base_index,
             "warnings": warnings.ctypes.data,
             "warning_stride": warnings.strides[0] // 4, "warning_count": len(warnings),
             "coefficients": law.coefficients.ctypes.data,
             "coefficient_count": len(law.coefficients), "gains": law.gains.ctypes.data,
             "state": law.state.ctypes.data,
             "addend": 0 if law.addend is None else law.addend.ctypes.data,
             **{name: a.ctypes.data for name, a in arrays.items() if name != "rows"},
             "rows": arrays["rows"].ctypes.data}
    context = np.zeros(len(nc.CONTROL), dtype=np.int64)
    for name, value in words.items():
        context[nc.CONTROL.index(name)] = value
    context[SUBSTEPS] = substeps
    arrays["law"] = law.coefficients  # the controller's own arrays, alive while the run is
    if law.addend is not None:
        arrays["addend"] = law.addend
    data.userdata.view(np.int64)[0] = context.ctypes.data
    return NativeRun(twin, None, context, arrays, supervisor, dt, substeps)
