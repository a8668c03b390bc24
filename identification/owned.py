"""The campaign for a machine someone owns: its runs exported, its logs identified.

``identify --export-program`` runs every identification run on the twin of the nameplate
values (the maps' traverses and friction-dynamics moves, then the seven experiments) to
write the programs a drive runs; ``identify --from-logs`` runs the same estimators on what
the drive logged (:class:`logs.Logs`), through the same :class:`Bench`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from gantry_twin.controllers.compensation import Compensation
from gantry_twin.models import GantryParameters
from gantry_twin.models.realism import EXACT
from gantry_twin.twin import GantryTwin

from .bench import Bench
from .campaign import Campaign, run_campaign
from .comparison import SUM_LABELS, estimate_row
from .experiments import EXPERIMENTS
from .fit import Fit
from .logs import Logs, Machine
from .presliding import identify_compensation
from .session import NOISY_ENCODER_INTERVAL, Runs

__all__ = ["POOR_FIT", "exported_runs", "logged_bench", "logged_result", "poor_fits",
           "stated_machine"]

POOR_FIT = 0.9
"""A fit whose residual RMS is above this fraction of its target's RMS (it explains less
than a fifth of the target's power) is poor: its values are reported, and flagged.
The campaign's fits on logs of the twin under the paper's phenomena stay below 0.7."""


def exported_runs(prior: GantryParameters, runs: Runs) -> Bench:
    """Every run of the identification on the exact twin of the nameplate values ``prior``
    (maps first, then the campaign's first pass), kept in ``runs``; the bench they ran on."""
    bench = Bench(GantryTwin(prior, realism=EXACT), prior.L_b, prior.L_h, prior=prior,
                  captured=runs)
    compensation, _ = identify_compensation(bench)
    run_campaign(dataclasses.replace(bench, compensation=compensation), bias=False)
    return bench


def stated_machine(bench: Bench) -> Machine:
    """What ``--save-logs`` states of ``bench``'s machine in ``machine.toml``: what its owner
    would (geometry, averaging, the drives' settings and ratings, the bars' tolerance)."""
    return Machine(bench.rail_spacing, bench.payload_length, bench.interval,
                   bench.twin.realism.only(("drive", "saturation")), bench.bar_deviations())


def logged_bench(logs: Logs, machine: Machine, prior: GantryParameters,
                 maps: Callable[[Bench], tuple[Compensation, dict[str, Any]]] | None = None
                 ) -> tuple[Bench, dict[str, Any] | None]:
    """The campaign's bench on the logged machine: the nameplate ``prior`` tunes the loops,
    ``machine`` states the rest; with the traverses logged, ``maps`` (or
    ``presliding.identify_compensation``) identifies the compensation first from them. The
    bench, and the maps' document or None."""
    twin = GantryTwin(prior, realism=machine.realism)
    bench = Bench(twin, machine.rail_spacing or prior.L_b, machine.payload_length or prior.L_h,
                  prior=prior, interval=machine.interval or NOISY_ENCODER_INTERVAL,
                  drive=machine.realism.drive, bar_tolerance=machine.bar_tolerance, logs=logs)
    if logs.path("traverse_x") is None:
        return bench, None
    compensation, document = (maps or identify_compensation)(
        dataclasses.replace(bench, interval=1))
    return dataclasses.replace(bench, compensation=compensation), document


def logged_result(campaign: Campaign, logs: Logs) -> dict[str, Any]:
    """``identify --from-logs``'s JSON: each value as :func:`comparison.estimate_row` (no
    true values: there are none), and per experiment its log and each fit's residual."""
    parameters = {key: estimate_row(campaign.estimates[key])
                  for key in GantryParameters.symbols()}
    measured = {label: estimate_row(campaign.estimates[key])
                for key, label in SUM_LABELS.items()}
    runs = {e.name: e.run_name for e in EXPERIMENTS}
    experiments = {result.name: {
        "log": str(logs.used[runs[result.name]]),
        "fits": {fit: _fit_row(entry) for fit, entry in result.fits.items()}}
        for result in campaign.experiments}
    return {"parameters": parameters, "measured": measured, "experiments": experiments,
            "wall_time_s": campaign.wall_time_s}


def _fit_row(fit: Fit) -> dict[str, Any]:
    target = float(np.sqrt(np.mean(fit.target**2))) if len(fit.target) else 0.0
    relative = fit.residual_rms / target if target > 0.0 else float("inf")
    return {"residual_rms": fit.residual_rms, "relative_residual": relative,
            "samples": fit.samples, "poor": bool(relative > POOR_FIT)}


def poor_fits(result: dict[str, Any]) -> list[str]:
    """One line per poor fit of :func:`logged_result`'s ``result``."""
    return [f"{name}: the fit of {fit} leaves {entry['relative_residual']:.0%} of its target "
            f"unexplained (above {POOR_FIT:.0%}): a poor fit, its values doubtful"
            for name, experiment in result["experiments"].items()
            for fit, entry in experiment["fits"].items() if entry["poor"]]
