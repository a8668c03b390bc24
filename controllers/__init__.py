"""Control laws and set-point generation. Pure Python: no MuJoCo import."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from gantry_twin.models import GantryParameters

from .base import Controller
from .independent import DEFAULT_BANDWIDTH, Bandwidth, IndependentPID, axis_masses
from .pid import PID, PIDGains
from .setpoint import Reference, TrapezoidalProfile, point_to_point

__all__ = [
    "CONTROLLERS",
    "DEFAULT_BANDWIDTH",
    "PID",
    "Bandwidth",
    "Controller",
    "IndependentPID",
    "PIDGains",
    "Reference",
    "TrapezoidalProfile",
    "axis_masses",
    "make_controller",
    "point_to_point",
]

ControllerFactory = Callable[[GantryParameters, float, Sequence[float], Bandwidth], Controller]

CONTROLLERS: dict[str, tuple[ControllerFactory, str]] = {
    "independent-pid": (IndependentPID, "one PID per actuator, X1 and X2 on the same reference"),
}
"""Name -> (factory, one-line description)."""


def make_controller(name: str, params: GantryParameters, dt: float,
                    force_limits: Sequence[float], bandwidth: Bandwidth = DEFAULT_BANDWIDTH
                    ) -> Controller:
    """Builds the controller ``name`` tuned for ``params`` at control period ``dt`` (s)."""
    try:
        factory = CONTROLLERS[name][0]
    except KeyError:
        raise ValueError(f"unknown controller '{name}' (available: {', '.join(CONTROLLERS)})"
                         ) from None
    return factory(params, dt, force_limits, bandwidth)
