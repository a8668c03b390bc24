"""What every scenario kind is: the base class, the checks kinds share, a 2D view's strips.

A kind is a frozen dataclass deriving :class:`Scenario`, in a module of its own, registered
in ``twin.scenarios`` by one line (``register_kind``). It carries what is specific to it:
its TOML keys (``required_keys``, ``optional_keys``) and their checks (``__post_init__``),
its set-points (:meth:`Scenario.reference`), the metrics it adds to a run's
(:meth:`Scenario.metrics`; those compared: ``lower_is_better``), the key metrics of
study tables and figures (``key_metrics``) and the 2D view it adds to a run's tab in a
recording (``view``, :meth:`Scenario.view_title`, :meth:`Scenario.view_strips`).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from gantry_twin.controllers import Reference
from gantry_twin.models.validation import check_number
from gantry_twin.twin.runner import Recording

__all__ = ["A_MAX_M_S2", "STROKE_M", "V_MAX_M_S", "Scenario", "Strip", "check_machine_limits",
           "check_point"]

STROKE_M = 0.2
"""Half stroke of X1, X2 and Y: positions stay within +-0.2 m (section 2.4)."""
V_MAX_M_S = 2.0
"""Velocity limit of the machine's axes, m/s (section 2.4)."""
A_MAX_M_S2 = 20.0
"""Acceleration limit of the machine's axes, m/s^2 (section 2.4)."""

_SLOWEST = {"v_max": 1e-4, "a_max": 1e-3}
"""Smallest v_max (m/s) and a_max (m/s^2) a scenario may ask for (0.1 mm/s, 1 mm/s^2)."""
_OVERRIDE_LIMITS = {"v_max": 100.0, "a_max": 1e4}
"""Even with override_limits: beyond these no linear motor moves, m/s and m/s^2."""


@dataclasses.dataclass(frozen=True)
class Strip:
    """A line of a kind's 2D view: ``points`` (n, 2) in world coordinates (+y up), m,
    drawn ``radius`` (m) wide in the controller's colour, or white for a ``reference``."""

    name: str
    points: np.ndarray
    radius: float
    reference: bool = False


class Scenario(abc.ABC):
    """The base of every scenario kind (see the module); its fields are the kind's own,
    ``name``, ``description`` and ``settle_window`` (m) among them."""

    kind: ClassVar[str]
    """The ``kind`` key of a scenario file."""
    required_keys: ClassVar[tuple[str, ...]]
    """Keys a scenario file of this kind must hold, in the order a missing one is named."""
    optional_keys: ClassVar[tuple[str, ...]] = ("description",)
    """Keys it may hold."""
    key_metrics: ClassVar[tuple[tuple[str, str], ...]]
    """(metric key, what the summaries call it) a study's tables and figures show."""
    lower_is_better: ClassVar[tuple[str, ...]] = ()
    """Metrics :meth:`metrics` adds for which comparisons report a reduction."""
    view: ClassVar[str | None] = None
    """The entity (under a run's prefix) of the 2D view the kind adds to a recording."""

    if TYPE_CHECKING:
        name: str
        description: str
        settle_window: float

    @abc.abstractmethod
    def duration_bound(self) -> float:
        """An upper bound of the reference's duration, s, computed without sampling it."""

    @abc.abstractmethod
    def reference(self, rate_hz: float) -> Reference:
        """Set-points of X1, X2, Y sampled at ``rate_hz``."""

    def metrics(self, recording: Recording, rail_spacing: float) -> dict[str, float]:
        """Metrics of a run the kind adds to the common ones (none by default)."""
        return {}

    def view_title(self) -> str:
        """Title of the recording's column of :attr:`view`, one view per controller."""
        return str(self.view)

    def view_strips(self, recording: Recording, rail_spacing: float) -> list[Strip]:
        """The lines of :attr:`view` for a run's ``recording`` (two ticks or more) on a
        machine of ``rail_spacing`` (L_b, m)."""
        return []


def check_machine_limits(owner: Any, context: str) -> None:
    """v_max and a_max within the machine's limits unless ``override_limits`` says otherwise."""
    if not isinstance(owner.override_limits, bool):
        raise ValueError(f"{context}'override_limits' must be true or false, "
                         f"got {owner.override_limits!r}")
    for key, low in _SLOWEST.items():
        if getattr(owner, key) < low:
            raise ValueError(f"{context}'{key}' = {getattr(owner, key)!r} is below {low:g}")
    if owner.override_limits:
        for key, high in _OVERRIDE_LIMITS.items():
            if getattr(owner, key) > high:
                raise ValueError(f"{context}'{key}' = {getattr(owner, key)!r} is above "
                                 f"{high:g}, even with override_limits")
        return
    for key, limit, unit in (("v_max", V_MAX_M_S, "m/s"), ("a_max", A_MAX_M_S2, "m/s^2")):
        if getattr(owner, key) > limit:
            raise ValueError(f"{context}'{key}' = {getattr(owner, key)!r} {unit} is above the "
                             f"machine's {limit:g} {unit} (set override_limits = true to "
                             "allow it)")


def check_point(context: str, key: str, point: Any, margin: float = 0.0) -> tuple[float, float]:
    """A (X, Y) pair within the stroke, ``margin`` (m) inside its ends."""
    if not isinstance(point, list | tuple) or len(point) != 2:
        raise ValueError(f"{context}'{key}' must be [X, Y] in m, got {point!r}")
    values = tuple(check_number(f"{key}", v, context=context) for v in point)
    for axis, value in zip("XY", values, strict=True):
        if abs(value) + margin > STROKE_M:
            where = f"{axis} = {value!r} m" + (f" with radius {margin!r} m" if margin else " m")
            raise ValueError(f"{context}'{key}' {where} leaves the +-{STROKE_M} m stroke")
    return values[0], values[1]
