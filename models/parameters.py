"""The gantry's physical parameters: Table I of the paper, one source of truth.

The same :class:`GantryParameters` configures the MJCF twin (``twin.build``),
the analytic model (``models.analytic``) and the controllers. Keys are Table I's
symbols; every value is in SI units.
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Mapping
from typing import Any

from .laws import m12, m22
from .validation import FINITE, NON_NEGATIVE, POSITIVE, check_keys, check_number, read_toml

__all__ = [
    "TABLE_I",
    "GantryParameters",
    "ParameterFileError",
    "load_parameters",
    "save_parameters",
]

# Symbol -> (unit, description, rule). Order is Table I's.
_FIELDS: dict[str, tuple[str, str, str]] = {
    "m_b": ("kg", "mass of the moving cross-arm", POSITIVE),
    "m_h": ("kg", "mass of the payload (Y axis)", POSITIVE),
    "m_1": ("kg", "mass of actuator X1", POSITIVE),
    "m_2": ("kg", "mass of actuator X2", POSITIVE),
    "J_b": ("kg m^2", "yaw inertia of the cross-arm about its centre of mass", POSITIVE),
    "J_h": ("kg m^2", "yaw inertia of the payload about its centre of mass", POSITIVE),
    "c_g1": ("N/(m/s)", "viscous friction of actuator X1", NON_NEGATIVE),
    "c_g2": ("N/(m/s)", "viscous friction of actuator X2", NON_NEGATIVE),
    "c_y": ("N/(m/s)", "viscous friction of the payload (Y axis)", NON_NEGATIVE),
    "c_b1": ("N m/(rad/s)", "viscous friction of flexible joint 1", NON_NEGATIVE),
    "c_b2": ("N m/(rad/s)", "viscous friction of flexible joint 2", NON_NEGATIVE),
    "c_c1": ("N", "Coulomb friction of actuator X1", NON_NEGATIVE),
    "c_c2": ("N", "Coulomb friction of actuator X2", NON_NEGATIVE),
    "c_cy": ("N", "Coulomb friction of the payload (Y axis)", NON_NEGATIVE),
    "k_b1": ("N m/rad", "stiffness of flexible joint 1", POSITIVE),
    "k_b2": ("N m/rad", "stiffness of flexible joint 2", POSITIVE),
    "L_b": ("m", "length of the cross-arm (rail spacing)", POSITIVE),
    "L_h": ("m", "length of the payload along the cross-arm", POSITIVE),
    "d": ("m", "offset of the payload centre of mass from the cross-arm axis", FINITE),
}


class ParameterFileError(ValueError):
    """A parameter file cannot be read or holds an invalid value."""


MASS_RANGE = (0.01, 1e4)
"""Masses a gantry's bodies can have, kg."""
LENGTH_RANGE = (0.05, 10.0)
"""Rail spacings L_b a gantry can have, m."""
INERTIA_RATIO = (0.01, 100.0)
"""J over the bar inertia m L²/12 (eq. 21) a body can have: two orders of magnitude each way."""


def _check_plausible(p: Any) -> None:
    """Refuses parameter sets that pass the number checks but are no machine."""
    for key in ("m_b", "m_h", "m_1", "m_2"):
        _within(key, getattr(p, key), MASS_RANGE, "kg")
    _within("L_b", p.L_b, LENGTH_RANGE, "m")
    if p.L_h > p.L_b:
        raise ValueError(f"parameter 'L_h' = {p.L_h!r} m: the payload must fit on the "
                         f"cross-arm, L_h <= L_b = {p.L_b!r} m")
    if abs(p.d) > p.L_b / 2.0:
        raise ValueError(f"parameter 'd' = {p.d!r} m puts the payload off the cross-arm: "
                         f"|d| <= L_b/2 = {p.L_b / 2.0!r} m")
    for key, mass, length in (("J_b", p.m_b, p.L_b), ("J_h", p.m_h, p.L_h)):
        bar = mass * length**2 / 12.0
        low, high = INERTIA_RATIO[0] * bar, INERTIA_RATIO[1] * bar
        if not low <= getattr(p, key) <= high:
            raise ValueError(f"parameter '{key}' = {getattr(p, key)!r} kg m^2 is not a body's "
                             f"inertia: it must be within {low:.3g} .. {high:.3g} kg m^2 "
                             "(0.01 to 100 times m L^2/12, eq. 21)")
    total = p.m_1 + p.m_2 + p.m_b + p.m_h
    for y in (-p.L_b / 2.0, 0.0, p.L_b / 2.0):
        coupling, inertia = m12(p, y), m22(p, y)
        # The (X, Θ) block's determinant over its diagonal: 1 - M12²/(M11 M22) > 0 with margin.
        if 1.0 - coupling * coupling / (total * inertia) < 1e-6:
            raise ValueError(f"parameters give a mass matrix that is not positive definite at "
                             f"Y = {y:.3g} m (check the masses, J_b, J_h and d)")


