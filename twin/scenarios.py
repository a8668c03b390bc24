"""Built-in scenarios: the paper's experiments as set-point programs."""

from __future__ import annotations

import dataclasses
import math

from gantry_twin.controllers.setpoint import Reference, point_to_point
from gantry_twin.models.validation import check_fields

__all__ = ["SCENARIOS", "STROKE_M", "PointToPoint", "get_scenario"]

STROKE_M = 0.2
"""Half stroke of X1, X2 and Y: positions stay within +-0.2 m (section 2.4)."""


@dataclasses.dataclass(frozen=True)
class PointToPoint:
    """A straight move of the tool point from ``start`` to ``end``, (X, Y) in m.

    X is the common reference of X1 and X2. Limits apply to the longest axis.

    Attributes:
      name: scenario name.
      description: one line for ``gantry-twin scenarios``.
      start, end: (X, Y) at rest, m.
      v_max: m/s. a_max: m/s^2. jerk_time: s (0: trapezoidal velocity).
      settle_window: half-width of the band an axis must stay in to count as settled, m.
      dwell: time at rest after the move, s.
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

    def __post_init__(self) -> None:
        for key in ("start", "end"):
            for axis, value in zip("XY", getattr(self, key), strict=True):
                if not (math.isfinite(value) and abs(value) <= STROKE_M):
                    raise ValueError(f"scenario '{self.name}': '{key}' {axis} = {value!r} m "
                                     f"is outside the +-{STROKE_M} m stroke")
        check_fields(self, positive=("v_max", "a_max", "settle_window"),
                     non_negative=("jerk_time", "dwell"), context=f"scenario '{self.name}': ")

    def reference(self, rate_hz: float) -> Reference:
        """Set-points of X1, X2, Y sampled at ``rate_hz``."""
        return point_to_point(self.start, self.end, v_max=self.v_max, a_max=self.a_max,
                              jerk_time=self.jerk_time, dwell=self.dwell, rate_hz=rate_hz)


SCENARIOS: dict[str, PointToPoint] = {
    scenario.name: scenario
    for scenario in (
        PointToPoint(
            name="p2p-sync",
            description="Fig. 5: X1, X2 -0.2 -> +0.2 m at 2 m/s, 20 m/s^2, jerk time 26.5 ms, "
                        "payload held at Y = 0.2 m (maximum unbalance)",
            start=(-0.2, 0.2), end=(0.2, 0.2), v_max=2.0, a_max=20.0, jerk_time=0.0265,
            settle_window=1e-6, dwell=0.3,
        ),
        PointToPoint(
            name="p2p-diagonal",
            description="Fig. 3/6: X1, X2 and Y together -0.2 -> +0.2 m at 2 m/s, 20 m/s^2, "
                        "no jerk time (payload crosses the cross-arm)",
            start=(-0.2, -0.2), end=(0.2, 0.2), v_max=2.0, a_max=20.0, jerk_time=0.0,
            settle_window=1e-6, dwell=0.3,
        ),
    )
}


def get_scenario(name: str) -> PointToPoint:
    """The built-in scenario ``name``; ``ValueError`` listing the names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario '{name}' (built in: {', '.join(SCENARIOS)})") from None
