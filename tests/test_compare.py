"""The paper's claims on the twin, and the reduction arithmetic."""

from __future__ import annotations

import json
import pathlib

import pytest

from gantry_twin.cli import main
from gantry_twin.controllers import CONTROLLERS
from gantry_twin.models import TABLE_I
from gantry_twin.twin.app.paper import CLAIMS, claims_table, run_experiments
from gantry_twin.twin.compare import compare, reduction
from gantry_twin.twin.scenarios import SCENARIOS


def test_reduction_is_one_minus_the_ratio() -> None:
    base = {"peak_force_N": 100.0, "settling_from_start_s": None, "peak_yaw_rad": 0.0}
    other = {"peak_force_N": 88.0, "settling_from_start_s": 0.1, "peak_yaw_rad": 0.0}
    assert reduction(base, other) == {"peak_force_N": pytest.approx(0.12),
                                      "settling_from_start_s": None, "peak_yaw_rad": None}


@pytest.fixture(scope="module")
def claims() -> list[dict]:
    return claims_table(run_experiments())


def _claim(rows: list[dict], metric: str, scenario: str) -> dict:
    return next(r for r in rows if r["metric"] == metric and r["scenario"] == scenario)


def test_p2p_sync_targets(claims: list[dict]) -> None:
    """Done-when targets of the controllers issue, against the per-axis feedforward baseline."""
    assert _claim(claims, "peak_tracking_error_m", "p2p-sync")["reduction_vs_independent"] >= 0.5
    assert _claim(claims, "settling_from_start_s", "p2p-sync")["reduction_vs_independent"] >= 0.1


def test_ballbar_target(claims: list[dict]) -> None:
    row = _claim(claims, "max_radius_error_m", "ballbar")
    assert row["reduction_vs_independent"] >= 0.33
    assert _claim(claims, "mean_radius_error_m", "ballbar")["reduction_vs_independent"] > 0.0


def test_peak_force_is_set_by_the_moving_mass(claims: list[dict]) -> None:
    """Both feedforwards ask the same rigid-body force: the 12 % claim does not appear.

    The README states this figure and why; the test keeps the statement true.
    """
    row = _claim(claims, "peak_force_N", "p2p-sync")
    assert abs(row["reduction_vs_independent"]) < 0.01
    assert row["reduction_vs_independent_pid"] > 0.0
    assert row["holds"] is False


def test_every_claim_is_reported(claims: list[dict]) -> None:
    assert [row["claim"] for row in claims] == [claim.label for claim in CLAIMS]
    for row in claims:
        assert set(row["values"]) == set(CONTROLLERS)  # every registered built-in
        assert set(row["reductions"]) == set(CONTROLLERS) - {"independent"}


def test_paper_command_writes_the_table(tmp_path: pathlib.Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "claims.json"
    assert main(["paper", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["claims"]
    assert len(rows) == len(CLAIMS)
    assert "reduction against independent" in capsys.readouterr().out


def test_model_mismatch_is_felt_by_the_decoupled_controller() -> None:
    """Believing a 20 % heavier payload costs the model-based controller accuracy."""
    scenario = SCENARIOS["p2p-diagonal"]
    exact = compare(scenario)
    wrong = compare(scenario, model_params=TABLE_I.replace(m_h=1.2 * TABLE_I.m_h))
    assert (wrong.candidate.metrics["peak_tracking_error_m"]
            > 10.0 * exact.candidate.metrics["peak_tracking_error_m"])
