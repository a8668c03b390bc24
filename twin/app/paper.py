"""The paper's claims (section 4), measured on the twin by running its three experiments."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE, CANDIDATE, CONTROLLERS, DEFAULT_BANDWIDTH, Bandwidth
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.twin import interrupt
from gantry_twin.twin.compare import reduction
from gantry_twin.twin.scenarios import SCENARIOS
from gantry_twin.twin.session import RunResult, run_scenario

__all__ = ["CLAIMS", "Claim", "built_ins", "claims_table", "run_experiments"]


def built_ins() -> tuple[str, ...]:
    """Every registered controller (the registry is read at call time)."""
    return tuple(CONTROLLERS)


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim: decoupling lowers ``metric`` on ``scenario`` by ``target`` or more.

    Attributes:
      label: what the paper says is better. paper: the paper's words.
      scenario: built-in scenario name. metric: metric key.
      target: smallest relative reduction that confirms the claim (0: "lower").
    """

    label: str
    paper: str
    scenario: str
    metric: str
    target: float

    def met_by(self, reduction: float | np.ndarray) -> bool | np.ndarray:
        """Whether a reduction (1 - decoupled / baseline; or an array of them) meets the
        claim: above ``target``, so "lower" (target 0) asks for any gain at all."""
        return reduction > self.target


CLAIMS = (
    Claim("position error during acceleration, Fig. 5", "more than 50 % lower", "p2p-sync",
          "peak_tracking_error_m", 0.50),
    Claim("position error during acceleration, Fig. 6", "more than 50 % lower",
          "p2p-diagonal", "peak_tracking_error_m", 0.50),
    Claim("synchronisation error X1 - X2, Fig. 5", "improved", "p2p-sync",
          "peak_sync_error_m", 0.0),
    Claim("synchronisation error X1 - X2, Fig. 6", "improved", "p2p-diagonal",
          "peak_sync_error_m", 0.0),
    Claim("move and settle time to +-1 um, Fig. 5", "about 10 % shorter", "p2p-sync",
          "settling_from_start_s", 0.10),
    Claim("peak X1/X2 force, Fig. 5", "about 12 % lower", "p2p-sync", "peak_force_N", 0.12),
    Claim("peak X1/X2 force, Fig. 6", "about 12 % lower", "p2p-diagonal", "peak_force_N", 0.12),
    Claim("ballbar maximum radius error, Fig. 7", "33 % lower", "ballbar",
          "max_radius_error_m", 0.33),
    Claim("ballbar mean radius error, Fig. 7", "lower", "ballbar", "mean_radius_error_m", 0.0),
)


def run_experiments(params: GantryParameters = TABLE_I,
                    model_params: GantryParameters | None = None,
                    bandwidth: Bandwidth = DEFAULT_BANDWIDTH,
                    progress: Callable[[str], None] | None = None, **machine: Any
                    ) -> dict[str, dict[str, RunResult]]:
    """Every scenario the claims use, with every controller: {scenario: {controller: run}}.

    ``progress`` is called with "scenario controller" after each run;
    ``machine`` (``realism``, ``seed``) goes to :func:`run_scenario`.
    """
    runs: dict[str, dict[str, RunResult]] = {}
    for name in dict.fromkeys(claim.scenario for claim in CLAIMS):
        runs[name] = {}
        for controller in built_ins():
            try:
                runs[name][controller] = run_scenario(
                    SCENARIOS[name], controller, params=params, model_params=model_params,
                    bandwidth=bandwidth, **machine)
            except interrupt.Stopped:  # the signal's deadline, while a design was computed
                return runs
            if progress is not None:
                progress(f"{name} {controller}")
            if interrupt.received() is not None:
                return runs
    return runs


def finished_runs(runs: dict[str, dict[str, RunResult]]) -> dict[str, Any]:
    """What an interrupted ``paper`` keeps: each finished run's metrics (and fault)."""
    return {"interrupted": True,
            "runs": {scenario: {name: run.as_json()["metrics"] | (
                {"fault": run.as_json()["fault"]} if run.recording.fault else {})
                for name, run in by_controller.items()}
                for scenario, by_controller in runs.items()}}


def claims_table(runs: dict[str, dict[str, RunResult]]) -> list[dict[str, Any]]:
    """Per claim: the metric for each controller and the reductions against both baselines.

    ``holds`` is True when the candidate's reduction against the baseline (the
    industrial one with feedforward, :data:`BASELINE`) meets the claim
    (:meth:`Claim.met_by`); ``reductions`` has every controller's reduction
    against the baseline.
    """
    rows = []
    for claim in CLAIMS:
        metrics = {name: run.metrics for name, run in runs[claim.scenario].items()}
        decoupled = metrics[CANDIDATE]
        against = {base: reduction(metrics[base], decoupled).get(claim.metric)
                   for base in (BASELINE, "independent-pid")}
        value = against[BASELINE]
        holds = None if value is None else bool(claim.met_by(value))
        rows.append({
            "claim": claim.label, "paper": claim.paper, "scenario": claim.scenario,
            "metric": claim.metric,
            "values": {name: m[claim.metric] for name, m in metrics.items()},
            "reduction_vs_independent": value,
            "reduction_vs_independent_pid": against["independent-pid"],
            "target": claim.target, "holds": holds,
            "reductions": {name: reduction(metrics[BASELINE], m).get(claim.metric)
                           for name, m in metrics.items() if name != BASELINE},
        })
    return rows
