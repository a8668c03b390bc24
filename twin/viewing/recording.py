"""Recordings for the Rerun viewer: every Rerun call of the project is here.

A recording holds, per run (an entity prefix per controller), the 3D gantry
moving on the simulation timeline and the time series of a run, each sample
at its control tick (sent column-wise with ``rr.send_columns``), with a
default blueprint that opens on the scene and the grouped plots. Files only:
nothing is spawned or sent over the network here.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gantry_twin.models import GantryParameters
from gantry_twin.twin.session import RunResult
from gantry_twin.twin.units import MM, UM, URAD, metric_unit

from .blueprint import BALLBAR_GAIN, FLIP_Y, YAW_GAIN, blueprint, frames
from .fits import send_identification
from .palette import controller_rgb as _rgb

__all__ = ["BALLBAR_GAIN", "YAW_GAIN", "scratch_recording", "spawn_viewer", "write_recording",
           "write_validation"]

TIMELINE = "time"

_LOG_FLOOR_UM = 1e-6
"""log10 views clip |error| below 1e-6 µm (1 fm): what the exact twin's rounding leaves."""
_FROM_ABOVE = rr.Transform3D(scale=[*FLIP_Y, 1.0])
"""On the tool path and the ballbar: their data stay in world coordinates (+y up)."""
_REFERENCE = [255, 255, 255]
"""References are white: the palette's neutral colour is a controller's (a grey)."""
_REFERENCE_BAND = [255, 255, 255, 70]
"""The tool path's reference: a pale band the measured paths run on."""
_BELOW = 20.0
"""Draw order of the reference band: under Rerun's default for lines (30)."""


def _quaternion_z(angle: np.ndarray) -> np.ndarray:
    """xyzw quaternions of rotations by ``angle`` (rad) about +z, shape (n, 4)."""
    zero = np.zeros_like(angle)
    return np.column_stack([zero, zero, np.sin(angle / 2.0), np.cos(angle / 2.0)])


def _log_machine(rec: rr.RecordingStream, prefix: str, p: GantryParameters) -> None:
    """Static geometry: rails, carriages, cross-arm and payload sized from ``p``."""
    half = p.L_b / 2.0
    grey, orange = [115, 120, 128], [217, 140, 51]
    rec.log(f"{prefix}/scene/rails", rr.Boxes3D(
        centers=[[0.0, -half, -0.03], [0.0, half, -0.03]], half_sizes=[[0.35, 0.02, 0.02]] * 2,
        colors=[grey, grey]), static=True)
    for name in ("carriage1", "carriage2"):
        rec.log(f"{prefix}/scene/{name}", rr.Boxes3D(half_sizes=[[0.06, 0.04, 0.02]],
                                                      colors=[orange]), static=True)
    rec.log(f"{prefix}/scene/crossarm", rr.Boxes3D(half_sizes=[[0.03, half, 0.02]],
                                                    colors=[orange]), static=True)
    rec.log(f"{prefix}/scene/crossarm/payload", rr.Boxes3D(
        centers=[[-p.d, 0.0, 0.0]], half_sizes=[[0.08, p.L_h / 2.0, 0.02]],
        colors=[[51, 140, 217]]), static=True)


def _send_scene(rec: rr.RecordingStream, prefix: str, run: RunResult, yaw_gain: float) -> None:
    recording, half = run.recording, run.params.L_b / 2.0
    index = [rr.TimeColumn(TIMELINE, duration=recording.time)]
    x1, x2, y = recording.position.T
    zeros = np.zeros_like(x1)
    for name, x, side in (("carriage1", x1, -half), ("carriage2", x2, half)):
        rr.send_columns(f"{prefix}/scene/{name}", indexes=index, recording=rec,
                        columns=rr.Transform3D.columns(
                            translation=np.column_stack([x, zeros + side, zeros])))
    rr.send_columns(f"{prefix}/scene/crossarm", indexes=index, recording=rec,
                    columns=rr.Transform3D.columns(
                        translation=np.column_stack([(x1 + x2) / 2.0, zeros, zeros + 0.04]),
                        quaternion=_quaternion_z(yaw_gain * recording.yaw)))
    rr.send_columns(f"{prefix}/scene/crossarm/payload", indexes=index, recording=rec,
                    columns=rr.Transform3D.columns(
                        translation=np.column_stack([zeros, y, zeros + 0.04])))


def _send_view(rec: rr.RecordingStream, prefix: str, run: RunResult) -> list[np.ndarray]:
    """The 2D view the run's scenario kind adds (the ballbar's radius error), seen from
    above; returns the points drawn, m."""
    entity = f"{prefix}/{run.scenario.view}"
    strips = run.scenario.view_strips(run.recording, run.params.L_b)
    for strip in strips:
        rec.log(f"{entity}/{strip.name}", rr.LineStrips2D(
            [strip.points], radii=[strip.radius],
            colors=[_REFERENCE if strip.reference else _rgb(run.controller.name)]), static=True)
    rec.log(entity, _FROM_ABOVE, static=True)
    return [strip.points for strip in strips]


