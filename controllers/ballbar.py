"""Ballbar set-points (Fig. 7): clockwise circles with a jerk-limited path speed.

The tool point runs ``laps`` circles: the first while the path speed rises
from rest, the middle ones at constant speed, the last while it falls back
to rest. Each speed ramp is the smoothest third-order ramp (triangular
tangential acceleration) and covers exactly one lap. ruckig plans axis moves,
not arcs, so the path and its speed are computed here in closed form.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.models.validation import check_fields

from .profiles import PiecewiseJerk, s_curve_ramp, sample_move
from .setpoint import Reference

__all__ = ["BallbarPath", "ballbar"]


@dataclasses.dataclass(frozen=True)
class BallbarPath:
    """Clockwise circles of the tool point.

    Attributes:
      center: (X, Y) of the circle, m.
      radius: m.
      speed: path speed of the constant-speed laps, m/s.
      laps: number of circles, >= 2 (one accelerating, one decelerating).
      start_angle: where the tool starts on the circle, rad from +X
        (pi/2: at the top).
    """

    center: tuple[float, float]
    radius: float
    speed: float
    laps: int = 3
    start_angle: float = math.pi / 2.0

    def __post_init__(self) -> None:
        check_fields(self, positive=("radius", "speed"))
        if isinstance(self.laps, bool) or not isinstance(self.laps, int) or self.laps < 2:
            raise ValueError(f"'laps' must be a whole number >= 2, got {self.laps!r}")

    @property
    def lap_length(self) -> float:
        """Circumference, m."""
        return 2.0 * math.pi * self.radius

    def speed_profile(self) -> PiecewiseJerk:
        """Path distance (m), speed (m/s) and tangential acceleration (m/s^2) against time."""
        ramp = s_curve_ramp(self.speed, 2.0 * self.lap_length / self.speed)
        t_ramp = ramp.duration
        t_cruise = (self.laps - 2) * self.lap_length / self.speed
        jerk, peak = ramp.jerks[0], ramp.accelerations[1]
        return PiecewiseJerk(
            starts=(0.0, t_ramp / 2.0, t_ramp, t_ramp + t_cruise, t_ramp * 1.5 + t_cruise),
            jerks=(jerk, -jerk, 0.0, -jerk, jerk),
            accelerations=(0.0, peak, 0.0, 0.0, -peak),
            duration=2.0 * t_ramp + t_cruise,
        )

    def peak_acceleration(self) -> float:
        """Largest acceleration magnitude of the tool point, m/s^2 (tangential and centripetal)."""
        profile = self.speed_profile()
        _, v, a_t = profile.sample(np.linspace(0.0, profile.duration, 4001))
        return float(np.max(np.hypot(a_t, v * v / self.radius)))

    def check_acceleration(self, a_max: float) -> None:
        """Raises ``ValueError`` if the circles need more than ``a_max`` (m/s^2)."""
        peak = self.peak_acceleration()
        if peak > a_max:
            raise ValueError(f"ballbar at {self.speed!r} m/s on a {self.radius!r} m radius "
                             f"needs {peak:.3g} m/s^2, more than 'a_max' = {a_max!r}")

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tool-point position, velocity, acceleration (X, Y) at ``t``, shapes (N, 2)."""
        s, v, a_t = sample_move(self.speed_profile(), self.laps * self.lap_length, t)
        angle = self.start_angle - s / self.radius  # clockwise
        cos, sin = np.cos(angle), np.sin(angle)
        position = np.column_stack([self.center[0] + self.radius * cos,
                                    self.center[1] + self.radius * sin])
        tangent = np.column_stack([sin, -cos])
        normal = np.column_stack([cos, sin])  # outward
        velocity = v[:, None] * tangent
        acceleration = a_t[:, None] * tangent - (v * v / self.radius)[:, None] * normal
        return position, velocity, acceleration


def ballbar(path: BallbarPath, *, a_max: float, dwell: float, rate_hz: float,
            lead_in: float = 0.01) -> Reference:
    """Set-points of X1 = X2 = X and Y along ``path``.

    Args:
      path: the circles.
      a_max: limit on the tool point's acceleration magnitude, m/s^2.
      dwell: time at rest after the last lap, s.
      rate_hz: control rate, Hz.
      lead_in: time at rest before the first lap, s.

    Raises:
      ValueError: the speed and radius need more than ``a_max``.
    """
    path.check_acceleration(a_max)
    duration = path.speed_profile().duration
    n = math.ceil((lead_in + duration + dwell) * rate_hz) + 1
    time = np.arange(n) / rate_hz
    position, velocity, acceleration = path.sample(np.maximum(time - lead_in, 0.0))
    at_rest = time < lead_in
    velocity[at_rest] = 0.0
    acceleration[at_rest] = 0.0

    def axes(xy: np.ndarray) -> np.ndarray:
        return np.column_stack([xy[:, 0], xy[:, 0], xy[:, 1]])

    return Reference(time=time, position=axes(position), velocity=axes(velocity),
                     acceleration=axes(acceleration), motion_start=lead_in,
                     motion_end=lead_in + duration)
