"""FRF measurements as a Rerun recording: Bode plots along a frequency timeline.

Rerun's time-series views plot against a timeline, so the frequency is one:
``log10_frequency`` (a duration whose seconds are log10 of the frequency: the
axis's "+1s" is 10 Hz, "+2s" 100 Hz; the default, a logarithmic axis) and
``frequency_hz`` (a sequence of the integer Hz lines: pick it in the viewer's
timeline menu for a linear axis labelled in Hz).
Magnitudes in dB, phases in degrees, coherence 0..1; analytic model dashed
against the measurement.
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .palette import controller_rgb

__all__ = ["write_frf_recording"]

_LOG_TIMELINE = "log10_frequency"
_PANELS = (("plant_db", "plant |P| (dB re 1 m/N, rad/(N m)) over log10 Hz"),
           ("plant_deg", "plant phase (deg)"), ("coherence", "coherence"),
           ("loop_db", "loop |L| (dB) over log10 Hz"), ("loop_deg", "loop phase (deg)"))


def _send(rec: rr.RecordingStream, entity: str, frequency: np.ndarray, values: np.ndarray,
          label: str, colour: list[int]) -> None:
    rec.log(entity, rr.SeriesLines(names=label, colors=[colour]), static=True)
    indexes = [rr.TimeColumn(_LOG_TIMELINE, duration=np.log10(frequency)),
               rr.TimeColumn("frequency_hz", sequence=np.rint(frequency).astype(np.int64))]
    rr.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values),
                    recording=rec)


def _db(values: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.abs(values))


def _deg(values: np.ndarray) -> np.ndarray:
    phase = np.degrees(np.unwrap(np.angle(values)))
    return phase - 360.0 * np.ceil(phase[0] / 360.0)


def write_frf_recording(path: str | pathlib.Path, results: Sequence[Any],
                        analytic: np.ndarray, summary: str) -> None:
    """Writes ``results`` (``FrfResult``) with the ``analytic`` plant (F, 3) and a
    markdown ``summary`` table; one tab per channel."""
    pathlib.Path(path).write_bytes(b"")
    channels = ("X", "yaw", "Y")
    tabs = []
    for channel in channels:
        views = [rrb.TimeSeriesView(
            origin=f"/frf/{channel}/{key}", name=f"{channel}: {title}",
            # One legend per tab, where it covers no data; coherence on a fixed 0-1 axis
            # (a measured 1 - 1e-15 would otherwise fill the view with rounding noise).
            plot_legend=(rrb.PlotLegend(corner=rrb.Corner2D.RightTop) if key == "loop_db"
                         else rrb.PlotLegend(visible=False)),
            axis_y=(rrb.ScalarAxis(range=(0.0, 1.05), zoom_lock=True) if key == "coherence"
                    else None))
            for key, title in _PANELS]
        tabs.append(rrb.Horizontal(rrb.Grid(*views, grid_columns=2),
                                   rrb.TextDocumentView(origin="/frf/summary", name="margins"),
                                   column_shares=[2, 1], name=channel))
    rec = rr.RecordingStream("gantry-twin", recording_id="gantry-twin-frf")
    # The yaw tab first on screen: that is where the controllers' loops differ.
    root = rrb.Tabs(*tabs, active_tab=1)
    rec.save(str(path), default_blueprint=rrb.Blueprint(root, collapse_panels=True))
    try:
        first = results[0].data
        grey = [120, 120, 120]
        for j, channel in enumerate(channels):
            base = f"frf/{channel}"
            _send(rec, f"{base}/plant_db/model", first.frequency_hz, _db(analytic[:, j]),
                  "linear model", grey)
            _send(rec, f"{base}/plant_deg/model", first.frequency_hz, _deg(analytic[:, j]),
                  "linear model", grey)
            for result in results:
                data, name = result.data, result.analysis.controller
                colour = controller_rgb(name)
                plant = data.plant[:, j]
                _send(rec, f"{base}/plant_db/{name}", data.frequency_hz, _db(plant), name, colour)
                _send(rec, f"{base}/plant_deg/{name}", data.frequency_hz, _deg(plant), name,
                      colour)
                _send(rec, f"{base}/coherence/{name}", data.frequency_hz,
                      data.coherence[:, 1, j], name, colour)
                loop = data.loops[:, j]
                _send(rec, f"{base}/loop_db/{name}", data.frequency_hz, _db(loop), name, colour)
                _send(rec, f"{base}/loop_deg/{name}", data.frequency_hz, _deg(loop), name, colour)
        rec.log("frf/summary", rr.TextDocument(summary, media_type="text/markdown"), static=True)
    finally:
        rec.flush()
        rec.disconnect()
