"""Scenarios: the paper's experiments as set-point programs, built in or from TOML."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

from gantry_twin.controllers import BallbarPath, Reference, ballbar, point_to_point
from gantry_twin.models.validation import check_fields, check_number, read_toml

__all__ = ["MAX_DURATION_S", "SCENARIOS", "STROKE_M", "Ballbar", "PointToPoint", "Scenario",
           "get_scenario", "load_scenario"]

STROKE_M = 0.2
"""Half stroke of X1, X2 and Y: positions stay within +-0.2 m (section 2.4)."""
V_MAX_M_S = 2.0
"""Velocity limit of the machine's axes, m/s (section 2.4)."""
A_MAX_M_S2 = 20.0
"""Acceleration limit of the machine's axes, m/s^2 (section 2.4)."""


MAX_DURATION_S = 120.0
"""Longest scenario run without ``--max-duration``, simulated s (1.2 million ticks at 10 kHz)."""
_SLOWEST = {"v_max": 1e-4, "a_max": 1e-3}
"""Smallest v_max (m/s) and a_max (m/s^2) a scenario may ask for (0.1 mm/s, 1 mm/s^2)."""
_OVERRIDE_LIMITS = {"v_max": 100.0, "a_max": 1e4}
"""Even with override_limits: beyond these no linear motor moves, m/s and m/s^2."""


def _check_machine_limits(owner: PointToPoint | Ballbar, context: str) -> None:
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


def _check_point(context: str, key: str, point: Any, margin: float = 0.0) -> tuple[float, float]:
    """A (X, Y) pair within the stroke, ``margin`` (m) inside its ends."""
    if not isinstance(point, list | tuple) or len(point) != 2:
        raise ValueError(f"{context}'{key}' must be [X, Y] in m, got {point!r}")
    values = tuple(check_number(f"{key}", v, context=context) for v in point)
    for axis, value in zip("XY", values, strict=True):
        if abs(value) + margin > STROKE_M:
            where = f"{axis} = {value!r} m" + (f" with radius {margin!r} m" if margin else " m")
            raise ValueError(f"{context}'{key}' {where} leaves the +-{STROKE_M} m stroke")
    return values[0], values[1]


@dataclasses.dataclass(frozen=True)
class PointToPoint:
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

    def __post_init__(self) -> None:
        context = f"scenario '{self.name}': "
        for key in ("start", "end"):
            object.__setattr__(self, key, _check_point(context, key, getattr(self, key)))
        check_fields(self, positive=("v_max", "a_max", "settle_window"),
                     non_negative=("jerk_time", "dwell"), context=context)
        _check_machine_limits(self, context)

    def duration_bound(self) -> float:
        """An upper bound of the reference's duration, s, computed without sampling it."""
        distance = max(abs(self.end[0] - self.start[0]), abs(self.end[1] - self.start[1]))
        return (0.01 + distance / self.v_max + self.v_max / self.a_max + 2.0 * self.jerk_time
                + self.dwell)

    def reference(self, rate_hz: float) -> Reference:
        """Set-points of X1, X2, Y sampled at ``rate_hz``."""
        return point_to_point(self.start, self.end, v_max=self.v_max, a_max=self.a_max,
                              jerk_time=self.jerk_time, dwell=self.dwell, rate_hz=rate_hz)


@dataclasses.dataclass(frozen=True)
class Ballbar:
    """Clockwise circles of the tool point (Fig. 7).

    Attributes:
      name, description: as for :class:`PointToPoint`.
      center: (X, Y) of the circle, m. radius: m.
      v_max: path speed of the constant-speed laps, m/s.
      a_max: limit on the tool point's acceleration, m/s^2.
      laps: circles, the first accelerating and the last decelerating.
      settle_window: m. dwell: s after the last lap.
      override_limits: as for :class:`PointToPoint`.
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

    def __post_init__(self) -> None:
        context = f"scenario '{self.name}': "
        check_fields(self, positive=("radius", "v_max", "a_max", "settle_window"),
                     non_negative=("dwell",), context=context)
        if self.radius < 1e-3:
            raise ValueError(f"{context}'radius' = {self.radius!r} m is below 1 mm")
        _check_machine_limits(self, context)
        center = _check_point(context, "center", self.center, margin=self.radius)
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


Scenario = PointToPoint | Ballbar

SCENARIOS: dict[str, Scenario] = {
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
                        "no jerk time (the payload crosses the cross-arm)",
            start=(-0.2, -0.2), end=(0.2, 0.2), v_max=2.0, a_max=20.0, jerk_time=0.0,
            settle_window=1e-6, dwell=0.3,
        ),
        Ballbar(
            name="ballbar",
            description="Fig. 7: three clockwise 100 mm circles, accelerating, at 1.3 m/s, "
                        "decelerating (peak axis acceleration 16.9 m/s^2)",
            center=(0.0, 0.0), radius=0.1, v_max=1.3, a_max=20.0, settle_window=1e-6,
            dwell=0.3, laps=3,
        ),
    )
}

_KEYS = {
    "point_to_point": (PointToPoint, ("name", "kind", "start", "end", "v_max", "a_max",
                                      "jerk_time", "settle_window", "dwell"),
                       ("description", "override_limits")),
    "ballbar": (Ballbar, ("name", "kind", "center", "radius", "v_max", "a_max",
                          "settle_window", "dwell"), ("description", "laps", "override_limits")),
}


def _from_mapping(values: dict[str, Any]) -> Scenario:
    kind = values.get("kind")
    if kind not in _KEYS:
        raise ValueError(f"key 'kind' must be one of {', '.join(map(repr, _KEYS))}, got {kind!r}")
    cls, required, optional = _KEYS[kind]
    unknown = sorted(set(values) - set(required) - set(optional))
    if unknown:
        raise ValueError(f"unknown key '{unknown[0]}' for kind '{kind}'")
    missing = [key for key in required if key not in values]
    if missing:
        raise ValueError(f"missing key '{missing[0]}'")
    if not isinstance(values.get("description", ""), str):
        raise ValueError(f"key 'description' must be a string, got {values['description']!r}")
    if not isinstance(values["name"], str) or not values["name"]:
        raise ValueError(f"key 'name' must be a non-empty string, got {values['name']!r}")
    fields = {key: value for key, value in values.items() if key != "kind"}
    fields.setdefault("description", f"from a scenario file ({kind})")
    return cls(**fields)


def load_scenario(path: str | pathlib.Path) -> Scenario:
    """Reads a scenario TOML file; ``ValueError`` naming the file and key otherwise."""
    path = pathlib.Path(path)
    values = read_toml(path)
    try:
        return _from_mapping(values)
    except (ValueError, TypeError) as error:
        raise ValueError(f"{path}: {error}") from None


def get_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a scenario file by path."""
    if name_or_path in SCENARIOS:
        return SCENARIOS[name_or_path]
    if name_or_path.endswith(".toml") or pathlib.Path(name_or_path).exists():
        return load_scenario(name_or_path)
    raise ValueError(f"unknown scenario '{name_or_path}' (built in: {', '.join(SCENARIOS)}; "
                     "or a .toml scenario file)")

