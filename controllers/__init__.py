"""Control laws and set-point generation. Pure Python: no MuJoCo import."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from gantry_twin.models import GantryParameters

from .ballbar import BallbarPath, ballbar
from .base import Controller
from .decoupled import Decoupled
from .independent import DEFAULT_BANDWIDTH, Bandwidth, IndependentAxis, axis_masses, coulomb
from .pid import PID, PIDGains
from .profiles import PiecewiseJerk, jerk_limited, s_curve_ramp, sample_move, trapezoid
from .setpoint import Reference, point_to_point

__all__ = [
    "CONTROLLERS",
    "DEFAULT_BANDWIDTH",
    "PID",
    "BallbarPath",
    "Bandwidth",
    "Controller",
    "Decoupled",
    "IndependentAxis",
    "PIDGains",
    "PiecewiseJerk",
    "Reference",
    "axis_masses",
    "ballbar",
    "coulomb",
    "jerk_limited",
    "make_controller",
    "point_to_point",
    "s_curve_ramp",
    "sample_move",
    "trapezoid",
]

ControllerFactory = Callable[..., Controller]

CONTROLLERS: dict[str, tuple[ControllerFactory, str]] = {
    "independent": (IndependentAxis,
                    "industrial master/master: PID per actuator plus per-axis rigid-body "
                    "and friction feedforward"),
    "independent-pid": (partial(IndependentAxis, feedforward=False),
                        "the same PID loops without feedforward"),
    "decoupled": (Decoupled,
                  "the paper's model-based decoupling: payload anticipation, modal "
                  "feedforward and modal PID"),
}
"""Name -> (factory(params, dt, force_limits, bandwidth), one-line description)."""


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
