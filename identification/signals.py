"""What the estimators see: encoder readings and commanded forces, per hold interval.

The force commanded at tick k acts over [t_k, t_k+1), so it is paired with
the mean acceleration over that interval, (v_k+1 - v_k) / dt, and with the
mid-interval velocity and position. For a zero-order-held force this pairing
is exact; sampled accelerations would lag by half a period.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.twin import Recording

__all__ = ["Signals", "coulomb_sign"]

STANDSTILL_M_S = 5e-3
"""Below this speed an axis counts as not sliding: its Coulomb friction is not c_c sign(v)."""


def coulomb_sign(velocity: np.ndarray) -> np.ndarray:
    """sign(v), 0 within +-STANDSTILL_M_S where friction is not the sliding law."""
    return np.where(np.abs(velocity) < STANDSTILL_M_S, 0.0, np.sign(velocity))


@dataclasses.dataclass(frozen=True)
class Signals:
    """Per-interval measurements of a recording, shape (n - 1,) or (n - 1, 3).

    Attributes:
      time: interval start t_k, s.
      force: commanded F1, F2, Fy, N.
      position, velocity: mid-interval encoder X1, X2, Y, m and m/s.
      acceleration: mean acceleration over the interval, m/s^2.
      theta, omega, alpha: yaw from the encoders (eq. 1) and its rate and
        acceleration, rad, rad/s, rad/s^2.
      torque: (F1 - F2) L_b/2 cos Θ, the motors' yaw torque, N m.
      rail_spacing: L_b, m (geometry, measured by the user).
    """

    time: np.ndarray
    force: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    torque: np.ndarray
    rail_spacing: float

    @classmethod
    def from_recording(cls, recording: Recording, rail_spacing: float,
                       interval: int = 1) -> Signals:
        """Encoder positions and velocities and commanded forces only.

        Args:
          recording: the run.
          rail_spacing: L_b, m.
          interval: ticks per interval. Over N ticks the mean force still pairs
            exactly with the mean acceleration (v_K+N - v_K) / (N dt), while
            the encoder noise in that acceleration falls as 1 / N: regressing
            on a noisy acceleration would bias every mass low.
        """
        n = (recording.ticks - 1) // interval
        dt = float(recording.time[1] - recording.time[0]) * interval
        edges = slice(0, n * interval + 1, interval)
        pos, vel = recording.position[edges], recording.velocity[edges]
        theta_k = np.arcsin((pos[:, 0] - pos[:, 1]) / rail_spacing)
        theta = 0.5 * (theta_k[1:] + theta_k[:-1])
        cos = np.cos(theta)
        omega_k = (vel[:, 0] - vel[:, 1]) / (rail_spacing * np.cos(theta_k))
        force = recording.force[: n * interval].reshape(n, interval, 3).mean(axis=1)
        return cls(
            time=recording.time[: n * interval : interval],
            force=force,
            position=0.5 * (pos[1:] + pos[:-1]),
            velocity=0.5 * (vel[1:] + vel[:-1]),
            acceleration=np.diff(vel, axis=0) / dt,
            theta=theta,
            omega=0.5 * (omega_k[1:] + omega_k[:-1]),
            alpha=np.diff(omega_k) / dt,
            torque=(force[:, 0] - force[:, 1]) * rail_spacing / 2.0 * cos,
            rail_spacing=rail_spacing,
        )

    def friction_torque(self, forces: np.ndarray) -> np.ndarray:
        """Yaw torque of per-axis forces (f1, f2) like :attr:`torque`, N m."""
        return (forces[:, 0] - forces[:, 1]) * self.rail_spacing / 2.0 * np.cos(self.theta)

    def window(self, start: float, end: float, settle: float) -> np.ndarray:
        """Indices of the intervals inside [start + settle, end), one period off each edge."""
        dt = float(self.time[1] - self.time[0])
        first = math.ceil((start + settle) / dt - 1e-9) + 1
        last = math.floor(end / dt + 1e-9) - 2
        return np.arange(first, last + 1) if last >= first else np.arange(0)
