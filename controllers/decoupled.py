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

import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.models.compiled import compiled

from .base import FeedbackLoops
from .kit import (
    DEFAULT_BANDWIDTH,
    MODEL_FIELDS,
    Bandwidth,
    ModelFeedforward,
    as_row,
    clamp,
    common_yaw_errors,
    model_modal_forces,
    model_motors,
)
from .pid import PID, pid_bank, pid_propose

__all__ = ["Decoupled", "decoupled_law"]

_INV_LENGTH = 4 + MODEL_FIELDS.index("inv_L_b")
"""Where 1/L_b sits in :func:`decoupled_law`'s coefficients."""


@compiled
def decoupled_law(c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
                  meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of :class:`Decoupled`, N: ``c`` is J(0) the yaw gains are designed at
    (kg m²), the force limits F1, F2, Fy (N), then the model's coefficients; ``gains``,
    ``state`` the η1, η2, Y loops' banks."""
    model = c[4:]
    ff1, ff2, phi, inertia = model_modal_forces(model, ref)
    # (X1, X2) -> (X, Θ) -> (η1, η2), eq. (39); one φ12 for reference and measurement.
    e_x, e_theta, r_x, r_theta = common_yaw_errors(ref, meas, c[_INV_LENGTH])
    f_eta1 = ff1 + pid_propose(gains, state, 0, e_x - phi * e_theta, r_x - phi * r_theta)
    f_eta2 = ff2 + inertia / c[0] * pid_propose(gains, state, 1, e_theta, r_theta)
    f1, f2, fy = model_motors(model, f_eta1, f_eta2, phi, ref)
    y_error = ref[2] - meas[2]
    fy += pid_propose(gains, state, 2, y_error, ref[5] - meas[5])
    # Clamps to the motor ranges; integrators hold while their output saturates.
    l1, l2, ly = c[1], c[2], c[3]
    if -l1 <= f1 <= l1 and -l2 <= f2 <= l2:
        state[0, 0] = state[0, 1]
        state[1, 0] = state[1, 1]
    if -ly <= fy <= ly or (fy > ly and y_error < 0.0) or (fy < -ly and y_error > 0.0):
        state[2, 0] = state[2, 1]
    return clamp(f1, l1), clamp(f2, l2), clamp(fy, ly)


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
    flat = staticmethod(decoupled_law)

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
        self._bank = pid_bank(tuple(g for _, g in loops), dt)
        super().__init__(loops, tuple(PID(g, dt, bank=self._bank, index=i)
                                      for i, (_, g) in enumerate(loops)), bandwidth.describe())
        self._law = np.array((self._inertia_design, *force_limits, *self._model.coefficients))

    def phi12(self, y: float) -> float:
        """Modal coupling φ12 at payload position ``y`` (m), m."""
        return self._model.modal.phi12(y)

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's model-inversion feedforward alone (F1, F2, Fy), N."""
        return self._model.forces(ref)

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        return decoupled_law(self._law, *self._bank, as_row(ref), as_row(meas))
