"""Independent-axis (master/master) control: one PID per actuator.

X1 and X2 follow the same reference with separate loops; the coupling through
the cross-arm is left to the feedback, as in most industrial gantries.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from gantry_twin.models import GantryParameters

from .pid import PID, PIDGains

__all__ = ["DEFAULT_BANDWIDTH", "Bandwidth", "IndependentPID", "axis_masses"]


@dataclasses.dataclass(frozen=True)
class Bandwidth:
    """Feedback specification shared by all loops.

    Attributes:
      crossover_hz: open-loop crossover frequency, Hz.
      phase_margin_deg: phase margin, degrees.
      integral_ratio: crossover over integrator corner frequency.
    """

    crossover_hz: float = 40.0
    phase_margin_deg: float = 45.0
    integral_ratio: float = 5.0

    def gains(self, inertia: float) -> PIDGains:
        """PID gains for a loop that sees ``inertia`` (kg or kg m^2)."""
        return PIDGains.from_bandwidth(inertia, self.crossover_hz, self.phase_margin_deg,
                                       self.integral_ratio)


DEFAULT_BANDWIDTH = Bandwidth()
"""40 Hz crossover, 45 degrees of phase margin, integrator a fifth of the crossover."""


def axis_masses(p: GantryParameters) -> tuple[float, float, float]:
    """Mass each motor moves with the payload at the centre: X1, X2, Y, kg.

    Cross-arm and payload are shared equally by X1 and X2.
    """
    shared = (p.m_b + p.m_h) / 2.0
    return p.m_1 + shared, p.m_2 + shared, p.m_h


class IndependentPID:
    """Three PID loops, X1, X2 and Y, on measured positions and velocities.

    Args:
      params: parameter set the tuning assumes.
      dt: control period, s.
      force_limits: motor force ranges F1, F2, Fy, N.
      bandwidth: feedback specification.
    """

    name = "independent-pid"

    def __init__(self, params: GantryParameters, dt: float,
                 force_limits: Sequence[float], bandwidth: Bandwidth = DEFAULT_BANDWIDTH) -> None:
        self.gains = tuple(bandwidth.gains(m) for m in axis_masses(params))
        self._loops = tuple(PID(g, dt, limit) for g, limit in zip(self.gains, force_limits,
                                                                  strict=True))

    def reset(self) -> None:
        """Clears the integrators."""
        for loop in self._loops:
            loop.reset()

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N.

        Args:
          ref: [x1, x2, y, vx1, vx2, vy, ax1, ax2, ay] set-point, m, m/s, m/s^2.
          meas: [x1, x2, y, vx1, vx2, vy] encoder positions and velocities, m, m/s.
        """
        l1, l2, ly = self._loops
        return (
            l1.update(ref[0] - meas[0], ref[3] - meas[3]),
            l2.update(ref[1] - meas[1], ref[4] - meas[4]),
            ly.update(ref[2] - meas[2], ref[5] - meas[5]),
        )
