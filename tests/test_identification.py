"""Identification: estimators on synthetic data, then the campaign on the twin."""

from __future__ import annotations

import json
import pathlib
import re

import numpy as np
import pytest
from conftest import other_machine

from gantry_twin.cli import main
from gantry_twin.identification import (
    Bench,
    Campaign,
    CampaignStudy,
    Move,
    Program,
    comparison,
    least_squares,
    run_campaign,
)
from gantry_twin.identification.validation import validate_model
from gantry_twin.models import TABLE_I, GantryParameters, load_parameters
from gantry_twin.twin import GantryTwin, get_scenario
from gantry_twin.twin.app.studies import summary_markdown
from gantry_twin.twin.compare import compare
from gantry_twin.twin.study import StudyFileError, load_study
from gantry_twin.twin.study_run import run_case
from gantry_twin.twin.sweep_files import summarise


def test_least_squares_recovers_known_values_and_their_spread() -> None:
    """Known c_c, c_g under noise: estimates scatter as the reported standard errors say."""
    rng = np.random.default_rng(3)
    v = rng.uniform(-1.0, 1.0, 2000)
    noise = 0.05
    fits = [least_squares({"c_c": np.sign(v), "c_g": v},
                          16.8 * np.sign(v) + 14.5 * v + rng.normal(0.0, noise, v.size))
            for _ in range(300)]
    values = np.array([f.values for f in fits])
    np.testing.assert_allclose(values.mean(axis=0), [16.8, 14.5], atol=2e-3)
    reported = np.mean([f.std_errors for f in fits], axis=0)
    np.testing.assert_allclose(values.std(axis=0), reported, rtol=0.15)
    assert fits[0].residual_rms == pytest.approx(noise, rel=0.05)


def test_least_squares_refuses_collinear_or_short_data() -> None:
    x = np.linspace(0.0, 1.0, 100)
    with pytest.raises(ValueError, match="collinear"):
        least_squares({"a": x, "b": 2.0 * x}, x)
    with pytest.raises(ValueError, match="cannot fit"):
        least_squares({"a": x[:1]}, x[:1])


def test_program_phases_follow_the_moves() -> None:
    program = Program((0.0, 0.0, -0.1), rate_hz=1e4, lead_in=0.05)
    end = program.add(Move((0.0, 0.0, 0.2), v_max=1.0, a_max=10.0, hold=0.1, tag=1.0))
    assert end == pytest.approx(0.05 + 0.2 / 1.0 + 0.1 + 0.1)
    kinds = [(p.kind, round(p.start, 9), round(p.end, 9)) for p in program.phases]
    assert kinds == [("accelerate", 0.05, 0.15), ("cruise", 0.15, 0.25),
                     ("decelerate", 0.25, 0.35), ("hold", 0.35, 0.45)]
    reference = program.reference()
    np.testing.assert_allclose(reference.position[-1], [0.0, 0.0, 0.1], atol=1e-15)
    with pytest.raises(ValueError, match="at least one axis"):
        program.add(Move((0.0, 0.0, 0.0), 1.0, 1.0))


def _truth(p: GantryParameters) -> dict[str, float]:
    return {"c_cy": p.c_cy, "c_y": p.c_y, "c_c1": p.c_c1, "c_g1": p.c_g1, "c_c2": p.c_c2,
            "c_g2": p.c_g2, "k_b": p.k_b1 + p.k_b2, "c_b": p.c_b1 + p.c_b2,
            "J_theta": p.J_b + p.J_h + (p.m_1 + p.m_2) * p.L_b**2 / 4 + p.m_h * p.d**2,
            "M": p.total_mass, "m_1-m_2": p.m_1 - p.m_2, "m_h": p.m_h, "d": p.d}


def _campaign(p: GantryParameters, bias: bool = True) -> Campaign:
    return run_campaign(Bench(GantryTwin(p), p.L_b, p.L_h), bias=bias)


@pytest.fixture(scope="module")
def table_i() -> Campaign:
    return _campaign(TABLE_I)


@pytest.fixture(scope="module")
def other() -> Campaign:
    return _campaign(other_machine())


def _equal_flexures() -> GantryParameters:
    """The other machine with Table I's convention of equal flexures."""
    p = other_machine()
    k, c = (p.k_b1 + p.k_b2) / 2, (p.c_b1 + p.c_b2) / 2
    return p.replace(k_b1=k, k_b2=k, c_b1=c, c_b2=c)


def test_each_experiment_recovers_its_parameters(table_i: Campaign) -> None:
    truth = _truth(TABLE_I)
    assert [e.name.split(":")[0] for e in table_i.experiments] == list("1356742")
    for experiment in table_i.experiments:
        assert experiment.estimates
        for key, estimate in experiment.estimates.items():
            assert estimate.value == pytest.approx(truth[key], rel=5e-3), (experiment.name, key)
            assert estimate.source == experiment.name


