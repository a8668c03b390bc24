"""The control tick and the hook that calls it, for :mod:`twin.runner`'s Python loop.

MuJoCo calls the hook at every integrator stage (four times a step with RK4) and the
friction law's replays call it again; the tick runs once, at the first stage of the
tick's first step. Without stage forces the hook is armed per tick: installed before
the tick's first step, it ticks and takes itself out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from gantry_twin.controllers.base import Controller
from gantry_twin.controllers.kit import Meas, Ref
from gantry_twin.controllers.setpoint import Reference

from . import interrupt
from .friction import IdealCoulomb
from .injection import Injection
from .lugre import LuGreFriction
from .machine import GantryTwin
from .plant import AxisForces, in_loop
from .supervision import Fault, Limits, Supervisor, Trip, warning_fault

__all__ = ["Loop", "ReadAhead", "countdown", "make_loop", "make_tick", "python_rows",
           "step_ticks", "substeps_per_tick"]


def substeps_per_tick(model: mujoco.MjModel, rate_hz: float) -> int:
    period = 1.0 / rate_hz
    steps = round(period / model.opt.timestep)
    if steps < 1 or abs(steps * model.opt.timestep - period) > 1e-9 * period:
        raise ValueError(f"control rate {rate_hz!r} Hz: the physics timestep "
                         f"{model.opt.timestep!r} s must divide the control period")
    return steps


@dataclasses.dataclass
class Loop:
    """Everything the control callback calls, built once per run."""

    rows: list[Any]
    update: Callable[[list[float], list[float]], Any]
    read: Callable[[int, list[float]], list[float]] | None = None
    corrupt: Callable[[float, list[float]], list[float]] | None = None
    check: Callable[[int, list[float], list[float], Any], None] | None = None
    delay: Callable[[list[float]], list[float]] | None = None
    stage: Callable[[], None] | None = None
    native_stage: tuple[np.ndarray, np.ndarray] | None = None
    """The stage's compiled form (``AxisForces.native``), or None."""
    supervisor: Supervisor | None = None

    @property
    def per_tick(self) -> bool:
        """True when realism or an injection acts in the tick or at a stage in Python (the
        tick is then Python's)."""
        return (any(f is not None for f in (self.read, self.corrupt, self.delay))
                or self.python_stage)

    @property
    def python_stage(self) -> bool:
        """True when a force at every integrator stage needs the Python hook."""
        return self.stage is not None and self.native_stage is None


class ReadAhead:
    """A realism's read that can be taken before its tick: :meth:`peek` reads tick ``k``
    once, and the tick's own call then gets that same reading (a read has state: the
    encoders' last count gives the velocity)."""

    def __init__(self, read: Callable[[int, list[float]], list[float]]) -> None:
        self._read = read
        self._k = -1
        self._values: list[float] = []

    def peek(self, k: int, true: list[float]) -> list[float]:
        """Tick ``k``'s reading of the encoders' ``true`` values (what the tick will get)."""
        if k != self._k:
            self._k, self._values = k, self._read(k, true)
        return list(self._values)

    def __call__(self, k: int, true: list[float]) -> list[float]:
        return list(self._values) if k == self._k else self._read(k, true)


