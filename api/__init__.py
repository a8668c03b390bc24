"""gantry-twin's Python API: a digital twin of a dual-drive gantry stage on MuJoCo.

Everything a study needs, from one import::

    import gantry_twin as gt

    result = gt.run_scenario(gt.get_scenario("p2p-sync"), "decoupled")
    comparison = gt.compare(gt.get_scenario("ballbar"), ["independent", "decoupled"])

- parameter sets: :data:`TABLE_I`, :class:`GantryParameters`, :func:`load_parameters`;
- realism: :class:`Realism`, :func:`parse_realism`, :data:`EXACT`;
- scenarios: :data:`SCENARIOS`, :func:`get_scenario`, :func:`load_scenario`;
- the twin: :class:`GantryTwin`, :func:`simulate`, :class:`Recording`;
- runs: :func:`run_scenario` (a controller name or instance), :func:`compare`;
- metrics: :func:`compute_metrics`, :func:`circle_metrics`;
- controllers: the registry :data:`CONTROLLERS`, :func:`register`,
  :func:`make_controller`, and the kit a control law is made of (:class:`Ref`,
  :class:`Meas`, :class:`Bandwidth`, :class:`PID`, :class:`AxisFeedforward`,
  :class:`ModelFeedforward`, coordinate maps, :func:`clamp`).

The sub-packages ``gantry_twin.models``, ``.twin``, ``.controllers`` and
``.identification`` hold the rest.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gantry_twin.controllers import (
        CONTROLLERS,
        DEFAULT_BANDWIDTH,
        PID,
        AxisFeedforward,
        Bandwidth,
        Controller,
        Meas,
        ModelFeedforward,
        PIDGains,
        Ref,
        axis_masses,
        clamp,
        common_yaw,
        coulomb,
        make_controller,
        motor_forces,
        register,
    )
    from gantry_twin.models import TABLE_I, GantryParameters, ModalModel, load_parameters
    from gantry_twin.models.realism import EXACT, Realism, parse_realism
    from gantry_twin.twin import (
        SCENARIOS,
        GantryTwin,
        Recording,
        RunResult,
        compute_metrics,
        get_scenario,
        run_scenario,
        simulate,
    )
    from gantry_twin.twin.compare import Comparison, compare
    from gantry_twin.twin.metrics import circle_metrics
    from gantry_twin.twin.scenarios import load_scenario

__all__ = [
    "CONTROLLERS",
    "DEFAULT_BANDWIDTH",
    "EXACT",
    "PID",
    "SCENARIOS",
    "TABLE_I",
    "AxisFeedforward",
    "Bandwidth",
    "Comparison",
    "Controller",
    "GantryParameters",
    "GantryTwin",
    "Meas",
    "ModalModel",
    "ModelFeedforward",
    "PIDGains",
    "Realism",
    "Recording",
    "Ref",
    "RunResult",
    "axis_masses",
    "circle_metrics",
    "clamp",
    "common_yaw",
    "compare",
    "compute_metrics",
    "coulomb",
    "get_scenario",
    "load_parameters",
    "load_scenario",
    "make_controller",
    "motor_forces",
    "parse_realism",
    "register",
    "run_scenario",
    "simulate",
]

_HOME = {
    "CONTROLLERS": "gantry_twin.controllers",
    "DEFAULT_BANDWIDTH": "gantry_twin.controllers",
    "PID": "gantry_twin.controllers",
    "AxisFeedforward": "gantry_twin.controllers",
    "Bandwidth": "gantry_twin.controllers",
    "Controller": "gantry_twin.controllers",
    "Meas": "gantry_twin.controllers",
    "ModelFeedforward": "gantry_twin.controllers",
    "PIDGains": "gantry_twin.controllers",
    "Ref": "gantry_twin.controllers",
    "axis_masses": "gantry_twin.controllers",
    "clamp": "gantry_twin.controllers",
    "common_yaw": "gantry_twin.controllers",
    "coulomb": "gantry_twin.controllers",
    "make_controller": "gantry_twin.controllers",
    "motor_forces": "gantry_twin.controllers",
    "register": "gantry_twin.controllers",
    "TABLE_I": "gantry_twin.models",
    "GantryParameters": "gantry_twin.models",
    "ModalModel": "gantry_twin.models",
    "load_parameters": "gantry_twin.models",
    "EXACT": "gantry_twin.models.realism",
    "Realism": "gantry_twin.models.realism",
    "parse_realism": "gantry_twin.models.realism",
    "SCENARIOS": "gantry_twin.twin",
    "GantryTwin": "gantry_twin.twin",
    "Recording": "gantry_twin.twin",
    "RunResult": "gantry_twin.twin",
    "compute_metrics": "gantry_twin.twin",
    "get_scenario": "gantry_twin.twin",
    "run_scenario": "gantry_twin.twin",
    "simulate": "gantry_twin.twin",
    "Comparison": "gantry_twin.twin.compare",
    "compare": "gantry_twin.twin.compare",
    "circle_metrics": "gantry_twin.twin.metrics",
    "load_scenario": "gantry_twin.twin.scenarios",
}
"""Where each name lives. Imported on first use, so ``import gantry_twin.controllers``
stays free of MuJoCo (PEP 562)."""


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'gantry_twin' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
