"""What the runner expects of a controller: plain floats in, forces out."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

__all__ = ["Controller"]


class Controller(Protocol):
    """A feedback/feedforward law called once per control tick.

    ``ref`` is [x1, x2, y, vx1, vx2, vy, ax1, ax2, ay] (m, m/s, m/s^2) at the
    tick time t_k; ``meas`` is [x1, x2, y, vx1, vx2, vy] (m, m/s) from the
    encoders at the same instant. The returned (F1, F2, Fy) in N is held
    over [t_k, t_k+1).
    """

    name: str

    def reset(self) -> None:
        """Returns the internal state (integrators) to zero."""
        ...

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy), N."""
        ...
