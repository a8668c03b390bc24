"""Point-to-point set-points: trapezoidal velocity, optionally with jerk time.

A jerk time T_j is the paper's third-order profile (jerk = a_max / T_j): it is
the trapezoidal profile averaged over a sliding window of T_j. Such an average
has a zero gain at 1/T_j, which is why a 26.5 ms jerk time cancels the 37.7 Hz
base resonance. Sampling is exact (closed-form piecewise polynomials), so a
reference sample k is the set-point at t_k = k / rate, no interpolation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.models.validation import check_fields

__all__ = ["Reference", "TrapezoidalProfile", "point_to_point"]


@dataclasses.dataclass(frozen=True)
class TrapezoidalProfile:
    """Rest-to-rest move over ``distance`` >= 0 with limits ``v_max``, ``a_max``.

    Attributes:
      distance: length of the move, m.
      v_max: velocity limit, m/s.
      a_max: acceleration limit, m/s^2.
      jerk_time: time for the acceleration to ramp 0 -> a_max, s (0: trapezoid).
    """

    distance: float
    v_max: float
    a_max: float
    jerk_time: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, positive=("v_max", "a_max"), non_negative=("distance", "jerk_time"))

    @property
    def _phases(self) -> tuple[float, float, float]:
        """Acceleration time, cruise end time and total time of the trapezoid, s."""
        t_acc = min(self.v_max / self.a_max, math.sqrt(self.distance / self.a_max))
        v_peak = self.a_max * t_acc
        t_cruise = (self.distance - v_peak * t_acc) / v_peak if v_peak > 0.0 else 0.0
        return t_acc, t_acc + t_cruise, 2.0 * t_acc + t_cruise

    @property
    def duration(self) -> float:
        """Time from the start of the move until it is at rest at the end, s."""
        return self._phases[2] + self.jerk_time

    def _trapezoid(self, t: np.ndarray, order: int) -> np.ndarray:
        """Acceleration (order 0) ... integral of position (order 3) of the trapezoid."""
        t_acc, t_dec, t_end = self._phases
        starts = np.array([0.0, t_acc, t_dec, t_end])
        accels = np.array([self.a_max, 0.0, -self.a_max, 0.0])
        # State at each segment start: [a, v, p, P] with P the integral of p.
        state = np.zeros((4, 4))
        for i in range(1, 4):
            tau = starts[i] - starts[i - 1]
            a, v, p, big_p = accels[i - 1], *state[i - 1, 1:]
            state[i] = [accels[i], v + a * tau,
                        p + v * tau + a * tau**2 / 2.0,
                        big_p + p * tau + v * tau**2 / 2.0 + a * tau**3 / 6.0]
        state[0, 0] = accels[0]
        # At rest at the end exactly, whatever the rounding of the phases.
        state[3, 1:3] = 0.0, self.distance
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, 3)
        tau = t - starts[index]
        a, v, p, big_p = (state[index, j] for j in range(4))
        before = t < 0.0
        tau = np.where(before, 0.0, tau)
        a = np.where(before, 0.0, a)
        terms = (
            a,
            v + a * tau,
            p + v * tau + a * tau**2 / 2.0,
            big_p + p * tau + v * tau**2 / 2.0 + a * tau**3 / 6.0,
        )
        return terms[order]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s) and acceleration (m/s^2) at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if self.distance == 0.0:
            zero = np.zeros_like(t)
            return zero, zero.copy(), zero.copy()
        if self.jerk_time == 0.0:
            return self._trapezoid(t, 2), self._trapezoid(t, 1), self._trapezoid(t, 0)
        shifted = t - self.jerk_time

        def window(order: int) -> np.ndarray:
            return (self._trapezoid(t, order) - self._trapezoid(shifted, order)) / self.jerk_time

        return window(3), window(2), window(1)


@dataclasses.dataclass(frozen=True)
class Reference:
    """Set-points of (X1, X2, Y) at the control ticks t_k = k / rate.

    Attributes:
      time: tick times, s, shape (N,).
      position, velocity, acceleration: m, m/s, m/s^2, shape (N, 3), columns X1, X2, Y.
      motion_start, motion_end: when the move starts and is at rest again, s.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    motion_start: float
    motion_end: float

    def rows(self) -> list[list[float]]:
        """Per tick: [x1, x2, y, vx1, vx2, vy, ax1, ax2, ay] as Python floats.

        Built once before a run so the control callback indexes a list instead
        of slicing arrays.
        """
        return np.hstack([self.position, self.velocity, self.acceleration]).tolist()


def point_to_point(start: tuple[float, float], end: tuple[float, float], *, v_max: float,
                   a_max: float, jerk_time: float, dwell: float, rate_hz: float,
                   lead_in: float = 0.01) -> Reference:
    """Straight-line move of X (= X1 = X2) and Y, all axes time- and phase-synchronised.

    The axis with the longest travel uses the limits; the others follow the same
    normalised profile, so the tool point moves on a straight line.

    Args:
      start, end: (X, Y) at rest, m.
      v_max, a_max, jerk_time: limits of the longest axis, m/s, m/s^2, s.
      dwell: time at rest after the move, s.
      rate_hz: control rate, Hz.
      lead_in: time at rest before the move, s.
    """
    delta = np.array([end[0] - start[0], end[0] - start[0], end[1] - start[1]])
    longest = float(np.max(np.abs(delta)))
    profile = TrapezoidalProfile(longest, v_max, a_max, jerk_time)
    n = math.ceil((lead_in + profile.duration + dwell) * rate_hz) + 1
    time = np.arange(n) / rate_hz
    p, v, a = profile.sample(time - lead_in)
    scale = delta / longest if longest > 0.0 else np.zeros(3)
    origin = np.array([start[0], start[0], start[1]])
    return Reference(
        time=time,
        position=origin + np.outer(p, scale),
        velocity=np.outer(v, scale),
        acceleration=np.outer(a, scale),
        motion_start=lead_in,
        motion_end=lead_in + profile.duration,
    )
