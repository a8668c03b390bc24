"""Two controllers on the same twin and scenario, and what one gains over the other."""

from __future__ import annotations

import dataclasses
from typing import Any

from gantry_twin.controllers import DEFAULT_BANDWIDTH, Bandwidth
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from .machine import resolve_seed
from .runner import DEFAULT_CONTROL_RATE_HZ
from .scenarios import Scenario
from .session import RunResult, run_scenario

__all__ = ["LOWER_IS_BETTER", "Comparison", "compare", "reduction"]

LOWER_IS_BETTER = (
    "peak_tracking_error_m", "rms_tracking_error_m", "peak_y_error_m", "peak_sync_error_m",
    "settling_time_s", "peak_force_N", "peak_force_y_N", "peak_yaw_rad",
    "max_radius_error_m", "mean_radius_error_m", "circular_deviation_m",
)
"""Metrics for which ``reduction`` is reported."""


def reduction(baseline: dict[str, Any], other: dict[str, Any]) -> dict[str, float | None]:
    """``1 - other / baseline`` per metric; None where either is missing or the baseline is 0."""
    out: dict[str, float | None] = {}
    for key in LOWER_IS_BETTER:
        if key not in baseline:
            continue
        base, value = baseline[key], other.get(key)
        out[key] = None if base is None or value is None or base == 0.0 else 1.0 - value / base
    return out


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Both runs and the relative reduction of each metric.

    Attributes:
      scenario: what ran. baseline, candidate: the two runs.
      reduction: ``1 - candidate / baseline`` per metric (positive: candidate better).
    """

    scenario: Scenario
    baseline: RunResult
    candidate: RunResult
    reduction: dict[str, float | None]

    def as_json(self) -> dict[str, Any]:
        """``{"scenario", "realism", "seed", "controllers": {name: metrics}, "reduction"}``.

        With a fault, also ``"faults": {controller: fault}``.
        """
        out: dict[str, Any] = {
            "scenario": self.scenario.name,
            "realism": self.baseline.realism.as_dict(),
            "seed": self.baseline.recording.seed,
            "controllers": {run.controller.name: run.metrics
                            for run in (self.baseline, self.candidate)},
            "reduction": self.reduction,
        }
        faults = {run.controller.name: dataclasses.asdict(run.recording.fault)
                  for run in (self.baseline, self.candidate) if run.recording.fault}
        if faults:
            out["faults"] = faults
        return out


def compare(scenario: Scenario, *, params: GantryParameters = TABLE_I,
            model_params: GantryParameters | None = None, baseline: str = "independent",
            candidate: str = "decoupled", control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
            bandwidth: Bandwidth = DEFAULT_BANDWIDTH, realism: Realism = EXACT,
            seed: int | None = None, **supervision: Any) -> Comparison:
    """Runs ``baseline`` and ``candidate`` on the twin of ``params``.

    Args:
      scenario: what to run.
      params: the machine. model_params: what the controllers believe
        (default: the machine's own parameters).
      baseline, candidate: controller names.
      control_rate_hz: control rate, Hz.
      bandwidth: the feedback specification both controllers share.
      realism, seed: the machine's un-modelled phenomena and noise seed; both
        runs see the same noise (one seed, drawn when None).
      supervision: ``limits`` and ``injection`` for :func:`run_scenario`.
    """
    seed = resolve_seed(realism, seed)
    runs = [run_scenario(scenario, name, params=params, model_params=model_params,
                         control_rate_hz=control_rate_hz, bandwidth=bandwidth,
                         realism=realism, seed=seed, **supervision)
            for name in (baseline, candidate)]
    return Comparison(scenario, runs[0], runs[1], reduction(runs[0].metrics, runs[1].metrics))
