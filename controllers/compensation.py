"""Detent and friction maps fed forward, as industrial linear-motor drives do.

A compensation file holds, per axis, the detent (cogging) force as a Fourier
series in the axis position (its pitch identified from data, two harmonics)
and the friction's variation along the stroke as a relative ripple. Any
controller, built-in or a user's, gets them as an additive feedforward
evaluated at the measured position (:class:`Compensated`):

    F_i += -F_detent,i(q_i) + (ripple_i(q_i) - 1) (c_c,i sign(v) + c_g,i v)

with q_i the encoder, v the set-point velocity (the sign the controllers'
own Coulomb feedforward uses) and c_c, c_g what the controller believes.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

from gantry_twin.models import GantryParameters
from gantry_twin.models.validation import POSITIVE, check_number, read_toml

from .base import Controller
from .kit import coulomb

__all__ = ["AXES", "Compensated", "Compensation", "CompensationFileError", "DetentMap",
           "FrictionMap", "load_compensation", "save_compensation"]

AXES = ("X1", "X2", "Y")
_TWO_PI = 2.0 * math.pi


class CompensationFileError(ValueError):
    """A compensation file could not be used; the message names the file and key."""


@dataclasses.dataclass(frozen=True)
class DetentMap:
    """F(q) = A1 sin(2π q/pitch + φ1) + A2 sin(4π q/pitch + φ2), N, q in m.

    Attributes:
      pitch_m: spatial period, m. amplitude_N, phase_rad: first harmonic.
      amplitude2_N, phase2_rad: second harmonic.
    """

    pitch_m: float
    amplitude_N: float
    phase_rad: float
    amplitude2_N: float = 0.0
    phase2_rad: float = 0.0

    def __post_init__(self) -> None:
        check_number("pitch_m", self.pitch_m, POSITIVE)
        for key in ("amplitude_N", "phase_rad", "amplitude2_N", "phase2_rad"):
            check_number(key, getattr(self, key))

    def force(self, q: float) -> float:
        """The detent force at position ``q`` (m), N."""
        angle = _TWO_PI * q / self.pitch_m
        return (self.amplitude_N * math.sin(angle + self.phase_rad)
                + self.amplitude2_N * math.sin(2.0 * angle + self.phase2_rad))


@dataclasses.dataclass(frozen=True)
class FrictionMap:
    """c(q)/c = 1 + amplitude sin(2π q/wavelength + φ): friction along the stroke."""

    wavelength_m: float
    amplitude: float
    phase_rad: float

    def __post_init__(self) -> None:
        check_number("wavelength_m", self.wavelength_m, POSITIVE)
        check_number("phase_rad", self.phase_rad)
        if not -1.0 < check_number("amplitude", self.amplitude) < 1.0:
            raise ValueError(f"'amplitude' must be within (-1, 1), got {self.amplitude!r}")

    def factor(self, q: float) -> float:
        """c(q)/c at position ``q`` (m)."""
        return 1.0 + self.amplitude * math.sin(_TWO_PI * q / self.wavelength_m + self.phase_rad)


@dataclasses.dataclass(frozen=True)
class Compensation:
    """Per-axis maps (None: that axis has none), X1, X2, Y."""

    cogging: tuple[DetentMap | None, DetentMap | None, DetentMap | None] = (None, None, None)
    friction: tuple[FrictionMap | None, FrictionMap | None, FrictionMap | None] = (
        None, None, None)

    def as_dict(self) -> dict[str, Any]:
        """``{"cogging": {axis: {...}}, "friction": {axis: {...}}}``, axes without maps left out."""
        return {kind: {axis: dataclasses.asdict(m) for axis, m in zip(AXES, maps, strict=True)
                       if m is not None}
                for kind, maps in (("cogging", self.cogging), ("friction", self.friction))}


class Compensated:
    """``controller`` with the maps of ``compensation`` added to its forces."""

    def __init__(self, controller: Controller, compensation: Compensation,
                 params: GantryParameters) -> None:
        self._controller = controller
        self.name = controller.name
        self.loops = getattr(controller, "loops", ())
        self.design = getattr(controller, "design", "") + "; detent and friction maps fed forward"
        self._cogging = compensation.cogging
        self._friction = compensation.friction
        self._coulomb = (params.c_c1, params.c_c2, params.c_cy)
        self._viscous = (params.c_g1, params.c_g2, params.c_y)

    def reset(self) -> None:
        self._controller.reset()

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        forces = list(self._controller.update(ref, meas))
        for i in range(3):
            detent, ripple = self._cogging[i], self._friction[i]
            q = meas[i]
            if detent is not None:
                forces[i] -= detent.force(q)
            if ripple is not None:
                v = ref[3 + i]
                forces[i] += (ripple.factor(q) - 1.0) * (coulomb(self._coulomb[i], v)
                                                         + self._viscous[i] * v)
        return forces[0], forces[1], forces[2]


_COMMENTS = {
    ("cogging", "pitch_m"): "spatial period of the detent force, m (found from the data)",
    ("cogging", "amplitude_N"): "first harmonic of the detent force, N",
    ("cogging", "phase_rad"): "its phase at q = 0: F = A sin(2 pi q / pitch + phase), rad",
    ("cogging", "amplitude2_N"): "second harmonic, N",
    ("cogging", "phase2_rad"): "its phase: + A2 sin(4 pi q / pitch + phase2), rad",
    ("friction", "wavelength_m"): "spatial period of the friction's variation, m",
    ("friction", "amplitude"): "relative variation of c_c and c_g: c(q) = c (1 + a sin(...)), 1",
    ("friction", "phase_rad"): "its phase at q = 0: sin(2 pi q / wavelength + phase), rad",
}


def save_compensation(compensation: Compensation, path: str | pathlib.Path,
                      source: str = "") -> None:
    """Writes ``compensation`` as TOML, units and a comment on every key."""
    lines = ["# Detent and friction maps fed forward by gantry-twin (--compensation FILE).",
             *(f"# {line}" for line in source.splitlines() if line)]
    for kind, maps in compensation.as_dict().items():
        for axis, values in maps.items():
            lines.append(f"\n[{kind}.{axis}]")
            for key, value in values.items():
                lines.append(f"{key} = {float(value)!r}  # {_COMMENTS[kind, key]}")
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def load_compensation(path: str | pathlib.Path) -> Compensation:
    """Reads a compensation file; :class:`CompensationFileError` naming file and key."""
    path = pathlib.Path(path)
    values = read_toml(path, CompensationFileError)
    try:
        return _parse(values)
    except (ValueError, TypeError) as error:
        raise CompensationFileError(f"{path}: {error}") from None


def _parse(values: Mapping[str, Any]) -> Compensation:
    unknown = set(values) - {"cogging", "friction"}
    if unknown:
        raise ValueError(f"unknown table '{sorted(unknown)[0]}' (known: cogging, friction)")
    out: dict[str, list[Any]] = {"cogging": [None] * 3, "friction": [None] * 3}
    kinds = {"cogging": DetentMap, "friction": FrictionMap}
    for kind, table in values.items():
        if not isinstance(table, dict):
            raise ValueError(f"[{kind}] must hold tables per axis ({', '.join(AXES)})")
        for axis, keys in table.items():
            if axis not in AXES:
                raise ValueError(f"[{kind}] unknown axis '{axis}' (known: {', '.join(AXES)})")
            if not isinstance(keys, dict):
                raise ValueError(f"[{kind}.{axis}] must be a table")
            fields = [f.name for f in dataclasses.fields(kinds[kind])]
            required = [f.name for f in dataclasses.fields(kinds[kind])
                        if f.default is dataclasses.MISSING]
            unknown_keys = sorted(set(keys) - set(fields))
            if unknown_keys:
                raise ValueError(f"[{kind}.{axis}] unknown key '{unknown_keys[0]}' "
                                 f"(known: {', '.join(fields)})")
            missing = [k for k in required if k not in keys]
            if missing:
                raise ValueError(f"[{kind}.{axis}] missing key '{missing[0]}'")
            try:
                out[kind][AXES.index(axis)] = kinds[kind](**keys)
            except ValueError as error:
                raise ValueError(f"[{kind}.{axis}] {error}") from None
    return Compensation(tuple(out["cogging"]), tuple(out["friction"]))  # type: ignore[arg-type]
