"""Discrete PID position loop with measured velocity and anti-windup.

Pure Python floats: it runs inside MuJoCo's control callback, where numpy on
scalars costs more than the arithmetic.
"""

from __future__ import annotations

import dataclasses
import math

from gantry_twin.models.validation import check_fields

__all__ = ["NO_FEEDBACK", "PID", "PIDGains"]


@dataclasses.dataclass(frozen=True)
class PIDGains:
    """Gains of F = kp e + ki ∫e dt + kd ė.

    Attributes:
      kp: proportional gain, N/m (N m/rad on a rotation).
      ki: integral gain, N/(m s).
      kd: derivative gain on the velocity error, N/(m/s).
    """

    kp: float
    ki: float
    kd: float

    def __post_init__(self) -> None:
        check_fields(self, non_negative=("kp", "ki", "kd"), context="gain ")

    @classmethod
    def from_bandwidth(cls, inertia: float, crossover_hz: float, phase_margin_deg: float,
                       integral_ratio: float = 5.0) -> PIDGains:
        """Gains that put the crossover of PID / (inertia s²) at ``crossover_hz``.

        Rule: with ω_c = 2π crossover_hz and ω_i = ω_c / integral_ratio, the PID
        kp (1 + ω_i/s) + kd s has phase PM and gain ``inertia`` ω_c² at ω_c, so
        the open loop has exactly unit gain and margin PM there:
        kp = J ω_c² cos PM, kd = kp (tan PM + 1/integral_ratio) / ω_c, ki = kp ω_i.

        Args:
          inertia: mass (kg) or rotary inertia (kg m^2) seen by the loop.
          crossover_hz: open-loop crossover frequency, Hz.
          phase_margin_deg: phase margin at the crossover, degrees (0, 90).
          integral_ratio: ω_c / ω_i, > 0.
        """
        if not (inertia > 0.0 and crossover_hz > 0.0 and integral_ratio > 0.0):
            raise ValueError("inertia, crossover_hz and integral_ratio must be > 0")
        if not 0.0 < phase_margin_deg < 90.0:
            raise ValueError(f"phase_margin_deg must be in (0, 90), got {phase_margin_deg!r}")
        omega_c = 2.0 * math.pi * crossover_hz
        margin = math.radians(phase_margin_deg)
        kp = inertia * omega_c**2 * math.cos(margin)
        kd = kp * (math.tan(margin) + 1.0 / integral_ratio) / omega_c
        return cls(kp=kp, ki=kp * omega_c / integral_ratio, kd=kd)


NO_FEEDBACK = PIDGains(kp=0.0, ki=0.0, kd=0.0)
"""Gains of a loop that is switched off (feedforward alone)."""


class PID:
    """One PID loop, called once per control period ``dt``.

    Anti-windup by conditional integration: the integrator holds while the
    output is saturated in the direction the error pushes it. Loops whose
    outputs are mixed before saturation (modal control) use :meth:`propose`
    and :meth:`commit` to decide after the mix.
    """

    __slots__ = ("_dt", "_integral", "_kd", "_ki", "_kp", "_limit", "_pending")

    def __init__(self, gains: PIDGains, dt: float, force_limit: float = math.inf) -> None:
        if not (dt > 0.0 and force_limit > 0.0):
            raise ValueError("dt and force_limit must be > 0")
        self._kp, self._ki, self._kd = gains.kp, gains.ki, gains.kd
        self._dt = dt
        self._limit = force_limit
        self._integral = 0.0
        self._pending = 0.0

    def reset(self) -> None:
        """Clears the integrator."""
        self._integral = 0.0
        self._pending = 0.0

    def propose(self, error: float, error_rate: float) -> float:
        """Unclamped output for this tick; the integrator moves only on :meth:`commit`."""
        self._pending = self._integral + error * self._dt
        return self._kp * error + self._ki * self._pending + self._kd * error_rate

    def commit(self) -> None:
        """Accepts the integration of the last :meth:`propose`."""
        self._integral = self._pending

    def update(self, error: float, error_rate: float, feedforward: float = 0.0) -> float:
        """Returns the force for position error (m) and its rate (m/s), clamped.

        ``feedforward`` (N) is added before the clamp so saturation sees the total.
        """
        force = feedforward + self.propose(error, error_rate)
        limit = self._limit
        if force > limit:
            if error < 0.0:
                self.commit()
            return limit
        if force < -limit:
            if error > 0.0:
                self.commit()
            return -limit
        self.commit()
        return force