def make_tick(twin: GantryTwin, loop: Loop, dt: float, buffers: dict[str, list[Any]],
               done: list[int]) -> Callable[[], None]:
    """The tick: the encoders read, the controller called, its forces held; no array
    allocation."""
    data = twin.data
    encoders = data.sensordata[twin.encoder_slice].tolist  # a view's, made once
    ctrl, qpos, warnings = data.ctrl, data.qpos, data.warning.number
    yaw_index, base_index = twin.yaw_index, twin.base_index
    # Flat Python lists: a slice assignment costs a third of a numpy row write.
    meas_buf, force_buf = buffers["meas"], buffers["force"]
    yaw_buf, base_buf = buffers["yaw"], buffers["base"]
    rows, update, read, corrupt = loop.rows, loop.update, loop.read, loop.corrupt
    check, delay = loop.check, loop.delay
    make_meas = Meas._make
    signals = interrupt.RECEIVED  # read every tick: empty until SIGINT or SIGTERM

    def tick() -> None:
        k = done[0]
        values = encoders()
        if read is not None:
            values = read(k, values)
        meas_buf[6 * k:6 * k + 6] = values
        meas = make_meas(values)
        row = rows[k]
        force = update(row, meas)
        if corrupt is not None:
            force = corrupt(k * dt, force)
        force_buf[3 * k], force_buf[3 * k + 1], force_buf[3 * k + 2] = force  # 3 or raise
        yaw_buf[k] = qpos[yaw_index]
        if base_index is not None:
            base_buf[k] = qpos[base_index]
        done[0] = k + 1
        try:
            if any(warnings.tolist()):  # a third of ndarray.any()'s cost per tick
                raise Trip(warning_fault(twin, k * dt))
            if signals:
                signum = interrupt.received()  # seen: the deadline is called off
                raise Trip(Fault(f"interrupted by {interrupt.signal_name(signum or signals[0])}",
                                 k * dt, "interrupted"))
            if check is not None:
                check(k, row, meas, force)
        except Trip:
            ctrl[:] = 0.0  # every axis of the gantry stops together
            raise
        ctrl[:] = force if delay is None else delay(force)

    return tick


def countdown(tick: Callable[[], None], period: int, stage: Callable[[], None] | None,
               friction: IdealCoulomb | LuGreFriction | None
               ) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """The hook: ``tick`` once every ``period`` calls, ``stage`` at every integrator stage.

    Without stage forces the hook is armed per tick (see this module): it ticks
    on its one call and takes itself out until :func:`step_ticks` arms it again.
    """
    if stage is None:
        unset = mujoco.set_mjcb_control

        def armed(model: mujoco.MjModel, d: mujoco.MjData) -> None:
            tick()
            unset(None)
        return armed

    countdown = 1

    def staged(model: mujoco.MjModel, d: mujoco.MjData) -> None:
        nonlocal countdown
        stage()
        if friction is not None and friction.replaying:
            return  # a friction event re-integrates a step: its tick is done
        countdown -= 1
        if not countdown:
            countdown = period
            tick()
    return staged


def step_ticks(twin: GantryTwin, hook: Callable[[mujoco.MjModel, mujoco.MjData], None],
                armed: bool, substeps: int, ticks: int) -> None:
    """Advances ``ticks`` control periods of ``substeps`` physics steps, arming ``hook``
    before each period when it is armed per tick."""
    if not armed:
        twin.step(ticks * substeps)
        return
    arm = mujoco.set_mjcb_control
    if twin.friction is None:
        model, data, step = twin.model, twin.data, mujoco.mj_step
        for _ in range(ticks):
            arm(hook)
            step(model, data, nstep=substeps)
        return
    friction_step = twin.friction.step
    for _ in range(ticks):
        arm(hook)
        for _ in range(substeps):
            friction_step()


def make_loop(twin: GantryTwin, controller: Controller, reference: Reference, dt: float,
          limits: Limits | None, injection: Injection | None) -> tuple[Loop, AxisForces | None]:
    loop = Loop(rows=[], update=controller.update)
    if limits is not None:
        loop.supervisor = Supervisor(limits, twin.force_limits, dt)
        loop.check = loop.supervisor.check
    external = injection.external() if injection is not None else None
    loop.read, loop.delay, forces = in_loop(twin, dt, len(reference.time), external)
    if forces is not None:
        loop.stage, loop.native_stage = forces.apply, forces.native()
    if injection is not None:
        loop.corrupt = injection.force()
    return loop, forces


def python_rows(loop: Loop, reference: Reference, injection: Injection | None, dt: float
                 ) -> None:
    """The set-point rows the Python loop indexes: floats, corrupted by ``injection``,
    named once final."""
    rows = reference.rows()
    if injection is not None:
        injection.corrupt_setpoints(rows, dt)
    loop.rows = [Ref._make(row) for row in rows]
