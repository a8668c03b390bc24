"""A throwaway scenario kind for tests/test_registries.py: one module, registered by one line.

A hop of the tool point along Y and back, then a dwell; it adds the peak Y error while
landing and a 2D view of the Y error against Y.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gantry_twin.controllers import Reference, point_to_point
from gantry_twin.models.validation import check_fields
from gantry_twin.twin.kinds import Scenario, Strip, check_machine_limits, check_point
from gantry_twin.twin.runner import Recording


@dataclasses.dataclass(frozen=True)
class Hop(Scenario):
    """From ``at`` (X, Y, m) up by ``height`` (m) along Y and back, ``dwell`` (s) at each end."""

    name: str
    description: str
    at: tuple[float, float]
    height: float
    v_max: float
    a_max: float
    settle_window: float
    dwell: float
    override_limits: bool = False
    kind = "hop"
    required_keys = ("name", "kind", "at", "height", "v_max", "a_max", "settle_window", "dwell")
    key_metrics = (("peak_landing_error_m", "peak landing error"),)
    lower_is_better = ("peak_landing_error_m",)
    view = "landing"

    def __post_init__(self) -> None:
        context = f"scenario '{self.name}': "
        check_fields(self, positive=("height", "v_max", "a_max", "settle_window"),
                     non_negative=("dwell",), context=context)
        object.__setattr__(self, "at", check_point(context, "at", self.at))
        check_point(context, "top", (self.at[0], self.at[1] + self.height))
        check_machine_limits(self, context)

    @property
    def top(self) -> tuple[float, float]:
        return self.at[0], self.at[1] + self.height

    def duration_bound(self) -> float:
        return 2.0 * (0.01 + self.height / self.v_max + self.v_max / self.a_max + self.dwell)

    def reference(self, rate_hz: float) -> Reference:
        legs = [point_to_point(a, b, v_max=self.v_max, a_max=self.a_max, jerk_time=0.0,
                               dwell=self.dwell, rate_hz=rate_hz)
                for a, b in ((self.at, self.top), (self.top, self.at))]
        up = len(legs[0].time)
        return Reference(time=np.arange(up + len(legs[1].time)) / rate_hz,
                         position=np.vstack([leg.position for leg in legs]),
                         velocity=np.vstack([leg.velocity for leg in legs]),
                         acceleration=np.vstack([leg.acceleration for leg in legs]),
                         motion_start=legs[0].motion_start,
                         motion_end=up / rate_hz + legs[1].motion_end)

    def metrics(self, recording: Recording, rail_spacing: float) -> dict[str, float]:
        landed = recording.time >= recording.reference.motion_end
        if not landed.any():
            return {}
        return {"peak_landing_error_m": float(np.max(np.abs(
            recording.tracking_error[landed, 2])))}

    def view_title(self) -> str:
        return "landing: Y error x1000 against Y"

    def view_strips(self, recording: Recording, rail_spacing: float) -> list[Strip]:
        y = recording.reference.position[: recording.ticks, 2]
        error = np.column_stack([y, 1e3 * recording.tracking_error[:, 2]])
        axis = np.array([[self.at[1], 0.0], [self.top[1], 0.0]])
        return [Strip("error", error, 0.0005), Strip("reference", axis, 0.0002, reference=True)]
