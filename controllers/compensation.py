"""Detent and friction maps fed forward, as industrial linear-motor drives do.

A compensation file holds, per axis, the detent (cogging) force as a Fourier
series in the axis position (its pitch identified from data, two harmonics),
the friction's variation along the stroke as a relative ripple, and
optionally the friction's dynamics (LuGre: pre-sliding and Stribeck) and the
drives' lag. Any controller, built-in or a user's, gets them as an additive
feedforward (:class:`Compensated`):

    F_i += -F_detent,i(q_i) + (ripple_i(q_i) - 1) (c_c,i sign(v) + c_g,i v)

with q_i the encoder, v the set-point velocity (the sign the controllers'
own Coulomb feedforward uses) and c_c, c_g what the controller believes.
With a ``[lugre.AXIS]`` table the Coulomb term c_c sign(v) is replaced by the
LuGre friction of a bristle state driven by the set-point (the break-away
force builds up over the pre-sliding micrometres instead of jumping, and
stays near the static level while the set-point is slower than the Stribeck
velocity). With ``[drive] lead_s`` a controller that exposes its feedforward
(``feedforward(ref)``, as the built-ins do) has it advanced by the drives'
delay and force-loop time constant: F_ff + lead dF_ff/dt.
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gantry_twin.models import GantryParameters
from gantry_twin.models.laws import coulomb_friction, detent_force, friction_ripple
from gantry_twin.models.phenomena import LuGre
from gantry_twin.models.validation import NON_NEGATIVE, POSITIVE, check_number, read_toml

from .base import AXES, DEFAULT_CONTROL_RATE_HZ, Controller

__all__ = ["AXES", "LUGRE_KEYS", "Compensated", "Compensation", "CompensationFileError",
           "DetentMap", "FrictionMap", "load_compensation", "lugre_table", "save_compensation"]

LUGRE_KEYS = {"static_ratio": "static_ratio", "stribeck_m_s": "stribeck_velocity",
              "stiffness_N_m": "bristle_stiffness", "damping_N_s_m": "bristle_damping"}
"""A compensation file's ``[lugre.AXIS]`` keys (the unit in each name) and the
:class:`~gantry_twin.models.phenomena.LuGre` fields they set."""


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
        """The detent force at position ``q`` (m, or an array of positions), N."""
        return detent_force(q, self.pitch_m, self.amplitude_N, self.phase_rad,
                            self.amplitude2_N, self.phase2_rad)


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
        """c(q)/c at position ``q`` (m, or an array of positions)."""
        return friction_ripple(q, self.amplitude, self.wavelength_m, self.phase_rad)


def lugre_table(model: LuGre) -> dict[str, float]:
    """``model`` as a compensation file's ``[lugre.AXIS]`` table (:data:`LUGRE_KEYS`)."""
    return {key: getattr(model, field) for key, field in LUGRE_KEYS.items()}


def _lugre(**keys: Any) -> LuGre:
    """The LuGre model of a ``[lugre.AXIS]`` table; ``ValueError`` naming the file's key.

    c_c is what the controller believes (Table I's or the identified value): the
    feedforward then replaces its Coulomb term with the same level, reshaped.
    """
    for key in ("stribeck_m_s", "stiffness_N_m"):
        check_number(key, keys[key], POSITIVE)
    check_number("damping_N_s_m", keys["damping_N_s_m"], NON_NEGATIVE)
    if not check_number("static_ratio", keys["static_ratio"]) >= 1.0:
        raise ValueError(f"'static_ratio' must be >= 1, got {keys['static_ratio']!r}")
    return LuGre(**{LUGRE_KEYS[key]: value for key, value in keys.items()})


