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

import numpy as np

from gantry_twin.controllers.base import AXES
from gantry_twin.models.validation import NON_NEGATIVE, POSITIVE, check_number

__all__ = [
    "AXES",
    "DEFAULT_LIMITS",
    "MECHANICAL_DESYNC_M",
    "Fault",
    "Limits",
    "RunFaultError",
    "SaturationError",
    "Supervisor",
    "Trip",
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
        self._peak = [SATURATED * f for f in force_limits]
        self._following_ticks = _ticks(limits.following_time, dt)
        self._saturation_ticks = _ticks(limits.saturation_time, dt)
        self._over = [0, 0, 0]
        self._saturated = [0, 0, 0]
        self._desync, self._following = limits.desync, limits.following_error

    def _trip(self, k: int, name: str, axis: str | None, reason: str,
              value: float | None = None, limit: float | None = None) -> None:
        raise Trip(Fault(reason, k * self._dt, name, axis, value, limit))

    def check(self, k: int, ref: Sequence[float], meas: Sequence[float],
              force: Sequence[float]) -> None:
        """Tick ``k``: set-point row, encoder readings, commanded forces."""
        # One test on the normal path: NaN and inf propagate through the sums.
        if not math.isfinite(sum(ref) + sum(meas) + sum(force)):
            self._finite(k, "nonfinite_setpoint", "set-point", ref)
            self._finite(k, "nonfinite_measurement", "encoder reading", meas)
            self._finite(k, "nonfinite_force", "force command", force)
        desync = meas[0] - meas[1]
        if abs(desync) > self._desync:
            self._trip(k, "desync_limit", "X1-X2",
                       f"desynchronisation X1 - X2 = {desync * 1e3:+.2f} mm beyond the "
                       f"+-{self.limits.desync * 1e3:g} mm limit", desync, self.limits.desync)
        for i in range(3):
            error = ref[i] - meas[i]
            limit = self._following[i]
            self._over[i] = self._over[i] + 1 if abs(error) > limit else 0
            if self._over[i] >= self._following_ticks:
                self._trip(k, "following_error", AXES[i],
                           f"following error of {AXES[i]} {error * 1e3:+.3f} mm beyond "
                           f"+-{limit * 1e3:g} mm for {self.limits.following_time * 1e3:g} ms",
                           error, limit)
            self._saturated[i] = self._saturated[i] + 1 if abs(force[i]) >= self._peak[i] else 0
            if self._saturated[i] >= self._saturation_ticks:
                self._trip(k, "force_saturation", AXES[i],
                           f"motor of {AXES[i]} at its peak force for "
                           f"{self.limits.saturation_time * 1e3:g} ms", force[i],
                           self._peak[i] / SATURATED)

    def _finite(self, k: int, name: str, what: str, values: Sequence[float]) -> None:
        if math.isfinite(sum(values)):  # one call on the normal path; NaN and inf propagate
            return
        for i, value in enumerate(values):
            if not math.isfinite(value):
                axis = AXES[i % 3]
                self._trip(k, name, axis, f"{what} of {axis} is {value!r}", value)


def saturated_time(force: np.ndarray, force_limits: Sequence[float], dt: float) -> float:
    """Time during which some motor was at its peak force in a recording, s."""
    peak = SATURATED * np.asarray(force_limits)
    return float(np.any(np.abs(force) >= peak, axis=1).sum() * dt)
