"""Rerun recordings, read back with the SDK's own rerun CLI."""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence

import numpy as np
import pytest

from gantry_twin.cli import main
from gantry_twin.controllers import IndependentAxis
from gantry_twin.models import TABLE_I
from gantry_twin.twin import GantryTwin, compute_metrics, get_scenario, simulate
from gantry_twin.twin.session import RunResult
from gantry_twin.twin.viewing import write_recording

RERUN = shutil.which("rerun", path=str(pathlib.Path(sys.executable).parent))
# The rerun CLI treats CI runs as such (no analytics); only its file commands are used.
ENV = {**os.environ, "CI": "true"}
pytestmark = pytest.mark.skipif(RERUN is None, reason="the rerun CLI ships with rerun-sdk")


def _chunks(path: pathlib.Path) -> dict[str, int]:
    """Time-indexed rows (scalars, poses) per entity path, from ``rerun rrd print``."""
    out = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True,
                         check=True, env=ENV).stdout
    rows: dict[str, int] = {}
    pattern = r"with (\d+) rows .*? - (\S+) - data columns: \[([^\]]*)\]"
    for count, entity, columns in re.findall(pattern, out):
        if "Scalars" in columns or "Transform3D" in columns:
            rows[entity] = rows.get(entity, 0) + int(count)
    assert "Blueprint" in out  # the default blueprint travels with the file
    return rows


def _verify(path: pathlib.Path) -> None:
    done = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True,
                          env=ENV)
    assert done.returncode == 0, done.stderr


