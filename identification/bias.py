"""Bias bounds: what the procedure cannot resolve even without noise, per parameter.

Two parts, each stated with where it comes from:

- **method**: the simplified model's neglected terms (Coriolis and yaw-payload
  coupling, the base and force loops as far as the twin has them), finite
  windows and the estimators' own choices. The campaign measures it by running
  itself once more on an exact twin (noise-free encoders, the drives' stated
  settings) built from the identified parameters: b₁ = θ̂(θ̂) - θ̂ is its bias at
  the identified point, and θ̂ - b₁ is reported (the parametric bootstrap's bias
  correction). What is left is b(θ) - b(θ̂), the bias's change between the true
  and the identified point. A third pass, on an exact twin of θ̂ - b₁, measures
  the change over that displacement, b₂ - b₁ with b₂ = θ̂(θ̂ - b₁) - (θ̂ - b₁): to
  first order it is the residual itself (θ̂ - θ ≈ b₁ when the bias dominates; where
  the noise dominates the residual is ∂b/∂θ times the noise, second order against
  it). The bound is :data:`METHOD_FACTOR` |b₂ - b₁| plus :data:`RESOLUTION` of the
  value, below which the exact twin's result is not smooth in its parameters. Realism
  the user cannot state (a base mode, pre-sliding, a detent left in the data) is not
  in it.
- **eq. (21)**: the bar inertias J = m L²/12 the procedure must assume. With the
  true J_b = m_b L_b²/12 + ΔJ_b and J_h = m_h L_h²/12 + ΔJ_h, eq. (20) read with
  ΔJ = 0 gives m̂_b = m_b - 6 (ΔJ_b + ΔJ_h)/L_b², hence m̂_1, m̂_2 off by
  +3 (ΔJ_b + ΔJ_h)/L_b², Ĵ_b off by -(1.5 ΔJ_b + 0.5 ΔJ_h) and Ĵ_h by -ΔJ_h.
  |ΔJ| is bounded by the bench's bar tolerance times the bar inertia of the
  mass at the top of its interval (the cross-term of the mass's own error).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from gantry_twin.models import GantryParameters

from .fit import quantile_95

__all__ = ["EQ21_WEIGHTS", "METHOD_FACTOR", "RESOLUTION", "eq21_bounds", "eq21_errors"]

METHOD_FACTOR = 2.0
"""The method-bias bound over the bias's change measured between the identified and the
corrected parameters (twice: the displacement to the truth is of that size, not exactly it)."""

RESOLUTION = 1e-6
"""Relative size below which the campaign's result on an exact twin is not a smooth function
of the parameters (window edges fall on the tick grid, encoders count): there the measured
change of the bias says nothing. On the exact twins of Table I and of the untuned machine the
largest residual beyond twice the measured change was 5e-8 (k_b1 + k_b2)."""

EQ21_WEIGHTS: dict[str, tuple[str, float, float]] = {
    "m_b": ("per_length", -6.0, -6.0),
    "m_1": ("per_length", 3.0, 3.0),
    "m_2": ("per_length", 3.0, 3.0),
    "J_b": ("inertia", -1.5, -0.5),
    "J_h": ("inertia", 0.0, -1.0),
}
"""Error of each eq. (21) parameter per ΔJ_b and per ΔJ_h (times 1/L_b² for the masses)."""


def _weights(key: str, rail_spacing: float) -> tuple[float, float]:
    kind, wb, wh = EQ21_WEIGHTS[key]
    scale = 1.0 / rail_spacing**2 if kind == "per_length" else 1.0
    return wb * scale, wh * scale


def eq21_bounds(values: Mapping[str, float], spread: Mapping[str, float],
                tolerance: tuple[float, float], rail_spacing: float, payload_length: float
                ) -> dict[str, float]:
    """Bias bound from the bar assumption of each eq. (21) parameter.

    Args:
      values: identified m_b and m_h, kg. spread: their other bias bounds plus the
        95 % quantile's standard errors, kg (the cross-term). tolerance: |J/(m L²/12) - 1| allowed
        for J_b and J_h. rail_spacing, payload_length: L_b and L_h, m.
    """
    dj_b = tolerance[0] * (values["m_b"] + spread["m_b"]) * rail_spacing**2 / 12.0
    dj_h = tolerance[1] * (values["m_h"] + spread["m_h"]) * payload_length**2 / 12.0
    out = {}
    for key in EQ21_WEIGHTS:
        wb, wh = _weights(key, rail_spacing)
        out[key] = abs(wb) * dj_b + abs(wh) * dj_h
    return out


def eq21_errors(truth: GantryParameters) -> dict[str, float]:
    """The signed error, relative, that eq. (21) alone gives each of its parameters on a
    machine whose every measured quantity is perfect."""
    dj_b = truth.J_b - truth.m_b * truth.L_b**2 / 12.0
    dj_h = truth.J_h - truth.m_h * truth.L_h**2 / 12.0
    out = {}
    for key in EQ21_WEIGHTS:
        wb, wh = _weights(key, truth.L_b)
        out[key] = (wb * dj_b + wh * dj_h) / getattr(truth, key)
    return out


def interval_spread(bias: float, std_error: float, dof: float = math.inf) -> float:
    """Half-width of a 95 % interval with ``bias`` and ``std_error`` of ``dof`` degrees of
    freedom."""
    return bias + quantile_95(dof) * std_error
