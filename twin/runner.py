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
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.controllers.user import ControllerError, ControllerOutputError

from . import interrupt, native_run
from .injection import Injection
from .machine import GantryTwin
from .native import install_zero_timer
from .supervision import Fault, Limits, Trip
from .ticks import (
    ReadAhead,
    countdown,
    make_loop,
    make_tick,
    python_rows,
    step_ticks,
    substeps_per_tick,
)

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


class Simulation:
    """A closed-loop run stepped a number of ticks at a time: what :func:`simulate` drives in
    chunks, and what an environment steps one agent step at a time (``gantry_twin.suite``).

    Arguments as :func:`simulate`'s; ``read_ahead`` lets :meth:`next_reading` take a
    realism's reading of the next tick before it runs. The MuJoCo hook is installed only while
    :meth:`advance` steps (another run may step in between); :meth:`finish` gives the
    recording. The run is the same, to the last bit, however its ticks are split.
    """

    def __init__(self, twin: GantryTwin, controller: Controller, reference: Reference, *,
                 control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                 limits: Limits | None = None, injection: Injection | None = None,
                 native: bool = True, read_ahead: bool = False) -> None:
        _refuse_if_busy()  # before any mj_forward would call the foreign hook
        install_zero_timer()  # see GantryTwin.step
        native_run.warm_up(controller)  # numba compiles before the tick timeout watches
        self.twin, self.controller, self.reference = twin, controller, reference
        self._substeps = substeps = substeps_per_tick(twin.model, control_rate_hz)
        self.dt = dt = 1.0 / control_rate_hz
        if not np.allclose(np.diff(reference.time[:2]), dt):
            raise ValueError("reference is not sampled at the control rate")
        self.ticks = n = len(reference.time)
        self._buffers: dict[str, list[Any]] = {"meas": [0.0] * (6 * n), "force": [0.0] * (3 * n),
                                               "yaw": [0.0] * n, "base": [0.0] * n}
        self.done = [0]
        """Ticks run (a one-element list: the tick and the watchdog count on it)."""
        loop, self._forces = make_loop(twin, controller, reference, dt, limits, injection)
        self._ahead = ReadAhead(loop.read) if read_ahead and loop.read is not None else None
        if self._ahead is not None:
            loop.read = self._ahead
        if self._forces is not None:
            self._forces.reset()
        twin.reset(*reference.position[0])
        per_tick = loop.per_tick or injection is not None
        compiled = native_run.plan(twin, controller, reference, per_tick, loop.supervisor, dt,
                                   substeps, loop.native_stage) if native else None
        if compiled is None:
            python_rows(loop, reference, injection, dt)
        self._tick = tick = make_tick(twin, loop, dt, self._buffers, self.done)
        calls = _CALLS_PER_STEP.get(int(twin.model.opt.integrator), 1) * substeps
        callback = countdown(tick, calls, loop.stage, twin.friction)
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
                        step_ticks(self.twin, self._callback, self._armed, self._substeps, ticks)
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

    def next_reading(self) -> list[float]:
        """The encoders (x1, x2, y, m, then m/s) as the next tick reads them, from the state
        now (``read_ahead`` when a realism reads them): what a plant shows between ticks."""
        true = self.twin.true_encoders()
        k = self.done[0]
        if self._ahead is None or k >= self.ticks:
            return true
        return self._ahead.peek(k, true)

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