def test_table_i_within_one_percent(table_i: Campaign) -> None:
    rows = comparison(table_i, TABLE_I)["parameters"]
    assert set(rows) == set(GantryParameters.symbols())
    for key, row in rows.items():
        bound = 0.01 + abs(row.get("eq21_error", 0.0))
        assert abs(row["rel_error"]) < bound, key
        assert row["std_error"] >= 0.0
    # J_h: Table I's 0.05 is 5 % off m_h L_h²/12 = 0.0526, and that is all the error.
    assert rows["J_h"]["eq21_error"] == pytest.approx(0.0521, abs=1e-3)


@pytest.mark.parametrize("name", ["table_i", "other"])
def test_exact_twin_every_true_value_inside_its_interval(name: str,
                                                         request: pytest.FixtureRequest) -> None:
    """No noise: the intervals are the bias bounds (method and eq. 21) and the windows'
    spread; each holds the truth, and J_b, J_h stay within eq. (21)'s allowance."""
    campaign = request.getfixturevalue(name)
    truth = TABLE_I if name == "table_i" else other_machine()
    result = comparison(campaign, truth)
    for key, row in {**result["parameters"], **result["measured"]}.items():
        lo, hi = row["interval_95"]
        assert lo <= row["true"] <= hi, (key, row)
        assert row["covered"] and row["bias_bound"] >= 0.0 and row["std_error"] >= 0.0
        assert set(row) >= {"identified", "std_error", "bias_bound", "interval_95", "source"}
    for key in ("J_b", "J_h"):
        row = result["parameters"][key]
        assert abs(row["rel_error"]) <= row["eq21_allowance"], key
    assert campaign.method_bias is not None
    assert result["parameters"]["k_b1"]["bias_from"]["split"] > 0.0


def test_the_method_bias_is_taken_off(table_i: Campaign) -> None:
    """c_b1 + c_b2 reads 0.08 % high before the bias passes; the value reported is the
    first pass's less the bias measured on the exact twin of it, far closer to the truth."""
    truth = TABLE_I.c_b1 + TABLE_I.c_b2
    estimate = table_i.estimates["c_b"]
    raw = estimate.value + estimate.correction
    assert raw / truth - 1.0 > 5e-4  # the bias the second pass measures
    assert abs(estimate.value - truth) < 0.1 * abs(raw - truth)
    assert table_i.bias_change is not None
    assert estimate.bias_from["method"] < 0.1 * abs(estimate.correction)


def test_another_gantry_within_two_percent(other: Campaign) -> None:
    """Different masses, frictions, lengths, d < 0 and unequal flexures; no retuning."""
    result = comparison(other, other_machine())
    for key, row in result["parameters"].items():
        if row.get("identifiable", True):
            assert abs(row["rel_error"]) < 0.02, key
    for key, row in result["measured"].items():  # the sums the split rows come from
        assert abs(row["rel_error"]) < 0.02, key


def test_another_gantry_with_equal_flexures_every_parameter_within_two_percent() -> None:
    machine = _equal_flexures()
    rows = comparison(_campaign(machine, bias=False), machine)["parameters"]
    for key, row in rows.items():
        assert abs(row["rel_error"]) < 0.02, key


def test_identified_parameters_close_the_loop(table_i: Campaign) -> None:
    """The decoupled controller with identified parameters performs like with the true ones.

    Within 10 % per metric, or within 0.1 µm (a tenth of the ±1 µm precision)
    for the errors, which are nanometres with either parameter set.
    """
    scenario = get_scenario("p2p-sync")
    true = compare(scenario).candidate.metrics
    identified = compare(scenario, model_params=table_i.identified).candidate.metrics
    for key in ("peak_tracking_error_m", "rms_tracking_error_m", "peak_sync_error_m",
                "peak_y_error_m"):
        assert identified[key] == pytest.approx(true[key], rel=0.1, abs=1e-7), key
    assert identified["settling_from_start_s"] == pytest.approx(true["settling_from_start_s"],
                                                               abs=1e-3)
    assert identified["peak_force_N"] == pytest.approx(true["peak_force_N"], rel=0.1)


def test_simplified_model_matches_the_twin_under_pid(table_i: Campaign) -> None:
    result = validate_model(TABLE_I, table_i.identified, controllers=("independent-pid",))
    nrms = result["independent-pid"]["nrms_difference"]
    assert max(nrms.values()) < 0.05
    series = result["independent-pid"]["series"]
    assert len(series["time"]) == len(series["twin"]["X1"]) == len(series["model"]["X1"])


