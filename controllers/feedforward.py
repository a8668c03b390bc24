"""A feedforward fixed sample by sample, added to any controller's forces, and its file.

What ``gantry-twin learn --save`` writes and ``run``/``compare --feedforward``
replays: one (F1, F2, Fy) sample per control tick of one scenario. The file is
a NumPy ``.npz`` holding ``samples`` (ticks, 3), N, and ``header``: commented
TOML text with the format version, the scenario (every field of its
definition), the control rate, the controller and how the samples were learned.
Replaying it on another scenario, or at another rate or duration (another
number of ticks), is refused with one line naming both.
"""

from __future__ import annotations

import pathlib
import stat
import tomllib
import zipfile
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .base import Controller, NativeLaw

__all__ = ["FORMAT_VERSION", "AgentForces", "Feedforward", "FeedforwardFile",
           "FeedforwardFileError", "load_feedforward", "save_feedforward"]

FORMAT_VERSION = 1
_MAX_BYTES = 64_000_000
"""Largest file read: 30 s at 10 kHz of three float64 samples is 7.2 MB."""


class FeedforwardFileError(ValueError):
    """A feedforward file could not be used; the message names the file and why."""


class Feedforward:
    """``controller`` with ``samples[k]`` (F1, F2, Fy, N) added to its forces at tick k.

    Past the last sample the last one is held (a run never has more ticks than
    the samples were made for: :func:`check_matches` refuses it).
    """

    def __init__(self, controller: Controller, samples: np.ndarray, what: str) -> None:
        self._controller = controller
        self.name = controller.name
        self.loops = getattr(controller, "loops", ())
        self.design = getattr(controller, "design", "") + f"; {what}"
        feedforward = getattr(controller, "feedforward", None)
        if feedforward is not None:  # Compensated's lead differentiates the model part only
            self.feedforward = feedforward
        self._samples = np.asarray(samples, dtype=float).tolist()
        self._k = 0

    def reset(self) -> None:
        self._controller.reset()
        self._k = 0

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        f1, f2, fy = self._controller.update(ref, meas)
        d1, d2, dy = self._samples[min(self._k, len(self._samples) - 1)]
        self._k += 1
        return f1 + d1, f2 + d2, fy + dy


class AgentForces:
    """What an agent holds between its steps: ``action`` (F1, F2, Fy, N), set from outside
    between ticks, alone (``controller`` None) or added to ``controller``'s forces (a
    residual on a base controller that keeps running at every tick)."""

    def __init__(self, controller: Controller | None, name: str = "agent") -> None:
        self._controller = controller
        self.name = name if controller is None else f"{controller.name}+{name}"
        self.loops = getattr(controller, "loops", ())
        self.design = getattr(controller, "design", "") + f"; {name}'s forces held per step"
        self.action = np.zeros(3)
        """The held forces, N (written in place: the native loop reads this array)."""

    def native(self) -> NativeLaw | None:
        """The base controller's flat law with :attr:`action` added, or None."""
        native = getattr(self._controller, "native", None)
        law = native() if callable(native) else None
        return law._replace(addend=self.action) if isinstance(law, NativeLaw) else None

    def reset(self) -> None:
        """The base controller's reset; the held action stays (the agent's first step sets
        it before the run's first tick resets the loop)."""
        if self._controller is not None:
            self._controller.reset()

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        d1, d2, dy = self.action
        if self._controller is None:
            return d1, d2, dy
        f1, f2, fy = self._controller.update(ref, meas)
        return f1 + d1, f2 + d2, fy + dy


