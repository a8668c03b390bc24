"""Per-actuator loops: independent-axis (master/master) control and its variants.

X1, X2 and Y each have a PID on their own error, tuned on the mass the motor
moves; the coupling through the cross-arm is left to the feedback, as in most
industrial gantries. The feedforward is per axis (what a per-axis drive knows:
the industrial baseline ``independent``), none (``independent-pid``), or the
decoupled controller's model-based one (``independent-modelff``, the ablation
that shows what the decoupled feedback structure adds).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from gantry_twin.models import GantryParameters

from .base import FeedbackLoops
from .kit import (
    DEFAULT_BANDWIDTH,
    AxisFeedforward,
    Bandwidth,
    ModelFeedforward,
    axis_masses,
)
from .pid import PID

__all__ = ["FEEDFORWARDS", "IndependentAxis"]

FEEDFORWARDS = ("axis", "model", "none")
"""Feedforward of the per-actuator loops: per-axis, the paper's model inversion, or none."""
_NAMES = {"axis": "independent", "model": "independent-modelff", "none": "independent-pid"}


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
        pids = tuple(PID(g, dt, limit) for (_, g), limit in zip(loops, force_limits, strict=True))
        super().__init__(loops, pids, bandwidth.describe())
        self._feedforward: Callable[[Sequence[float]], tuple[float, float, float]] | None = None
        if mode == "axis":
            self._feedforward = AxisFeedforward(params, dt).forces
        elif mode == "model":
            self._feedforward = ModelFeedforward(params, dt).forces

    def axis_bandwidths(self, bandwidth: Bandwidth) -> tuple[Bandwidth, Bandwidth, Bandwidth]:
        """Specification of the X1, X2 and Y loops: each actuator at ``bandwidth``'s
        crossover (the industrial design ignores channel crossovers)."""
        return bandwidth, bandwidth, bandwidth

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's feedforward forces (F1, F2, Fy), N."""
        return (0.0, 0.0, 0.0) if self._feedforward is None else self._feedforward(ref)

    def errors(self, ref: Sequence[float], meas: Sequence[float]
               ) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """(error, error rate) of X1, X2, Y: set-point minus encoder, m and m/s."""
        return ((ref[0] - meas[0], ref[3] - meas[3]), (ref[1] - meas[1], ref[4] - meas[4]),
                (ref[2] - meas[2], ref[5] - meas[5]))

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        ff = self.feedforward(ref)
        (e1, r1), (e2, r2), (ey, ry) = self.errors(ref, meas)
        pid1, pid2, pidy = self._pids
        return pid1.update(e1, r1, ff[0]), pid2.update(e2, r2, ff[1]), pidy.update(ey, ry, ff[2])
