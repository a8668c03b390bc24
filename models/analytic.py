"""Closed-form results of the paper's lumped model, for tests and controllers.

Conventions and corrected signs are those of ``docs/conventions.md``:
coordinates q = (X, Θ, Y), generalised forces Q = (F1 + F2, (F1 - F2) L_b/2, F_y).
Pure numpy: nothing here imports MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .compiled import compiled
from .laws import coulomb_friction, m12, m22
from .parameters import GantryParameters

__all__ = [
    "ModalModel",
    "actuator_to_generalised",
    "bearing_m23",
    "coulomb_viscous_force",
    "mass_matrix",
    "modal_inertia",
    "modal_phi12",
    "phi12",
    "yaw_modal_inertia",
    "yaw_natural_frequency",
]


def mass_matrix(p: GantryParameters, y: float) -> np.ndarray:
    """3x3 inertia matrix in (X, Θ, Y) at Θ = 0: eq. (12) (M12, M22 of ``laws``) plus
    M23 = -m_h d.

    Args:
      p: parameter set.
      y: payload position Y along the cross-arm, m.

    Returns:
      M in kg, kg m and kg m^2 entries, symmetric.
    """
    coupling = m12(p, y)
    m23 = -p.m_h * p.d
    return np.array(
        [
            [p.total_mass, coupling, 0.0],
            [coupling, m22(p, y), m23],
            [0.0, m23, p.m_h],
        ]
    )


def actuator_to_generalised(p: GantryParameters, theta: float = 0.0) -> np.ndarray:
    """3x3 matrix B with Q = B (F1, F2, F_y): eq. (6) at yaw ``theta`` (rad), friction aside."""
    half = p.L_b / 2.0 * math.cos(theta)
    return np.array([[1.0, 1.0, 0.0], [half, -half, 0.0], [0.0, 0.0, 1.0]])


def bearing_m23(p: GantryParameters, theta: float) -> float:
    """M23 of the twin's arm at yaw ``theta``: -m_h d - m_h (L_b/4) sin 2Θ, kg m.

    The twin's cross-arm pivots on carriage 1 and slides across the rails at
    carriage 2 (a fixed and a floating bearing), so its centre moves by
    -(L_b/2)(1 - cos Θ) across the rails as it yaws; eq. (3)'s arm keeps its
    centre on the axis and has M23 = -m_h d at every Θ. The difference is
    first order in Θ: 3.6 % of M23 at 10 mrad on Table I.
    """
    return -p.m_h * p.d - p.m_h * p.L_b / 4.0 * math.sin(2.0 * theta)


@dataclasses.dataclass(frozen=True)
class ModalModel:
    """The payload-dependent modal quantities of eqs. (28)-(29) and (33), as plain floats.

    Controllers evaluate these every tick, so the constants are computed once:
    M12(Y) = M12(0) - m_h Y and M22(Y) = M22(0) + m_h Y² (eq. 12, ``laws.m12``, ``laws.m22``).

    Attributes:
      total_mass: M = m_1 + m_2 + m_b + m_h, kg.
      unbalance: M12 at Y = 0, (m_1 - m_2) L_b / 2, kg m.
      payload_mass: m_h, kg.
      inertia_fixed: J_b + J_h + (m_1 + m_2) L_b²/4 + m_h d², kg m² (M22 less m_h Y²).
    """

    total_mass: float
    unbalance: float
    payload_mass: float
    inertia_fixed: float

    @classmethod
    def of(cls, p: GantryParameters) -> ModalModel:
        """The modal model of the parameter set ``p``."""
        return cls(total_mass=p.total_mass, unbalance=m12(p, 0.0), payload_mass=p.m_h,
                   inertia_fixed=m22(p, 0.0))

    def phi12(self, y: float) -> float:
        """φ12 = -M12/M11 = [m_h Y - (m_1 - m_2) L_b/2] / M (eq. 29 corrected), m."""
        return modal_phi12(self.total_mass, self.unbalance, self.payload_mass, y)

    def inertia(self, y: float) -> float:
        """Rotary inertia about the centre of mass, M22 - M12²/M11 (eq. 33), kg m²."""
        return modal_inertia(self.total_mass, self.unbalance, self.payload_mass,
                             self.inertia_fixed, y)

    def coefficients(self) -> tuple[float, float, float, float]:
        """(total_mass, unbalance, payload_mass, inertia_fixed): the arguments of
        :func:`modal_phi12` and :func:`modal_inertia`."""
        return self.total_mass, self.unbalance, self.payload_mass, self.inertia_fixed


@compiled
def modal_phi12(total_mass: float, unbalance: float, payload_mass: float, y: float) -> float:
    """φ12 of :class:`ModalModel` from its attributes (compiled: the controllers' law), m."""
    return (payload_mass * y - unbalance) / total_mass


@compiled
def modal_inertia(total_mass: float, unbalance: float, payload_mass: float,
                  inertia_fixed: float, y: float) -> float:
    """The rotary inertia of :class:`ModalModel` from its attributes (compiled), kg m²."""
    phi = modal_phi12(total_mass, unbalance, payload_mass, y)
    return inertia_fixed + payload_mass * y * y - total_mass * phi * phi


def phi12(p: GantryParameters, y: float) -> float:
    """Modal coupling φ12 = -M12/M11 of eq. (29), corrected (m_b + m_h, L_b), m."""
    return ModalModel.of(p).phi12(y)


def yaw_modal_inertia(p: GantryParameters, y: float) -> float:
    """Rotary inertia about the centre of mass, M22 - M12²/M11 (eq. 33), kg m^2."""
    return ModalModel.of(p).inertia(y)


def yaw_natural_frequency(p: GantryParameters, y: float) -> float:
    """Undamped yaw natural frequency ω2 of eq. (28), rad/s."""
    return math.sqrt((p.k_b1 + p.k_b2) / yaw_modal_inertia(p, y))


def coulomb_viscous_force(coulomb: float, viscous: float, velocity: float) -> float:
    """Friction force c_c sign(v) + c_g v that an axis must overcome, N."""
    return coulomb_friction(coulomb, velocity) + viscous * velocity
