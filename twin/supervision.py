"""Drive supervision: the trips an industrial gantry axis pair has.

Modelled on the monitoring of Beckhoff TwinCAT NC and Aerotech gantry axes:
a desynchronisation (yaw) limit between the two X drives below the
mechanical one, a following-error limit per axis that must be exceeded for
a filter time before it trips, a limit on how long a motor may stay at its
peak force, and non-finite set-points, measurements or forces. MuJoCo's
own warning counters (bad qacc, ...) are watched by the runner.

A trip stops every axis of the gantry at once: the runner zeroes all three
motor commands together, so one X drive is never left pushing against the
other through the flexures.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from gantry_twin.controllers.base import AXES
from gantry_twin.controllers.kit import as_row
from gantry_twin.models.compiled import compiled
from gantry_twin.models.validation import NON_NEGATIVE, POSITIVE, check_number

from .build import ACTUATORS
from .friction import JOINTS

if TYPE_CHECKING:
    from .machine import GantryTwin

__all__ = [
    "AXES",
    "DEFAULT_LIMITS",
    "FAULTS",
    "MECHANICAL_DESYNC_M",
    "TRIPS",
    "Fault",
    "Limits",
    "RunFaultError",
    "SaturationError",
    "Supervisor",
    "Trip",
    "supervise",
    "warning_fault",
]

MECHANICAL_DESYNC_M = 0.060
"""Mechanical limit of |X1 - X2|, m (section 2.4: +-60 mm, yaw about +-0.1 rad)."""
SATURATED = 0.999
"""A command at or beyond this share of the peak force counts as saturated."""


@dataclasses.dataclass(frozen=True)
class Fault:
    """Why a run stopped early.

    Attributes:
      reason: what happened, one line.
      time: simulation time of the tick that tripped (or the last complete one), s.
      name: the fault: desync_limit, following_error, force_saturation,
        nonfinite_setpoint, nonfinite_measurement, nonfinite_force,
        mujoco_warning, mujoco_error, controller_error (the controller raised) or
        bad_controller_output (it returned something other than three finite floats) or
        interrupted (SIGINT or SIGTERM).
      axis: X1, X2, Y, X1-X2, or None when no axis is to blame.
      value, limit: the supervised quantity and its limit (SI units), when there is one.
    """

    reason: str
    time: float
    name: str = "controller_error"
    axis: str | None = None
    value: float | None = None
    limit: float | None = None


class Trip(Exception):  # noqa: N818 (a trip is what drives call it, not an error)
    """Raised inside the control callback to stop the run; carries the fault."""

    def __init__(self, fault: Fault) -> None:
        super().__init__(fault.reason)
        self.fault = fault


class RunFaultError(RuntimeError):
    """A run that must be whole (an identification run, a map traverse) stopped on a
    fault: a diverged machine, a limit, a signal."""

    def __init__(self, what: str, fault: Fault) -> None:
        super().__init__(f"{what} faulted: {fault.name} at t = {fault.time:.4f} s: "
                         f"{fault.reason}")
        self.fault = fault


class SaturationError(RuntimeError):
    """A motor reached its force limit in a run that must stay below it (an experiment
    whose amplitudes were too large)."""


@dataclasses.dataclass(frozen=True)
class Limits:
    """Supervision limits.

    Attributes:
      desync: software limit of |X1 - X2|, m; below the mechanical 60 mm.
      following_error: limit of |set-point - encoder| for X1, X2, Y, m.
      following_time: time the following error must stay beyond its limit
        to trip (the drive's filter time), s.
      saturation_time: time a motor may stay at its peak force, s.
    """

    desync: float = 0.040
    following_error: tuple[float, float, float] = (5e-3, 5e-3, 5e-3)
    following_time: float = 5e-3
    saturation_time: float = 0.01

    def __post_init__(self) -> None:
        check_number("desync", self.desync, POSITIVE)
        if self.desync >= MECHANICAL_DESYNC_M:
            raise ValueError(f"'desync' must be below the mechanical limit "
                             f"{MECHANICAL_DESYNC_M} m, got {self.desync!r}")
        errors = self.following_error
        if not isinstance(errors, tuple | list) or len(errors) != 3:
            raise ValueError(f"'following_error' must be three limits in m, got {errors!r}")
        object.__setattr__(self, "following_error",
                           tuple(check_number("following_error", e, POSITIVE) for e in errors))
        check_number("following_time", self.following_time, NON_NEGATIVE)
        check_number("saturation_time", self.saturation_time, NON_NEGATIVE)


DEFAULT_LIMITS = Limits()


def _ticks(seconds: float, dt: float) -> int:
    return max(1, round(seconds / dt))


TRIPS = ("", "nonfinite_setpoint", "nonfinite_measurement", "nonfinite_force", "desync_limit",
         "following_error", "force_saturation")
"""The supervision's trips by code (0: none), as :func:`supervise` returns them."""
_DESYNC, _FOLLOWING, _SATURATION = 4, 5, 6
FAULTS = (*TRIPS[1:], "mujoco_warning", "mujoco_error", "controller_error",
          "bad_controller_output", "controller_timeout", "interrupted")
"""Every :attr:`Fault.name` a run can stop with (the trips first, in their order)."""


@compiled
def _first_nonfinite(values: np.ndarray) -> int:
    for i in range(values.shape[0]):
        if not math.isfinite(values[i]):
            return i
    return -1


@compiled
def supervise(limits: np.ndarray, counts: np.ndarray, ref: np.ndarray, meas: np.ndarray,
              force: np.ndarray) -> tuple[int, int, float]:
    """One tick's checks: (trip code in ``TRIPS`` or 0, axis index, the value that tripped).

    ``limits``: desync (m), following errors X1, X2, Y (m), following and saturation
    ticks, peak forces F1, F2, Fy (N); ``counts``: ticks beyond the following limit and
    ticks at the peak, per axis (updated).
    """
    # One test on the normal path: NaN and inf propagate through the sums.
    if not math.isfinite(np.sum(ref) + np.sum(meas) + np.sum(force)):
        for code, values in ((1, ref), (2, meas), (3, force)):
            i = _first_nonfinite(values)
            if i >= 0:
                return code, i % 3, values[i]
    desync = meas[0] - meas[1]
    if abs(desync) > limits[0]:
        return _DESYNC, -1, desync
    for i in range(3):
        error = ref[i] - meas[i]
        counts[i] = counts[i] + 1.0 if abs(error) > limits[1 + i] else 0.0
        if counts[i] >= limits[4]:
            return _FOLLOWING, i, error
        counts[3 + i] = counts[3 + i] + 1.0 if abs(force[i]) >= limits[6 + i] else 0.0
        if counts[3 + i] >= limits[5]:
            return _SATURATION, i, force[i]
    return 0, -1, 0.0


class Supervisor:
    """Checks one tick at a time; raises :class:`Trip` on the first violated limit.

    Args:
      limits: what to enforce.
      force_limits: peak forces F1, F2, Fy, N.
      dt: control period, s.
    """

    def __init__(self, limits: Limits, force_limits: Sequence[float], dt: float) -> None:
        self.limits = limits
        self._dt = dt
        peak = [SATURATED * f for f in force_limits]
        self.bounds = np.array([limits.desync, *limits.following_error,
                                _ticks(limits.following_time, dt),
                                _ticks(limits.saturation_time, dt), *peak])
        """The ``limits`` argument of :func:`supervise`."""
        self.counts = np.zeros(6)
        """Its ``counts``: this run's."""

    def check(self, k: int, ref: Sequence[float], meas: Sequence[float],
              force: Sequence[float]) -> None:
        """Tick ``k``: set-point row, encoder readings, commanded forces."""
        code, axis, value = supervise(self.bounds, self.counts, as_row(ref), as_row(meas),
                                      as_row(force))
        if code:
            raise Trip(self.fault(k, code, axis, value))

    def fault(self, k: int, code: int, axis: int, value: float) -> Fault:
        """The fault of trip ``code`` (``TRIPS``) at tick ``k`` on axis index ``axis``."""
        name, time, limits, value = TRIPS[code], k * self._dt, self.limits, float(value)
        if code < _DESYNC:
            what = ("set-point", "encoder reading", "force command")[code - 1]
            return Fault(f"{what} of {AXES[axis]} is {value!r}", time, name, AXES[axis], value)
        if code == _DESYNC:
            return Fault(f"desynchronisation X1 - X2 = {value * 1e3:+.2f} mm beyond the "
                         f"+-{limits.desync * 1e3:g} mm limit", time, name, "X1-X2", value,
                         limits.desync)
        if code == _FOLLOWING:
            limit = limits.following_error[axis]
            return Fault(f"following error of {AXES[axis]} {value * 1e3:+.3f} mm beyond "
                         f"+-{limit * 1e3:g} mm for {limits.following_time * 1e3:g} ms",
                         time, name, AXES[axis], value, limit)
        return Fault(f"motor of {AXES[axis]} at its peak force for "
                     f"{limits.saturation_time * 1e3:g} ms", time, name, AXES[axis], value,
                     float(self.bounds[6 + axis]) / SATURATED)


def warning_fault(twin: GantryTwin, time: float) -> Fault:
    """The MuJoCo warnings raised since the last tick (at ``time``, s), as a fault naming
    the axis."""
    numbers = twin.data.warning.number
    raised = [int(i) for i in np.flatnonzero(numbers)]
    names = ", ".join(mujoco.mjtWarning(i).name.removeprefix("mjWARN_") for i in raised)
    # The cause comes first in MuJoCo's order of computation: a bad control, then
    # a bad acceleration; the bad qpos and qvel follow from them.
    order = [mujoco.mjtWarning.mjWARN_BADCTRL, mujoco.mjtWarning.mjWARN_BADQACC]
    cause = next((int(w) for w in order if numbers[w]), raised[0])
    info = int(twin.data.warning[cause].lastinfo)
    model, axis = twin.model, None
    if cause == mujoco.mjtWarning.mjWARN_BADCTRL and 0 <= info < model.nu:
        axis = _AXIS_OF[model.actuator(info).name]
    elif 0 <= info < model.nv:
        joint = model.joint(int(model.dof_jntid[info])).name
        axis = _AXIS_OF.get(joint, joint)
    what = "actuator" if cause == mujoco.mjtWarning.mjWARN_BADCTRL else "dof"
    return Fault(f"MuJoCo warning {names} ({what} {info})", time, "mujoco_warning", axis)


_AXIS_OF = dict(zip(JOINTS + ACTUATORS, AXES * 2, strict=True))


def saturated_time(force: np.ndarray, force_limits: Sequence[float], dt: float) -> float:
    """Time during which some motor was at its peak force in a recording, s."""
    peak = SATURATED * np.asarray(force_limits)
    return float(np.any(np.abs(force) >= peak, axis=1).sum() * dt)
