"""Control laws and set-point generation. Pure Python: no MuJoCo import."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial

from gantry_twin.models import GantryParameters

from .ballbar import BallbarPath, ballbar
from .base import AXES, DEFAULT_CONTROL_RATE_HZ, Controller
from .decoupled import Decoupled
from .fmu import FmuController, is_fmu_spec
from .independent import FEEDFORWARDS, IndependentAxis
from .kit import (
    DEFAULT_BANDWIDTH,
    AxisFeedforward,
    Bandwidth,
    Meas,
    ModelFeedforward,
    Ref,
    axis_masses,
    clamp,
    commit_within,
    common_yaw,
    common_yaw_errors,
    coulomb,
    motor_forces,
)
from .matching import matched, matched_cross_coupled
from .pid import PID, PIDGains
from .profiles import PiecewiseJerk, jerk_limited, s_curve_ramp, sample_move, trapezoid
from .schemes import COUPLING_RATIO, CrossCoupled, MasterSlave, YawLoop
from .setpoint import Reference, point_to_point
from .user import ControllerOutputError, ControllerSpecError, UserController, load_factory

__all__ = [
    "AXES",
    "BASELINE",
    "CANDIDATE",
    "CONTROLLERS",
    "COUPLING_RATIO",
    "DEFAULT_BANDWIDTH",
    "DEFAULT_CONTROL_RATE_HZ",
    "FEEDFORWARDS",
    "PID",
    "AxisFeedforward",
    "BallbarPath",
    "Bandwidth",
    "Controller",
    "ControllerOutputError",
    "ControllerSpecError",
    "CrossCoupled",
    "Decoupled",
    "FmuController",
    "IndependentAxis",
    "MasterSlave",
    "Meas",
    "ModelFeedforward",
    "PIDGains",
    "PiecewiseJerk",
    "Ref",
    "Reference",
    "UserController",
    "YawLoop",
    "axis_masses",
    "ballbar",
    "check_controller",
    "clamp",
    "commit_within",
    "common_yaw",
    "common_yaw_errors",
    "coulomb",
    "is_fmu_spec",
    "jerk_limited",
    "make_controller",
    "motor_forces",
    "point_to_point",
    "register",
    "s_curve_ramp",
    "sample_move",
    "trapezoid",
]

ControllerFactory = Callable[..., Controller]

BASELINE = "independent"
"""The industrial baseline (master/master PID with per-axis feedforward): the default
controller, and what comparisons, claims and studies measure the others against."""
CANDIDATE = "decoupled"
"""The paper's controller: the one whose reductions against the baseline the claims test."""

CONTROLLERS: dict[str, tuple[ControllerFactory, str]] = {
    BASELINE: (IndependentAxis,
               "industrial master/master: PID per actuator plus per-axis rigid-body "
               "and friction feedforward"),
    "independent-pid": (partial(IndependentAxis, feedforward="none"),
                        "the same PID loops without feedforward"),
    "independent-modelff": (partial(IndependentAxis, feedforward="model"),
                            "the same PID loops with the decoupled controller's model-based "
                            "feedforward (the ablation)"),
    "master-slave": (matched(MasterSlave),
                     "X1 follows the set-point, X2 follows X1's encoder and gets X1's "
                     "correction force (channels matched)"),
    "cross-coupled": (matched_cross_coupled,
                      "independent loops plus a PI coupling loop on X1 - X2 (Koren), "
                      "yaw crossover matched"),
    "yaw-loop": (matched(YawLoop), "gantry mode: common-mode X loop and yaw loop, per-axis "
                 "feedforward (channels matched)"),
    CANDIDATE: (matched(Decoupled),
                "the paper's model-based decoupling: payload anticipation, modal "
                "feedforward and modal PID (channels matched)"),
    "decoupled-unmatched": (Decoupled,
                            "the same, every modal loop at the specification on its own "
                            "inertia (its yaw loop softer than the baseline's)"),
}
"""Name -> (factory(params, dt, force_limits, bandwidth), one-line description): the one
list of controllers every command, comparison, figure and recording takes."""


def register(name: str, factory: ControllerFactory, description: str) -> None:
    """Adds a controller to the registry (a name not taken yet)."""
    if name in CONTROLLERS or ":" in name or not name:
        raise ValueError(f"controller name {name!r} is taken or not a plain name")
    CONTROLLERS[name] = (factory, description)


def check_controller(name: str) -> str:
    """``name`` if it is registered, a loadable ``FILE.py:NAME``/``module:NAME`` or a
    controller FMU that instantiates (``FILE.fmu``, ``FILE.fmu:MAP.toml``: ``controllers.fmu``);
    ``ValueError`` (a :class:`ControllerSpecError` for specs) naming it otherwise."""
    if name in CONTROLLERS:
        return name
    if is_fmu_spec(name):
        FmuController(name, 1.0 / DEFAULT_CONTROL_RATE_HZ)  # instantiated: it can be run
        return name
    if ":" in name:
        load_factory(name)
        return name
    raise ValueError(f"unknown controller '{name}' (registered: {', '.join(CONTROLLERS)}; "
                     "or FILE.py:NAME, package.module:NAME, FILE.fmu)")


def make_controller(name: str, params: GantryParameters, dt: float,
                    force_limits: Sequence[float], bandwidth: Bandwidth = DEFAULT_BANDWIDTH
                    ) -> Controller:
    """Builds a registered controller, or a user's (``FILE.py:NAME``, ``module:NAME``)."""
    if name in CONTROLLERS:
        controller = CONTROLLERS[name][0](params, dt, force_limits, bandwidth)
        controller.name = name  # a variant built from another's class carries its own name
        return controller
    if is_fmu_spec(name):
        return FmuController(name, dt)
    if ":" in name:
        return UserController(name, params, dt, force_limits, bandwidth)
    raise ValueError(f"unknown controller '{name}' (registered: {', '.join(CONTROLLERS)}; "
                     "or FILE.py:NAME, package.module:NAME, FILE.fmu)")