def test_compare_writes_both_controllers_one_sample_per_tick(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "cmp.rrd"
    assert main(["compare", "p2p-sync", "--rrd", str(path)]) == 0
    _verify(path)
    rows = _chunks(path)
    ticks = len(get_scenario("p2p-sync").reference(1e4).time)
    for controller in ("independent", "decoupled"):
        for series in ("errors/X1", "errors/X2", "errors/Y", "sync/sync", "yaw/yaw",
                       "forces/F1", "forces/F2", "forces/Fy", "reference/X1"):
            assert rows[f"/{controller}/{series}"] == ticks, (controller, series)
        for body in ("carriage1", "carriage2", "crossarm", "crossarm/payload"):
            assert rows[f"/{controller}/scene/{body}"] == ticks  # a pose per tick


def test_ballbar_recording_has_the_polar_view(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "ballbar.rrd"
    assert main(["compare", "ballbar", "--rrd", str(path)]) == 0
    _verify(path)
    out = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True,
                         check=True, env=ENV).stdout
    for controller in ("independent", "decoupled"):
        assert f"/{controller}/ballbar/path - data columns: [LineStrips2D" in out
        assert f"/{controller}/ballbar/reference" in out


def test_the_gantry_moves_in_the_3d_scene(tmp_path: pathlib.Path) -> None:
    import rerun.chunk as chunk

    path = tmp_path / "run.rrd"
    assert main(["run", "p2p-sync", "--rrd", str(path)]) == 0
    poses = [c.to_record_batch() for c in chunk.RrdReader(path).stream()
             if c.entity_path == "/independent/scene/crossarm" and not c.is_static]
    translation = [row[0] for batch in poses
                   for row in batch.column("Transform3D:translation").to_pylist()]
    assert translation[0][0] == pytest.approx(-0.2, abs=1e-6)  # X from -0.2 m ...
    assert translation[-1][0] == pytest.approx(0.2, abs=1e-6)  # ... to +0.2 m


def test_a_faulted_run_still_leaves_a_readable_recording(tmp_path: pathlib.Path) -> None:
    class Failing(IndependentAxis):
        calls = 0

        def update(self, ref: Sequence[float], meas: Sequence[float]
                   ) -> tuple[float, float, float]:
            self.calls += 1
            if self.calls > 1234:
                raise ArithmeticError("drive fault")
            return super().update(ref, meas)

    scenario = get_scenario("p2p-diagonal")
    twin = GantryTwin()
    controller = Failing(TABLE_I, 1e-4, twin.force_limits)
    recording = simulate(twin, controller, scenario.reference(1e4))
    assert recording.fault is not None and recording.ticks == 1234
    run = RunResult(scenario, controller, TABLE_I, recording,
                    compute_metrics(recording, scenario.settle_window))
    path = tmp_path / "fault.rrd"
    write_recording(path, [run])
    _verify(path)
    assert _chunks(path)["/independent/errors/X1"] == 1234


def test_demo_prints_both_tables_and_records_every_view(
        tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "ballbar maximum radius error" in out and ">50 % less" in out
    assert "identified" in out and "eq. (21)" in out and "rerun demo.rrd" in out
    path = tmp_path / "demo.rrd"
    _verify(path)
    rows = _chunks(path)
    for scenario in ("p2p-sync", "p2p-diagonal", "ballbar"):
        for controller in ("independent", "decoupled"):
            assert f"/{scenario}/{controller}/errors/X1" in rows
            assert f"/{scenario}/{controller}/scene/crossarm" in rows
    out = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True,
                         check=True, env=ENV).stdout
    assert "/ballbar/decoupled/ballbar/path" in out
    for fit in ("1/Fy", "3/F1", "5/torque", "6/torque", "7/torque", "4/F1_F2", "2/torque"):
        assert f"/identification/{fit}/plot - data columns: [Image" in out, fit
    assert "/identification/table" in out


def test_unwritable_recording_path_exits_2(tmp_path: pathlib.Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "no").write_text("a file, not a folder")
    assert main(["run", "p2p-sync", "--rrd", str(tmp_path / "no" / "x.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a folder" in err


def test_report_writes_the_figures_and_the_index(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "report"
    assert main(["report", "--out", str(out)]) == 0
    names = {"fig3_model_vs_twin.png", "fig5_p2p-sync.png", "fig6_p2p-diagonal.png",
             "fig7_ballbar.png", "fig_frf_loops.png"}
    for name in names:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    page = (out / "index.html").read_text()
    for name in names:
        assert f'src="{name}"' in page
    assert "The paper's claims" in page and "Identified against true" in page


def test_spawn_opens_the_viewer_with_analytics_off(tmp_path: pathlib.Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    from gantry_twin.twin.viewing import recording

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    launched = []

    class Running:
        def wait(self, timeout: float) -> int:
            raise subprocess.TimeoutExpired("rerun", timeout)

    def launch(command: list[str], **kwargs: object) -> Running:
        launched.append((command, kwargs))
        return Running()

    monkeypatch.setattr(recording, "_launch", launch)
    assert main(["run", "p2p-sync", "--spawn"]) == 0
    assert "opened" in capsys.readouterr().out
    (command, kwargs), = launched
    assert command[0] == RERUN and pathlib.Path(command[1]).is_file()
    _verify(pathlib.Path(command[1]))
    # The viewer's own view of its configuration: analytics disabled, user config untouched.
    config = subprocess.run([RERUN, "analytics", "config"], capture_output=True, text=True,
                            env=kwargs["env"], check=True).stdout
    assert '"analytics_enabled": false' in config
    assert kwargs["env"]["XDG_CONFIG_HOME"].startswith(str(tmp_path))


def test_fig3_plots_the_runs_errors_in_micrometres() -> None:
    """The plotted data, read back from the figure, are the runs' errors x 1e6 (µm)."""
    import matplotlib.pyplot as plt

    from gantry_twin.identification.validation import validate_model
    from gantry_twin.twin.app.report import model_vs_twin_figure

    validation = validate_model(TABLE_I, TABLE_I)
    figure = model_vs_twin_figure(validation)
    axes = figure.axes
    assert len(axes) == 12  # panels (a)-(f) for independent and independent-pid
    for column, name in enumerate(validation):
        series = validation[name]["series"]
        panel = {ax.get_ylabel()[:3]: ax for ax in axes[column::2]}
        twin, model = panel["(c)"].lines
        np.testing.assert_allclose(twin.get_ydata(), series["twin"]["X1"] * 1e6)
        np.testing.assert_allclose(model.get_ydata(), series["model"]["X1"] * 1e6)
        sync = panel["(b)"].lines[0].get_ydata()
        np.testing.assert_allclose(sync, series["twin"]["sync"] * 1e6)
        assert "µm" in panel["(c)"].get_ylabel() and "mm" in panel["(a)"].get_ylabel()
        np.testing.assert_allclose(panel["(a)"].lines[0].get_ydata(),
                                   series["reference"][:, 0] * 1e3)
    # micrometres: the independent loops' X1 error peaks at tens of µm, not 1e-5
    assert 10.0 < np.max(np.abs(axes[4].lines[0].get_ydata())) < 1000.0
    plt.close(figure)


def test_spawn_says_so_when_the_viewer_exits_at_once(tmp_path: pathlib.Path,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    from gantry_twin.twin.viewing import recording

    class Exited:
        def wait(self, timeout: float) -> int:
            return 1

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(recording, "_launch", lambda command, **kwargs: Exited())
    assert main(["run", "p2p-sync", "--spawn", "--rrd", str(tmp_path / "r.rrd")]) == 0
    captured = capsys.readouterr()
    assert "opened" not in captured.out and "exited at once" in captured.err
    assert (tmp_path / "r.rrd").is_file()


def test_progress_is_a_few_plain_lines_into_a_pipe(capfd: pytest.CaptureFixture[str]) -> None:
    from gantry_twin.twin.app.progress import with_progress

    with_progress(9, "experiments", "run", lambda done: [done(f"run {i}") for i in range(9)])
    err = capfd.readouterr().err
    assert "\r" not in err and 1 <= err.count("\n") <= 4 and "9/9 runs done" in err
