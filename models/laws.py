"""The model's physical laws, each written once: the machine, the controllers' feedforward
and the estimators all evaluate these.

- Coulomb's law c_c sign(v) (eq. 6) with its sign convention and, as explicit
  parameters, the regularisations callers need: a dead band (an estimator's
  "not sliding" band) or a smooth band (tanh, for an explicit integrator);
- the detent (cogging) force of a PMLSM and the friction's ripple along the stroke;
- the mass matrix's M12 and M22 (eq. 12).

LuGre friction is :class:`gantry_twin.models.phenomena.LuGre`, its parameters and its law.

Every law takes floats or numpy arrays. A float in gives a float out computed with
``math`` exactly as the scalar callers always have; an array is computed with numpy
(``np.sin`` on a scalar may differ from ``math.sin`` in the last bit, and in the twin
1e-16 m can flip an encoder count, so the two paths are kept apart).
Pure numpy: nothing here imports MuJoCo.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from .compiled import compiled

if TYPE_CHECKING:
    from .parameters import GantryParameters

__all__ = ["coulomb_force", "coulomb_friction", "coulomb_sign", "detent_force", "friction_ripple",
           "m12", "m22"]

Value = TypeVar("Value", float, np.ndarray)
"""A float or an array of them; a law returns the same kind."""

_TWO_PI = 2.0 * math.pi


def _sin(x: Value) -> Value:
    return np.sin(x) if isinstance(x, np.ndarray) else math.sin(x)  # type: ignore[return-value]


def coulomb_sign(velocity: Value, dead_band: float = 0.0, smooth_band: float = 0.0) -> Value:
    """sign(v) of Coulomb's law: +1 sliding forward, -1 backward, 0 at rest.

    Args:
      velocity: v, m/s.
      dead_band: |v| below this counts as at rest (0), m/s; 0 for the bare sign.
      smooth_band: when > 0, tanh(v / smooth_band) replaces sign(v) (a smooth right-hand
        side for an explicit integrator), m/s; the dead band is then unused.

    Returns:
      the sign, 1 (a float NaN reads as at rest, 0).
    """
    if isinstance(velocity, np.ndarray):
        if smooth_band > 0.0:
            return np.tanh(velocity / smooth_band)
        return np.where(np.abs(velocity) < dead_band, 0.0, np.sign(velocity))
    if smooth_band > 0.0:
        return math.tanh(velocity / smooth_band)
    if abs(velocity) < dead_band:
        return 0.0
    return 1.0 if velocity > 0.0 else (-1.0 if velocity < 0.0 else 0.0)


@compiled
def coulomb_force(force: float, velocity: float) -> float:
    """c_c sign(v) of one velocity with the bare sign (0 at rest and for a NaN), N: the
    controllers' per-tick law, compiled (``models.compiled``)."""
    return force if velocity > 0.0 else (-force if velocity < 0.0 else 0.0)


def coulomb_friction(force: float, velocity: Value, dead_band: float = 0.0,
                     smooth_band: float = 0.0) -> Value:
    """Coulomb friction ``force`` c_c (N) signed by the motion: c_c sign(v), N.

    The direction is the motion's (the force that opposes it is the negative);
    ``dead_band`` and ``smooth_band`` as in :func:`coulomb_sign`.
    """
    if dead_band == 0.0 and smooth_band == 0.0 and not isinstance(velocity, np.ndarray):
        return coulomb_force(force, velocity)  # type: ignore[return-value]
    sign = coulomb_sign(velocity, dead_band, smooth_band)
    if isinstance(sign, np.ndarray) or smooth_band > 0.0:
        return force * sign
    return force if sign > 0.0 else (-force if sign < 0.0 else 0.0)  # type: ignore[return-value]


def detent_force(q: Value, pitch: float, amplitude: float, phase: float,
                 amplitude2: float | None = None, phase2: float = 0.0) -> Value:
    """Detent force A1 sin(2π q/pitch + φ1) [+ A2 sin(4π q/pitch + φ2)], N.

    Args:
      q: axis position, m. pitch: spatial period (the magnet pole pitch), m.
      amplitude, phase: first harmonic, N and rad.
      amplitude2, phase2: second harmonic, N and rad; None: the first alone.
    """
    angle = _TWO_PI * q / pitch
    force = amplitude * _sin(angle + phase)
    if amplitude2 is not None:
        force = force + amplitude2 * _sin(2.0 * angle + phase2)
    return force


def friction_ripple(q: Value, amplitude: float, wavelength: float, phase: float) -> Value:
    """c(q)/c = 1 + amplitude sin(2π q/wavelength + phase): friction along the stroke, 1.

    Args:
      q: axis position, m. amplitude: relative variation, 1.
      wavelength: spatial period, m. phase: at q = 0, rad.
    """
    return 1.0 + amplitude * _sin(_TWO_PI * q / wavelength + phase)


def m12(p: GantryParameters, y: Value) -> Value:
    """M12 = (m_1 - m_2) L_b/2 - m_h Y of eq. (12), kg m, at payload position ``y`` (m)."""
    return (p.m_1 - p.m_2) * p.L_b / 2.0 - p.m_h * y


def m22(p: GantryParameters, y: Value) -> Value:
    """M22 = J_b + J_h + (m_1 + m_2) L_b²/4 + m_h (d² + Y²) of eq. (12), kg m², at ``y`` (m).

    At Y = 0 it is eq. (20)'s total rotary inertia J_Θ.
    """
    return p.J_b + p.J_h + (p.m_1 + p.m_2) * p.L_b**2 / 4.0 + p.m_h * (p.d**2 + y**2)
