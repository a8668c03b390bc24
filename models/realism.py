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
import pathlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .phenomena import (
    BaseMode,
    Cogging,
    Drive,
    Encoder,
    FrictionVariation,
    LuGre,
    Phenomenon,
    Saturation,
)
from .registry import Registry
from .validation import check_keys, read_toml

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
    "Phenomenon",
    "Realism",
    "RealismFileError",
    "Saturation",
    "load_realism",
    "parse_realism",
    "phenomena",
    "realism_file",
    "register_phenomenon",
    "unregister_phenomenon",
]

PAPER_REALISM_TOML = pathlib.Path(__file__).resolve().parent / "realism_paper.toml"


class RealismFileError(ValueError):
    """A realism file or preset could not be used; the message names file and key."""


_REGISTRY: Registry[type[Phenomenon]] = Registry(
    "section", "a phenomenon needs a section name",
    (BaseMode, Cogging, FrictionVariation, LuGre, Encoder, Drive, Saturation),
    "'{name}' is built in")
PHENOMENA = _REGISTRY.built_in
"""Section names of the built-in phenomena; :func:`phenomena` adds the registered ones."""
register_phenomenon = _REGISTRY.register
"""Adds a phenomenon (a frozen dataclass deriving :class:`Phenomenon`) by its section."""
unregister_phenomenon = _REGISTRY.unregister
"""Takes a registered phenomenon out again; the built-in ones stay."""


def phenomena() -> tuple[str, ...]:
    """Section names of every phenomenon, built in and registered, in the order they apply."""
    return tuple(_REGISTRY)


class Realism:
    """The phenomena switched on, by section name; ``None`` is off (the exact model).

    ``Realism(base=BaseMode(), encoder=Encoder())``; each section is an attribute
    (``realism.base``, None when off).
    """

    __slots__ = ("_on",)
    if TYPE_CHECKING:
        base: BaseMode | None
        cogging: Cogging | None
        friction: FrictionVariation | None
        lugre: LuGre | None
        encoder: Encoder | None
        drive: Drive | None
        saturation: Saturation | None

    def __init__(self, **sections: Phenomenon | None) -> None:
        for name, value in sections.items():
            cls = _REGISTRY.get(name)
            if cls is None:
                raise TypeError(f"Realism() got an unexpected keyword argument '{name}'")
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"'{name}' must be a {cls.__name__} or None, got {value!r}")
        on = {name: sections[name] for name in _REGISTRY if sections.get(name) is not None}
        object.__setattr__(self, "_on", on)

    def __getattr__(self, name: str) -> Any:
        if name in _REGISTRY:
            return self._on.get(name)
        raise AttributeError(f"'Realism' object has no attribute '{name}'")

    def __setattr__(self, name: str, value: Any) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot assign to field '{name}'")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Realism) and self._on == other._on

    def __hash__(self) -> int:
        return hash(tuple(self._on.items()))

    def __repr__(self) -> str:
        return f"Realism({', '.join(f'{k}={v!r}' for k, v in self._on.items())})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (self._on,))

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the phenomena switched on."""
        return tuple(self._on)

    @property
    def sections(self) -> tuple[Phenomenon, ...]:
        """The phenomena switched on, in the order of :func:`phenomena`."""
        return tuple(self._on.values())

    def replace(self, **changes: Phenomenon | None) -> Realism:
        """This set with the sections in ``changes`` replaced (None: switched off)."""
        return Realism(**{**self._on, **changes})

    def only(self, names: tuple[str, ...]) -> Realism:
        """This set with every phenomenon not in ``names`` switched off."""
        return Realism(**{name: value for name, value in self._on.items() if name in names})

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """``{section: {key: value}}`` of the phenomena switched on (the TOML layout)."""
        return {name: _as_plain(value) for name, value in self._on.items()}

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Realism:
        """Builds the set from ``{section: {key: value}}``; ``ValueError`` naming the key."""
        unknown = sorted(set(values) - set(_REGISTRY))
        if unknown:
            raise ValueError(f"unknown section '{unknown[0]}' (known: {', '.join(_REGISTRY)})")
        return cls(**{name: _section(name, table) for name, table in values.items()})


def _rebuild(on: dict[str, Phenomenon]) -> Realism:
    return Realism(**on)


def _as_plain(section: Any) -> dict[str, Any]:
    return {field.name: (list(value) if isinstance(value := getattr(section, field.name), tuple)
                         else value) for field in dataclasses.fields(section)}


def _section(name: str, table: Any) -> Any:
    cls = _REGISTRY[name]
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


def _named(text: str) -> tuple[str, ...] | None:
    """The phenomena ``text`` names (``paper``: all, ``exact``: none), or None for a file."""
    if text == "exact":
        return ()
    names = tuple(part.strip() for part in text.split(","))
    if text == "paper" or all(name in PHENOMENA for name in names):
        return names
    return None


def realism_file(text: str) -> pathlib.Path | None:
    """The file ``--realism text`` reads, or None when ``text`` names a set (a name wins
    over a file of that name)."""
    return None if _named(text) is not None else pathlib.Path(text)


def parse_realism(text: str) -> Realism:
    """``paper``, ``exact``, phenomena of the paper set (``base,encoder``), or a TOML file."""
    names = _named(text)
    if names == ():
        return EXACT
    if names is not None:
        paper = load_realism(PAPER_REALISM_TOML)
        return paper if text == "paper" else paper.only(names)
    path = pathlib.Path(text)
    if path.suffix == ".toml" or path.exists():
        return load_realism(path)
    raise RealismFileError(f"--realism {text!r}: not 'paper', 'exact', a list of "
                           f"{', '.join(PHENOMENA)}, or a .toml file")
