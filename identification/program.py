"""Excitation programs: sequences of rest-to-rest moves for X1, X2 and Y.

Each axis runs its own timeline of trapezoidal moves, so one axis can cruise
while another cycles. Every move knows its phases (accelerating, cruising,
decelerating, holding), which is what the estimators select windows from.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from gantry_twin.controllers import Reference, sample_move, trapezoid

__all__ = ["Move", "Phase", "Program"]


@dataclasses.dataclass(frozen=True)
class Move:
    """One rest-to-rest move of a group of axes, all on one normalised profile.

    Attributes:
      delta: travel of X1, X2, Y, m (0 for an axis that stays).
      v_max, a_max: limits of the longest travel, m/s, m/s^2.
      hold: time at rest after the move, s.
      tag: free label the estimators use (for example the approach side).
    """

    delta: tuple[float, float, float]
    v_max: float
    a_max: float
    hold: float = 0.0
    tag: float = 0.0


@dataclasses.dataclass(frozen=True)
class Phase:
    """A time interval of one move where the set-point acceleration is constant.

    Attributes:
      kind: "accelerate", "cruise", "decelerate" or "hold".
      start, end: s. axes: indices of the axes that move in the move.
      tag: the move's tag.
    """

    kind: str
    start: float
    end: float
    axes: tuple[int, ...]
    tag: float


class Program:
    """Timelines of moves, one per axis group, sampled at the control rate.

    Args:
      start: (X1, X2, Y) at rest at t = 0, m.
      rate_hz: control rate, Hz.
      lead_in: rest before the first move of every timeline, s.
    """

    def __init__(self, start: Sequence[float], rate_hz: float, lead_in: float = 0.05) -> None:
        self.start = np.array(start, dtype=float)
        self.rate_hz = rate_hz
        self.lead_in = lead_in
        self._moves: list[tuple[float, Move]] = []
        self._ends: dict[tuple[int, ...], float] = {}
        self.phases: list[Phase] = []

    def add(self, move: Move, after: float | None = None) -> float:
        """Appends ``move`` to the timeline of the axes it moves; returns its end time, s.

        ``after`` delays the move's start to at least that time.
        """
        axes = tuple(i for i in range(3) if move.delta[i] != 0.0)
        if not axes:
            raise ValueError("a move must move at least one axis")
        begin = max(self._ends.get(axes, self.lead_in), after or 0.0)
        longest = max(abs(d) for d in move.delta)
        profile = trapezoid(longest, move.v_max, move.a_max)
        t_acc = profile.starts[1]
        t_dec = profile.starts[2]
        for kind, t0, t1 in (("accelerate", 0.0, t_acc), ("cruise", t_acc, t_dec),
                             ("decelerate", t_dec, profile.duration),
                             ("hold", profile.duration, profile.duration + move.hold)):
            if t1 > t0:
                self.phases.append(Phase(kind, begin + t0, begin + t1, axes, move.tag))
        end = begin + profile.duration + move.hold
        self._moves.append((begin, move))
        self._ends[axes] = end
        return end

    @property
    def duration(self) -> float:
        """End of the last timeline, s."""
        return max(self._ends.values(), default=self.lead_in)

    def reference(self, tail: float = 0.05) -> Reference:
        """The set-points of the whole program, ``tail`` s of rest at the end."""
        n = math.ceil((self.duration + tail) * self.rate_hz) + 1
        time = np.arange(n) / self.rate_hz
        position = np.tile(self.start, (n, 1))
        velocity = np.zeros((n, 3))
        acceleration = np.zeros((n, 3))
        for begin, move in self._moves:
            longest = max(abs(d) for d in move.delta)
            profile = trapezoid(longest, move.v_max, move.a_max)
            p, v, a = sample_move(profile, longest, time - begin)
            scale = np.array(move.delta) / longest
            position += np.outer(p, scale)
            velocity += np.outer(v, scale)
            acceleration += np.outer(a, scale)
        return Reference(time=time, position=position, velocity=velocity,
                         acceleration=acceleration, motion_start=self.lead_in,
                         motion_end=self.duration)
