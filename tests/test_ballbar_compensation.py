"""The ballbar under realism with everything identified fed back: issue's measurement.

Identification runs as a user would: maps, friction dynamics and the drives' lag
(``identify_compensation``), then the seven experiments with the maps in their
estimators; both controllers then believe the identified parameters.
"""

from __future__ import annotations

import dataclasses

import pytest

from gantry_twin.identification import Bench, run_campaign
from gantry_twin.identification.presliding import identify_compensation
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import PAPER_REALISM_TOML, load_realism
from gantry_twin.twin import GantryTwin
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

REALISM = load_realism(PAPER_REALISM_TOML)


@pytest.fixture(scope="module")
def identified() -> tuple[object, object]:
    twin = GantryTwin(TABLE_I, realism=REALISM, seed=1)
    bench = Bench(twin, TABLE_I.L_b, TABLE_I.L_h, drive=REALISM.drive)
    compensation, _ = identify_compensation(bench)
    # The first pass's values serve (the bias passes move no value by more than 0.5 %).
    campaign = run_campaign(dataclasses.replace(bench, interval=20, compensation=compensation),
                            bias=False)
    return compensation, campaign.identified


def test_compensated_decoupling_halves_the_ballbar_error_and_beats_independent(
        identified: tuple[object, object]) -> None:
    compensation, params = identified
    scenario = get_scenario("ballbar")
    error = {}
    for controller in ("independent", "decoupled"):
        for fed in (None, compensation):
            run = run_scenario(scenario, controller, realism=REALISM, seed=1,
                               model_params=params, compensation=fed)  # type: ignore[arg-type]
            error[controller, fed is not None] = run.metrics["max_radius_error_m"]
    assert error["decoupled", True] <= 0.5 * error["decoupled", False]
    assert error["decoupled", True] <= 0.8 * error["independent", True]