def write_validation(path: str | pathlib.Path, validation: dict[str, Any]) -> None:
    """Fig. 3 as a recording: twin and simplified-model errors overlaid, per controller (µm)."""
    pathlib.Path(path).write_bytes(b"")
    names = list(validation)
    views = [rrb.TimeSeriesView(origin=f"/validate/{c}/{signal}", name=f"{c}: {signal} error (µm)")
             for c in names for signal in ("X1", "X2", "Y", "sync")]
    rec = rr.RecordingStream("gantry-twin", recording_id="gantry-twin-validate")
    rec.save(str(path), default_blueprint=rrb.Blueprint(rrb.Grid(*views),
                                                       collapse_panels=True))
    try:
        for controller, entry in validation.items():
            series = entry["series"]
            index = [rr.TimeColumn(TIMELINE, duration=series["time"])]
            for source in ("twin", "model"):
                for signal, values in series[source].items():
                    entity = f"validate/{controller}/{signal}/{source}"
                    rec.log(entity, rr.SeriesLines(names=source), static=True)
                    rr.send_columns(entity, indexes=index, recording=rec,
                                    columns=rr.Scalars.columns(scalars=UM(values)))
    finally:
        rec.flush()
        rec.disconnect()


def _series(run: RunResult) -> dict[str, dict[str, np.ndarray]]:
    from gantry_twin.twin.metrics import sync_error

    recording = run.recording
    error = UM(recording.tracking_error)
    reference = recording.reference.position[: recording.ticks]
    sync = UM(sync_error(recording))
    return {
        "errors": {"X1": error[:, 0], "X2": error[:, 1], "Y": error[:, 2]},
        "sync": {"sync": sync},
        "log": {"X1": np.log10(np.maximum(np.abs(error[:, 0]), _LOG_FLOOR_UM)),
                "sync": np.log10(np.maximum(np.abs(sync), _LOG_FLOOR_UM))},
        "yaw": {"yaw": URAD(recording.yaw)},
        "forces": {"F1": recording.force[:, 0], "F2": recording.force[:, 1],
                   "Fy": recording.force[:, 2]},
        "reference": {"X1": reference[:, 0], "X2": reference[:, 1], "Y": reference[:, 2]},
    }


def _send_series(rec: rr.RecordingStream, prefix: str, run: RunResult) -> None:
    index = [rr.TimeColumn(TIMELINE, duration=run.recording.time)]
    color = _rgb(run.controller.name)
    for group, signals in _series(run).items():
        for name, values in signals.items():
            path = f"{prefix}/{group}/{name}"
            rec.log(path, rr.SeriesLines(names=run.controller.name, colors=[color]),
                    static=True)
            rr.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values),
                            recording=rec)


