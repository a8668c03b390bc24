"""Model-based decoupling control (section 3 of the paper).

Per tick: references and measurements go to modal coordinates (eq. 39),
η1 = X - φ12(Y) Θ (translation of the centre of mass) and η2 = Θ (rotation
about it), with φ12(Y) recomputed from the payload reference. The model
feedforward (:class:`~gantry_twin.controllers.kit.ModelFeedforward`) inverts
the modal model; a PID acts on each of η1, η2 and Y; the modal forces go back
to F1, F2 through eq. (43) with the payload anticipation.
"""

from __future__ import annotations

from collections.abc import Sequence

from gantry_twin.models import GantryParameters

from .base import FeedbackLoops
from .kit import DEFAULT_BANDWIDTH, Bandwidth, ModelFeedforward, clamp, common_yaw_errors
from .pid import PID

__all__ = ["Decoupled"]


class Decoupled(FeedbackLoops):
    """Decoupling feedforward and modal PID feedback.

    Args:
      params: parameter set the controller believes.
      dt: control period, s.
      force_limits: motor force ranges F1, F2, Fy, N.
      bandwidth: feedback specification; its channel crossovers (matched tuning),
        when set, apply to eta1 (X), eta2 (yaw) and Y.
      anticipation: sign of the payload-torque anticipation, +1 as derived,
        -1 to reproduce the printed eq. (24), 0 to switch it off.
      feedback: False leaves the feedforward alone (all gains zero), for tests.
    """

    name = "decoupled"

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, anticipation: float = 1.0,
                 feedback: bool = True) -> None:
        self._model = ModelFeedforward(params, dt, anticipation)
        modal = self._model.modal
        self._inertia_design = modal.inertia(0.0)
        inertias = (("eta1", "X", modal.total_mass), ("eta2", "yaw", self._inertia_design),
                    ("Y", "Y", params.m_h))
        # eta2's gains are designed at Y = 0 and scaled by J(Y) / J(0) every tick.
        loops = tuple((name, bandwidth.channel(channel).gains(inertia, feedback))
                      for name, channel, inertia in inertias)
        super().__init__(loops, tuple(PID(g, dt) for _, g in loops), bandwidth.describe())
        self._limits = tuple(force_limits)
        self._inv_length = 1.0 / params.L_b

    def phi12(self, y: float) -> float:
        """Modal coupling φ12 at payload position ``y`` (m), m."""
        return self._model.modal.phi12(y)

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's model-inversion feedforward alone (F1, F2, Fy), N."""
        return self._model.forces(ref)

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        ff1, ff2, phi, inertia = self._model.modal_forces(ref)
        # (X1, X2) -> (X, Θ) -> (η1, η2), eq. (39); one φ12 for reference and measurement.
        e_x, e_theta, r_x, r_theta = common_yaw_errors(ref, meas, self._inv_length)
        pid1, pid2, pidy = self._pids
        f_eta1 = ff1 + pid1.propose(e_x - phi * e_theta, r_x - phi * r_theta)
        f_eta2 = ff2 + inertia / self._inertia_design * pid2.propose(e_theta, r_theta)
        f1, f2, fy = self._model.motors(f_eta1, f_eta2, phi, ref)
        fy += pidy.propose(ref[2] - meas[2], ref[5] - meas[5])
        return self._saturate(f1, f2, fy, ref[2] - meas[2])

    def _saturate(self, f1: float, f2: float, fy: float, y_error: float
                  ) -> tuple[float, float, float]:
        """Clamps to the motor ranges; integrators hold while their output saturates."""
        l1, l2, ly = self._limits
        pid1, pid2, pidy = self._pids
        if -l1 <= f1 <= l1 and -l2 <= f2 <= l2:
            pid1.commit()
            pid2.commit()
        if -ly <= fy <= ly or (fy > ly and y_error < 0.0) or (fy < -ly and y_error > 0.0):
            pidy.commit()
        return clamp(f1, l1), clamp(f2, l2), clamp(fy, ly)
