"""Time series a user can take away: one row per control tick, as CSV or Parquet.

Columns (SI units in the names): the encoder readings and velocities as the
controller saw them at t_k, the forces it commanded at t_k, the cross-arm's
true yaw, and the set-point of tick k. CSV values are written with 17
significant digits, so they read back bit for bit.
"""

from __future__ import annotations

import pathlib
from collections.abc import Mapping

import numpy as np

from .outputs import atomic_output
from .runner import Recording

__all__ = ["SERIES_COLUMNS", "SERIES_FORMATS", "check_series_path", "read_series",
           "series_columns", "write_series"]

SERIES_COLUMNS = ("time_s", "x1_m", "x2_m", "y_m", "vx1_m_s", "vx2_m_s", "vy_m_s",
                  "F1_N", "F2_N", "Fy_N", "yaw_rad", "x1_ref_m", "x2_ref_m", "y_ref_m")
SERIES_FORMATS = (".csv", ".parquet")


def series_columns(recording: Recording) -> dict[str, np.ndarray]:
    """The recording's ticks as named columns, in :data:`SERIES_COLUMNS` order."""
    n = recording.ticks
    stacked = np.column_stack([recording.time, recording.position, recording.velocity,
                               recording.force, recording.yaw,
                               recording.reference.position[:n]])
    return {name: stacked[:, i] for i, name in enumerate(SERIES_COLUMNS)}


def check_series_path(path: str | pathlib.Path) -> pathlib.Path:
    """``path`` if it names a .csv or .parquet file; ``ValueError`` naming it otherwise."""
    path = pathlib.Path(path)
    if path.suffix not in SERIES_FORMATS:
        raise ValueError(f"series file {str(path)!r} must end in .csv or .parquet")
    return path


def write_series(path: str | pathlib.Path, recording: Recording) -> None:
    """Writes the recording's time series to a .csv or .parquet file, atomically
    (:func:`twin.outputs.atomic_output`: never half a file)."""
    path = check_series_path(path)
    columns = series_columns(recording)
    with atomic_output(path) as temporary:
        if path.suffix == ".csv":
            np.savetxt(temporary, np.column_stack(list(columns.values())), delimiter=",",
                       fmt="%.17g", header=",".join(columns), comments="")
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table(dict(columns)), temporary)


def read_series(path: str | pathlib.Path) -> Mapping[str, np.ndarray]:
    """Reads a file written by :func:`write_series` back into named columns."""
    path = check_series_path(path)
    if path.suffix == ".csv":
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        with path.open(encoding="utf-8") as file:
            names = file.readline().strip().split(",")
        return {name: table[:, i] for i, name in enumerate(names)}
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}
