"""One-dimensional motion profiles, sampled exactly at any time.

A profile is piecewise constant jerk: on each segment the acceleration is
linear, the velocity quadratic, the position cubic, so a sample is the closed
form at that instant, not an interpolation. Acceleration may jump between
segments (jerk time 0: the trapezoidal profile of Fig. 6).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

from gantry_twin.models.validation import check_fields

__all__ = ["PiecewiseJerk", "jerk_limited", "s_curve_ramp", "sample_move", "trapezoid"]


@dataclasses.dataclass(frozen=True)
class PiecewiseJerk:
    """Rest-to-state motion from position 0 at t = 0 along constant-jerk segments.

    Attributes:
      starts: segment start times, s, increasing, starts[0] = 0.
      jerks: jerk on each segment, m/s^3.
      accelerations: acceleration at the start of each segment, m/s^2.
      duration: end of the last segment, s; after it the state coasts with
        the last velocity and zero acceleration.
    """

    starts: tuple[float, ...]
    jerks: tuple[float, ...]
    accelerations: tuple[float, ...]
    duration: float

    def __post_init__(self) -> None:
        if not len(self.starts) == len(self.jerks) == len(self.accelerations) >= 1:
            raise ValueError("starts, jerks and accelerations must have one entry per segment")
        steps = zip(self.starts, self.starts[1:], strict=False)
        if self.starts[0] != 0.0 or any(b < a for a, b in steps):
            raise ValueError("segment starts must begin at 0 and increase")

    def _initial_states(self) -> np.ndarray:
        """[v, p] at each segment start, integrated exactly."""
        bounds = (*self.starts[1:], self.duration)
        state = np.zeros((len(self.starts) + 1, 2))
        for i, (t0, t1) in enumerate(zip(self.starts, bounds, strict=True)):
            tau, a, j = t1 - t0, self.accelerations[i], self.jerks[i]
            v, p = state[i]
            state[i + 1] = (v + a * tau + j * tau**2 / 2.0,
                            p + v * tau + a * tau**2 / 2.0 + j * tau**3 / 6.0)
        return state

    @property
    def final_position(self) -> float:
        """Position at ``duration``, m."""
        return float(self._initial_states()[-1, 1])

    @property
    def final_velocity(self) -> float:
        """Velocity at ``duration``, m/s."""
        return float(self._initial_states()[-1, 0])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s), acceleration (m/s^2) at times ``t`` (s).

        Before 0 the state is at rest at 0; after ``duration`` it coasts.
        """
        t = np.asarray(t, dtype=float)
        state = self._initial_states()
        starts = np.array((*self.starts, self.duration))
        jerks = np.array((*self.jerks, 0.0))
        accels = np.array((*self.accelerations, 0.0))
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        before = t < 0.0
        tau = np.where(before, 0.0, t - starts[index])
        j = np.where(before, 0.0, jerks[index])
        a0 = np.where(before, 0.0, accels[index])
        v0, p0 = state[index, 0], state[index, 1]
        position = p0 + v0 * tau + a0 * tau**2 / 2.0 + j * tau**3 / 6.0
        velocity = v0 + a0 * tau + j * tau**2 / 2.0
        return position, velocity, a0 + j * tau


def sample_move(profile: PiecewiseJerk, distance: float, t: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples a rest-to-rest ``profile`` over ``distance`` (m): exactly at rest after its end."""
    p, v, a = profile.sample(np.minimum(t, profile.duration))
    done = t >= profile.duration  # whatever the rounding of the phase times
    return np.where(done, distance, p), np.where(done, 0.0, v), np.where(done, 0.0, a)


def trapezoid(distance: float, v_max: float, a_max: float) -> PiecewiseJerk:
    """Time-optimal rest-to-rest move with acceleration steps (no jerk limit).

    Args:
      distance: length of the move, >= 0, m.
      v_max: velocity limit, m/s. a_max: acceleration limit, m/s^2.
    """
    _Limits(distance, v_max, a_max, 0.0)
    t_acc = min(v_max / a_max, math.sqrt(distance / a_max))
    v_peak = a_max * t_acc
    t_cruise = max((distance - v_peak * t_acc) / v_peak, 0.0) if v_peak > 0.0 else 0.0
    t_dec = t_acc + t_cruise
    return PiecewiseJerk(starts=(0.0, t_acc, t_dec), jerks=(0.0, 0.0, 0.0),
                         accelerations=(a_max, 0.0, -a_max), duration=t_dec + t_acc)


def s_curve_ramp(v_final: float, duration: float) -> PiecewiseJerk:
    """From rest to ``v_final`` (m/s) in ``duration`` (s) with a triangular acceleration.

    The smoothest third-order ramp: the acceleration rises linearly to
    2 v_final / duration and falls back to zero; it covers v_final duration / 2.
    """
    if not (math.isfinite(v_final) and math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"ramp needs a finite v_final and duration > 0, got "
                         f"{v_final!r}, {duration!r}")
    peak = 2.0 * v_final / duration
    jerk = 2.0 * peak / duration
    return PiecewiseJerk(starts=(0.0, duration / 2.0), jerks=(jerk, -jerk),
                         accelerations=(0.0, peak), duration=duration)


@dataclasses.dataclass(frozen=True)
class _Limits:
    distance: float
    v_max: float
    a_max: float
    jerk_time: float

    def __post_init__(self) -> None:
        check_fields(self, positive=("v_max", "a_max"), non_negative=("distance", "jerk_time"))


def jerk_limited(delta: Sequence[float], v_max: float, a_max: float,
                 jerk_time: float) -> Trajectory:
    """Phase-synchronised, time-optimal jerk-limited rest-to-rest move with ruckig.

    All axes share one normalised profile, so the path is a straight line;
    the limits apply to the axis with the longest travel.

    Args:
      delta: travel of each axis, m.
      v_max, a_max: limits, m/s, m/s^2; jerk = a_max / jerk_time, m/s^3.
      jerk_time: time for the acceleration to ramp 0 -> a_max, > 0, s.

    Returns:
      A ruckig trajectory starting at 0 (``at_time(t)`` -> position, velocity,
      acceleration lists).
    """
    _Limits(max(abs(d) for d in delta), v_max, a_max, jerk_time)
    if jerk_time <= 0.0:
        raise ValueError(f"'jerk_time' must be > 0 for a jerk-limited move, got {jerk_time!r}")
    dofs = len(delta)
    request = InputParameter(dofs)
    request.current_position = [0.0] * dofs
    request.target_position = list(delta)
    request.max_velocity = [v_max] * dofs
    request.max_acceleration = [a_max] * dofs
    request.max_jerk = [a_max / jerk_time] * dofs
    request.synchronization = Synchronization.Phase
    trajectory = Trajectory(dofs)
    result = Ruckig(dofs).calculate(request, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise ValueError(f"ruckig could not plan the move: {result}")
    return trajectory
