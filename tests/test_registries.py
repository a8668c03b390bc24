"""A new scenario kind and a new realism phenomenon, each one module (tests/hop_kind.py,
tests/push_phenomenon.py) and one registry line, through run, compare, sweep and a recording."""

from __future__ import annotations

import json
import pathlib
from collections.abc import Iterator

import numpy as np
import pytest
from hop_kind import Hop
from push_phenomenon import Push
from test_viewing import RERUN, _blueprint_views, _strips

import gantry_twin as gt
from gantry_twin.cli import main
from gantry_twin.models.realism import phenomena, unregister_phenomenon
from gantry_twin.twin.app.studies import summary_markdown, write_figures
from gantry_twin.twin.scenarios import KINDS, unregister_kind
from gantry_twin.twin.study import load_study
from gantry_twin.twin.sweep import run_sweep
from gantry_twin.twin.sweep_files import summarise

HOP = """name = "hop"
kind = "hop"
at = [0.0, -0.05]
height = 0.02
v_max = 0.5
a_max = 10.0
settle_window = 1e-6
dwell = 0.05
"""
PUSH = """[push]
force = 200.0
offset = 2e-6
"""


@pytest.fixture
def registered(tmp_path: pathlib.Path) -> Iterator[tuple[str, str]]:
    """Hop and Push registered (one line each), and their files; the built-in registries
    again afterwards."""
    built_in = (tuple(KINDS), phenomena())
    gt.register_kind(Hop)
    gt.register_phenomenon(Push)
    (tmp_path / "hop.toml").write_text(HOP)
    (tmp_path / "push.toml").write_text(PUSH)
    try:
        yield str(tmp_path / "hop.toml"), str(tmp_path / "push.toml")
    finally:
        unregister_kind("hop")
        unregister_phenomenon("push")
    assert (tuple(KINDS), phenomena()) == built_in


def test_the_registries_refuse_a_taken_name_and_keep_the_built_ins() -> None:
    with pytest.raises(ValueError, match="of its own"):
        gt.register_kind(gt.Ballbar)
    with pytest.raises(ValueError, match="of its own"):
        gt.register_phenomenon(gt.Encoder)
    with pytest.raises(ValueError, match="built in"):
        unregister_kind("ballbar")
    assert "hop" not in KINDS and "push" not in phenomena()


def test_run_has_the_kinds_metric_and_the_phenomenons_effect(registered: tuple[str, str],
                                                             tmp_path: pathlib.Path) -> None:
    hop, push = registered
    scenario = gt.load_scenario(hop)
    assert isinstance(scenario, Hop) and scenario.top == (0.0, -0.05 + 0.02)
    realism = gt.parse_realism(push)
    assert realism.push == Push(200.0, 2e-6) and realism.active == ("push",)
    assert realism.base is None and gt.Realism.from_mapping(realism.as_dict()) == realism
    exact = gt.run_scenario(scenario, "decoupled")
    pushed = gt.run_scenario(scenario, "decoupled", realism=realism, seed=1)
    # 200 N on Y the controller does not know: twice the error at landing.
    assert pushed.metrics["peak_landing_error_m"] > 2 * exact.metrics["peak_landing_error_m"]
    # At rest at the start the Y encoder reads the stage's position and the offset.
    assert pushed.recording.position[0, 2] == -0.05 + 2e-6
    assert exact.recording.position[0, 2] == -0.05
    assert main(["run", hop, "--controller", "decoupled", "--realism", push, "--seed", "1",
                 "--json", str(tmp_path / "run.json")]) == 0
    written = json.loads((tmp_path / "run.json").read_text())
    assert written["realism"] == {"push": {"force": 200.0, "offset": 2e-6}}
    assert written["metrics"] == pushed.metrics  # bit for bit


def test_compare_and_its_recording_show_the_kinds_view(registered: tuple[str, str],
                                                       tmp_path: pathlib.Path) -> None:
    hop, push = registered
    path = tmp_path / "hop.rrd"
    assert main(["compare", hop, "--realism", push, "--seed", "2", "--no-frf",
                 "--json", str(tmp_path / "cmp.json"), "--rrd", str(path)]) == 0
    written = json.loads((tmp_path / "cmp.json").read_text())
    assert "peak_landing_error_m" in written["reduction"]["decoupled"]
    if RERUN is None:
        pytest.skip("the rerun CLI ships with rerun-sdk")
    strips, views = _strips(path), _blueprint_views(path)
    for controller in ("independent", "decoupled"):
        error = strips[f"/{controller}/landing/error"]
        # Rerun keeps the points as float32.
        assert len(error) > 1000 and np.ptp(error[:, 0]) == pytest.approx(0.02, rel=1e-6)
        np.testing.assert_allclose(strips[f"/{controller}/landing/reference"],
                                   [[-0.05, 0.0], [-0.05 + 0.02, 0.0]], rtol=1e-6)
        assert views[controller] is not None  # framed on its own data
        assert f"/{controller}/toolpath/measured" in strips


def test_a_sweep_runs_the_new_kind_under_the_new_phenomenon(
        registered: tuple[str, str], tmp_path: pathlib.Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """On an in-process cluster: its worker sees the registrations of this process."""
    import matplotlib.axes
    from distributed import LocalCluster

    hop, push = registered
    study_file = tmp_path / "study.toml"
    study_file.write_text(f'name = "hops"\nscenarios = ["{hop}"]\n'
                          'controllers = ["independent", "decoupled"]\n'
                          f'realism = "{push}"\nseeds = [1]\n[true]\nm_h = [0.2]\n')
    study = load_study(study_file)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
                      protocol="tcp://", dashboard_address=None) as cluster:
        result = run_sweep(study, tmp_path / "out", scheduler=cluster.scheduler_address)
    assert result.complete and result.stopped is None
    assert [row["status"] for row in result.rows] == ["ok", "ok"]
    assert all(row["peak_landing_error_m"] > 1e-9 for row in result.rows)
    summary = summarise(study, result.rows)
    entry = summary["scenarios"]["hop"]["metrics"]["peak_landing_error_m"]
    assert entry["decoupled"]["n"] == 1 and "reduction" in entry["decoupled"]
    assert "peak landing error (µm)" in summary_markdown(study, summary)
    labels: list[str] = []
    set_ylabel = matplotlib.axes.Axes.set_ylabel
    monkeypatch.setattr(matplotlib.axes.Axes, "set_ylabel", lambda ax, text, **kw: (
        labels.append(text), set_ylabel(ax, text, **kw))[1])
    figures = write_figures(study, result.rows, tmp_path / "figures")
    assert tmp_path / "figures" / "hop_peak_landing_error_m_box.png" in figures
    assert "peak landing error (µm)" in labels  # the box plot names the kind's key metric
