"""The linearised gantry (eqs. 11-17 with the full mass matrix) as python-control systems.

Coordinates q = (X, Θ, Y) and generalised forces Q = (F_X, F_Θ, F_Y) =
(F1 + F2, (F1 - F2) L_b/2, F_y), the measurement channels of ``twin.frf``:
M(Y) q̈ + C q̇ + K q = Q with M from :func:`mass_matrix`, C the viscous
friction of the axes and hinges mapped through X1 = X + (L_b/2) Θ,
X2 = X - (L_b/2) Θ, and K the hinges' stiffness on Θ. Coulomb friction is
not linear and is left out (the FRF measurement keeps the axes sliding).
"""

from __future__ import annotations

import control
import numpy as np

from .analytic import mass_matrix
from .parameters import GantryParameters

__all__ = ["CHANNEL_NAMES", "damping_matrix", "plant", "stiffness_matrix"]

CHANNEL_NAMES = ("X", "yaw", "Y")


def damping_matrix(p: GantryParameters) -> np.ndarray:
    """3x3 viscous damping in (X, Θ, Y): c_g1, c_g2 on the carriages, c_b on Θ, c_y on Y."""
    half = p.L_b / 2.0
    c_x = p.c_g1 + p.c_g2
    c_x_theta = (p.c_g1 - p.c_g2) * half
    c_theta = (p.c_g1 + p.c_g2) * half**2 + p.c_b1 + p.c_b2
    return np.array([[c_x, c_x_theta, 0.0], [c_x_theta, c_theta, 0.0], [0.0, 0.0, p.c_y]])


def stiffness_matrix(p: GantryParameters) -> np.ndarray:
    """3x3 stiffness in (X, Θ, Y): the flexible hinges k_b1 + k_b2 on Θ only, N m/rad."""
    return np.diag([0.0, p.k_b1 + p.k_b2, 0.0])


def plant(p: GantryParameters, y: float, *, y_locked: bool = False) -> control.StateSpace:
    """Q -> q of the linearised gantry with the payload at ``y`` (m), continuous time.

    With ``y_locked`` the payload is held on the cross-arm (static friction, as
    while X and yaw are measured): the system has the inputs and outputs X and
    yaw only, and its yaw mode is sqrt((k_b1 + k_b2)/J(Y)) with eq. (33)'s J.
    """
    keep = [0, 1] if y_locked else [0, 1, 2]
    mass = mass_matrix(p, y)[np.ix_(keep, keep)]
    damping = damping_matrix(p)[np.ix_(keep, keep)]
    stiffness = stiffness_matrix(p)[np.ix_(keep, keep)]
    n = len(keep)
    inverse = np.linalg.inv(mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ stiffness, -inverse @ damping]])
    b = np.vstack([np.zeros((n, n)), inverse])
    c = np.hstack([np.eye(n), np.zeros((n, n))])
    names = [CHANNEL_NAMES[i] for i in keep]
    return control.ss(a, b, c, np.zeros((n, n)), inputs=[f"F_{name}" for name in names],
                      outputs=names, name="gantry")