@dataclasses.dataclass(frozen=True)
class Compensation:
    """Per-axis maps (None: that axis has none), X1, X2, Y; the feedforward lead, s."""

    cogging: tuple[DetentMap | None, DetentMap | None, DetentMap | None] = (None, None, None)
    friction: tuple[FrictionMap | None, FrictionMap | None, FrictionMap | None] = (
        None, None, None)
    lugre: tuple[LuGre | None, LuGre | None, LuGre | None] = (None, None, None)
    lead_s: float = 0.0

    def __post_init__(self) -> None:
        check_number("lead_s", self.lead_s, NON_NEGATIVE)

    def as_dict(self) -> dict[str, Any]:
        """``{"cogging": {axis: {...}}, "friction": {...}, "lugre": {...}, "drive": {...}}``,
        axes without maps left out."""
        out: dict[str, Any] = {
            kind: {axis: dataclasses.asdict(m) for axis, m in zip(AXES, maps, strict=True)
                   if m is not None}
            for kind, maps in (("cogging", self.cogging), ("friction", self.friction))}
        out["lugre"] = {axis: lugre_table(m) for axis, m in zip(AXES, self.lugre, strict=True)
                        if m is not None}
        out["drive"] = {"lead_s": self.lead_s}
        return out


class Compensated:
    """``controller`` with the maps of ``compensation`` added to its forces.

    Args:
      controller: any controller. compensation: what to feed forward.
      params: what the controller believes (its c_c and c_g).
      dt: control period, s (the bristle states and the lead need it).
    """

    def __init__(self, controller: Controller, compensation: Compensation,
                 params: GantryParameters, dt: float = 1.0 / DEFAULT_CONTROL_RATE_HZ) -> None:
        self._controller = controller
        self.name = controller.name
        self.loops = getattr(controller, "loops", ())
        self.design = getattr(controller, "design", "") + "; " + _describe(compensation)
        self._cogging = compensation.cogging
        self._friction = compensation.friction
        self._lugre = compensation.lugre
        self._coulomb = (params.c_c1, params.c_c2, params.c_cy)
        self._viscous = (params.c_g1, params.c_g2, params.c_y)
        self._dt = dt
        feedforward = getattr(controller, "feedforward", None)
        self._feedforward = feedforward if compensation.lead_s > 0.0 else None
        self._lead = compensation.lead_s / dt
        self._last_ff: tuple[float, float, float] | None = None
        self._z = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self._controller.reset()
        self._last_ff = None
        self._z = [0.0, 0.0, 0.0]

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        forces = list(self._controller.update(ref, meas))
        if self._feedforward is not None:
            ff = self._feedforward(ref)
            if self._last_ff is not None:
                for i in range(3):
                    forces[i] += self._lead * (ff[i] - self._last_ff[i])
            self._last_ff = ff
        for i in range(3):
            detent, ripple = self._cogging[i], self._friction[i]
            q, v = meas[i], ref[3 + i]
            factor = 1.0 if ripple is None else ripple.factor(q)
            if detent is not None:
                forces[i] -= detent.force(q)
            if ripple is not None:
                forces[i] += (factor - 1.0) * (coulomb_friction(self._coulomb[i], v)
                                               + self._viscous[i] * v)
            if self._lugre[i] is not None:
                forces[i] += self._bristles(i, v + 0.5 * ref[6 + i] * self._dt, factor)
        return forces[0], forces[1], forces[2]

    def _bristles(self, i: int, v: float, factor: float) -> float:
        """LuGre friction over this hold interval less the Coulomb force fed so far,
        factor c_c sign(v) (the controller's term and the ripple's); the ripple
        ``factor`` scales the bristles' level like the Coulomb level."""
        model = self._lugre[i]
        assert model is not None
        coulomb_i = factor * self._coulomb[i]
        z0 = self._z[i]
        z1 = model.advance(z0, v * self._dt, model.level(coulomb_i, v))
        self._z[i] = z1
        return model.mean_force(z0, z1, self._dt) - coulomb_friction(coulomb_i, v)


def _describe(compensation: Compensation) -> str:
    parts = ["detent and friction maps fed forward"]
    if any(m is not None for m in compensation.lugre):
        parts.append("LuGre friction feedforward")
    if compensation.lead_s > 0.0:
        parts.append(f"feedforward led by {compensation.lead_s * 1e6:.0f} us")
    return ", ".join(parts)