def _toolpaths(run: RunResult) -> dict[str, np.ndarray]:
    """The tool point's reference and measured (up to a fault) paths from above, mm, (n, 2).

    At most 5001 points each (every k-th sample and the last): the view draws lines.
    """
    from gantry_twin.twin.metrics import tool_point

    recording = run.recording.before_fault()
    paths = {"reference": MM(tool_point(recording.reference.position, run.params.L_b)),
             "measured": MM(tool_point(recording.position, run.params.L_b))}
    return {name: np.vstack([tool[:: max(1, -(-len(tool) // 5000))], tool[-1:]])
            for name, tool in paths.items()}


def _send_toolpath(rec: rr.RecordingStream, prefix: str, run: RunResult) -> list[np.ndarray]:
    """The reference as a wide pale band, the measured path in the controller's colour on
    it; returns the points drawn, mm."""
    paths = _toolpaths(run)
    rec.log(f"{prefix}/toolpath", _FROM_ABOVE, static=True)
    rec.log(f"{prefix}/toolpath/reference", rr.LineStrips2D(
        [paths["reference"]], radii=[rr.Radius.ui_points(4.0)], colors=[_REFERENCE_BAND],
        draw_order=_BELOW), static=True)
    rec.log(f"{prefix}/toolpath/measured", rr.LineStrips2D(
        [paths["measured"]], radii=[rr.Radius.ui_points(1.5)],
        colors=[_rgb(run.controller.name)]), static=True)
    return list(paths.values())


def _metrics_markdown(runs: Sequence[RunResult]) -> str:
    """The runs' main metrics in engineering units, as a markdown table."""
    names = {"peak_tracking_error_m": "peak tracking error",
             "peak_sync_error_m": "peak X1 - X2 error", "settling_from_start_s": "move and settle",
             "peak_force_N": "peak X1/X2 force", "max_radius_error_m": "ballbar max radius error",
             "iso_circular_deviation_m": "ISO 230-4 G"}
    present = [key for key in names if key in runs[0].metrics]
    lines = ["| controller | " + " | ".join(f"{names[key]} ({metric_unit(key)[1].label})"
                                            for key in present) + " |",
             "| --- |" + " --- |" * len(present)]
    for run in runs:
        cells = [("n/a" if run.metrics.get(key) is None
                  else f"{metric_unit(key)[1](run.metrics[key]):.4g}") for key in present]
        fault = f" (fault: {run.recording.fault.name})" if run.recording.fault else ""
        lines.append(f"| {run.controller.name}{fault} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_recording(path: str | pathlib.Path, runs: Sequence[RunResult],
                    yaw_gain: float = YAW_GAIN, by_scenario: bool = False,
                    campaign: Any = None, table: str = "") -> None:
    """Writes ``runs`` as a Rerun .rrd file, one entity prefix per run.

    The prefix is the controller's name, or "scenario/controller" with
    ``by_scenario`` (one blueprint tab per scenario). The file is complete when
    this returns, also for a run that faulted (it holds the data up to the fault).
    With an identification ``campaign`` (and its markdown ``table``), each
    experiment's fits are added in a tab of their own.

    Raises:
      OSError: the file cannot be written.
    """
    if not math.isfinite(yaw_gain) or yaw_gain <= 0.0:
        raise ValueError(f"yaw gain must be > 0, got {yaw_gain!r}")
    prefixes = [f"{r.scenario.name}/{r.controller.name}" if by_scenario else r.controller.name
                for r in runs]
    if (not runs and campaign is None) or len(set(prefixes)) != len(prefixes):
        raise ValueError("a recording needs runs with distinct names")
    pathlib.Path(path).write_bytes(b"")  # fail here, clearly: the SDK only warns
    name = prefixes[0] if prefixes else "identification"
    rec = rr.RecordingStream("gantry-twin", recording_id=f"gantry-twin-{name}")
    views = [None if run.scenario.view is None else (run.scenario.view,
                                                     run.scenario.view_title())
             for run in runs]
    rec.save(str(path))  # the blueprint comes last: it frames the 2D views on what they show
    try:
        by_tab: dict[str, list[RunResult]] = {}
        shown: dict[str, list[np.ndarray]] = {}
        for prefix, run in zip(prefixes, runs, strict=True):
            by_tab.setdefault(prefix.rpartition("/")[0] or "run", []).append(run)
            _log_machine(rec, prefix, run.params)
            if run.recording.ticks:
                _send_scene(rec, prefix, run, yaw_gain)
                _send_series(rec, prefix, run)
                shown.setdefault(f"{prefix.rpartition('/')[0]}/toolpath", []).extend(
                    _send_toolpath(rec, prefix, run))
            if run.scenario.view is not None and run.recording.ticks > 1:
                shown[f"{prefix}/{run.scenario.view}"] = _send_view(rec, prefix, run)
        for tab, members in by_tab.items():
            rec.log(f"{tab}/metrics", rr.TextDocument(_metrics_markdown(members),
                                                      media_type="text/markdown"), static=True)
        if campaign is not None:
            send_identification(rec, campaign, table)
        # As rec.save(path, default_blueprint) sends it: the default, not forced on a viewer.
        rec.send_blueprint(blueprint(prefixes, views, frames(shown), campaign),
                           make_active=False, make_default=True)
    finally:
        rec.flush()
        rec.disconnect()


def _cache() -> pathlib.Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return pathlib.Path(root) / "gantry-twin"


def scratch_recording() -> pathlib.Path:
    """Where ``--spawn`` writes a recording when no ``--rrd`` is given."""
    folder = _cache()
    folder.mkdir(parents=True, exist_ok=True)
    return folder / "last.rrd"


def viewer_environment() -> dict[str, str]:
    """Environment for the viewer: a private config folder whose analytics are off.

    Rerun's analytics are on by default and only a config file turns them off;
    the user's own ~/.config is left alone.
    """
    config = _cache() / "viewer-config"
    (config / "rerun").mkdir(parents=True, exist_ok=True)
    data = _cache() / "viewer-data"
    data.mkdir(parents=True, exist_ok=True)
    settings = {"analytics_enabled": False, "analytics_id": "gantry-twin", "metadata": {},
                "config_file_path": str(config / "rerun" / "analytics.json"),
                "data_dir_path": str(data)}
    (config / "rerun" / "analytics.json").write_text(json.dumps(settings), encoding="utf-8")
    return {**os.environ, "XDG_CONFIG_HOME": str(config)}


def spawn_viewer(path: str | pathlib.Path) -> subprocess.Popen[bytes]:
    """Opens ``path`` in the Rerun viewer shipped with rerun-sdk, detached, analytics off,
    its port bound to 127.0.0.1."""
    viewer = (shutil.which("rerun", path=str(pathlib.Path(sys.executable).parent))
              or shutil.which("rerun"))
    if viewer is None:
        raise RuntimeError("the rerun viewer is not installed next to this Python")
    # Absolute, so no file name (--rrd=--serve-grpc) can reach the viewer as an option.
    # The viewer listens for SDK clients, by default on every interface: here on this host.
    return _launch([viewer, str(pathlib.Path(path).resolve()), "--bind", "127.0.0.1"],
                   env=viewer_environment(),
                   start_new_session=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


_launch = subprocess.Popen
"""Starts the viewer process (a seam for tests, which have no display)."""
