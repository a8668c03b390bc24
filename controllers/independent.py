"""Independent-axis (master/master) control: one loop per actuator.

X1 and X2 follow the same reference with separate PID loops; the coupling
through the cross-arm is left to the feedback, as in most industrial gantries.
With feedforward (the industrial baseline) each axis adds its own rigid-body
term: acceleration times its constant share of the moving mass, plus its
viscous and Coulomb friction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from gantry_twin.models import GantryParameters

from .base import FeedbackLoops
from .pid import NO_FEEDBACK, PID, PIDGains

__all__ = [
    "DEFAULT_BANDWIDTH",
    "Bandwidth",
    "IndependentAxis",
    "axis_masses",
    "coulomb",
]


@dataclasses.dataclass(frozen=True)
class Bandwidth:
    """Feedback specification shared by all loops of every controller.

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

    def describe(self) -> str:
        """The design rule with its numbers, one line."""
        return (f"crossover {self.crossover_hz:g} Hz, phase margin {self.phase_margin_deg:g} deg, "
                f"integrator at crossover/{self.integral_ratio:g}: kp = J wc^2 cos(PM), "
                f"kd = kp (tan(PM) + 1/{self.integral_ratio:g}) / wc, "
                f"ki = kp wc / {self.integral_ratio:g}, J the inertia the loop sees")


DEFAULT_BANDWIDTH = Bandwidth()
"""40 Hz crossover, 45 degrees of phase margin, integrator a fifth of the crossover."""


def axis_masses(p: GantryParameters) -> tuple[float, float, float]:
    """Constant mass each motor moves, X1, X2, Y, kg: the payload counted at the centre.

    A per-axis drive knows no payload position, so cross-arm and payload are
    shared equally by X1 and X2.
    """
    shared = (p.m_b + p.m_h) / 2.0
    return p.m_1 + shared, p.m_2 + shared, p.m_h


def coulomb(force: float, velocity: float) -> float:
    """Coulomb friction ``force`` (N) opposing a motion at ``velocity``: c_c sign(v)."""
    if velocity > 0.0:
        return force
    if velocity < 0.0:
        return -force
    return 0.0


class IndependentAxis(FeedbackLoops):
    """Three PID loops, X1, X2 and Y, each with its own per-axis feedforward.

    Args:
      params: parameter set the controller believes.
      dt: control period, s.
      force_limits: motor force ranges F1, F2, Fy, N.
      bandwidth: feedback specification.
      feedforward: add the rigid-body and friction feedforward (the
        industrial baseline "independent"); without it "independent-pid".
      feedback: False leaves the feedforward alone (all gains zero), for tests.
    """

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, feedforward: bool = True,
                 feedback: bool = True) -> None:
        self.name = "independent" if feedforward else "independent-pid"
        masses = axis_masses(params)
        loops = tuple((axis, bandwidth.gains(m) if feedback else NO_FEEDBACK)
                      for axis, m in zip(("X1", "X2", "Y"), masses, strict=True))
        pids = tuple(PID(g, dt, limit) for (_, g), limit in zip(loops, force_limits, strict=True))
        super().__init__(loops, pids, bandwidth.describe())
        scale = 1.0 if feedforward else 0.0
        self._mass = tuple(scale * m for m in masses)
        self._viscous = (scale * params.c_g1, scale * params.c_g2, scale * params.c_y)
        self._coulomb = (scale * params.c_c1, scale * params.c_c2, scale * params.c_cy)
        self._half_dt = dt / 2.0

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        half_dt = self._half_dt
        forces = []
        for i in range(3):
            # Friction feedforward on the mean set-point velocity over the hold interval.
            velocity = ref[3 + i] + ref[6 + i] * half_dt
            feedforward = (self._mass[i] * ref[6 + i] + self._viscous[i] * velocity
                           + coulomb(self._coulomb[i], velocity))
            forces.append(self._pids[i].update(ref[i] - meas[i], ref[3 + i] - meas[3 + i],
                                               feedforward))
        return forces[0], forces[1], forces[2]