def test_identify_cli_round_trips_the_parameters(tmp_path: pathlib.Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out, saved, logs = tmp_path / "id.json", tmp_path / "identified.toml", tmp_path / "logs"
    assert main(["identify", "--json", str(out), "--save-params", str(saved),
                 "--save-logs", str(logs)]) == 0
    payload = json.loads(out.read_text())
    assert set(payload["parameters"]) == set(GantryParameters.symbols())
    for row in payload["parameters"].values():
        assert set(row) >= {"true", "identified", "rel_error", "std_error", "bias_bound",
                            "interval_95", "source"}
        assert row["covered"], row
    assert payload["wall_time_s"] > 0.0
    identified = load_parameters(saved)
    assert identified.m_h == pytest.approx(payload["parameters"]["m_h"]["identified"])
    text = capsys.readouterr().out
    assert "eq. (21)" in text and "std error" in text and "95 % interval" in text
    assert "wrote 7 logs and machine.toml" in text  # tests/test_logs.py reads them back
    assert sorted(p.name for p in logs.iterdir())[0] == "exp1_y_constant_velocity.csv"
    overlay = tmp_path / "validate.rrd"
    for command in (["run", "p2p-sync", "--params", str(saved)],
                    ["compare", "p2p-sync", "--model-params", str(saved)],
                    ["validate", "--model-params", str(saved), "--rrd", str(overlay)]):
        assert main(command) == 0, command
    assert "NRMS difference" in capsys.readouterr().out
    assert overlay.stat().st_size > 100_000


def test_identify_rejects_a_bad_params_file(tmp_path: pathlib.Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("m_b = -1\n")
    assert main(["identify", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err


def test_an_identification_study_runs_the_campaign_as_its_case(
        tmp_path: pathlib.Path, table_i: Campaign) -> None:
    """`identify = true`: each case is the campaign identify runs on its machine, one row
    of the calibration's columns; the summary is the calibration's per value."""
    path = tmp_path / "calibration.toml"
    path.write_text('name = "calibration"\nidentify = true\n')
    study = load_study(path)
    assert study.kind is CampaignStudy and len(study.cases) == 1
    assert (study.scenarios, study.controllers) == (("identify",), ("campaign",))
    [row] = run_case(study, study.cases[0])
    assert (row["status"], row["scenario"], row["controller"]) == ("ok", "identify", "campaign")
    for key in ("m_h", "c_b", "M"):
        assert row[f"{key}.identified"] == table_i.estimates[key].value
        assert row[f"{key}.covered"] and row[f"{key}.lo"] <= row[f"{key}.true"] <= row[f"{key}.hi"]
    summary = summarise(study, [row])
    assert summary["values"]["m_h"]["coverage"] == 1.0 and summary["not_ok"] == 0
    assert "| m_h | nan | " in summary_markdown(study, summary)  # one case: z has no spread


@pytest.mark.parametrize(("text", "named"), [
    ('scenarios = ["p2p-sync"]', "'scenarios' has no place"),
    ('controllers = ["independent"]', "'controllers' has no place"),
    ("[model]\nm_h = [0.1]", "'model' has no place"),
    ('compensation = "maps.toml"', "'compensation' has no place"),
    ("[sample]\nn = 2\nseed = 1\nmodel = { m_h = [-0.1, 0.1] }", "[sample.model]"),
])
def test_an_identification_study_refuses_what_the_campaign_cannot_use(
        tmp_path: pathlib.Path, text: str, named: str) -> None:
    path = tmp_path / "calibration.toml"
    path.write_text(f'name = "calibration"\nidentify = true\n{text}\n')
    with pytest.raises(StudyFileError, match=re.escape(named)):
        load_study(path)
    path.write_text('name = "calibration"\nidentify = "yes"\n')
    with pytest.raises(StudyFileError, match="'identify' must be true or false"):
        load_study(path)


def test_mujoco_sysid_cross_check_moves_toward_the_truth() -> None:
    """A short version of ``identify --sysid``: one cycle, one quick stage."""
    from gantry_twin.identification.sysid_check import (
        FITTED,
        _fitted_values,
        sysid_cross_check,
        sysid_table,
    )

    bench = Bench(GantryTwin(TABLE_I), TABLE_I.L_b, TABLE_I.L_h)
    result = sysid_cross_check(bench, TABLE_I, TABLE_I, cycles=1, stages=((0.03, 0.15, 4),))
    truth = _fitted_values(TABLE_I)
    assert set(result.fitted) == set(FITTED)
    total = sum(result.fitted[k] for k in ("m_1", "m_2", "m_b", "m_h"))
    start = sum(result.start[k] for k in ("m_1", "m_2", "m_b", "m_h"))
    assert abs(total / TABLE_I.total_mass - 1.0) < 0.5 * abs(start / TABLE_I.total_mass - 1.0)
    assert abs(result.fitted["m_h"] / truth["m_h"] - 1.0) < 0.1
    table = sysid_table(result, TABLE_I, truth)
    assert table["k_b"]["paper_rel_error"] == 0.0 and "sysid_rel_error" in table["m_b"]
