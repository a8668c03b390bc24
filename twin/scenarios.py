"""Scenarios: the paper's experiments as set-point programs, built in or from TOML.

A scenario is one of the registered kinds (``twin.kinds``: what a kind carries);
``register_kind`` adds one, and a scenario file names it by its ``kind`` key.
"""

from __future__ import annotations

import pathlib
from typing import Any

from gantry_twin.models.registry import Registry
from gantry_twin.models.validation import read_toml

from .kinds import STROKE_M, Scenario
from .kinds.ballbar import Ballbar
from .kinds.point_to_point import PointToPoint

__all__ = ["KINDS", "MAX_DURATION_S", "SCENARIOS", "STROKE_M", "Ballbar", "PointToPoint",
           "Scenario", "get_scenario", "load_scenario", "register_kind",
           "unregister_kind"]

MAX_DURATION_S = 120.0
"""Longest scenario run without ``--max-duration``, simulated s (1.2 million ticks at 10 kHz)."""

KINDS: Registry[type[Scenario]] = Registry(
    "kind", "a scenario kind needs a 'kind' name", (PointToPoint, Ballbar),
    "kind '{name}' is built in")
"""The scenario kinds by their ``kind`` key, in the order errors list them."""
register_kind = KINDS.register
"""Adds a scenario kind (a frozen dataclass deriving ``twin.kinds.Scenario``)."""
unregister_kind = KINDS.unregister
"""Takes a registered kind out again; the built-in ones stay."""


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


def _from_mapping(values: dict[str, Any]) -> Scenario:
    kind = values.get("kind")
    if kind not in KINDS:
        raise ValueError(f"key 'kind' must be one of {', '.join(map(repr, KINDS))}, got {kind!r}")
    cls = KINDS[kind]
    required = cls.required_keys
    unknown = sorted(set(values) - set(required) - set(cls.optional_keys))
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

