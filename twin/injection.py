"""Fault injection: one failure of a real machine, started at a chosen time.

Each injection is built to trip one supervised fault (``expected``) with
the default limits; ``gantry-twin run --inject NAME[@TIME]`` runs it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from gantry_twin.models.validation import NON_NEGATIVE, check_number

__all__ = ["INJECTIONS", "Injection", "parse_injection"]


@dataclasses.dataclass(frozen=True)
class _Kind:
    description: str
    expected: str


INJECTIONS: dict[str, _Kind] = {
    "x2-decoupled": _Kind("the X2 set-point runs away from X1's at 0.5 m/s (gantry coupling "
                          "lost in the set-point generator)", "desync_limit"),
    "x1-drive-loss": _Kind("the X1 drive stops producing force (power stage off)",
                           "following_error"),
    "y-overload": _Kind("an 850 N load pushes the payload along +Y, more than its 800 N "
                        "motor holds", "force_saturation"),
    "nan-setpoint": _Kind("the Y set-point becomes NaN", "nonfinite_setpoint"),
    "nan-force": _Kind("the controller's F2 command becomes NaN", "nonfinite_force"),
    "divergence": _Kind("a 1e12 N force on X1 makes the accelerations blow up", "mujoco_warning"),
}
_RUNAWAY_M_S = 0.5
_OVERLOAD_N = 850.0
_DIVERGENCE_N = 1e12


@dataclasses.dataclass(frozen=True)
class Injection:
    """A fault that starts at ``time`` (s) into the run.

    Attributes:
      name: a key of :data:`INJECTIONS`.
      time: start, s.
    """

    name: str
    time: float = 0.1

    def __post_init__(self) -> None:
        if self.name not in INJECTIONS:
            raise ValueError(f"unknown injection {self.name!r} (known: {', '.join(INJECTIONS)})")
        check_number("time", self.time, NON_NEGATIVE, f"injection '{self.name}': ")

    @property
    def expected(self) -> str:
        """The fault this injection trips with the default limits."""
        return INJECTIONS[self.name].expected

    def corrupt_setpoints(self, rows: list[list[float]], dt: float) -> None:
        """Changes the set-point rows (x1, x2, y, v..., a...) from ``time`` on, in place."""
        start = math.ceil(self.time / dt - 1e-9)
        for k in range(start, len(rows)):
            if self.name == "nan-setpoint":
                rows[k][2] = math.nan
            elif self.name == "x2-decoupled":
                rows[k][1] -= _RUNAWAY_M_S * (k - start) * dt
                rows[k][4] -= _RUNAWAY_M_S

    def force(self) -> Callable[[float, list[float]], list[float]] | None:
        """What happens to the controller's command at (tick time, force), if anything."""
        axis = {"x1-drive-loss": (0, 0.0), "nan-force": (1, math.nan)}.get(self.name)
        if axis is None:
            return None
        index, value = axis
        start = self.time

        def corrupt(t: float, force: list[float]) -> list[float]:
            if t >= start - 1e-12:
                force = list(force)
                force[index] = value
            return force

        return corrupt

    def external(self) -> Callable[[float, int], float] | None:
        """An outside force on a joint at (time, axis index), N, if any."""
        axis = {"y-overload": (2, _OVERLOAD_N), "divergence": (0, _DIVERGENCE_N)}.get(self.name)
        if axis is None:
            return None
        index, value = axis
        start = self.time

        def push(t: float, i: int) -> float:
            return value if i == index and t >= start else 0.0

        return push


def parse_injection(text: str) -> Injection:
    """``NAME`` or ``NAME@TIME`` (TIME in s); ``ValueError`` naming the problem."""
    name, _, when = text.partition("@")
    if not when:
        return Injection(name)
    try:
        time = float(when)
    except ValueError:
        raise ValueError(f"--inject {text!r}: time {when!r} is not a number of seconds") from None
    return Injection(name, time)
