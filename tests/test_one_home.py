"""Each derived signal, default and name has one home: the metrics, report, recording,
studies, tables and help texts take them from it (issue 26)."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import pathlib
import types

import numpy as np
import pytest

from gantry_twin import cli as entry_point
from gantry_twin.controllers import BASELINE, CANDIDATE, DEFAULT_CONTROL_RATE_HZ
from gantry_twin.models import TABLE_I
from gantry_twin.twin import Recording, get_scenario
from gantry_twin.twin import metrics as metrics_module
from gantry_twin.twin.app import cli, cli_support, report, studies, tables
from gantry_twin.twin.app.paper import CLAIMS, claims_table
from gantry_twin.twin.build import build_model
from gantry_twin.twin.compare import LOWER_IS_BETTER, reduction
from gantry_twin.twin.metrics import (
    circle_metrics,
    compute_metrics,
    during_motion,
    radius_error,
    relative_reduction,
    sync_error,
)
from gantry_twin.twin.session import RunResult
from gantry_twin.twin.units import METRIC_UNITS, MM, UM, Unit
from gantry_twin.twin.viewing import recording as viewing

ROOT = pathlib.Path(__file__).resolve().parents[1]
RATE_HZ = 1000.0


def _ballbar_run() -> RunResult:
    """A ballbar whose set-point yaws (X2 ramps 20 µm away from X1) and whose encoders read
    it plus known offsets: X1 2 µm sin, X2 1 µm cos, Y 3 µm; no simulation."""
    scenario = get_scenario("ballbar")
    reference = scenario.reference(RATE_HZ)
    n = len(reference.time)
    skew = np.column_stack([np.zeros(n), np.linspace(0.0, 20e-6, n), np.zeros(n)])
    reference = dataclasses.replace(reference, position=reference.position + skew)
    phase = np.linspace(0.0, 6.0 * np.pi, n)
    offset = np.column_stack([2e-6 * np.sin(phase), 1e-6 * np.cos(phase), np.full(n, 3e-6)])
    recording = Recording(reference=reference, time=reference.time,
                          position=reference.position + offset, velocity=reference.velocity,
                          force=np.zeros((n, 3)), yaw=np.zeros(n))
    metrics = compute_metrics(recording, scenario.settle_window)
    metrics.update(circle_metrics(recording, scenario.center, scenario.radius, TABLE_I.L_b))
    controller = types.SimpleNamespace(name=CANDIDATE)
    return RunResult(scenario, controller, TABLE_I, recording, metrics)  # type: ignore[arg-type]


def test_sync_error_is_against_the_reference_and_shared_by_metrics_report_and_recording() -> None:
    run = _ballbar_run()
    rec = run.recording
    ref = rec.reference.position
    expected = (rec.position[:, 0] - rec.position[:, 1]) - (ref[:, 0] - ref[:, 1])
    assert np.array_equal(sync_error(rec), expected)
    assert np.array_equal(rec.x1_minus_x2, rec.position[:, 0] - rec.position[:, 1])
    assert run.metrics["peak_sync_error_m"] == float(np.max(np.abs(sync_error(rec))))
    assert run.metrics["peak_sync_error_m"] == pytest.approx(np.sqrt(5.0) * 1e-6, rel=1e-3)
    assert np.array_equal(report._run_series(run)[1]["sync"], UM(sync_error(rec)))
    assert np.array_equal(viewing._series(run)["sync"]["sync"], UM(sync_error(rec)))


def test_the_motion_mask_bounds_the_tracking_and_radius_errors() -> None:
    run = _ballbar_run()
    rec = run.recording
    moving = during_motion(rec)
    assert 0 < moving.sum() < rec.ticks
    assert rec.time[moving][0] >= rec.reference.motion_start
    assert rec.time[moving][-1] <= rec.reference.motion_end
    peak = float(np.max(np.abs(rec.tracking_error[moving][:, :2])))
    assert run.metrics["peak_tracking_error_m"] == peak
    trace = radius_error(rec, run.scenario.center, run.scenario.radius, run.params.L_b)
    assert len(trace.distance) == moving.sum()
    assert run.metrics["max_radius_error_m"] == float(np.max(np.abs(trace.error)))
    assert run.metrics["mean_radius_error_m"] == float(np.mean(np.abs(trace.error)))
    assert np.array_equal(trace.amplified(1e5), run.scenario.radius + 1e5 * trace.error)


def test_report_and_recording_draw_the_radius_error_of_the_metrics(
        tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run = _ballbar_run()
    calls: list[object] = []

    def spy(*args: object) -> object:
        trace = radius_error(*args)  # type: ignore[arg-type]
        calls.append(trace)
        return trace

    monkeypatch.setattr(report, "radius_error", spy)
    monkeypatch.setattr(metrics_module, "radius_error", spy)
    report.ballbar_figure(tmp_path / "fig7.png", [run])
    logged: list[tuple[str, object]] = []
    stream = types.SimpleNamespace(log=lambda path, item, static=False: logged.append((path,
                                                                                     item)))
    viewing._send_view(stream, "run", run)  # type: ignore[arg-type]
    assert len(calls) == 2 and (tmp_path / "fig7.png").exists()
    # The path and its circle, then the view's from-above transform.
    assert [path for path, _ in logged] == ["run/ballbar/path", "run/ballbar/reference",
                                            "run/ballbar"]
    for trace in calls:
        assert float(np.max(np.abs(trace.error))) == run.metrics["max_radius_error_m"]


def test_one_reduction_for_comparisons_sweeps_and_claims() -> None:
    assert relative_reduction(2.0, 0.5) == 0.75
    assert relative_reduction(2.0, 3.0) == -0.5
    for missing in ((None, 1.0), (1.0, None), (0.0, 1.0)):
        assert relative_reduction(*missing) is None
    base = {key: 2.0 for key in LOWER_IS_BETTER[:4]} | {LOWER_IS_BETTER[4]: 0.0}
    other = dict.fromkeys(base, 0.5)
    assert reduction(base, other) == {key: relative_reduction(base[key], 0.5) for key in base}


def _claim_runs(candidate_share: float) -> dict[str, dict[str, object]]:
    """Runs whose every claim metric is 1 for the baselines and ``candidate_share`` for the
    candidate: each reduction is 1 - candidate_share."""
    keys = {claim.metric for claim in CLAIMS}
    runs: dict[str, dict[str, object]] = {}
    for claim in CLAIMS:
        runs[claim.scenario] = {
            name: types.SimpleNamespace(metrics=dict.fromkeys(keys, value))
            for name, value in ((BASELINE, 1.0), ("independent-pid", 1.0),
                                (CANDIDATE, candidate_share))}
    return runs


@pytest.mark.parametrize("share", [0.5, 0.4, 0.88, 1.0, 0.67])
def test_the_claim_rule_is_the_same_for_the_paper_and_the_studies(share: float) -> None:
    rows = claims_table(_claim_runs(share))  # type: ignore[arg-type]
    study = types.SimpleNamespace(name="s", controllers=[BASELINE, CANDIDATE])
    scenarios = list(dict.fromkeys(c.scenario for c in CLAIMS))  # one case each
    rows_by_case: dict[tuple[str, str], dict[str, object]] = {}
    for claim in CLAIMS:
        for name, value in ((BASELINE, 1.0), (CANDIDATE, share)):
            row = rows_by_case.setdefault((claim.scenario, name), {
                "case": scenarios.index(claim.scenario), "scenario": claim.scenario,
                "controller": name, "status": "ok"})
            row[claim.metric] = value
    text = studies.claims_markdown(study, list(rows_by_case.values()))  # type: ignore[arg-type]
    for claim, row in zip(CLAIMS, rows, strict=True):
        # "more than 50 % lower": a reduction of exactly the target does not meet it
        assert row["holds"] == bool(claim.met_by(1.0 - share)) == (1.0 - share > claim.target)
        line = next(x for x in text.splitlines() if x.startswith(f"| {claim.label} |"))
        assert line.endswith(f"| {100 if row['holds'] else 0}% of 1 |")


def test_the_units_table_drives_every_table(monkeypatch: pytest.MonkeyPatch) -> None:
    assert tables.metric_label("peak_sync_error_m") == f"peak sync error ({UM.label})"
    monkeypatch.setitem(METRIC_UNITS, "m", Unit("nm", 1e9))
    assert tables.metric_label("peak_sync_error_m") == "peak sync error (nm)"
    assert tables.format_metric("peak_sync_error_m", 2.5e-9) == "2.5"
    assert studies._cell({"n": 1, "median": 2e-9, "q05": 1e-9, "q95": 3e-9},
                         "max_radius_error_m") == "2 [1, 3]"
    run = _ballbar_run()
    markdown = viewing._metrics_markdown([run])
    assert "peak tracking error (nm)" in markdown and "ballbar max radius error (nm)" in markdown
    cell = f"{run.metrics['max_radius_error_m'] * 1e9:.4g}"
    assert cell in markdown.splitlines()[-1]
    assert MM(0.25) == 250.0


def _help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """``gantry-twin ARGV --help`` on one line (wide: no name is broken at a hyphen)."""
    with pytest.raises(SystemExit):
        entry_point.parser().parse_args([*argv, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_texts_show_the_constants(monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("COLUMNS", "1000")
    text = _help(["run", "p2p-sync"], capsys)
    assert f"(default {DEFAULT_CONTROL_RATE_HZ:g})" in text
    assert f"(default {BASELINE})" in text
    monkeypatch.setattr(cli, "DEFAULT_CONTROL_RATE_HZ", 2500.0)
    monkeypatch.setattr(cli, "YAW_GAIN", 250.0)
    monkeypatch.setattr(cli, "BASELINE", "yaw-loop")
    monkeypatch.setattr(cli_support, "PHYSICS_STEP_S", 2e-4)
    text = _help(["run", "p2p-sync"], capsys)
    assert "control rate, 5 kHz divided by a whole number (default 2500)" in text
    assert "3D scene (default 250)" in text and "(default yaw-loop)" in text
    assert "or yaw-loop)" in _help(["compare", "p2p-sync"], capsys)


def test_the_physics_timestep_is_read_from_the_model(monkeypatch: pytest.MonkeyPatch) -> None:
    assert build_model().opt.timestep == cli_support.PHYSICS_STEP_S
    assert cli_support.control_rate(f"{1.0 / (3 * cli_support.PHYSICS_STEP_S)!r}")
    monkeypatch.setattr(cli_support, "PHYSICS_STEP_S", 2e-4)
    assert cli_support.control_rate("2500") == 2500.0
    steps = r"0\.2 ms physics steps \(5000, 2500, 1666\.67\.\.\., 1250, \.\.\. Hz, down to 100 Hz"
    with pytest.raises(argparse.ArgumentTypeError, match=steps):
        cli_support.control_rate("10000")


def _string_constants(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {node.value for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)}


# Where a controller's own name is its identity rather than a default: the registry that
# defines BASELINE and CANDIDATE, the classes' own names, and the colour of each name.
_NAMED_HERE = {"controllers/__init__.py", "controllers/independent.py",
               "controllers/decoupled.py", "twin/viewing/palette.py"}


def test_the_baseline_and_candidate_are_named_once() -> None:
    found = []
    for folder in ("api", "controllers", "identification", "models", "twin"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            relative = path.relative_to(ROOT).as_posix()
            if relative not in _NAMED_HERE:
                found += [f"{relative}: {name!r}" for name in (BASELINE, CANDIDATE)
                          if name in _string_constants(path)]
    assert found == []
