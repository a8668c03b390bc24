"""A throwaway realism phenomenon for tests/test_registries.py: one module, registered by one
line. A constant force on Y at every integrator stage, and a fixed offset on the Y encoder."""

from __future__ import annotations

import dataclasses

from gantry_twin.models.phenomena import Phenomenon
from gantry_twin.models.validation import check_number


@dataclasses.dataclass(frozen=True)
class Push(Phenomenon):
    """``force`` (N) on Y; the Y encoder reads ``offset`` (m) more than the stage's position."""

    force: float = 40.0
    offset: float = 0.0
    section = "push"
    stage = True

    def __post_init__(self) -> None:
        for key in ("force", "offset"):
            object.__setattr__(self, key, check_number(key, getattr(self, key),
                                                       context="[push] "))

    def stage_force(self, axis: int, q: float, v: float, t: float) -> float:
        return self.force if axis == 2 else 0.0

    def measure(self, k: int, values: list[float]) -> list[float]:
        return [*values[:2], values[2] + self.offset, *values[3:]]