_COMMENTS = {
    ("cogging", "pitch_m"): "spatial period of the detent force, m (found from the data)",
    ("cogging", "amplitude_N"): "first harmonic of the detent force, N",
    ("cogging", "phase_rad"): "its phase at q = 0: F = A sin(2 pi q / pitch + phase), rad",
    ("cogging", "amplitude2_N"): "second harmonic, N",
    ("cogging", "phase2_rad"): "its phase: + A2 sin(4 pi q / pitch + phase2), rad",
    ("friction", "wavelength_m"): "spatial period of the friction's variation, m",
    ("friction", "amplitude"): "relative variation of c_c and c_g: c(q) = c (1 + a sin(...)), 1",
    ("friction", "phase_rad"): "its phase at q = 0: sin(2 pi q / wavelength + phase), rad",
    ("lugre", "static_ratio"): "break-away over Coulomb force, 1",
    ("lugre", "stribeck_m_s"): "Stribeck velocity, m/s",
    ("lugre", "stiffness_N_m"): "bristle stiffness sigma0 (pre-sliding), N/m",
    ("lugre", "damping_N_s_m"): "bristle damping sigma1, N s/m",
    ("drive", "lead_s"): "feedforward lead: the drives' delay plus force-loop time constant, s",
}


def save_compensation(compensation: Compensation, path: str | pathlib.Path,
                      source: str = "") -> None:
    """Writes ``compensation`` as TOML, units and a comment on every key."""
    lines = ["# Detent and friction maps fed forward by gantry-twin (--compensation FILE).",
             *(f"# {line}" for line in source.splitlines() if line)]
    for kind, maps in compensation.as_dict().items():
        if kind == "drive":
            lines.append("\n[drive]")
            lines.extend(f"{key} = {float(value)!r}  # {_COMMENTS[kind, key]}"
                         for key, value in maps.items())
            continue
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


_KINDS: dict[str, Callable[..., Any]] = {"cogging": DetentMap, "friction": FrictionMap,
                                        "lugre": _lugre}
"""What a ``[kind.AXIS]`` table is read as."""


def _parse(values: Mapping[str, Any]) -> Compensation:
    unknown = set(values) - {"cogging", "friction", "lugre", "drive"}
    if unknown:
        raise ValueError(f"unknown table '{sorted(unknown)[0]}' "
                         "(known: cogging, friction, lugre, drive)")
    out: dict[str, list[Any]] = {"cogging": [None] * 3, "friction": [None] * 3,
                                 "lugre": [None] * 3}
    drive = values.get("drive", {})
    if not isinstance(drive, dict) or set(drive) - {"lead_s"}:
        raise ValueError("[drive] holds one key, 'lead_s'")
    for kind, table in values.items():
        if kind == "drive":
            continue
        if not isinstance(table, dict):
            raise ValueError(f"[{kind}] must hold tables per axis ({', '.join(AXES)})")
        for axis, keys in table.items():
            if axis not in AXES:
                raise ValueError(f"[{kind}] unknown axis '{axis}' (known: {', '.join(AXES)})")
            if not isinstance(keys, dict):
                raise ValueError(f"[{kind}.{axis}] must be a table")
            fields, required = _keys(kind)
            unknown_keys = sorted(set(keys) - set(fields))
            if unknown_keys:
                raise ValueError(f"[{kind}.{axis}] unknown key '{unknown_keys[0]}' "
                                 f"(known: {', '.join(fields)})")
            missing = [k for k in required if k not in keys]
            if missing:
                raise ValueError(f"[{kind}.{axis}] missing key '{missing[0]}'")
            try:
                out[kind][AXES.index(axis)] = _KINDS[kind](**keys)
            except ValueError as error:
                raise ValueError(f"[{kind}.{axis}] {error}") from None
    return Compensation(tuple(out["cogging"]), tuple(out["friction"]),  # type: ignore[arg-type]
                        tuple(out["lugre"]), drive.get("lead_s", 0.0))  # type: ignore[arg-type]


def _keys(kind: str) -> tuple[list[str], list[str]]:
    """The keys of a ``[kind.AXIS]`` table, and those it must hold."""
    if kind == "lugre":
        return list(LUGRE_KEYS), list(LUGRE_KEYS)
    fields = dataclasses.fields(_KINDS[kind])  # type: ignore[arg-type]
    return ([f.name for f in fields],
            [f.name for f in fields if f.default is dataclasses.MISSING])
