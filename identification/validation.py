"""Fig. 3: the simplified model with identified parameters against the twin."""

from __future__ import annotations

from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE, DEFAULT_CONTROL_RATE_HZ, make_controller
from gantry_twin.models import GantryParameters
from gantry_twin.models.simplified import SimplifiedRun, simulate_simplified
from gantry_twin.twin import GantryTwin, Recording, get_scenario, simulate

__all__ = ["SIGNALS", "validate_model"]

SIGNALS = ("X1", "X2", "Y", "sync")
"""Compared signals: tracking errors of X1, X2, Y and the synchronisation error X1 - X2."""


def _signals(error: np.ndarray, sync: np.ndarray) -> dict[str, np.ndarray]:
    return {"X1": error[:, 0], "X2": error[:, 1], "Y": error[:, 2], "sync": sync}


def _compare(recording: Recording, model: SimplifiedRun) -> dict[str, Any]:
    twin = _signals(recording.tracking_error, recording.x1_minus_x2)
    simplified = _signals(model.tracking_error, model.position[:, 0] - model.position[:, 1])

    def rms(values: np.ndarray) -> float:
        return float(np.sqrt(np.mean(values**2)))

    return {
        "nrms_difference": {k: rms(simplified[k] - twin[k]) / rms(twin[k]) for k in SIGNALS},
        "peak_twin_m": {k: float(np.max(np.abs(twin[k]))) for k in SIGNALS},
        "peak_model_m": {k: float(np.max(np.abs(simplified[k]))) for k in SIGNALS},
        "series": {"time": recording.time, "twin": twin, "model": simplified,
                   "reference": recording.reference.position[: recording.ticks]},
    }


def validate_model(machine: GantryParameters, model: GantryParameters,
                   scenario: str = "p2p-diagonal",
                   controllers: tuple[str, ...] = (BASELINE, "independent-pid"),
                   rate_hz: float = DEFAULT_CONTROL_RATE_HZ) -> dict[str, dict[str, Any]]:
    """Runs each controller (tuned from ``model``) on the twin of ``machine`` and on the
    simplified model of ``model``, along ``scenario``; compares their errors.

    Returns:
      Per controller: ``nrms_difference`` (RMS of model minus twin over RMS of
      the twin, per signal), ``peak_twin_m``, ``peak_model_m`` and ``series``
      (time, both error signals in m, and the set-points X1, X2, Y in m, for overlays).
    """
    reference = get_scenario(scenario).reference(rate_hz)
    out = {}
    for name in controllers:
        twin = GantryTwin(machine)
        recording = simulate(twin, make_controller(name, model, 1.0 / rate_hz,
                                                   twin.force_limits), reference,
                             control_rate_hz=rate_hz)
        simplified = simulate_simplified(model, make_controller(name, model, 1.0 / rate_hz,
                                                                twin.force_limits), reference)
        out[name] = _compare(recording, simplified)
    return out
