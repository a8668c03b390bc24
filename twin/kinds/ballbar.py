"""The ballbar kind (Fig. 7): circles of the tool point, measured as a ballbar would."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.controllers import BallbarPath, Reference, ballbar
from gantry_twin.models.validation import check_fields
from gantry_twin.twin.runner import Recording

from . import Scenario, Strip, check_machine_limits, check_point

__all__ = ["Ballbar"]


@dataclasses.dataclass(frozen=True)
class Ballbar(Scenario):
    """Clockwise circles of the tool point (Fig. 7).

    Attributes:
      name, description: as for :class:`~gantry_twin.twin.kinds.point_to_point.PointToPoint`.
      center: (X, Y) of the circle, m. radius: m.
      v_max: path speed of the constant-speed laps, m/s.
      a_max: limit on the tool point's acceleration, m/s^2.
      laps: circles, the first accelerating and the last decelerating.
      settle_window: m. dwell: s after the last lap.
      override_limits: as for ``PointToPoint``.
    """

    name: str
    description: str
    center: tuple[float, float]
    radius: float
    v_max: float
    a_max: float
    settle_window: float
    dwell: float
    laps: int = 3
    override_limits: bool = False
    kind = "ballbar"
    required_keys = ("name", "kind", "center", "radius", "v_max", "a_max", "settle_window",
                     "dwell")
    optional_keys = ("description", "laps", "override_limits")
    key_metrics = (("max_radius_error_m", "ballbar max radius error"),
                   ("mean_radius_error_m", "ballbar mean radius error"))
    lower_is_better = ("max_radius_error_m", "mean_radius_error_m", "circular_deviation_m",
                       "iso_circular_deviation_m")
    view = "ballbar"

    def __post_init__(self) -> None:
        context = f"scenario '{self.name}': "
        check_fields(self, positive=("radius", "v_max", "a_max", "settle_window"),
                     non_negative=("dwell",), context=context)
        if self.radius < 1e-3:
            raise ValueError(f"{context}'radius' = {self.radius!r} m is below 1 mm")
        check_machine_limits(self, context)
        center = check_point(context, "center", self.center, margin=self.radius)
        object.__setattr__(self, "center", center)
        try:
            BallbarPath(center, self.radius, self.v_max, self.laps).check_acceleration(self.a_max)
        except ValueError as error:
            raise ValueError(f"{context}{error}") from None

    def duration_bound(self) -> float:
        """An upper bound of the reference's duration, s: no lap slower than half the speed."""
        return 0.01 + self.laps * 4.0 * math.pi * self.radius / self.v_max + self.dwell

    @property
    def path(self) -> BallbarPath:
        """The circles."""
        return BallbarPath(self.center, self.radius, self.v_max, self.laps)

    def reference(self, rate_hz: float) -> Reference:
        """Set-points of X1, X2, Y sampled at ``rate_hz``."""
        return ballbar(self.path, a_max=self.a_max, dwell=self.dwell, rate_hz=rate_hz)

    def metrics(self, recording: Recording, rail_spacing: float) -> dict[str, float]:
        """The radius errors of the tool point (``twin.metrics.circle_metrics``)."""
        from gantry_twin.twin.metrics import circle_metrics

        if not recording.ticks:
            return {}
        return circle_metrics(recording, self.center, self.radius, rail_spacing)

    def view_title(self) -> str:
        """The ballbar column: each controller's radius error on its own circle."""
        from gantry_twin.twin.viewing.blueprint import BALLBAR_GAIN

        return f"ballbar: radius error x{BALLBAR_GAIN:g}, each on its own circle"

    def view_strips(self, recording: Recording, rail_spacing: float) -> list[Strip]:
        """The tool point's radius error, amplified, around the reference circle, m."""
        from gantry_twin.twin.metrics import radius_error
        from gantry_twin.twin.viewing.blueprint import BALLBAR_GAIN

        trace = radius_error(recording, self.center, self.radius, rail_spacing)
        drawn = trace.amplified(BALLBAR_GAIN)
        path = np.column_stack([drawn * trace.offset[:, 0] / trace.distance,
                                drawn * trace.offset[:, 1] / trace.distance])
        angle = np.linspace(0.0, 2.0 * math.pi, 721)
        circle = self.radius * np.column_stack([np.cos(angle), np.sin(angle)])
        return [Strip("path", path, 0.0005), Strip("reference", circle, 0.0002, reference=True)]
