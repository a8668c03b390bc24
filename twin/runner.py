"""Headless simulation loop: the controller runs in MuJoCo's control callback.

Timing (one control period T_c = 1 / rate, an integer number of physics steps):
at tick k, time t_k = k T_c, the callback reads the encoders at t_k, takes
reference sample k (the set-point at t_k), and sets forces that MuJoCo holds
over [t_k, t_k+1). Row k of a :class:`Recording` holds exactly these.

``mujoco.set_mjcb_control`` is one hook per process, so one simulation runs
at a time per process; the hook is always removed, also on exceptions.

MuJoCo calls the hook at every integrator stage (four times a step with RK4)
and the friction law's replays call it again; the tick runs once, at the first
stage of the tick's first step. Three loops, one timing, the same recording to
the last bit (``tests/test_native.py``), chosen per run (``Recording.loop``):

- ``compiled``: a built-in controller's flat law (``controllers.flat``) and the
  whole tick (encoders, recording, supervision, MuJoCo's warnings) in a native
  hook (``twin.native_control``), over physics and the friction law stepped in
  compiled code (``twin.native_run``): nothing enters Python between chunks;
- ``native``: the same native hook and compiled physics, the tick Python's (a
  user's controller, realism that reads or delays in the tick, an injection),
  called from the native hook through a guarded ctypes function, once per tick;
  in both, the built-in phenomena's forces at every stage (detent, ripple, LuGre:
  ``plant.stage_forces``) are the native hook's too;
- ``python``: a Python hook, where a force at every stage is Python's (a registered
  phenomenon's, an injected one, realism over the exact Coulomb law) or numba
  cannot compile; it is armed per tick when no stage needs it (installed before
  the tick's first step, it ticks and takes itself out).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from gantry_twin.controllers.base import DEFAULT_CONTROL_RATE_HZ, Controller
from gantry_twin.controllers.kit import Meas, Ref
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.controllers.user import ControllerError, ControllerOutputError

from . import interrupt, native_run
from .friction import IdealCoulomb
from .injection import Injection
from .lugre import LuGreFriction
from .machine import GantryTwin
from .native import install_zero_timer
from .plant import AxisForces, in_loop
from .supervision import Fault, Limits, Supervisor, Trip, warning_fault

__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "Fault",
    "Recording",
    "Simulation",
    "SimulationBusyError",
    "control_callback_installed",
    "simulate",
]

_CALLS_PER_STEP = {int(mujoco.mjtIntegrator.mjINT_RK4): 4}
"""mj_forward evaluations (hence control callbacks) per mj_step, by integrator."""


class SimulationBusyError(RuntimeError):
    """Another control callback is installed in this process."""


@dataclasses.dataclass(frozen=True)
class Recording:
    """One row per control tick, up to the end of the run or the fault.

    Attributes:
      reference: the set-points the run followed (all planned ticks).
      time: tick times t_k, s, shape (n,).
      position, velocity: encoder readings X1, X2, Y at t_k (what the
        controller saw), m and m/s, (n, 3).
      force: motor forces F1, F2, Fy commanded at t_k, N, (n, 3).
      yaw: cross-arm yaw Θ at t_k (true state, not an encoder), rad, (n,).
      fault: why the run stopped early, or None.
      base: displacement of the base along X at t_k (true state), m, (n,);
        zero without the realism base mode.
      seed: the twin's noise seed, or None.
      loop: how the loop ran: ``compiled`` (the built-in law's native tick),
        ``native`` (the Python tick called from the native callback over compiled
        physics) or ``python`` (the Python hook: forces at every stage, no numba).
    """

    reference: Reference
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    yaw: np.ndarray
    fault: Fault | None = None
    base: np.ndarray | None = None
    seed: int | None = None
    loop: str = "python"

    @property
    def ticks(self) -> int:
        """Number of recorded ticks."""
        return len(self.time)

    def before_fault(self) -> Recording:
        """The ticks before the one that tripped (all of them when nothing did).

        The tripping tick holds what tripped it (a diverged state, a NaN), so
        metrics of a faulted run leave it out.
        """
        if self.fault is None or self.ticks == 0:
            return self
        n = self.ticks - 1
        return dataclasses.replace(self, time=self.time[:n], position=self.position[:n],
                                   velocity=self.velocity[:n], force=self.force[:n],
                                   yaw=self.yaw[:n],
                                   base=None if self.base is None else self.base[:n])

    @property
    def x1_minus_x2(self) -> np.ndarray:
        """Encoder X1 minus encoder X2 at each tick, m: the raw difference; against the
        reference's it is the synchronisation error (``metrics.sync_error``)."""
        return self.position[:, 0] - self.position[:, 1]

    @property
    def tracking_error(self) -> np.ndarray:
        """Reference minus encoder position of X1, X2, Y, m, (n, 3)."""
        return self.reference.position[: self.ticks] - self.position


_RUNNING = [False]
"""True while :func:`simulate` runs (its hook is out of MuJoCo between two ticks)."""


def control_callback_installed() -> bool:
    """True while some control callback is installed in this process (or a run is on)."""
    return _RUNNING[0] or mujoco.get_mjcb_control() is not None


def _refuse_if_busy() -> None:
    if control_callback_installed():
        raise SimulationBusyError("a MuJoCo control callback is already installed in this process")


@contextlib.contextmanager
def _installed(callback: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> Iterator[None]:
    _refuse_if_busy()
    mujoco.set_mjcb_control(callback)
    _RUNNING[0] = True
    try:
        yield
    finally:
        mujoco.set_mjcb_control(None)
        _RUNNING[0] = False


def _substeps(model: mujoco.MjModel, rate_hz: float) -> int:
    period = 1.0 / rate_hz
    steps = round(period / model.opt.timestep)
    if steps < 1 or abs(steps * model.opt.timestep - period) > 1e-9 * period:
        raise ValueError(f"control rate {rate_hz!r} Hz: the physics timestep "
                         f"{model.opt.timestep!r} s must divide the control period")
    return steps


@dataclasses.dataclass
class _Loop:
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


def _make_tick(twin: GantryTwin, loop: _Loop, dt: float, buffers: dict[str, list[Any]],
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


def _countdown(tick: Callable[[], None], period: int, stage: Callable[[], None] | None,
               friction: IdealCoulomb | LuGreFriction | None
               ) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """The hook: ``tick`` once every ``period`` calls, ``stage`` at every integrator stage.

    Without stage forces the hook is armed per tick (see the module): it ticks
    on its one call and takes itself out until :func:`_step_ticks` arms it again.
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


def _step_ticks(twin: GantryTwin, hook: Callable[[mujoco.MjModel, mujoco.MjData], None],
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


def _loop(twin: GantryTwin, controller: Controller, reference: Reference, dt: float,
          limits: Limits | None, injection: Injection | None) -> tuple[_Loop, AxisForces | None]:
    loop = _Loop(rows=[], update=controller.update)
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


def _python_rows(loop: _Loop, reference: Reference, injection: Injection | None, dt: float
                 ) -> None:
    """The set-point rows the Python loop indexes: floats, corrupted by ``injection``,
    named once final."""
    rows = reference.rows()
    if injection is not None:
        injection.corrupt_setpoints(rows, dt)
    loop.rows = [Ref._make(row) for row in rows]


class Simulation:
    """A closed-loop run stepped a number of ticks at a time: what :func:`simulate` drives in
    chunks, and what an environment steps one agent step at a time (``gantry_twin.suite``).

    Arguments as :func:`simulate`'s. The MuJoCo hook is installed only while
    :meth:`advance` steps (another run may step in between); :meth:`finish` gives the
    recording. The run is the same, to the last bit, however its ticks are split.
    """

    def __init__(self, twin: GantryTwin, controller: Controller, reference: Reference, *,
                 control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                 limits: Limits | None = None, injection: Injection | None = None,
                 native: bool = True) -> None:
        _refuse_if_busy()  # before any mj_forward would call the foreign hook
        install_zero_timer()  # see GantryTwin.step
        native_run.warm_up(controller)  # numba compiles before the tick timeout watches
        self.twin, self.controller, self.reference = twin, controller, reference
        self._substeps = substeps = _substeps(twin.model, control_rate_hz)
        self.dt = dt = 1.0 / control_rate_hz
        if not np.allclose(np.diff(reference.time[:2]), dt):
            raise ValueError("reference is not sampled at the control rate")
        self.ticks = n = len(reference.time)
        self._buffers: dict[str, list[Any]] = {"meas": [0.0] * (6 * n), "force": [0.0] * (3 * n),
                                               "yaw": [0.0] * n, "base": [0.0] * n}
        self.done = [0]
        """Ticks run (a one-element list: the tick and the watchdog count on it)."""
        loop, self._forces = _loop(twin, controller, reference, dt, limits, injection)
        if self._forces is not None:
            self._forces.reset()
        twin.reset(*reference.position[0])
        per_tick = loop.per_tick or injection is not None
        compiled = native_run.plan(twin, controller, reference, per_tick, loop.supervisor, dt,
                                   substeps, loop.native_stage) if native else None
        if compiled is None:
            _python_rows(loop, reference, injection, dt)
        self._tick = tick = _make_tick(twin, loop, dt, self._buffers, self.done)
        calls = _CALLS_PER_STEP.get(int(twin.model.opt.integrator), 1) * substeps
        callback = _countdown(tick, calls, loop.stage, twin.friction)
        self._armed = loop.stage is None
        if compiled is None and native and not loop.python_stage:
            compiled = native_run.plan_python(twin, tick, dt, substeps, loop.native_stage)
        self._compiled, self._callback = compiled, callback
        self._hook = compiled.callback if compiled is not None else callback
        self.fault: Fault | None = None
        self._started = False

    @property
    def finished(self) -> bool:
        """True once every tick ran or a fault stopped the run."""
        return self.fault is not None or self.done[0] >= self.ticks

    def advance(self, ticks: int) -> None:
        """Runs up to ``ticks`` more ticks (fewer at the end or at a fault: :attr:`fault`)."""
        if self.finished:
            return
        done, dt, compiled = self.done, self.dt, self._compiled
        with _installed(self._hook):
            try:
                if not self._started:
                    self._started = True
                    self.controller.reset()
                ticks = min(ticks, self.ticks - done[0])
                with self.twin.physics.check_invalid_state():
                    if compiled is not None:
                        compiled.step(ticks, done)
                    else:
                        _step_ticks(self.twin, self._callback, self._armed, self._substeps, ticks)
            except Trip as trip:
                self.fault = trip.fault
            except ControllerOutputError as error:
                self.fault = Fault(str(error), _last_tick(done, dt), "bad_controller_output")
            except ControllerError as error:
                self.fault = Fault(str(error), _last_tick(done, dt), "controller_error")
            except interrupt.ControllerTimeout as error:
                self.fault = Fault(f"controller {self.controller.name}: {error}",
                                   _last_tick(done, dt), "controller_timeout")
            except interrupt.Stopped as error:  # the deadline, in a tick that would not end
                self.fault = Fault(str(error), _last_tick(done, dt), "interrupted")
            except PhysicsError as error:
                self.fault = Fault(f"MuJoCo: {error}".splitlines()[0], _last_tick(done, dt),
                                   "mujoco_error")
            except Exception as error:
                self.fault = Fault(f"controller {type(error).__name__}: {error}",
                                   _last_tick(done, dt))
            finally:
                if compiled is not None and (self.fault is not None or done[0] >= self.ticks):
                    compiled.close()

    def measured(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """The encoders (stop - start, 6: x1, x2, y, m, then m/s) and the forces (stop -
        start, 3), N, recorded at ticks ``start`` .. ``stop - 1`` (ticks already run)."""
        stop = min(stop, self.done[0])
        compiled = self._compiled
        if compiled is not None and compiled.python is None:
            return (compiled.arrays["meas"][start:stop].copy(),
                    compiled.arrays["force"][start:stop].copy())
        meas, force = self._buffers["meas"], self._buffers["force"]
        return (np.array(meas[6 * start:6 * stop], dtype=float).reshape(-1, 6),
                np.array(force[3 * start:3 * stop], dtype=float).reshape(-1, 3))

    def finish(self) -> Recording:
        """The recording of the ticks run (all of them, or up to the fault, or up to now)."""
        compiled, data = self._compiled, self.twin.data
        if compiled is not None and not self.finished:
            compiled.close()
        if self._forces is not None:
            self._forces.reset()
            data.qfrc_applied[:] = 0.0
        k = self.done[0]
        if compiled is not None and compiled.python is None:
            self.done[0] = k = int(compiled.context[native_run.TICK])
            recorded = compiled.recorded(k)
        else:
            buffers = self._buffers
            recorded = {"meas": np.array(buffers["meas"][:6 * k], dtype=float).reshape(k, 6),
                        "force": np.array(buffers["force"][:3 * k], dtype=float).reshape(k, 3),
                        "yaw": np.array(buffers["yaw"][:k], dtype=float),
                        "base": np.array(buffers["base"][:k], dtype=float)}
        meas = recorded["meas"]
        return Recording(reference=self.reference, time=self.reference.time[:k],
                         position=meas[:, :3], velocity=meas[:, 3:], force=recorded["force"],
                         yaw=recorded["yaw"], fault=self.fault, base=recorded["base"],
                         seed=self.twin.seed,
                         loop="python" if compiled is None else (
                             "native" if compiled.python is not None else "compiled"))


def simulate(twin: GantryTwin, controller: Controller, reference: Reference, *,
             control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ, chunk_ticks: int = 500,
             limits: Limits | None = None, injection: Injection | None = None,
             native: bool = True) -> Recording:
    """Runs ``controller`` on ``twin`` along ``reference``, one tick per sample.

    The stage starts at rest at the first reference sample. A supervision
    trip, a MuJoCo warning (bad qacc, ...), an exception raised by the
    controller (in ``reset`` too), a tick longer than
    :func:`interrupt.tick_timeout_s` (``controller_timeout``) or the deadline
    after a signal stops the run cleanly; the returned recording then holds the
    ticks up to the fault (the tripping tick included) and names it.

    Args:
      twin: the machine (its state is reset; its realism applies).
      controller: the control law, called from the MuJoCo control callback.
      reference: set-points sampled at ``control_rate_hz``.
      control_rate_hz: control rate, Hz; the physics timestep must divide it.
      chunk_ticks: ticks stepped in C between two checks of the state.
      limits: supervision limits; None runs unsupervised.
      injection: a fault to inject, or None.
      native: False keeps a built-in controller's loop in Python (``twin.native_run``
        runs it compiled where it can: the same law, to the last bit).
    """
    run = Simulation(twin, controller, reference, control_rate_hz=control_rate_hz,
                     limits=limits, injection=injection, native=native)
    dt, limit = run.dt, interrupt.tick_timeout_s()
    watch = contextlib.nullcontext() if limit is None else interrupt.watching(
        interrupt.stall_probe(run.done, limit, lambda k: f"tick {k} at t = {k * dt:.4f} s"))
    with watch:
        while not run.finished:
            run.advance(chunk_ticks)
    return run.finish()


def _last_tick(done: list[int], dt: float) -> float:
    return max(done[0] - 1, 0) * dt
