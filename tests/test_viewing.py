"""Rerun recordings, read back with the SDK's own rerun CLI."""

from __future__ import annotations

import math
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
    assert command[2:] == ["--bind", "127.0.0.1"]  # its port, which defaults to every interface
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


def _blueprint_views(path: pathlib.Path) -> dict[str, dict[str, list[float]] | None]:
    """Display name -> visual bounds ({"x_range", "y_range"}, or None) of every view."""
    import rerun.chunk as chunk

    reader = chunk.RrdReader(path)
    blueprint, = reader.blueprints()
    names: dict[str, str] = {}
    ranges: dict[str, dict[str, list[float]]] = {}
    for piece in reader.stream(store=blueprint):
        batch = piece.to_record_batch()
        view = piece.entity_path.split("/")[2] if piece.entity_path.startswith("/view/") else ""
        if "ViewBlueprint:display_name" in batch.schema.names:
            names[view] = batch.column("ViewBlueprint:display_name").to_pylist()[0][0]
        if "VisualBounds2D:range" in batch.schema.names:
            ranges[view] = batch.column("VisualBounds2D:range").to_pylist()[0][0]
    return {name: ranges.get(view) for view, name in names.items()}


def _strips(path: pathlib.Path) -> dict[str, np.ndarray]:
    """Entity path -> the points of its (static, single) LineStrips2D."""
    import rerun.chunk as chunk

    strips = {}
    for piece in chunk.RrdReader(path).stream():
        batch = piece.to_record_batch()
        if "LineStrips2D:strips" in batch.schema.names:
            strip, = batch.column("LineStrips2D:strips").to_pylist()[0]
            strips[piece.entity_path] = np.array(strip)
    return strips


def _from_above(points: np.ndarray) -> np.ndarray:
    """Points as a 2D view draws them under the /toolpath and /ballbar flip (+y up)."""
    return points * [1.0, -1.0]


def _frames_tightly(frame: dict[str, list[float]], points: np.ndarray, what: str) -> None:
    """``frame`` holds ``points`` with a margin (5 % of their larger side at least) and is
    at most 1.5 times their larger side on each axis."""
    low, high = points.min(axis=0), points.max(axis=0)
    side = float(np.max(high - low))
    for axis, key in enumerate(("x_range", "y_range")):
        start, end = frame[key]
        assert start <= low[axis] - 0.05 * side and end >= high[axis] + 0.05 * side, (what, key)
        assert end - start <= 1.5 * side, (what, key, end - start, side)


def test_the_tool_path_view_draws_reference_and_measured_path_framed(
        tmp_path: pathlib.Path) -> None:
    """p2p-sync moves along X only: a line without height, which Rerun left undrawn."""
    from gantry_twin.twin import run_scenario
    from gantry_twin.twin.metrics import tool_point

    path = tmp_path / "p2p.rrd"
    assert main(["compare", "p2p-sync", "--rrd", str(path)]) == 0
    strips = _strips(path)
    run = run_scenario(get_scenario("p2p-sync"), "decoupled")
    drawn = []
    for controller in ("independent", "decoupled"):
        reference = strips[f"/{controller}/toolpath/reference"]
        measured = strips[f"/{controller}/toolpath/measured"]
        assert 1000 < len(measured) <= 5001 and 1000 < len(reference) <= 5001
        # World coordinates in mm: from (-200, 200) to (200, 200), the tool 0.1 m along Y.
        ends = tool_point(run.recording.reference.position[[0, -1]], TABLE_I.L_b) * 1e3
        np.testing.assert_allclose(reference[[0, -1]], ends, atol=1e-9)
        np.testing.assert_allclose(measured[[0, -1]], ends, atol=1e-3)  # within 1 µm
        assert np.ptp(reference[:, 0]) > 399.0 and np.ptp(reference[:, 1]) < 1e-6
        drawn += [reference, measured]
    view, = (frame for name, frame in _blueprint_views(path).items()
             if name.startswith("tool path"))
    assert view is not None
    points = _from_above(np.vstack(drawn))
    _frames_tightly(view, points, "tool path")
    # A line gets height: the margin of its length above and below it.
    assert view["y_range"][1] - view["y_range"][0] >= 0.2 * np.ptp(points[:, 0])


def test_each_ballbar_view_is_framed_on_its_own_circle(tmp_path: pathlib.Path) -> None:
    """independent-pid's error (~90 µm, drawn ~9 m) no longer sets every controller's frame."""
    from gantry_twin.controllers import CONTROLLERS

    path = tmp_path / "ballbar.rrd"
    assert main(["compare", "ballbar", "--controllers", ",".join(CONTROLLERS), "--no-frf",
                 "--rrd", str(path)]) == 0
    strips, views = _strips(path), _blueprint_views(path)
    radius = get_scenario("ballbar").radius
    sides = {}
    for controller in CONTROLLERS:
        circle = strips[f"/{controller}/ballbar/reference"]
        np.testing.assert_allclose(np.hypot(*circle.T), radius)
        points = _from_above(np.vstack([strips[f"/{controller}/ballbar/path"], circle]))
        frame = views[controller]
        assert frame is not None, controller
        _frames_tightly(frame, points, controller)
        sides[controller] = frame["x_range"][1] - frame["x_range"][0]
    assert sides["independent-pid"] > 20 * sides["decoupled"]  # each frame its own
    assert sides["decoupled"] < 4 * radius


def _lab(colour: str) -> np.ndarray:
    """CIE L*a*b* (D65) of an sRGB "#RRGGBB"."""
    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)]) / 255.0
    return _lab_linear(np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4))


