"""One case of a study run: every controller on its scenario, or a study kind's case."""

from __future__ import annotations

import threading
import time
from typing import Any

from gantry_twin.models import GantryParameters

from .scenarios import Scenario, get_scenario
from .study import Case, Study, scenario_name

__all__ = ["run_case"]


_ONE_SIMULATION = threading.Lock()
"""MuJoCo's control callback is one per process: a worker with several threads
runs its cases one after the other."""


def run_case(study: Study, case: Case) -> list[dict[str, Any]]:
    """Every controller of ``study`` on ``case``: one row each (see ``twin.sweep``); the
    campaign's one row in an identification study.

    A controller that faults or raises gets its row with ``status`` saying so;
    the other controllers of the case run all the same.
    """
    from .session import run_scenario

    if study.kind is not None:
        return [_kind_row(study, case)]
    scenario: Scenario = get_scenario(case.scenario)
    try:
        true, model = study.machine(case)
    except ValueError as error:  # a point beyond the ones checked when the file was read
        return [_implausible(case, scenario.name, controller, error)
                for controller in study.controllers]
    realism = study.realism_of(case)
    rows = []
    with _ONE_SIMULATION:
        for controller in study.controllers:
            start = time.perf_counter()
            row: dict[str, Any] = _row_keys(study, case, controller, true, model)
            try:
                run = run_scenario(scenario, controller, params=true, model_params=model,
                                   realism=realism, seed=case.seed,
                                   compensation=study.compensation)
                fault = run.recording.fault
                row["status"] = "ok" if fault is None else f"fault:{fault.name}"
                row.update(run.metrics)
            except Exception as error:  # a user's controller may raise anything
                row["status"] = f"error:{type(error).__name__}: {error}"[:200]
            row["wall_s"] = time.perf_counter() - start
            rows.append(row)
    return rows


def _implausible(case: Case, scenario: str, controller: str, error: ValueError
                 ) -> dict[str, Any]:
    return {"case": case.index, "scenario": scenario, "controller": controller,
            "seed": case.seed, "status": f"error:implausible machine: {error}"[:200],
            "wall_s": 0.0}


def _kind_row(study: Study, case: Case) -> dict[str, Any]:
    """The one row of ``case`` of a study kind (the campaign on its machine)."""
    assert study.kind is not None
    kind = study.kind
    try:
        true, model = study.machine(case)
    except ValueError as error:
        return _implausible(case, kind.scenario, kind.controller, error)
    start = time.perf_counter()
    row = _row_keys(study, case, kind.controller, true, model)
    with _ONE_SIMULATION:
        try:
            row.update(kind.run(true, study.realism_of(case), case.seed))
            row["status"] = "ok"
        except Exception as error:  # a failed fit is this case's, not the study's
            row["status"] = f"error:{type(error).__name__}: {error}"[:200]
    row["wall_s"] = time.perf_counter() - start
    return row


def _row_keys(study: Study, case: Case, controller: str, true: GantryParameters,
              model: GantryParameters) -> dict[str, Any]:
    row: dict[str, Any] = {"case": case.index, "scenario": scenario_name(study, case.scenario),
                           "controller": controller, "seed": case.seed}
    for symbol in study.model_symbols:
        row[f"model.{symbol}"] = getattr(model, symbol)
    for symbol in study.true_symbols:
        row[f"true.{symbol}"] = getattr(true, symbol)
    return row
