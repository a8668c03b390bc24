"""The twin: MuJoCo model and data, simulation loop, scenarios, metrics and CLI."""

from .build import apply_parameters, build_model, build_spec, write_xml
from .machine import ACTUATORS, ENCODERS, GantryTwin
from .metrics import compute_metrics, settling
from .runner import (
    DEFAULT_CONTROL_RATE_HZ,
    Fault,
    Recording,
    SimulationBusyError,
    control_callback_installed,
    simulate,
)
from .scenarios import SCENARIOS, STROKE_M, PointToPoint, get_scenario
from .session import RunResult, run_scenario

__all__ = [
    "ACTUATORS",
    "DEFAULT_CONTROL_RATE_HZ",
    "ENCODERS",
    "SCENARIOS",
    "STROKE_M",
    "Fault",
    "GantryTwin",
    "PointToPoint",
    "Recording",
    "RunResult",
    "SimulationBusyError",
    "apply_parameters",
    "build_model",
    "build_spec",
    "compute_metrics",
    "control_callback_installed",
    "get_scenario",
    "run_scenario",
    "settling",
    "simulate",
    "write_xml",
]
