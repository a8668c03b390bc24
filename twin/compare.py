"""Controllers on the same twin, scenario and set-points, and what each gains over a baseline."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import (
    BASELINE,
    CANDIDATE,
    DEFAULT_BANDWIDTH,
    DEFAULT_CONTROL_RATE_HZ,
    Bandwidth,
    Controller,
)
from gantry_twin.controllers.compensation import Compensation
from gantry_twin.controllers.feedforward import FeedforwardFile
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from . import interrupt
from .injection import Injection
from .machine import resolve_seed
from .metrics import relative_reduction
from .scenarios import KINDS, MAX_DURATION_S, Scenario
from .session import RunResult, run_scenario
from .supervision import DEFAULT_LIMITS, Limits

__all__ = ["LOWER_IS_BETTER", "Comparison", "compare", "lower_is_better", "reduction"]

LOWER_IS_BETTER = (
    "peak_tracking_error_m", "rms_tracking_error_m", "peak_y_error_m", "peak_sync_error_m",
    "settling_from_start_s", "settling_after_reference_s", "peak_force_N", "peak_force_y_N",
    "peak_yaw_rad",
)
"""Metrics of every run for which ``reduction`` is reported; each scenario kind adds those
of its own metrics that are lower-is-better (:func:`lower_is_better`)."""


def lower_is_better() -> tuple[str, ...]:
    """Every metric for which ``reduction`` is reported: the common ones, then the kinds'."""
    return tuple(dict.fromkeys(LOWER_IS_BETTER + tuple(
        metric for cls in KINDS.values() for metric in cls.lower_is_better)))


def reduction(baseline: dict[str, Any], other: dict[str, Any]) -> dict[str, float | None]:
    """:func:`relative_reduction` ``1 - other / baseline`` per metric the baseline has."""
    return {key: relative_reduction(baseline[key], other.get(key))
            for key in lower_is_better() if key in baseline}


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Every controller's run on one scenario and twin, and its gain over the baseline.

    Attributes:
      scenario: what ran.
      runs: the runs keyed by the controller names as given, baseline first.
      baseline_name: the key of the baseline's run.
      reductions: per non-baseline controller, ``1 - its metric / baseline's``
        (positive: better than the baseline).
    """

    scenario: Scenario
    runs: dict[str, RunResult]
    baseline_name: str
    reductions: dict[str, dict[str, float | None]]

    @property
    def baseline(self) -> RunResult:
        """The baseline's run."""
        return self.runs[self.baseline_name]

    @property
    def candidate(self) -> RunResult:
        """The last controller's run (the candidate of a two-way comparison)."""
        return list(self.runs.values())[-1]

    @property
    def reduction(self) -> dict[str, float | None]:
        """The candidate's reductions against the baseline."""
        return self.reductions[list(self.runs)[-1]]

    def as_json(self) -> dict[str, Any]:
        """``{"scenario", "realism", "seed", "baseline", "controllers": {name: metrics},
        "reduction": {name: {metric: 1 - name/baseline}}}``; with faults, ``"faults"``."""
        out: dict[str, Any] = {
            "scenario": self.scenario.name,
            "realism": self.baseline.realism.as_dict(),
            "seed": self.baseline.recording.seed,
            "baseline": self.baseline_name,
            "controllers": {name: run.metrics for name, run in self.runs.items()},
            "reduction": self.reductions,
        }
        faults = {name: dataclasses.asdict(run.recording.fault)
                  for name, run in self.runs.items() if run.recording.fault}
        if faults:
            out["faults"] = faults
        return out


ControllerChoice = str | Controller


def compare(scenario: Scenario, controllers: Sequence[ControllerChoice] | None = None, *,
            baseline: ControllerChoice | None = None, params: GantryParameters = TABLE_I,
            model_params: GantryParameters | None = None,
            control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
            bandwidth: Bandwidth = DEFAULT_BANDWIDTH, realism: Realism = EXACT,
            seed: int | None = None, limits: Limits | None = DEFAULT_LIMITS,
            injection: Injection | None = None, max_duration: float = MAX_DURATION_S,
            compensation: Compensation | None = None,
            feedforward: FeedforwardFile | np.ndarray | None = None) -> Comparison:
    """Runs every controller on the twin of ``params`` along the same set-points.

    Args:
      scenario: what to run.
      controllers: names (registered, ``FILE.py:NAME``, ``module:NAME``) or
        controller instances; default (baseline or :data:`BASELINE`, :data:`CANDIDATE`).
      baseline: the one the others are measured against; the first by default.
        Put first when it is not among ``controllers``.
      params: the machine. model_params: what the controllers believe
        (default: the machine's own parameters).
      control_rate_hz: control rate, Hz.
      bandwidth: the feedback specification every built-in shares.
      realism, seed: the machine's un-modelled phenomena and noise seed; every
        run sees the same noise (one seed, drawn when None).
      limits, injection, max_duration, compensation, feedforward: as
        :func:`run_scenario` takes them, the same for every run.
    """
    if controllers is None:
        controllers = (baseline or BASELINE, CANDIDATE)
    chosen = list(controllers)
    if baseline is not None and baseline not in chosen:
        chosen.insert(0, baseline)
    base = chosen[0] if baseline is None else baseline
    chosen.remove(base)
    chosen.insert(0, base)
    seed = resolve_seed(realism, seed)
    runs: dict[str, RunResult] = {}
    for choice in chosen:
        try:
            run = run_scenario(scenario, choice, params=params, model_params=model_params,
                               control_rate_hz=control_rate_hz, bandwidth=bandwidth,
                               realism=realism, seed=seed, limits=limits,
                               injection=injection, max_duration=max_duration,
                               compensation=compensation, feedforward=feedforward)
        except interrupt.Stopped:  # the signal's deadline, while a design was computed
            if not runs:
                raise
            break  # keep the finished runs
        label = choice if isinstance(choice, str) else run.controller.name
        if label in runs:
            raise ValueError(f"controller '{label}' is listed twice")
        runs[label] = run
        if interrupt.received() is not None:
            break  # the run stopped cleanly; start no other
    first = next(iter(runs))
    reductions = {name: reduction(runs[first].metrics, run.metrics)
                  for name, run in runs.items() if name != first}
    return Comparison(scenario, runs, first, reductions)
