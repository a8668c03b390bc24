"""The engineering units the twin shows its SI values in, and how much a view exaggerates.

Every table, figure and recording converts with the units here, so a micrometre
is scaled the same way in the metrics table, a study's summary, the report's
figures and the viewer. Values are computed and stored in SI; a unit only
formats them (``UM(0.5e-6)`` is 0.5).
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

import numpy as np

__all__ = ["METRIC_UNITS", "MM", "MS", "NEWTON", "NM", "NO_UNIT", "UM", "UNITS", "URAD", "US",
           "YAW_GAIN", "Unit", "metric_unit"]

_Value = TypeVar("_Value", float, np.ndarray)


@dataclasses.dataclass(frozen=True)
class Unit:
    """A display unit: its label and the SI value's factor (shown = SI x scale)."""

    label: str
    scale: float

    def __call__(self, si: _Value) -> _Value:
        """``si`` in this unit."""
        return si * self.scale


UM = Unit("µm", 1e6)
"""Errors: tracking, synchronisation, radius; the paper's figures."""
MM = Unit("mm", 1e3)
"""Positions: set-points, the tool path, pitches and wavelengths along the stroke."""
NM = Unit("nm", 1e9)
"""Creep below the static friction."""
MS = Unit("ms", 1e3)
"""Durations: settling, runs."""
US = Unit("µs", 1e6)
"""Short times: a physics step's wall time, the drives' delay."""
URAD = Unit("µrad", 1e6)
"""The cross-arm's yaw."""
NEWTON = Unit("N", 1.0)
"""Forces, as they are."""
NO_UNIT = Unit("", 1.0)
"""A count, a flag or a ratio: shown as it is, without a label."""

UNITS: dict[str, Unit] = {unit.label: unit for unit in (UM, MM, NM, MS, US, URAD, NEWTON,
                                                        NO_UNIT)}
"""Label -> unit: the one table of display units."""

METRIC_UNITS: dict[str, Unit] = {"m": UM, "s": MS, "rad": URAD, "N": NEWTON}
"""SI unit a metric key ends in (``peak_sync_error_m``) -> the unit the paper reports it in."""

YAW_GAIN = 1000.0
"""How much the 3D scene exaggerates the yaw (it is micro-radians)."""


def metric_unit(key: str) -> tuple[str, Unit]:
    """(name, unit) of a metric key: ``peak_sync_error_m`` -> ("peak sync error", µm); a key
    without an SI suffix has :data:`NO_UNIT`."""
    for si, unit in METRIC_UNITS.items():
        if key.endswith(f"_{si}"):
            return key[: -len(si) - 1].replace("_", " "), unit
    return key.replace("_", " "), NO_UNIT
