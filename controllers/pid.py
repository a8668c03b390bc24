"""Discrete PID position loop with measured velocity and anti-windup.

The law is written once, as compiled functions of a gains row (kp, ki, kd, dt,
force limit) and a state row (integral, pending integral): :class:`PID` calls
them on its own rows (or on rows of a controller's bank, see ``bank``), and the
flat control laws (``controllers.flat``) call them on whole banks from the
native control callback.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.models.compiled import compiled
from gantry_twin.models.validation import check_fields

__all__ = ["GAINS_ROW", "NO_FEEDBACK", "PID", "PIDGains", "pid_bank", "pid_propose",
           "pid_update"]

GAINS_ROW = ("kp", "ki", "kd", "dt", "force_limit")
"""A loop's row of a gains bank: gains, control period (s) and force limit (N)."""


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


@compiled
def pid_propose(gains: np.ndarray, state: np.ndarray, i: int, error: float,
                error_rate: float) -> float:
    """Loop ``i``'s unclamped output (N) for position error (m) and its rate (m/s); the
    integral it would take is kept pending in ``state[i, 1]``."""
    pending = state[i, 0] + error * gains[i, 3]
    state[i, 1] = pending
    return gains[i, 0] * error + gains[i, 1] * pending + gains[i, 2] * error_rate


@compiled
def pid_update(gains: np.ndarray, state: np.ndarray, i: int, error: float, error_rate: float,
               feedforward: float) -> float:
    """Loop ``i``'s force, ``feedforward`` (N) added before the clamp at its limit;
    conditional integration: the integral holds while the clamp pushes against the error."""
    force = feedforward + pid_propose(gains, state, i, error, error_rate)
    limit = gains[i, 4]
    if force > limit:
        if error < 0.0:
            state[i, 0] = state[i, 1]
        return limit
    if force < -limit:
        if error > 0.0:
            state[i, 0] = state[i, 1]
        return -limit
    state[i, 0] = state[i, 1]
    return force


def pid_bank(gains: tuple[PIDGains, ...], dt: float,
             force_limits: tuple[float, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(gains bank (n, 5) in ``GAINS_ROW`` order, zero state (n, 2)) of ``n`` loops;
    ``force_limits`` None: unlimited."""
    limits = force_limits or (math.inf,) * len(gains)
    bank = np.array([(g.kp, g.ki, g.kd, dt, limit) for g, limit in
                     zip(gains, limits, strict=True)], dtype=np.float64).reshape(-1, 5)
    return bank, np.zeros((len(gains), 2))


class PID:
    """One PID loop, called once per control period ``dt``.

    Anti-windup by conditional integration: the integrator holds while the
    output is saturated in the direction the error pushes it. Loops whose
    outputs are mixed before saturation (modal control) use :meth:`propose`
    and :meth:`commit` to decide after the mix.

    Args:
      gains, dt, force_limit: the loop (s, N).
      bank: (gains bank, state bank) and the loop's row ``index`` there, when the
        loop belongs to a controller whose flat law works on the whole bank.
    """

    __slots__ = ("_gains", "_i", "_state")

    def __init__(self, gains: PIDGains, dt: float, force_limit: float = math.inf,
                 bank: tuple[np.ndarray, np.ndarray] | None = None, index: int = 0) -> None:
        if not (dt > 0.0 and force_limit > 0.0):
            raise ValueError("dt and force_limit must be > 0")
        if bank is None:
            bank, index = pid_bank((gains,), dt, (force_limit,)), 0
        self._gains, self._state = bank
        self._i = index

    def reset(self) -> None:
        """Clears the integrator."""
        self._state[self._i] = 0.0

    def propose(self, error: float, error_rate: float) -> float:
        """Unclamped output for this tick; the integrator moves only on :meth:`commit`."""
        return pid_propose(self._gains, self._state, self._i, error, error_rate)

    def commit(self) -> None:
        """Accepts the integration of the last :meth:`propose`."""
        state = self._state[self._i]
        state[0] = state[1]

    def update(self, error: float, error_rate: float, feedforward: float = 0.0) -> float:
        """Returns the force for position error (m) and its rate (m/s), clamped.

        ``feedforward`` (N) is added before the clamp so saturation sees the total.
        """
        return pid_update(self._gains, self._state, self._i, error, error_rate, feedforward)
