"""The model's physical laws, each written once: the machine, the controllers' feedforward
and the estimators all evaluate these.

- Coulomb's law c_c sign(v) (eq. 6) with its sign convention and, as explicit
  parameters, the regularisations callers need: a dead band (an estimator's
  "not sliding" band) or a smooth band (tanh, for an explicit integrator);
- the detent (cogging) force of a PMLSM and the friction's ripple along the stroke;
- LuGre friction's laws (its parameters are :class:`gantry_twin.models.phenomena.LuGre`);
- the mass matrix's M12 and M22 (eq. 12).

Every law takes floats or numpy arrays; a law the twin evaluates at every stage has its
float form compiled (``models.compiled``), for Python and the native loop alike. A float
in gives a float out computed with libm's functions (``math``'s, and numba's), exactly as
the scalar callers always have; an array is computed with numpy (``np.sin`` on a scalar
may differ from ``math.sin`` in the last bit, and in the twin 1e-16 m can flip an encoder
count, so the two paths are kept apart).
Pure numpy: nothing here imports MuJoCo.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from .compiled import compiled

if TYPE_CHECKING:
    from .parameters import GantryParameters

__all__ = ["coulomb_force", "coulomb_friction", "coulomb_sign", "detent_first", "detent_force",
           "friction_ripple", "lugre_advance", "lugre_advance1", "lugre_force", "lugre_force1",
           "lugre_level", "lugre_level1", "lugre_rate", "lugre_rate1", "m12", "m22", "ripple"]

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
    if amplitude2 is None and not isinstance(q, np.ndarray):
        return detent_first(q, pitch, amplitude, phase)  # type: ignore[return-value]
    angle = _TWO_PI * q / pitch
    force = amplitude * _sin(angle + phase)
    if amplitude2 is not None:
        force = force + amplitude2 * _sin(2.0 * angle + phase2)
    return force


@compiled
def detent_first(q: float, pitch: float, amplitude: float, phase: float) -> float:
    """The detent force's first harmonic A1 sin(2π q/pitch + φ1) of one position (the
    twin's, at every integrator stage), N: :func:`detent_force`'s float law, compiled."""
    return amplitude * math.sin(_TWO_PI * q / pitch + phase)


def friction_ripple(q: Value, amplitude: float, wavelength: float, phase: float) -> Value:
    """c(q)/c = 1 + amplitude sin(2π q/wavelength + phase): friction along the stroke, 1.

    Args:
      q: axis position, m. amplitude: relative variation, 1.
      wavelength: spatial period, m. phase: at q = 0, rad.
    """
    if not isinstance(q, np.ndarray):
        return ripple(q, amplitude, wavelength, phase)  # type: ignore[return-value]
    return 1.0 + amplitude * _sin(_TWO_PI * q / wavelength + phase)


@compiled
def ripple(q: float, amplitude: float, wavelength: float, phase: float) -> float:
    """:func:`friction_ripple` of one position, 1, compiled."""
    return 1.0 + amplitude * math.sin(_TWO_PI * q / wavelength + phase)


def lugre_level(coulomb: Value, v: Value, static_ratio: float, stribeck_velocity: float
                ) -> Value:
    """LuGre's Stribeck curve g(v) = c_c (1 + (F_s/c_c - 1) exp(-(v/v_s)^2)) at velocity
    ``v`` (m/s) for the Coulomb force ``coulomb`` (N), N."""
    if isinstance(v, np.ndarray) or isinstance(coulomb, np.ndarray):
        return coulomb * (1.0 + (static_ratio - 1.0) * np.exp(-(v / stribeck_velocity) ** 2))
    return lugre_level1(coulomb, v, static_ratio, stribeck_velocity)  # type: ignore[return-value]


def lugre_advance(z: Value, dq: Value, g: Value, sigma0: float) -> Value:
    """The bristle deflection (m) after a displacement ``dq`` (m) from ``z`` at level ``g``
    (N) and bristle stiffness ``sigma0`` (N/m), exact for g held: dz/dq = 1 - sigma0
    sign(dq) z / g integrated, z_inf + (z - z_inf) exp(-sigma0 |dq| / g) with
    z_inf = sign(dq) g / sigma0."""
    if not any(isinstance(x, np.ndarray) for x in (z, dq, g)):
        return lugre_advance1(z, dq, g, sigma0)  # type: ignore[return-value]
    steady = np.copysign(g / sigma0, dq)
    return np.where(dq == 0.0, z, steady + (z - steady) * np.exp(-sigma0 * abs(dq) / g))


def lugre_rate(z: Value, v: Value, g: Value, sigma0: float) -> Value:
    """dz/dt = v - sigma0 |v| z / g at deflection ``z`` (m), velocity ``v`` (m/s), level
    ``g`` (N), m/s."""
    if not any(isinstance(x, np.ndarray) for x in (z, v, g)):
        return lugre_rate1(z, v, g, sigma0)  # type: ignore[return-value]
    return v - sigma0 * abs(v) * z / g


def lugre_force(z: Value, rate: Value, sigma0: float, sigma1: float) -> Value:
    """LuGre's friction force sigma0 z + sigma1 dz/dt in the direction of motion, N."""
    if not isinstance(z, np.ndarray) and not isinstance(rate, np.ndarray):
        return lugre_force1(z, rate, sigma0, sigma1)  # type: ignore[return-value]
    return sigma0 * z + sigma1 * rate


@compiled
def lugre_level1(coulomb: float, v: float, static_ratio: float, stribeck_velocity: float
                 ) -> float:
    """:func:`lugre_level` of floats, compiled."""
    # The square as a product, as numpy's array power computes it: libm's pow(x, 2), which
    # CPython's ``x ** 2`` calls, misses x * x by one bit for about 1 x in 1000, and numba
    # squares by multiplying.
    ratio = v / stribeck_velocity
    return coulomb * (1.0 + (static_ratio - 1.0) * math.exp(-(ratio * ratio)))


@compiled
def lugre_advance1(z: float, dq: float, g: float, sigma0: float) -> float:
    """:func:`lugre_advance` of floats, compiled."""
    if dq == 0.0:
        return z
    steady = math.copysign(g / sigma0, dq)
    return steady + (z - steady) * math.exp(-sigma0 * abs(dq) / g)


@compiled
def lugre_rate1(z: float, v: float, g: float, sigma0: float) -> float:
    """:func:`lugre_rate` of floats, compiled."""
    return v - sigma0 * abs(v) * z / g


@compiled
def lugre_force1(z: float, rate: float, sigma0: float, sigma1: float) -> float:
    """:func:`lugre_force` of floats, compiled."""
    return sigma0 * z + sigma1 * rate


def m12(p: GantryParameters, y: Value) -> Value:
    """M12 = (m_1 - m_2) L_b/2 - m_h Y of eq. (12), kg m, at payload position ``y`` (m)."""
    return (p.m_1 - p.m_2) * p.L_b / 2.0 - p.m_h * y


def m22(p: GantryParameters, y: Value) -> Value:
    """M22 = J_b + J_h + (m_1 + m_2) L_b²/4 + m_h (d² + Y²) of eq. (12), kg m², at ``y`` (m).

    At Y = 0 it is eq. (20)'s total rotary inertia J_Θ.
    """
    return p.J_b + p.J_h + (p.m_1 + p.m_2) * p.L_b**2 / 4.0 + p.m_h * (p.d**2 + y**2)
