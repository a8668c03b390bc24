"""The point-to-point kind (Fig. 3, 5, 6): a straight move of the tool point."""

from __future__ import annotations

import dataclasses

from gantry_twin.controllers import Reference, point_to_point
from gantry_twin.models.validation import check_fields

from . import Scenario, check_machine_limits, check_point

__all__ = ["PointToPoint"]


@dataclasses.dataclass(frozen=True)
class PointToPoint(Scenario):
    """A straight move of the tool point from ``start`` to ``end``, (X, Y) in m.

    X is the common reference of X1 and X2. Limits apply to the longest axis.

    Attributes:
      name: scenario name. description: one line for ``gantry-twin scenarios``.
      start, end: (X, Y) at rest, m.
      v_max: m/s. a_max: m/s^2. jerk_time: s (0: trapezoidal velocity).
      settle_window: half-width of the band every axis must stay in to count as settled, m.
      dwell: time at rest after the move, s.
      override_limits: allow v_max above 2 m/s and a_max above 20 m/s^2.
    """

    name: str
    description: str
    start: tuple[float, float]
    end: tuple[float, float]
    v_max: float
    a_max: float
    jerk_time: float
    settle_window: float
    dwell: float
    override_limits: bool = False
    kind = "point_to_point"
    required_keys = ("name", "kind", "start", "end", "v_max", "a_max", "jerk_time",
                     "settle_window", "dwell")
    optional_keys = ("description", "override_limits")
    key_metrics = (("peak_tracking_error_m", "peak tracking error"),
                   ("peak_sync_error_m", "peak synchronisation error"),
                   ("settling_from_start_s", "move and settle time"))

    def __post_init__(self) -> None:
        context = f"scenario '{self.name}': "
        for key in ("start", "end"):
            object.__setattr__(self, key, check_point(context, key, getattr(self, key)))
        check_fields(self, positive=("v_max", "a_max", "settle_window"),
                     non_negative=("jerk_time", "dwell"), context=context)
        check_machine_limits(self, context)

    def duration_bound(self) -> float:
        """An upper bound of the reference's duration, s, computed without sampling it."""
        distance = max(abs(self.end[0] - self.start[0]), abs(self.end[1] - self.start[1]))
        return (0.01 + distance / self.v_max + self.v_max / self.a_max + 2.0 * self.jerk_time
                + self.dwell)

    def reference(self, rate_hz: float) -> Reference:
        """Set-points of X1, X2, Y sampled at ``rate_hz``."""
        return point_to_point(self.start, self.end, v_max=self.v_max, a_max=self.a_max,
                              jerk_time=self.jerk_time, dwell=self.dwell, rate_hz=rate_hz)