def _within(key: str, value: float, bounds: tuple[float, float], unit: str) -> None:
    if not bounds[0] <= value <= bounds[1]:
        raise ValueError(f"parameter '{key}' = {value!r} {unit} is outside "
                         f"{bounds[0]:g} .. {bounds[1]:g} {unit}")


@dataclasses.dataclass(frozen=True)
class GantryParameters:
    """Physical parameters of the dual-drive gantry (Table I symbols, SI units).

    Attributes:
      m_b, m_h, m_1, m_2: masses of cross-arm, payload, carriages X1 and X2, kg.
      J_b, J_h: yaw inertias of cross-arm and payload about their centres, kg m^2.
      c_g1, c_g2, c_y: viscous friction of X1, X2 and Y, N/(m/s).
      c_b1, c_b2: viscous friction of the two flexible joints, N m/(rad/s).
      c_c1, c_c2, c_cy: Coulomb friction of X1, X2 and Y, N.
      k_b1, k_b2: stiffness of the two flexible joints, N m/rad.
      L_b: cross-arm length (distance between the rails), m.
      L_h: payload length along the cross-arm, m.
      d: payload centre-of-mass offset from the cross-arm axis, m.
    """

    m_b: float = 22.8
    m_h: float = 10.1
    m_1: float = 10.2
    m_2: float = 10.7
    J_b: float = 1.0
    J_h: float = 0.05
    c_g1: float = 14.5
    c_g2: float = 20.3
    c_y: float = 10.0
    c_b1: float = 9.0
    c_b2: float = 9.0
    c_c1: float = 16.8
    c_c2: float = 18.35
    c_cy: float = 11.6
    k_b1: float = 1987.5
    k_b2: float = 1987.5
    L_b: float = 0.725
    L_h: float = 0.25
    d: float = 0.1

    def __post_init__(self) -> None:
        for key in _FIELDS:
            value = check_number(key, getattr(self, key), _FIELDS[key][2], "parameter ")
            object.__setattr__(self, key, value)
        _check_plausible(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> GantryParameters:
        """Builds a parameter set from a mapping holding every Table I key once."""
        check_keys(values, _FIELDS, "parameter")
        return cls(**{key: values[key] for key in _FIELDS})

    def as_dict(self) -> dict[str, float]:
        """Returns ``{symbol: value}`` in Table I order."""
        return {key: getattr(self, key) for key in _FIELDS}

    def replace(self, **changes: float) -> GantryParameters:
        """Returns a copy with ``changes`` applied (and validated)."""
        return dataclasses.replace(self, **changes)

    @property
    def total_mass(self) -> float:
        """m_1 + m_2 + m_b + m_h, kg: the mass translated by X (eq. 18)."""
        return self.m_1 + self.m_2 + self.m_b + self.m_h

    @staticmethod
    def unit(key: str) -> str:
        """SI unit of the parameter ``key``."""
        return _FIELDS[key][0]

    @staticmethod
    def description(key: str) -> str:
        """One-line description of the parameter ``key``."""
        return _FIELDS[key][1]

    @staticmethod
    def symbols() -> tuple[str, ...]:
        """The Table I symbols, in Table I order."""
        return tuple(_FIELDS)


TABLE_I = GantryParameters()
"""Table I of the paper: the default machine."""


def load_parameters(path: str | pathlib.Path) -> GantryParameters:
    """Reads a parameter file: TOML, one ``symbol = value`` per Table I key.

    Raises:
      ParameterFileError: the file is unreadable, not TOML, or a key is
        missing, unknown or out of range; the message names file and key.
    """
    path = pathlib.Path(path)
    values = read_toml(path, ParameterFileError)
    try:
        return GantryParameters.from_mapping(values)
    except ValueError as error:
        raise ParameterFileError(f"{path}: {error}") from None


def save_parameters(params: GantryParameters, path: str | pathlib.Path) -> None:
    """Writes ``params`` as a TOML file that :func:`load_parameters` reads back exactly."""
    lines = ["# gantry-twin parameter set: Table I symbols, SI units."]
    for key, value in params.as_dict().items():
        # repr() of a float round-trips exactly and is valid TOML.
        lines.append(f"{key} = {value!r}  # {GantryParameters.unit(key)}, "
                     f"{GantryParameters.description(key)}")
    pathlib.Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
