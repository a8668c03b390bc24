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
import scipy.signal

from gantry_twin.models.realism import Drive
from gantry_twin.twin import Recording

__all__ = ["STANDSTILL_M_S", "Signals", "applied_force"]

STANDSTILL_M_S = 5e-3
"""Below this speed an axis counts as not sliding: its Coulomb friction is not c_c sign(v)
(the estimators' dead band of ``models.laws.coulomb_friction``)."""


def applied_force(command: np.ndarray, drive: Drive, dt: float) -> np.ndarray:
    """Mean force the drives apply over each tick's interval, N, shape of ``command``.

    The command held over a period reaches the motor ``delay_ticks`` periods
    late through a first-order force loop of time constant tau; over one
    period the loop's output moves from f_k to f_k+1 = f_k + (u - f_k)(1 - e),
    e = exp(-dt / tau), and its mean is u + (f_k - u) tau (1 - e) / dt, exact
    for the held input. A constant-rate yaw experiment would otherwise read
    the lag as damping: K tau (0.26 ms here) is 6 % of c_b1 + c_b2.
    """
    u = np.zeros_like(command)
    u[drive.delay_ticks:] = command[: len(command) - drive.delay_ticks]
    decay, mean = drive.period_factors(dt)  # as twin.plant.ForceLoop applies them
    # f_k = decay f_k-1 + (1 - decay) u_k-1: the loop's output at each interval's start.
    start = scipy.signal.lfilter([0.0, 1.0 - decay], [1.0, -decay], u, axis=0)
    return u + (start - u) * mean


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
      set_acceleration, set_alpha: the set-point's mean acceleration over the
        interval, m/s^2 (X1, X2, Y) and rad/s^2 (yaw): instruments for the
        fits whose regressor is a measured acceleration.
      set_position, set_velocity: the set-point's mid-interval X1, X2, Y, m and
        m/s: what windows and rows are selected on (free of the encoders' noise).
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
    set_acceleration: np.ndarray
    set_alpha: np.ndarray
    set_position: np.ndarray
    set_velocity: np.ndarray

    @classmethod
    def from_recording(cls, recording: Recording, rail_spacing: float,
                       interval: int = 1, drive: Drive | None = None) -> Signals:
        """Encoder positions and velocities and commanded forces only.

        Args:
          recording: the run.
          rail_spacing: L_b, m.
          interval: ticks per interval. Over N ticks the mean force still pairs
            exactly with the mean acceleration (v_K+N - v_K) / (N dt), while
            the encoder noise in that acceleration falls as 1 / N: regressing
            on a noisy acceleration would bias every mass low.
          drive: the drives' force loop and computation delay, as their settings
            state them; the fits then see the force the drives applied
            (:func:`applied_force`) instead of the command.
        """
        n = (recording.ticks - 1) // interval
        dt = float(recording.time[1] - recording.time[0]) * interval
        edges = slice(0, n * interval + 1, interval)
        pos, vel = recording.position[edges], recording.velocity[edges]
        theta_k = np.arcsin((pos[:, 0] - pos[:, 1]) / rail_spacing)
        theta = 0.5 * (theta_k[1:] + theta_k[:-1])
        cos = np.cos(theta)
        omega_k = (vel[:, 0] - vel[:, 1]) / (rail_spacing * np.cos(theta_k))
        dt_tick = float(recording.time[1] - recording.time[0])
        force = recording.force if drive is None else applied_force(recording.force, drive,
                                                                     dt_tick)
        force = force[: n * interval].reshape(n, interval, 3).mean(axis=1)
        ref_vel = recording.reference.velocity[edges]
        ref_pos = recording.reference.position[edges]
        ref_omega = (ref_vel[:, 0] - ref_vel[:, 1]) / (
            rail_spacing * np.sqrt(1.0 - ((ref_pos[:, 0] - ref_pos[:, 1]) / rail_spacing) ** 2))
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
            set_acceleration=np.diff(ref_vel, axis=0) / dt,
            set_alpha=np.diff(ref_omega) / dt,
            set_position=0.5 * (ref_pos[1:] + ref_pos[:-1]),
            set_velocity=0.5 * (ref_vel[1:] + ref_vel[:-1]),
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