def _lab_linear(rgb: np.ndarray) -> np.ndarray:
    xyz = np.array([[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750],
                    [0.0193339, 0.1191920, 0.9503041]]) @ rgb / [0.95047, 1.0, 1.08883]
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116.0 * f[1] - 16.0, 500.0 * (f[0] - f[1]), 200.0 * (f[1] - f[2])])


def _ciede2000(lab1: np.ndarray, lab2: np.ndarray) -> float:
    """CIEDE2000 colour difference (Sharma, Wu, Dalal 2005, eqs. 1-22), kL = kC = kH = 1."""
    (l1, a1, b1), (l2, a2, b2) = lab1, lab2
    c_mean = (math.hypot(a1, b1) + math.hypot(a2, b2)) / 2.0
    g = 0.5 * (1.0 - math.sqrt(c_mean ** 7 / (c_mean ** 7 + 25.0 ** 7)))
    c1, c2 = math.hypot((1 + g) * a1, b1), math.hypot((1 + g) * a2, b2)
    h1 = math.degrees(math.atan2(b1, (1 + g) * a1)) % 360.0
    h2 = math.degrees(math.atan2(b2, (1 + g) * a2)) % 360.0
    dh = 0.0 if c1 * c2 == 0 else (h2 - h1 + 180.0) % 360.0 - 180.0
    big_dh = 2.0 * math.sqrt(c1 * c2) * math.sin(math.radians(dh / 2.0))
    h_mean = h1 + h2 if c1 * c2 == 0 else (
        (h1 + h2) / 2.0 if abs(h1 - h2) <= 180.0 else (h1 + h2 + 360.0 * (
            1 if h1 + h2 < 360.0 else -1)) / 2.0)
    t = (1 - 0.17 * math.cos(math.radians(h_mean - 30)) + 0.24 * math.cos(math.radians(2 * h_mean))
         + 0.32 * math.cos(math.radians(3 * h_mean + 6))
         - 0.20 * math.cos(math.radians(4 * h_mean - 63)))
    l_mean, cp_mean = (l1 + l2) / 2.0, (c1 + c2) / 2.0
    s_l = 1 + 0.015 * (l_mean - 50) ** 2 / math.sqrt(20 + (l_mean - 50) ** 2)
    s_c, s_h = 1 + 0.045 * cp_mean, 1 + 0.015 * cp_mean * t
    r_t = (-2.0 * math.sqrt(cp_mean ** 7 / (cp_mean ** 7 + 25.0 ** 7))
           * math.sin(math.radians(60.0 * math.exp(-(((h_mean - 275.0) / 25.0) ** 2)))))
    dl, dc, dhh = (l2 - l1) / s_l, (c2 - c1) / s_c, big_dh / s_h
    return math.sqrt(dl ** 2 + dc ** 2 + dhh ** 2 + r_t * dc * dhh)


# Machado, Oliveira, Fernandes 2009, severity 1: linear-sRGB simulation matrices.
_DEUTERANOPIA = np.array([[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
                          [-0.011820, 0.042940, 0.968881]])
_PROTANOPIA = np.array([[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
                        [-0.003882, -0.048116, 1.051998]])


def _seen(colour: str, vision: np.ndarray | None) -> np.ndarray:
    """L*a*b* of ``colour`` as a reader with ``vision`` (a simulation matrix) sees it."""
    if vision is None:
        return _lab(colour)
    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)]) / 255.0
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return _lab_linear(np.clip(vision @ linear, 0.0, 1.0))


def _closest(colours: Sequence[str], vision: np.ndarray | None = None) -> float:
    import itertools

    return min(_ciede2000(_seen(a, vision), _seen(b, vision))
               for a, b in itertools.combinations(colours, 2))


def test_every_registered_controller_has_a_colour_a_reader_tells_apart() -> None:
    from gantry_twin.controllers import CONTROLLERS
    from gantry_twin.twin.viewing import controller_color

    # The colour difference as published (Sharma et al. 2005, Table 1, pairs 1 and 17).
    assert _ciede2000(np.array([50.0, 2.6772, -79.7751]),
                      np.array([50.0, 0.0, -82.7485])) == pytest.approx(2.0425, abs=1e-4)
    assert _ciede2000(np.array([50.0, 2.5, 0.0]),
                      np.array([73.0, 25.0, -18.0])) == pytest.approx(27.1492, abs=1e-4)
    # The earlier ColorBrewer Dark2 oranges of independent, independent-pid and yaw-loop,
    # which readers could not tell apart: CIE76 puts them 31-35 apart, CIEDE2000 17-19.
    old = ("#d95f02", "#a6761d", "#e6ab02")
    assert min(float(np.linalg.norm(_lab(a) - _lab(b)))
               for a, b in [(old[0], old[1]), (old[1], old[2])]) > 30.0
    assert _closest(old) < 20.0
    colours = [controller_color(name) for name in CONTROLLERS]
    assert len(set(colours)) == len(CONTROLLERS)
    assert _closest(colours) > 20.0
    assert min(float(np.linalg.norm(_lab(a) - _lab(b)))
               for i, a in enumerate(colours) for b in colours[i + 1:]) > 20.0  # CIE76
    for vision in (_DEUTERANOPIA, _PROTANOPIA):  # the Dark2 set: 3.4 and 2.3
        assert _closest(colours, vision) > 10.0
    # Seen on the viewer's dark background and on the white of the PNG figures.
    for background in ("#0d1011", "#ffffff"):
        assert all(_ciede2000(_lab(c), _lab(background)) > 15.0 for c in colours), background
