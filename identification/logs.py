"""A drive's scope logs as the campaign's recordings: read, checked, mapped and resampled.

A log folder holds one file per run of the identification (``<run>.csv`` or
``.parquet``: ``traverse_x``, ``standstill_x``, ``presliding_x``, ..., ``exp1_y_constant_velocity``,
...; ``identify --export-program`` lists them) with the columns ``identify --save-logs``
and ``run --series`` write: ``time_s``, the encoders ``x1_m``, ``x2_m``, ``y_m``, the
commanded forces ``F1_N``, ``F2_N``, ``Fy_N``, the set-points ``x1_ref_m``, ``x2_ref_m``,
``y_ref_m`` and, optionally, the velocities ``vx1_m_s``, ``vx2_m_s``, ``vy_m_s``
(differentiated from the positions when absent). A map file renames and scales a drive's
own columns into these (:func:`read_column_map`), and ``machine.toml`` states what the
user knows of the machine (:func:`read_machine`).

Each log is aligned on its program: the constant offset of its clock is the shift that
lays its logged set-points on the program's (searched to a hundredth of a log period),
and every column is interpolated linearly onto the program's control ticks. A log
on the program's own ticks (``--save-logs``) is taken as it is, to the last bit.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib
from collections.abc import Mapping

import numpy as np

from gantry_twin.controllers.setpoint import Reference
from gantry_twin.models.realism import Drive, Realism, Saturation
from gantry_twin.twin import Recording
from gantry_twin.twin.series import read_series

__all__ = [
    "MACHINE_FILE",
    "MIN_RATE_HZ",
    "POSITIONS",
    "Logs",
    "Machine",
    "read_column_map",
    "read_machine",
]

POSITIONS = ("x1_m", "x2_m", "y_m")
VELOCITIES = ("vx1_m_s", "vx2_m_s", "vy_m_s")
FORCES = ("F1_N", "F2_N", "Fy_N")
SETPOINTS = ("x1_ref_m", "x2_ref_m", "y_ref_m")
COLUMNS = ("time_s", *POSITIONS, *VELOCITIES, *FORCES, *SETPOINTS)
"""The columns a log may have (a map file's keys); all but the velocities are needed."""
MIN_RATE_HZ = 1000.0
"""Slowest logging rate the estimators take (a tenth of the control rate)."""
SETPOINT_TOLERANCE_M = 1e-5
"""Largest distance of an aligned log's set-points from its program's, m."""
STROKE_MARGIN_M = 0.02
"""How far beyond the stroke a logged position may be before its unit is taken as wrong, m."""
MACHINE_FILE = "machine.toml"


class LogError(ValueError):
    """What is wrong with a log, its file and column named."""


@dataclasses.dataclass(frozen=True)
class Source:
    """Where a log column comes from: the drive's ``column``, times ``scale``, plus ``offset``
    (SI units after both)."""

    column: str
    scale: float = 1.0
    offset: float = 0.0


def read_column_map(path: str | pathlib.Path) -> dict[str, Source]:
    """The map file at ``path``: ``x1_m = {column = "Pos_Axis1", scale = 1e-6}`` per column
    renamed; ``ValueError`` naming the file and key."""
    path = pathlib.Path(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"map file {str(path)!r}: {error}") from None
    out = {}
    for key, entry in table.items():
        where = f"map file {str(path)!r}: '{key}'"
        if key not in COLUMNS:
            raise ValueError(f"{where} is not a log column (one of {', '.join(COLUMNS)})")
        if not isinstance(entry, dict) or not isinstance(entry.get("column"), str):
            raise ValueError(f"{where} must be a table with a 'column' name")
        unknown = set(entry) - {"column", "scale", "offset"}
        if unknown:
            raise ValueError(f"{where} has unknown key '{sorted(unknown)[0]}'")
        numbers = {}
        for name in ("scale", "offset"):
            value = entry.get(name, 1.0 if name == "scale" else 0.0)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                    value) or (name == "scale" and value == 0.0):
                raise ValueError(f"{where}: '{name}' must be a finite number"
                                 f"{' other than 0' if name == 'scale' else ''}, got {value!r}")
            numbers[name] = float(value)
        out[key] = Source(entry["column"], **numbers)
    return out


@dataclasses.dataclass(frozen=True)
class Machine:
    """What the owner states of the logged machine (``machine.toml``; each key optional).

    Attributes:
      rail_spacing, payload_length: L_b and L_h, m (None: the nameplate's).
      interval: control ticks averaged per fitted sample (the campaign's
        ``NOISY_ENCODER_INTERVAL`` when not stated: a real encoder is noisy).
      realism: the drives' settings and ratings (``[drive]``, ``[saturation]``).
      bar_tolerance: J_b's and J_h's departure from uniform bars, relative, or None.
    """

    rail_spacing: float | None = None
    payload_length: float | None = None
    interval: int | None = None
    realism: Realism = dataclasses.field(default_factory=Realism)
    bar_tolerance: tuple[float, float] | None = None