class FeedforwardFile:
    """A loaded feedforward: the samples and the header's tables."""

    def __init__(self, path: str, samples: np.ndarray, header: Mapping[str, Any]) -> None:
        self.path = path
        self.samples = samples
        self.header = header

    def check_matches(self, scenario: Mapping[str, Any], ticks: int, rate_hz: float) -> None:
        """Refuses another scenario, rate or duration: :class:`FeedforwardFileError`."""
        learned = self.header["scenario"]
        where = f"--feedforward {self.path}"
        if learned.get("name") != scenario.get("name"):
            raise FeedforwardFileError(f"{where}: learned on scenario '{learned.get('name')}', "
                                       f"not '{scenario.get('name')}'")
        if _plain(learned) != _plain(scenario):
            raise FeedforwardFileError(f"{where}: scenario '{scenario.get('name')}' is not the "
                                       "one it was learned on (its definition differs)")
        rate = self.header["run"]["control_rate_hz"]
        if rate != rate_hz or len(self.samples) != ticks:
            raise FeedforwardFileError(
                f"{where}: {len(self.samples)} ticks at {rate:g} Hz, the run has {ticks} at "
                f"{rate_hz:g} Hz (another duration or rate)")

    def describe(self) -> str:
        learning = self.header.get("learning", {})
        return (f"learned feedforward ({learning.get('structure', '?')} ILC, "
                f"{learning.get('trials', '?')} trials) from {self.path}")


def _plain(values: Mapping[str, Any]) -> dict[str, Any]:
    """A scenario's fields without its description, sequences as lists."""
    return {k: list(v) if isinstance(v, tuple | list) else v for k, v in values.items()
            if k != "description"}


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    escaped = str(value).replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ")
    return f'"{escaped}"'


def _header(tables: Mapping[str, Mapping[str, Any]], comments: Mapping[str, str]) -> str:
    lines = ["# gantry-twin learned feedforward: samples (ticks, 3) = F1, F2, Fy per control",
             "# tick, N, added to the controller's forces (run/compare --feedforward FILE).",
             f"format_version = {FORMAT_VERSION}"]
    for table, values in tables.items():
        lines.append(f"\n[{table}]" + (f"  # {comments[table]}" if table in comments else ""))
        lines.extend(f"{key} = {_toml_value(value)}" for key, value in values.items()
                     if value is not None)
    return "\n".join(lines) + "\n"


def save_feedforward(path: str | pathlib.Path, samples: np.ndarray,
                     tables: Mapping[str, Mapping[str, Any]],
                     comments: Mapping[str, str] = {}) -> None:
    """Writes ``samples`` (ticks, 3) and the header ``tables`` (``scenario``, ``run`` with
    ``control_rate_hz``, ``controller``, ``learning``...) as an .npz file."""
    text = _header(tables, comments)
    tomllib.loads(text)  # what load_feedforward will read back
    with pathlib.Path(path).open("wb") as file:
        np.savez(file, samples=np.asarray(samples, dtype=float), header=np.array(text))


def load_feedforward(path: str | pathlib.Path) -> FeedforwardFile:
    """Reads a file :func:`save_feedforward` wrote; :class:`FeedforwardFileError` otherwise."""
    path = pathlib.Path(path)
    try:
        status = path.stat()
    except OSError as failure:
        raise FeedforwardFileError(f"{path}: cannot read ({failure.strerror})") from None
    if not stat.S_ISREG(status.st_mode) or status.st_size > _MAX_BYTES:
        raise FeedforwardFileError(f"{path}: not a regular file under {_MAX_BYTES} bytes")
    try:
        with np.load(path, allow_pickle=False) as data:
            samples, text = np.array(data["samples"], dtype=float), str(data["header"])
        header = tomllib.loads(text)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, tomllib.TOMLDecodeError) as error:
        raise FeedforwardFileError(f"{path}: not a feedforward file written by 'learn --save' "
                                   f"({type(error).__name__})") from None
    if header.get("format_version") != FORMAT_VERSION:
        raise FeedforwardFileError(f"{path}: format_version {header.get('format_version')!r}, "
                                   f"this gantry-twin reads {FORMAT_VERSION}")
    for table in ("scenario", "run"):
        if not isinstance(header.get(table), dict):
            raise FeedforwardFileError(f"{path}: header has no [{table}] table")
    if samples.ndim != 2 or samples.shape[1] != 3 or not np.all(np.isfinite(samples)):
        raise FeedforwardFileError(f"{path}: 'samples' must be finite, (ticks, 3)")
    return FeedforwardFile(str(path), samples, header)
