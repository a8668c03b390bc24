"""The paper's simplified model (eqs. 11-17), simulated under a controller (Fig. 3).

Coordinates (X, Θ) and Y; M12 and M22 of eq. (12) (``laws``); the payload's
reaction torque m_h d Ÿ enters the Θ equation (eq. 15); Y is eq. (17).
Coulomb friction uses tanh(v / 1 mm/s) for sign(v) (``laws.coulomb_friction``'s
smooth band): a smooth law keeps RK4 at the control period stable and differs
from sign() only below 1 mm/s.
Pure Python floats, RK4 over each control period with the forces held. Like
``stickslip``, nothing here imports MuJoCo, the twin or the controllers: any object
with a controller's ``reset`` and ``update`` and a reference's ``time``, ``period``,
``position`` and ``rows`` will do (``gantry_twin.controllers`` has both).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from .laws import coulomb_friction, m12, m22
from .parameters import GantryParameters

__all__ = ["SIGN_BAND_M_S", "SimplifiedRun", "simulate_simplified"]

SIGN_BAND_M_S = 1e-3
"""Velocity scale of the smoothed Coulomb law, m/s."""


class Controller(Protocol):
    """What the model asks of a controller (``gantry_twin.controllers.Controller``)."""

    def reset(self) -> None: ...

    def update(self, ref: Sequence[float], meas: Sequence[float]
               ) -> tuple[float, float, float]: ...


class Reference(Protocol):
    """What the model reads of the set-points (``gantry_twin.controllers.Reference``)."""

    @property
    def time(self) -> np.ndarray: ...

    @property
    def position(self) -> np.ndarray: ...

    @property
    def period(self) -> float: ...

    def rows(self) -> list[list[float]]: ...


@dataclasses.dataclass(frozen=True)
class SimplifiedRun:
    """Per tick, like a twin recording: encoder-equivalent X1, X2, Y and forces.

    Attributes:
      reference: the set-points. position, velocity: (n, 3), m and m/s.
      force: (n, 3), N. yaw: (n,), rad.
    """

    reference: Reference
    position: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    yaw: np.ndarray

    @property
    def tracking_error(self) -> np.ndarray:
        """Reference minus position of X1, X2, Y, m."""
        return self.reference.position - self.position


class _Dynamics:
    """State derivative of (X, Θ, Y, Ẋ, Θ̇, Ẏ) under held forces."""

    def __init__(self, p: GantryParameters) -> None:
        self.p = p
        self.half = p.L_b / 2.0

    def __call__(self, s: list[float], f: tuple[float, float, float]) -> list[float]:
        p, half = self.p, self.half
        _, theta, y, vx, omega, vy = s
        v1, v2 = vx + half * omega, vx - half * omega
        c1 = coulomb_friction(p.c_c1, v1, smooth_band=SIGN_BAND_M_S)
        c2 = coulomb_friction(p.c_c2, v2, smooth_band=SIGN_BAND_M_S)
        ay = (f[2] - p.c_y * vy - coulomb_friction(p.c_cy, vy, smooth_band=SIGN_BAND_M_S)) / p.m_h
        fx = f[0] + f[1] - (c1 + c2) - (p.c_g1 + p.c_g2) * vx - (p.c_g1 - p.c_g2) * half * omega
        ft = ((f[0] - f[1]) - (c1 - c2)) * half + p.m_h * p.d * ay
        ft -= (p.c_g1 - p.c_g2) * half * vx + (p.c_b1 + p.c_b2 + (p.c_g1 + p.c_g2)
                                                * half * half) * omega
        ft -= (p.k_b1 + p.k_b2) * theta
        m11, coupling, inertia = p.total_mass, m12(p, y), m22(p, y)
        det = m11 * inertia - coupling * coupling
        ax = (inertia * fx - coupling * ft) / det
        alpha = (m11 * ft - coupling * fx) / det
        return [vx, omega, vy, ax, alpha, ay]


def _rk4(dynamics: _Dynamics, s: list[float], f: tuple[float, float, float], h: float
         ) -> list[float]:
    k1 = dynamics(s, f)
    k2 = dynamics([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)], f)
    k3 = dynamics([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)], f)
    k4 = dynamics([a + h * b for a, b in zip(s, k3, strict=True)], f)
    return [a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e)
            for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]


def simulate_simplified(params: GantryParameters, controller: Controller,
                        reference: Reference) -> SimplifiedRun:
    """Runs ``controller`` on the simplified model of ``params`` along ``reference``.

    The model starts at rest at the first set-point, like the twin.
    """
    dynamics = _Dynamics(params)
    half, dt = params.L_b / 2.0, reference.period
    x1, x2, y = (float(v) for v in reference.position[0])
    state = [0.5 * (x1 + x2), math.asin((x1 - x2) / params.L_b), y, 0.0, 0.0, 0.0]
    n = len(reference.time)
    out = np.zeros((n, 10))
    controller.reset()
    for k, row in enumerate(reference.rows()):
        x, theta, y, vx, omega, vy = state
        offset, rate = half * math.sin(theta), half * math.cos(theta) * omega
        meas = [x + offset, x - offset, y, vx + rate, vx - rate, vy]
        force = controller.update(row, meas)
        out[k] = [*meas, *force, theta]
        state = _rk4(dynamics, state, force, dt)
    return SimplifiedRun(reference, out[:, :3], out[:, 3:6], out[:, 6:9], out[:, 9])