def read_machine(folder: pathlib.Path) -> Machine:
    """``folder``'s ``machine.toml``, or the defaults when there is none."""
    path = folder / MACHINE_FILE
    if not path.exists():
        return Machine()
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
        drive = table.pop("drive", None)
        saturation = table.pop("saturation", None)
        realism = Realism(drive=None if drive is None else Drive(**drive),
                          saturation=None if saturation is None else Saturation(**saturation))
        bar = table.pop("bar_tolerance", None)
        machine = Machine(table.pop("rail_spacing_m", None), table.pop("payload_length_m", None),
                          table.pop("interval", None), realism,
                          None if bar is None else (float(bar[0]), float(bar[1])))
    except (OSError, tomllib.TOMLDecodeError, TypeError, ValueError, IndexError) as error:
        raise ValueError(f"{path}: {error}") from None
    if table:
        raise ValueError(f"{path}: unknown key '{sorted(table)[0]}'")
    interval = machine.interval
    if interval is not None and (isinstance(interval, bool) or not isinstance(interval, int)
                                 or interval < 1):
        raise ValueError(f"{path}: 'interval' must be a whole number >= 1, got {interval!r}")
    return machine


def machine_toml(machine: Machine) -> str:
    """:class:`Machine` as ``machine.toml`` text (what ``--save-logs`` writes)."""
    lines = ["# What the owner states of the logged machine: geometry (a ruler), the ticks",
             "# averaged per fitted sample, the drives' settings and ratings."]
    for key, value in (("rail_spacing_m", machine.rail_spacing),
                       ("payload_length_m", machine.payload_length),
                       ("interval", machine.interval)):
        if value is not None:  # TOML has no null: a key left out is "not stated"
            lines.append(f"{key} = {value!r}")
    if machine.bar_tolerance is not None:
        lines.append(f"bar_tolerance = [{machine.bar_tolerance[0]!r}, "
                     f"{machine.bar_tolerance[1]!r}]")
    for section in ("drive", "saturation"):
        value = getattr(machine.realism, section)
        if value is not None:
            lines.append(f"\n[{section}]")
            for key, item in dataclasses.asdict(value).items():
                lines.append(f"{key} = {list(item) if isinstance(item, tuple) else item!r}")
    return "\n".join(lines) + "\n"


class Logs:
    """The runs a drive's scope logged, in ``folder``, read as the campaign asks for them.

    Args:
      folder: one file per run (see the module).
      column_map: the drive's columns for log columns (:func:`read_column_map`).
      stroke: usable half stroke of X1, X2, Y, m (a position beyond it by more than
        ``STROKE_MARGIN_M`` is a unit error).
    """

    def __init__(self, folder: str | pathlib.Path, column_map: Mapping[str, Source] | None = None,
                 stroke: float = 0.19) -> None:
        self.folder = pathlib.Path(folder)
        if not self.folder.is_dir():
            raise LogError(f"log folder {str(self.folder)!r} is not a folder")
        self._map = dict(column_map or {})
        self._stroke = stroke
        self.used: dict[str, pathlib.Path] = {}
        """The file each run was read from."""

    def path(self, name: str) -> pathlib.Path | None:
        """The log of run ``name``, or None."""
        for suffix in (".csv", ".parquet"):
            path = self.folder / f"{name}{suffix}"
            if path.exists():
                return path
        return None

    def recording(self, name: str, reference: Reference) -> Recording:
        """The logged run ``name`` of the program ``reference``, on its ticks; ``ValueError``
        naming the file and column of what is wrong."""
        path = self.path(name)
        if path is None:
            raise LogError(f"{self.folder}: no log of the run '{name}' ({name}.csv or "
                             f"{name}.parquet)")
        try:
            table = read_series(path)
        except (OSError, ValueError, ImportError) as error:
            raise LogError(f"{path}: cannot read: {error}") from None
        columns = self._columns(path, table)
        self.used[name] = path
        return _on_ticks(path, columns, reference)

    def _columns(self, path: pathlib.Path, table: Mapping[str, np.ndarray]
                 ) -> dict[str, np.ndarray]:
        out = {}
        for key in COLUMNS:
            source = self._map.get(key, Source(key))
            if source.column not in table:
                if key in VELOCITIES:
                    continue
                mapped = f" (mapped from '{source.column}')" if source.column != key else ""
                raise LogError(f"{path}: no column '{source.column}'{mapped}")
            values = np.asarray(table[source.column], dtype=float)
            if source.scale != 1.0 or source.offset != 0.0:
                values = values * source.scale + source.offset
            bad = np.flatnonzero(~np.isfinite(values))
            if len(bad):
                raise LogError(f"{path}: column '{source.column}' is not a finite number "
                                 f"in row {bad[0] + 1}")
            out[key] = values
        _check_time(path, out["time_s"], self._map.get("time_s", Source("time_s")).column)
        for key in (*POSITIONS, *SETPOINTS):
            reach = float(np.max(np.abs(out[key])))
            if reach > self._stroke + STROKE_MARGIN_M:
                raise LogError(f"{path}: column '{self._map.get(key, Source(key)).column}' "
                                 f"reaches {reach:.6g} m, outside the stroke +-{self._stroke} m "
                                 "(its unit? a map file scales it)")
        return out


