"""What the paper's model leaves out (section 2.4), as switchable parameter sets.

Every phenomenon is off unless its section is present, so the exact twin
stays exact. ``models/realism_paper.toml`` holds all of them with the values
the paper states or implies, each with its source or reasoning.

A realism TOML file has one table per phenomenon, every key required::

    [base]            # the rails on a base with its first mode along X
    [cogging]         # PMLSM detent force on X1, X2, Y
    [friction]        # Coulomb and viscous friction varying along the stroke
    [lugre]           # pre-sliding and Stribeck friction (LuGre) instead of Coulomb's law
    [encoder]         # quantisation and noise of the linear encoders
    [drive]           # force loop: first-order lag and computation delay
    [saturation]      # motor force clamped at the drive's peak force
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from .laws import Value, detent_force, friction_ripple
from .validation import NON_NEGATIVE, POSITIVE, check_keys, check_number, read_toml

__all__ = [
    "EXACT",
    "PAPER_REALISM_TOML",
    "PHENOMENA",
    "BaseMode",
    "Cogging",
    "Drive",
    "Encoder",
    "FrictionVariation",
    "LuGre",
    "Realism",
    "RealismFileError",
    "Saturation",
    "load_realism",
    "parse_realism",
]

PAPER_REALISM_TOML = pathlib.Path(__file__).resolve().parent / "realism_paper.toml"


class RealismFileError(ValueError):
    """A realism file or preset could not be used; the message names file and key."""


def _triple(key: str, value: Any, rule: str, context: str) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValueError(f"{context}'{key}' must be [X1, X2, Y], got {value!r}")
    return tuple(check_number(key, v, rule, context) for v in value)  # type: ignore[return-value]


def _checked(owner: Any, rules: Mapping[str, str], triples: Mapping[str, str] = {}) -> None:
    context = f"[{owner.section}] "
    for key, rule in rules.items():
        object.__setattr__(owner, key, check_number(key, getattr(owner, key), rule, context))
    for key, rule in triples.items():
        object.__setattr__(owner, key, _triple(key, getattr(owner, key), rule, context))


@dataclasses.dataclass(frozen=True)
class BaseMode:
    """The base's first mode along X: a base body on a spring under the rails.

    Attributes:
      frequency_hz: natural frequency of the base on its spring, Hz (the
        carriages slide on it: only friction and the motors couple them).
      modal_mass: mass of the base that vibrates, kg.
      damping_ratio: modal damping ratio, 1.
    """

    frequency_hz: float = 37.7
    modal_mass: float = 300.0
    damping_ratio: float = 0.02
    section = "base"

    def __post_init__(self) -> None:
        _checked(self, {"frequency_hz": POSITIVE, "modal_mass": POSITIVE,
                        "damping_ratio": NON_NEGATIVE})

    @property
    def stiffness(self) -> float:
        """Spring of the base, N/m: modal_mass (2 pi f)^2."""
        return self.modal_mass * (2.0 * math.pi * self.frequency_hz) ** 2

    @property
    def damping(self) -> float:
        """Viscous damping of the base, N/(m/s): 2 zeta m omega."""
        return 2.0 * self.damping_ratio * self.modal_mass * 2.0 * math.pi * self.frequency_hz


@dataclasses.dataclass(frozen=True)
class Cogging:
    """Detent force of iron-core PMLSMs: F_i = A_i sin(2 pi q_i / pitch + phase_i).

    Attributes:
      amplitude: A for X1, X2, Y, N.
      pitch: spatial period of the detent force (the magnet pole pitch), m.
      phase: phase of each magnet track at q = 0, rad.
    """

    amplitude: tuple[float, float, float] = (8.0, 8.0, 5.0)
    pitch: float = 0.024
    phase: tuple[float, float, float] = (0.0, 1.3, 0.4)
    section = "cogging"

    def __post_init__(self) -> None:
        _checked(self, {"pitch": POSITIVE}, {"amplitude": NON_NEGATIVE, "phase": "finite"})

    def force(self, axis: int, q: float) -> float:
        """Detent force on axis ``axis`` (0, 1, 2: X1, X2, Y) at its joint position ``q`` (m), N."""
        return detent_force(q, self.pitch, self.amplitude[axis], self.phase[axis])


@dataclasses.dataclass(frozen=True)
class FrictionVariation:
    """Friction along the stroke: c(q) = c (1 + amplitude sin(2 pi q / wavelength + phase)).

    Scales both the Coulomb and the viscous coefficient of X1, X2 and Y.

    Attributes:
      amplitude: relative variation, 1 (below 1, so friction stays positive).
      wavelength: spatial period, m.
      phase: phase of each axis at q = 0, rad.
    """

    amplitude: float = 0.08
    wavelength: float = 0.1
    phase: tuple[float, float, float] = (0.0, 2.1, 4.2)
    section = "friction"

    def __post_init__(self) -> None:
        _checked(self, {"amplitude": NON_NEGATIVE, "wavelength": POSITIVE}, {"phase": "finite"})
        if self.amplitude >= 1.0:
            raise ValueError(f"[friction] 'amplitude' must be < 1, got {self.amplitude!r}")

    def factor(self, axis: int, q: float) -> float:
        """c(q) / c of axis ``axis`` (0, 1, 2: X1, X2, Y) at its joint position ``q`` (m)."""
        return friction_ripple(q, self.amplitude, self.wavelength, self.phase[axis])


@dataclasses.dataclass(frozen=True)
class LuGre:
    """The LuGre friction model (Canudas de Wit, Olsson, Astrom, Lischinsky, 1995): its
    parameters and its law, for the twin's X1, X2, Y and for the controllers' feedforward.

    Replaces the ideal Coulomb law c_c sign(v): a bristle deflection z with
    dz/dt = v - sigma0 |v| z / g(v), g(v) = c_c (1 + (static_ratio - 1)
    exp(-(v / stribeck_velocity)^2)), and friction force sigma0 z + sigma1 dz/dt
    (the viscous c_g v stays in the joints' damping). Below breakaway the
    contact behaves as a spring of stiffness sigma0 (pre-sliding); the static
    force is static_ratio c_c; at constant speed the force follows the Stribeck
    curve g(v) + c_g v.

    The methods take floats or arrays (float in, float out with ``math``).

    Attributes:
      bristle_stiffness: sigma0, N/m. bristle_damping: sigma1, N s/m.
      static_ratio: F_s / c_c, 1 (at least 1).
      stribeck_velocity: v_s, m/s.
    """

    bristle_stiffness: float = 1e7
    bristle_damping: float = 3000.0
    static_ratio: float = 1.3
    stribeck_velocity: float = 2e-3
    section = "lugre"

    def __post_init__(self) -> None:
        _checked(self, {"bristle_stiffness": POSITIVE, "bristle_damping": NON_NEGATIVE,
                        "static_ratio": POSITIVE, "stribeck_velocity": POSITIVE})
        if self.static_ratio < 1.0:
            raise ValueError(f"[lugre] 'static_ratio' must be >= 1, got {self.static_ratio!r}")

    def level(self, coulomb: Value, v: Value) -> Value:
        """The Stribeck curve g(v) for the Coulomb force ``coulomb`` (N) at velocity ``v``, N."""
        exp = np.exp if isinstance(v, np.ndarray) else math.exp
        return coulomb * (1.0 + (self.static_ratio - 1.0)
                          * exp(-(v / self.stribeck_velocity) ** 2))

    def advance(self, z: Value, dq: Value, g: Value) -> Value:
        """The bristle deflection (m) after a displacement ``dq`` (m) from ``z`` at level
        ``g`` (N), exact for g held: dz/dq = 1 - sigma0 sign(dq) z / g integrated,
        z_inf + (z - z_inf) exp(-sigma0 |dq| / g) with z_inf = sign(dq) g / sigma0."""
        sigma0 = self.bristle_stiffness
        if isinstance(dq, np.ndarray):
            steady = np.copysign(g / sigma0, dq)
            return np.where(dq == 0.0, z, steady + (z - steady) * np.exp(-sigma0 * abs(dq) / g))
        if dq == 0.0:
            return z
        steady = math.copysign(g / sigma0, dq)
        return steady + (z - steady) * math.exp(-sigma0 * abs(dq) / g)

    def rate(self, z: Value, v: Value, g: Value) -> Value:
        """dz/dt = v - sigma0 |v| z / g at deflection ``z`` (m), velocity ``v``, level ``g``,
        m/s."""
        return v - self.bristle_stiffness * abs(v) * z / g

    def force(self, z: Value, rate: Value) -> Value:
        """Friction force sigma0 z + sigma1 dz/dt in the direction of motion, N."""
        return self.bristle_stiffness * z + self.bristle_damping * rate

    def mean_force(self, z0: Value, z1: Value, dt: float) -> Value:
        """The friction force's mean over an interval ``dt`` (s) in which the deflection goes
        from ``z0`` to ``z1`` (m): sigma0 (z0 + z1)/2 (trapezoid) + sigma1 (z1 - z0)/dt, N."""
        return (self.bristle_stiffness * 0.5 * (z0 + z1)
                + self.bristle_damping * (z1 - z0) / dt)


@dataclasses.dataclass(frozen=True)
class Encoder:
    """Linear encoders: reading = floor((q + noise) / resolution) resolution.

    Velocities are then the backward difference of the readings over one
    control period, as a drive computes them.

    Attributes:
      resolution: one count, m.
      noise: standard deviation of the white noise before quantisation, m.
    """

    resolution: float = 1e-7
    noise: float = 3e-8
    section = "encoder"

    def __post_init__(self) -> None:
        _checked(self, {"resolution": POSITIVE, "noise": NON_NEGATIVE})


@dataclasses.dataclass(frozen=True)
class Drive:
    """The drives' force loop: F' = (F_cmd(t - delay) - F) 2 pi bandwidth.

    Attributes:
      bandwidth_hz: bandwidth of the first-order force (current) loop, Hz.
      delay_ticks: computation delay, control periods (whole periods).
    """

    bandwidth_hz: float = 1000.0
    delay_ticks: int = 1
    section = "drive"

    def __post_init__(self) -> None:
        _checked(self, {"bandwidth_hz": POSITIVE})
        ticks = self.delay_ticks
        if isinstance(ticks, bool) or not isinstance(ticks, int) or not 0 <= ticks <= 100:
            raise ValueError(f"[drive] 'delay_ticks' must be a whole number 0..100, got {ticks!r}")

    @property
    def time_constant(self) -> float:
        """1 / (2 pi bandwidth), s."""
        return 1.0 / (2.0 * math.pi * self.bandwidth_hz)

    def period_factors(self, dt: float) -> tuple[float, float]:
        """(e, m) of the force loop over one period ``dt`` (s) of held input u: the output
        moves from f to u + (f - u) e, and its mean over the period is u + (f - u) m."""
        decay = math.exp(-dt / self.time_constant)
        return decay, self.time_constant * (1.0 - decay) / dt


@dataclasses.dataclass(frozen=True)
class Saturation:
    """Motor force saturation.

    Attributes:
      peak_force: peak force of the F1, F2, Fy drives, N; commands beyond are clamped.
    """

    peak_force: tuple[float, float, float] = (1500.0, 1500.0, 800.0)
    section = "saturation"

    def __post_init__(self) -> None:
        _checked(self, {}, {"peak_force": POSITIVE})


_SECTIONS: dict[str, type] = {cls.section: cls for cls in  # type: ignore[attr-defined]
                              (BaseMode, Cogging, FrictionVariation, LuGre, Encoder, Drive,
                               Saturation)}
PHENOMENA = tuple(_SECTIONS)
"""Section names, one per phenomenon."""


@dataclasses.dataclass(frozen=True)
class Realism:
    """The phenomena switched on; ``None`` is off (the exact model)."""

    base: BaseMode | None = None
    cogging: Cogging | None = None
    friction: FrictionVariation | None = None
    lugre: LuGre | None = None
    encoder: Encoder | None = None
    drive: Drive | None = None
    saturation: Saturation | None = None

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            value = getattr(self, name)
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"'{name}' must be a {cls.__name__} or None, got {value!r}")

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the phenomena switched on."""
        return tuple(name for name in PHENOMENA if getattr(self, name) is not None)

    def only(self, names: tuple[str, ...]) -> Realism:
        """This set with every phenomenon not in ``names`` switched off."""
        return Realism(**{name: getattr(self, name) if name in names else None
                          for name in PHENOMENA})

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """``{section: {key: value}}`` of the phenomena switched on (the TOML layout)."""
        return {name: _as_plain(getattr(self, name)) for name in self.active}

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Realism:
        """Builds the set from ``{section: {key: value}}``; ``ValueError`` naming the key."""
        unknown = sorted(set(values) - set(_SECTIONS))
        if unknown:
            raise ValueError(f"unknown section '{unknown[0]}' (known: {', '.join(PHENOMENA)})")
        return cls(**{name: _section(name, table) for name, table in values.items()})


def _as_plain(section: Any) -> dict[str, Any]:
    return {field.name: (list(value) if isinstance(value := getattr(section, field.name), tuple)
                         else value) for field in dataclasses.fields(section)}


def _section(name: str, table: Any) -> Any:
    cls = _SECTIONS[name]
    if not isinstance(table, dict):
        raise ValueError(f"'{name}' must be a table ([{name}]), got {table!r}")
    check_keys(table, [field.name for field in dataclasses.fields(cls)], context=f"[{name}] ")
    return cls(**table)


EXACT = Realism()
"""No un-modelled phenomenon: the exact model of the paper."""


def load_realism(path: str | pathlib.Path) -> Realism:
    """Reads a realism TOML file; :class:`RealismFileError` naming the file and key."""
    path = pathlib.Path(path)
    values = read_toml(path, RealismFileError)
    try:
        return Realism.from_mapping(values)
    except (ValueError, TypeError) as error:
        raise RealismFileError(f"{path}: {error}") from None


def parse_realism(text: str) -> Realism:
    """``paper``, ``exact``, phenomena of the paper set (``base,encoder``), or a TOML file."""
    if text == "exact":
        return EXACT
    names = tuple(part.strip() for part in text.split(","))
    if text == "paper" or all(name in PHENOMENA for name in names):
        paper = load_realism(PAPER_REALISM_TOML)
        return paper if text == "paper" else paper.only(names)
    path = pathlib.Path(text)
    if path.suffix == ".toml" or path.exists():
        return load_realism(path)
    raise RealismFileError(f"--realism {text!r}: not 'paper', 'exact', a list of "
                           f"{', '.join(PHENOMENA)}, or a .toml file")
