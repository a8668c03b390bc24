"""The default blueprint of a recording: one tab per scenario, and each view's frame.

Each 2D view is framed on what it shows (its ``VisualBounds2D`` computed from the
data with a margin): a tab's tool paths, a run's ballbar circle. Rerun would frame a
view on everything in it, and a straight move (no height) on nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import rerun.blueprint as rrb

from gantry_twin.twin.units import YAW_GAIN

from .fits import fit_views

__all__ = ["BALLBAR_GAIN", "FLIP_Y", "YAW_GAIN", "blueprint", "bounds", "frames"]

BALLBAR_GAIN = 1e5
"""Radius-error amplification of every ballbar plot (viewer and report): 1 µm draws as 0.1 m,
the circle's own radius, so the 0.1-10 µm errors of the twin are legible around it."""
FLIP_Y = np.array([1.0, -1.0])
"""2D views draw +y down; the tool path and the ballbar are seen from above (+y up)."""
_MARGIN = 0.1
"""A 2D view frames its data with a tenth of the data's larger side on each side."""

_PLOTS = (
    ("errors/X1", "X1 tracking error (µm)"), ("errors/X2", "X2 tracking error (µm)"),
    ("sync/sync", "synchronisation error X1 - X2 (µm)"), ("errors/Y", "Y tracking error (µm)"),
    ("log/X1", "log10 |X1 error| (µm): nm and µm on one axis"),
    ("log/sync", "log10 |X1 - X2 error| (µm)"),
    ("forces/F1", "F1 (N)"), ("forces/F2", "F2 (N)"),
)
"""(entity under each run's prefix, view title): one plot per signal, one colour per controller.
Eight plots in four rows leave each tall enough for a legend of every built-in controller
(yaw, Fy and the set-points are recorded too; the tool path shows the motion)."""


def bounds(points: np.ndarray) -> rrb.VisualBounds2D:
    """The range of a 2D view that frames ``points`` (n, 2, as the view draws them).

    The margin is a share of the larger side, so a straight move (no height) has room too.
    """
    low, high = points.min(axis=0), points.max(axis=0)
    span = float(np.max(high - low))
    pad = _MARGIN * span if span > 0.0 else 1.0
    return rrb.VisualBounds2D(x_range=(low[0] - pad, high[0] + pad),
                              y_range=(low[1] - pad, high[1] + pad))


def frames(shown: dict[str, list[np.ndarray]]) -> dict[str, rrb.VisualBounds2D]:
    """Each 2D view's range, by the entity it shows ("TAB/toolpath", "PREFIX/ballbar"):
    ``shown`` holds the points logged there, in world coordinates (+y up)."""
    return {entity: bounds(np.vstack(points) * FLIP_Y) for entity, points in shown.items()
            if sum(map(len, points))}


def _layout(prefixes: Sequence[str], name: str, extra: tuple[str, str] | None,
            views: dict[str, rrb.VisualBounds2D]) -> rrb.Horizontal:
    """Scenes, tool path and metrics on the left; one plot per signal on the right.

    Every plot overlays the controllers in their colours; its legend sits in the
    top right corner, where the traces have settled. A tab whose scenario kind adds a
    2D view (``extra``: its entity and the column's title; the ballbar's) has a column
    of its own between them: each controller's view framed on its own data (one view for
    all would be framed on the worst).
    """
    group = prefixes[0].rpartition("/")[0]
    scenes: list[Any] = [rrb.Spatial3DView(origin=f"/{p}/scene",
                                           name=f"{p}: gantry (yaw x{YAW_GAIN:g})")
                         for p in prefixes[:2]]
    scenes.append(rrb.Spatial2DView(origin="/", name="tool path from above (mm), reference white",
                                    contents=[f"+ /{p}/toolpath/**" for p in prefixes],
                                    visual_bounds=views.get(f"{group}/toolpath")))
    scenes.append(rrb.TextDocumentView(origin=f"/{group or 'run'}/metrics", name="metrics"))
    legend = rrb.PlotLegend(corner=rrb.Corner2D.RightTop)
    plots = [rrb.TimeSeriesView(origin="/", name=title, plot_legend=legend,
                                contents=[f"+ /{p}/{entity}" for p in prefixes])
             for entity, title in _PLOTS]
    columns: list[Any] = [rrb.Vertical(*scenes)]
    if extra is not None:  # a tab's title names the column; each view only its controller
        view, title = extra
        columns.append(rrb.Tabs(rrb.Grid(*[rrb.Spatial2DView(
            origin="/", name=p.rpartition("/")[2], contents=[f"+ /{p}/{view}/**"],
            visual_bounds=views.get(f"{p}/{view}")) for p in prefixes], grid_columns=2,
            name=title)))
    columns.append(rrb.Grid(*plots, grid_columns=2))
    return rrb.Horizontal(*columns, column_shares=[2, 3, 5] if extra else [2, 5], name=name)


def _identification_tab(campaign: Any) -> rrb.Container:
    views = [rrb.Spatial2DView(origin=f"/{path}", name=title)
             for path, title in fit_views(campaign)]
    return rrb.Horizontal(rrb.Grid(*views), rrb.TextDocumentView(
        origin="/identification/table", name="identified against true"),
        column_shares=[3, 2], name="identification")


def blueprint(prefixes: Sequence[str], extras: Sequence[tuple[str, str] | None],
              views: dict[str, rrb.VisualBounds2D], campaign: Any = None) -> rrb.Blueprint:
    """One tab per scenario when prefixes are "scenario/controller"; ``extras``: per prefix,
    the 2D view its scenario kind adds (entity, title) or None; ``views``: the 2D views'
    ranges (:func:`frames`)."""
    groups: dict[str, list[str]] = {}
    added: dict[str, tuple[str, str] | None] = {}
    for prefix, extra in zip(prefixes, extras, strict=True):
        group = prefix.rpartition("/")[0]
        groups.setdefault(group, []).append(prefix)
        added[group] = added.get(group) or extra
    tabs = [_layout(members, name or "run", added[name], views)
            for name, members in groups.items()]
    if campaign is not None:
        tabs.append(_identification_tab(campaign))
    root = tabs[0] if len(tabs) == 1 else rrb.Tabs(*tabs)
    return rrb.Blueprint(root, collapse_panels=True)