def _check_time(path: pathlib.Path, time: np.ndarray, column: str) -> None:
    if len(time) < 2:
        raise LogError(f"{path}: fewer than two rows")
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0.0)
    if len(bad):
        raise LogError(f"{path}: column '{column}' is not increasing at row {bad[0] + 2}")
    rate = 1.0 / float(np.median(steps))
    if rate < MIN_RATE_HZ * (1.0 - 1e-9):
        raise LogError(f"{path}: logged at {rate:.4g} Hz, below {MIN_RATE_HZ:g} Hz")


def _on_ticks(path: pathlib.Path, columns: dict[str, np.ndarray], reference: Reference
              ) -> Recording:
    """The log's columns on the program's ticks, its clock's offset taken off."""
    ticks = reference.time
    time = columns["time_s"] - columns["time_s"][0]
    logged_ref = np.column_stack([columns[k] for k in SETPOINTS])
    n = len(ticks)
    if len(time) == n and np.array_equal(time, ticks) and np.max(
            np.abs(logged_ref - reference.position)) <= SETPOINT_TOLERANCE_M:
        exact = True
    else:
        exact = False
        offset = _clock_offset(time, logged_ref, reference)
        time = time - offset
    span = float(np.median(np.diff(time)))
    if time[-1] < ticks[-1] - 2.0 * span:
        raise LogError(f"{path}: the log ends {ticks[-1] - time[-1]:.4g} s before its "
                         f"program ({ticks[-1]:.4g} s)")

    def on_ticks(keys: tuple[str, ...]) -> np.ndarray:
        stacked = np.column_stack([columns[k] for k in keys])
        if exact:
            return stacked
        return np.column_stack([np.interp(ticks, time, stacked[:, i]) for i in range(3)])

    position, force, setpoints = on_ticks(POSITIONS), on_ticks(FORCES), on_ticks(SETPOINTS)
    if all(k in columns for k in VELOCITIES):
        velocity = on_ticks(VELOCITIES)
    else:
        raw = np.column_stack([columns[k] for k in POSITIONS])
        velocity = np.column_stack([np.interp(ticks, time, np.gradient(raw[:, i], time))
                                    for i in range(3)])
    departure = np.abs(setpoints - reference.position)
    worst = np.unravel_index(int(np.argmax(departure)), departure.shape)
    if departure[worst] > SETPOINT_TOLERANCE_M:
        raise LogError(f"{path}: column '{SETPOINTS[worst[1]]}' departs from the program by "
                         f"{departure[worst] * 1e3:.4g} mm at {ticks[worst[0]]:.4g} s "
                         "(another run's log, or a mis-mapped column)")
    if time[0] > 2.0 * span:
        raise LogError(f"{path}: the log starts {time[0]:.4g} s after its program")
    zeros = np.zeros(n)
    return Recording(reference=reference, time=ticks.copy(), position=position,
                     velocity=velocity, force=force, yaw=zeros, base=zeros.copy(),
                     loop="logged")


def _clock_offset(time: np.ndarray, logged: np.ndarray, reference: Reference) -> float:
    """The constant offset of the log's clock (starting at 0) that lays its set-points on
    the program's, s: least squares over +-3 log periods, to a hundredth of one (none
    where the set-points stand still)."""
    period = float(np.median(np.diff(time)))
    inside = time < reference.time[-1] - 4.0 * period

    def misfit(offset: float) -> float:
        shifted = time[inside] - offset
        return float(sum(np.sum((np.interp(shifted, reference.time, reference.position[:, i])
                                 - logged[inside, i]) ** 2) for i in range(3)))

    best = 0.0
    for width in (3.0, 0.1):  # a tenth of a period over +-3, then a hundredth around it
        candidates = best + np.linspace(-width, width, 61) * period
        misfits = np.array([misfit(c) for c in candidates])
        if np.ptp(misfits) <= 1e-12 * (1.0 + np.max(misfits)):
            return best  # the set-points do not move (a standstill run): the clock's own
        best = float(candidates[int(np.argmin(misfits))])
    return best

