"""Per-actuator loops: independent-axis (master/master) control and its variants.

X1, X2 and Y each have a PID on their own error, tuned on the mass the motor
moves; the coupling through the cross-arm is left to the feedback, as in most
industrial gantries. The feedforward is per axis (what a per-axis drive knows:
the industrial baseline ``independent``), none (``independent-pid``), or the
decoupled controller's model-based one (``independent-modelff``, the ablation
that shows what the decoupled feedback structure adds).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.models.compiled import compiled

from .base import FeedbackLoops
from .kit import (
    DEFAULT_BANDWIDTH,
    AxisFeedforward,
    Bandwidth,
    ModelFeedforward,
    as_row,
    axis_feedforward,
    axis_masses,
    model_feedforward,
)
from .pid import PID, pid_bank, pid_update

__all__ = ["FEEDFORWARDS", "IndependentAxis", "independent_law"]

FEEDFORWARDS = ("axis", "model", "none")
"""Feedforward of the per-actuator loops: per-axis, the paper's model inversion, or none."""
_NAMES = {"axis": "independent", "model": "independent-modelff", "none": "independent-pid"}
_MODE = {"none": 0.0, "axis": 1.0, "model": 2.0}
"""The feedforward's code, the first coefficient of :func:`independent_law`."""


@compiled
def independent_law(c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
                    meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of :class:`IndependentAxis`, N: ``c`` is the feedforward's code
    (``_MODE``) then its coefficients; ``gains``, ``state`` the X1, X2, Y loops' banks."""
    ff1 = ff2 = ffy = 0.0
    if c[0] == 1.0:
        axis = c[1:]
        ff1 = axis_feedforward(axis, 0, ref[3], ref[6])
        ff2 = axis_feedforward(axis, 1, ref[4], ref[7])
        ffy = axis_feedforward(axis, 2, ref[5], ref[8])
    elif c[0] == 2.0:
        ff1, ff2, ffy = model_feedforward(c[1:], ref)
    return (pid_update(gains, state, 0, ref[0] - meas[0], ref[3] - meas[3], ff1),
            pid_update(gains, state, 1, ref[1] - meas[1], ref[4] - meas[4], ff2),
            pid_update(gains, state, 2, ref[2] - meas[2], ref[5] - meas[5], ffy))


class IndependentAxis(FeedbackLoops):
    """Three PID loops, X1, X2 and Y, on the mass each motor moves, plus a feedforward.

    Args:
      params: parameter set the controller believes.
      dt: control period, s.
      force_limits: motor force ranges F1, F2, Fy, N.
      bandwidth: feedback specification.
      feedforward: ``axis`` (True), ``model`` or ``none`` (False); see the module.
      feedback: False leaves the feedforward alone (all gains zero), for tests.
    """

    flat = staticmethod(independent_law)

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, feedforward: bool | str = True,
                 feedback: bool = True) -> None:
        mode = {True: "axis", False: "none"}.get(feedforward, feedforward)  # type: ignore[call-overload]
        if mode not in FEEDFORWARDS:
            raise ValueError(f"feedforward must be one of {', '.join(FEEDFORWARDS)}, "
                             f"got {feedforward!r}")
        self.name = _NAMES[mode]
        loops = tuple((axis, spec.gains(m, feedback)) for axis, spec, m in
                      zip(("X1", "X2", "Y"), self.axis_bandwidths(bandwidth),
                          axis_masses(params), strict=True))
        self._bank = pid_bank(tuple(g for _, g in loops), dt, tuple(force_limits))
        pids = tuple(PID(g, dt, limit, self._bank, i) for i, ((_, g), limit) in
                     enumerate(zip(loops, force_limits, strict=True)))
        super().__init__(loops, pids, bandwidth.describe())
        self._feedforward: AxisFeedforward | ModelFeedforward | None = None
        if mode == "axis":
            self._feedforward = AxisFeedforward(params, dt)
        elif mode == "model":
            self._feedforward = ModelFeedforward(params, dt)
        coefficients = () if self._feedforward is None else self._feedforward.coefficients
        self._law = np.array((_MODE[mode], *coefficients))

    def axis_bandwidths(self, bandwidth: Bandwidth) -> tuple[Bandwidth, Bandwidth, Bandwidth]:
        """Specification of the X1, X2 and Y loops: each actuator at ``bandwidth``'s
        crossover (the industrial design ignores channel crossovers)."""
        return bandwidth, bandwidth, bandwidth

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's feedforward forces (F1, F2, Fy), N."""
        return (0.0, 0.0, 0.0) if self._feedforward is None else self._feedforward.forces(ref)

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        return independent_law(self._law, *self._bank, as_row(ref), as_row(meas))
