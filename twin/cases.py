"""A study's cases, computed from their index: no study is ever enumerated whole.

A study of S scenarios, E seeds and P (model, true) points has S x E x P cases,
scenario outermost, then seed, then point. The points are the grid (every
combination of the [model] and [true] values, last symbol fastest; or one
symbol at a time) followed by the Monte Carlo [sample]. Each sequence here
holds only its axes and, for a sample, the drawn errors, so its length is known
before any case exists and a case is built when asked for: memory grows with
the file, not with the number of cases.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np

__all__ = ["MAX_CASES", "Case", "Cases", "FullGrid", "Point", "Points", "Sample", "count_text"]

MAX_CASES = 100_000
"""Most cases a study may have (at 2 cases/s on two cores, about 14 hours)."""

Errors = tuple[tuple[str, float], ...]
Point = tuple[Errors, Errors]
"""(model errors, true errors): (symbol, relative error) pairs, in the file's order."""
Axis = tuple[str, str, tuple[float, ...]]
"""(``"model"`` or ``"true"``, symbol, values) of a grid."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One point of a study: a scenario, a seed, relative errors of model and machine."""

    index: int
    scenario: str
    seed: int | None
    model: Errors
    true: Errors


def _index(i: int, n: int) -> int:
    if i < 0:
        i += n
    if not 0 <= i < n:
        raise IndexError(f"index {i} out of range for {n} items")
    return i


@dataclasses.dataclass(frozen=True)
class FullGrid(Sequence[Point]):
    """Every combination of the axes' values, the last axis fastest (``itertools.product``)."""

    axes: tuple[Axis, ...]

    def __len__(self) -> int:
        return math.prod(len(values) for _, _, values in self.axes)

    @overload
    def __getitem__(self, i: int) -> Point: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[Point]: ...

    def __getitem__(self, i: int | slice) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        rest = _index(i, len(self))
        chosen: list[tuple[str, str, float]] = []
        for kind, symbol, values in reversed(self.axes):
            rest, which = divmod(rest, len(values))
            chosen.append((kind, symbol, values[which]))
        chosen.reverse()
        return (tuple((s, v) for k, s, v in chosen if k == "model"),
                tuple((s, v) for k, s, v in chosen if k == "true"))


@dataclasses.dataclass(frozen=True, eq=False)
class Sample(Sequence[Point]):
    """Monte Carlo points: row i of ``errors`` holds the relative errors of ``columns``."""

    columns: tuple[tuple[str, str], ...]
    errors: np.ndarray

    def __len__(self) -> int:
        return int(self.errors.shape[0])

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        row = self.errors[_index(i, len(self))]
        pairs = [(kind, symbol, float(v)) for (kind, symbol), v in zip(self.columns, row,
                                                                        strict=True)]
        return (tuple((s, v) for k, s, v in pairs if k == "model"),
                tuple((s, v) for k, s, v in pairs if k == "true"))

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Sample) and self.columns == other.columns
                and np.array_equal(self.errors, other.errors))

    def __hash__(self) -> int:
        return hash((self.columns, self.errors.tobytes()))


@dataclasses.dataclass(frozen=True)
class Points(Sequence[Point]):
    """Several point sequences one after the other (the grid, then the sample)."""

    parts: tuple[Sequence[Point], ...]

    def __len__(self) -> int:
        return sum(len(part) for part in self.parts)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        rest = _index(i, len(self))
        for part in self.parts:
            if rest < len(part):
                return part[rest]
            rest -= len(part)
        raise AssertionError("unreachable: the index was checked against the length")


@dataclasses.dataclass(frozen=True)
class Cases(Sequence[Case]):
    """Every case of a study, built from its index (scenario, then seed, then point)."""

    scenarios: tuple[str, ...]
    seeds: tuple[int | None, ...]
    points: Sequence[Point]

    def __len__(self) -> int:
        return len(self.scenarios) * len(self.seeds) * len(self.points)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        index = _index(i, len(self))
        per_scenario = len(self.seeds) * len(self.points)
        scenario, rest = divmod(index, per_scenario)
        seed, point = divmod(rest, len(self.points))
        model, true = self.points[point]
        return Case(index, self.scenarios[scenario], self.seeds[seed], model, true)

    def __iter__(self) -> Iterator[Case]:
        return (self[i] for i in range(len(self)))


def count_text(count: int) -> str:
    """``count`` for a message: exact up to a trillion, then as a power of ten."""
    return str(count) if count < 10**12 else f"about 10^{len(str(count)) - 1}"

