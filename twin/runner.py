"""Headless simulation loop: the controller runs in MuJoCo's control callback.

Timing (one control period T_c = 1 / rate, an integer number of physics steps):
at tick k, time t_k = k T_c, the callback reads the encoders at t_k, takes
reference sample k (the set-point at t_k), and sets forces that MuJoCo holds
over [t_k, t_k+1). Row k of a :class:`Recording` holds exactly these.

``mujoco.set_mjcb_control`` is one hook per process, so one simulation runs
at a time per process; the hook is always removed, also on exceptions.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from gantry_twin.controllers.base import Controller
from gantry_twin.controllers.setpoint import Reference

from .machine import GantryTwin

__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "Fault",
    "Recording",
    "SimulationBusyError",
    "control_callback_installed",
    "simulate",
]

DEFAULT_CONTROL_RATE_HZ = 10_000.0

_CALLS_PER_STEP = {int(mujoco.mjtIntegrator.mjINT_RK4): 4}
"""mj_forward evaluations (hence control callbacks) per mj_step, by integrator."""


class SimulationBusyError(RuntimeError):
    """Another control callback is installed in this process."""


@dataclasses.dataclass(frozen=True)
class Fault:
    """Why a run stopped early.

    Attributes:
      reason: what happened, one line.
      time: simulation time of the last complete tick, s.
    """

    reason: str
    time: float


@dataclasses.dataclass(frozen=True)
class Recording:
    """One row per control tick, up to the end of the run or the fault.

    Attributes:
      reference: the set-points the run followed (all planned ticks).
      time: tick times t_k, s, shape (n,).
      position, velocity: encoder readings X1, X2, Y at t_k, m and m/s, (n, 3).
      force: motor forces F1, F2, Fy commanded at t_k, N, (n, 3).
      yaw: cross-arm yaw Θ at t_k (true state, not an encoder), rad, (n,).
      fault: why the run stopped early, or None.
    """

    reference: Reference
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    yaw: np.ndarray
    fault: Fault | None = None

    @property
    def ticks(self) -> int:
        """Number of recorded ticks."""
        return len(self.time)

    @property
    def sync_error(self) -> np.ndarray:
        """Synchronisation error X1 - X2 at each tick, m."""
        return self.position[:, 0] - self.position[:, 1]

    @property
    def tracking_error(self) -> np.ndarray:
        """Reference minus encoder position of X1, X2, Y, m, (n, 3)."""
        return self.reference.position[: self.ticks] - self.position


def control_callback_installed() -> bool:
    """True while some control callback is installed in this process."""
    return mujoco.get_mjcb_control() is not None


def _refuse_if_busy() -> None:
    if control_callback_installed():
        raise SimulationBusyError("a MuJoCo control callback is already installed in this process")


@contextlib.contextmanager
def _installed(callback: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> Iterator[None]:
    _refuse_if_busy()
    mujoco.set_mjcb_control(callback)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(None)


def _substeps(model: mujoco.MjModel, rate_hz: float) -> int:
    period = 1.0 / rate_hz
    steps = round(period / model.opt.timestep)
    if steps < 1 or abs(steps * model.opt.timestep - period) > 1e-9 * period:
        raise ValueError(f"control rate {rate_hz!r} Hz: the physics timestep "
                         f"{model.opt.timestep!r} s must divide the control period")
    return steps


def _make_callback(twin: GantryTwin, controller: Controller, reference: Reference,
                   substeps: int, buffers: dict[str, np.ndarray], done: list[int]
                   ) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """The per-step hook: cheap on non-tick calls, no array allocation on ticks."""
    data = twin.data
    encoders = data.sensordata[twin.encoder_slice]  # views, made once
    ctrl, qpos = data.ctrl, data.qpos
    yaw_index = int(twin.model.joint("flex1").qposadr[0])
    meas_buf, force_buf, yaw_buf = buffers["meas"], buffers["force"], buffers["yaw"]
    rows = reference.rows()
    update = controller.update
    period = _CALLS_PER_STEP.get(int(twin.model.opt.integrator), 1) * substeps
    countdown = 1

    def callback(model: mujoco.MjModel, d: mujoco.MjData) -> None:
        nonlocal countdown
        countdown -= 1
        if countdown:
            return
        countdown = period
        k = done[0]
        meas = encoders.tolist()
        ctrl[:] = update(rows[k], meas)
        meas_buf[k] = encoders
        force_buf[k] = ctrl
        yaw_buf[k] = qpos[yaw_index]
        done[0] = k + 1

    return callback


def simulate(twin: GantryTwin, controller: Controller, reference: Reference, *,
             control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ, chunk_ticks: int = 500
             ) -> Recording:
    """Runs ``controller`` on ``twin`` along ``reference``, one tick per sample.

    The stage starts at rest at the first reference sample. MuJoCo warnings
    (bad qacc, ...) and exceptions raised by the controller stop the run
    cleanly; the returned recording then holds the ticks before the fault.

    Args:
      twin: the machine (its state is reset).
      controller: the control law, called from the MuJoCo control callback.
      reference: set-points sampled at ``control_rate_hz``.
      control_rate_hz: control rate, Hz; the physics timestep must divide it.
      chunk_ticks: ticks stepped in C between two checks for warnings.
    """
    _refuse_if_busy()  # before any mj_forward would call the foreign hook
    substeps = _substeps(twin.model, control_rate_hz)
    if not np.allclose(np.diff(reference.time[:2]), 1.0 / control_rate_hz):
        raise ValueError("reference is not sampled at the control rate")
    n = len(reference.time)
    buffers = {"meas": np.zeros((n, 6)), "force": np.zeros((n, 3)), "yaw": np.zeros(n)}
    done = [0]
    twin.reset(*reference.position[0])
    controller.reset()
    callback = _make_callback(twin, controller, reference, substeps, buffers, done)
    fault = None
    model, data = twin.model, twin.data
    with _installed(callback):
        try:
            while done[0] < n:
                with twin.physics.check_invalid_state():
                    mujoco.mj_step(model, data, nstep=min(chunk_ticks, n - done[0]) * substeps)
        except PhysicsError as error:
            fault = Fault(f"MuJoCo: {error}".splitlines()[0], _last_tick(done, control_rate_hz))
        except Exception as error:
            fault = Fault(f"controller {type(error).__name__}: {error}",
                          _last_tick(done, control_rate_hz))
    k = done[0]
    meas = buffers["meas"][:k]
    return Recording(reference=reference, time=reference.time[:k], position=meas[:, :3],
                     velocity=meas[:, 3:], force=buffers["force"][:k], yaw=buffers["yaw"][:k],
                     fault=fault)


def _last_tick(done: list[int], rate_hz: float) -> float:
    return max(done[0] - 1, 0) / rate_hz
