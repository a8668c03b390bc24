"""What the runner expects of a controller: plain floats in, forces out."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol

import numpy as np

from .pid import PID, PIDGains

__all__ = ["AXES", "DEFAULT_CONTROL_RATE_HZ", "Controller", "FeedbackLoops", "NativeLaw"]

AXES = ("X1", "X2", "Y")
"""The encoder and motor axes, in the order of ``meas``, ``ref`` and the forces."""
DEFAULT_CONTROL_RATE_HZ = 10_000.0
"""Rate at which the runner calls a controller unless told otherwise, Hz (period 0.1 ms)."""


class Controller(Protocol):
    """A feedback/feedforward law called once per control tick.

    ``ref`` is [x1, x2, y, vx1, vx2, vy, ax1, ax2, ay]: set-point positions
    (m) and velocities (m/s) at the tick time t_k, and the mean set-point
    accelerations (m/s^2) over the hold interval [t_k, t_k+1) (see
    ``Reference.rows``); ``meas`` is [x1, x2, y, vx1, vx2, vy] (m, m/s) from
    the encoders at t_k. The returned (F1, F2, Fy) in N is held over
    [t_k, t_k+1).
    """

    name: str
    loops: tuple[tuple[str, PIDGains], ...]
    """(coordinate, gains) of each feedback loop."""
    design: str
    """The gain design rule, one line."""

    def reset(self) -> None:
        """Returns the internal state (integrators) to zero."""
        ...

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy), N."""
        ...


class NativeLaw(NamedTuple):
    """A built-in controller as the native loop runs it (``controllers.flat``): its flat
    law and the arrays it works on, shared with the controller (the compiled loop moves
    the controller's own integrators)."""

    law: Callable[..., tuple[float, float, float]]
    coefficients: np.ndarray
    gains: np.ndarray
    state: np.ndarray
    addend: np.ndarray | None = None
    """(F1, F2, Fy), N, added to the law's forces at every tick (an agent's held residual,
    written between ticks), or None."""


class FeedbackLoops:
    """The named PID loops of a controller: their gains and their reset.

    Args:
      loops: (coordinate, gains) of each loop.
      pids: the loops themselves, in the same order.
      design: the gain design rule, one line.
    """

    def __init__(self, loops: tuple[tuple[str, PIDGains], ...], pids: tuple[PID, ...],
                 design: str) -> None:
        self.loops = loops
        self.design = design
        self._pids = pids

    flat: Callable[..., tuple[float, float, float]] | None = None
    """The flat law (``controllers.flat.LAWS``, a static method) this class's ``update``
    evaluates on ``self._law`` and ``self._bank``; None: none."""

    def native(self) -> NativeLaw | None:
        """What the native loop runs in place of ``update``; None when the class that
        defines ``update`` (a subclass's own, say) names no flat law."""
        owner = next(cls for cls in type(self).__mro__ if "update" in cls.__dict__)
        law = vars(owner).get("flat")
        if law is None:
            return None
        return NativeLaw(law.__func__, self._law, *self._bank)  # type: ignore[attr-defined]

    @property
    def gains(self) -> tuple[PIDGains, ...]:
        """Gains of each loop, in ``loops`` order."""
        return tuple(g for _, g in self.loops)

    def reset(self) -> None:
        """Clears the integrators."""
        for pid in self._pids:
            pid.reset()
