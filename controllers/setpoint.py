"""Set-points of X1, X2 and Y at the control ticks: point-to-point moves.

A reference sample k is the set-point at t_k = k / rate, computed in closed
form (no interpolation). X1 and X2 always share the reference X.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from .profiles import jerk_limited, sample_move, trapezoid

__all__ = ["Reference", "point_to_point"]


@dataclasses.dataclass(frozen=True)
class Reference:
    """Set-points of (X1, X2, Y) at the control ticks t_k = k / rate.

    Attributes:
      time: tick times, s, shape (N,).
      position, velocity, acceleration: the set-point at t_k, m, m/s, m/s^2,
        shape (N, 3), columns X1, X2, Y.
      motion_start, motion_end: when the move starts and is at rest again, s.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    motion_start: float
    motion_end: float

    @property
    def period(self) -> float:
        """Control period, s."""
        return float(self.time[1] - self.time[0])

    def hold_acceleration(self) -> np.ndarray:
        """Mean acceleration over each tick's hold interval [t_k, t_k+1), m/s^2, (N, 3).

        This is the zero-order-hold equivalent: a force that gives it to a
        pure mass over the interval lands exactly on v(t_k+1). The sampled
        acceleration would lag by half a period, v dt/2 of position (100 um
        at 2 m/s and 10 kHz).
        """
        held = np.zeros_like(self.velocity)
        held[:-1] = np.diff(self.velocity, axis=0) / self.period
        return held

    def rows(self) -> list[list[float]]:
        """Per tick: [x1, x2, y, vx1, vx2, vy, ax1, ax2, ay] as Python floats.

        Positions and velocities are the set-point at t_k, accelerations the
        hold-interval means (:meth:`hold_acceleration`). Built once before a
        run so the control callback indexes a list instead of slicing arrays.
        """
        return self.row_array().tolist()

    def row_array(self) -> np.ndarray:
        """:meth:`rows` as one float64 array (ticks, 9)."""
        return np.hstack([self.position, self.velocity, self.hold_acceleration()])


Sampler = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _profile(distance: float, v_max: float, a_max: float, jerk_time: float
             ) -> tuple[Sampler, float]:
    """Sampler of a rest-to-rest move over ``distance`` (at rest before 0) and its duration."""
    if jerk_time == 0.0 or distance == 0.0:
        profile = trapezoid(distance, v_max, a_max)

        def sample_trapezoid(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return sample_move(profile, distance, t)

        return sample_trapezoid, profile.duration
    trajectory = jerk_limited([distance], v_max, a_max, jerk_time)
    duration = float(trajectory.duration)

    def sample_ruckig(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        clipped = np.clip(t, 0.0, duration)
        samples = np.array([[s[0] for s in trajectory.at_time(float(ti))] for ti in clipped])
        return samples[:, 0], samples[:, 1], samples[:, 2]

    return sample_ruckig, duration


def point_to_point(start: tuple[float, float], end: tuple[float, float], *, v_max: float,
                   a_max: float, jerk_time: float, dwell: float, rate_hz: float,
                   lead_in: float = 0.01) -> Reference:
    """Straight-line move of X (= X1 = X2) and Y, time- and phase-synchronised.

    The axis with the longest travel uses the limits; the others follow the
    same normalised profile, so the tool point moves on a straight line. A
    jerk time > 0 gives ruckig's time-optimal jerk-limited profile
    (jerk = a_max / jerk_time); 0 gives the trapezoidal velocity profile.

    Args:
      start, end: (X, Y) at rest, m.
      v_max, a_max, jerk_time: limits of the longest axis, m/s, m/s^2, s.
      dwell: time at rest after the move, s.
      rate_hz: control rate, Hz.
      lead_in: time at rest before the move, s.
    """
    delta = np.array([end[0] - start[0], end[0] - start[0], end[1] - start[1]])
    longest = float(np.max(np.abs(delta)))
    sample, duration = _profile(longest, v_max, a_max, jerk_time)
    n = math.ceil((lead_in + duration + dwell) * rate_hz) + 1
    time = np.arange(n) / rate_hz
    p, v, a = sample(time - lead_in)
    scale = delta / longest if longest > 0.0 else np.zeros(3)
    return Reference(
        time=time,
        position=np.array([start[0], start[0], start[1]]) + np.outer(p, scale),
        velocity=np.outer(v, scale),
        acceleration=np.outer(a, scale),
        motion_start=lead_in,
        motion_end=lead_in + duration,
    )
