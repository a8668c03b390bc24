"""Identified against true, with each value's uncertainty beside it."""

from __future__ import annotations

import math
from typing import Any

from gantry_twin.models import GantryParameters
from gantry_twin.models.laws import m22

from .bias import eq21_errors, interval_spread
from .campaign import SPLITS, Campaign
from .fit import Estimate

__all__ = ["SUM_LABELS", "comparison", "estimate_row", "true_values"]

SUM_LABELS = {"k_b": "k_b1 + k_b2", "c_b": "c_b1 + c_b2", "M": "M (total mass)",
              "m_1-m_2": "m_1 - m_2", "J_theta": "J_Θ (eq. 20)"}
"""What the experiments measure directly, beside the Table I symbols."""


def true_values(p: GantryParameters) -> dict[str, float]:
    """Every symbol the campaign reports, Table I's and the measured sums, of ``p``."""
    return {**{key: float(getattr(p, key)) for key in GantryParameters.symbols()},
            "k_b": p.k_b1 + p.k_b2, "c_b": p.c_b1 + p.c_b2, "M": p.total_mass,
            "m_1-m_2": p.m_1 - p.m_2,
            "J_theta": m22(p, 0.0)}  # eq. (20): M22 at Y = 0


def estimate_row(estimate: Estimate) -> dict[str, Any]:
    """``{"identified", "std_error", "dof", "bias_bound", "interval_95": [lo, hi], "source",
    "bias_from", "bias_correction"}``: what the campaign says of one value (the method's
    bias measured on the exact twin, already taken off ``identified``; ``dof`` the standard
    error's degrees of freedom, None when exact)."""
    lo, hi = estimate.interval_95
    return {"identified": estimate.value, "std_error": estimate.std_error,
            "dof": None if math.isinf(estimate.dof) else estimate.dof,
            "bias_bound": estimate.bias_bound, "interval_95": [lo, hi],
            "source": estimate.source, "bias_from": dict(estimate.bias_from),
            "bias_correction": estimate.correction}


def _row(true: float, estimate: Estimate) -> dict[str, Any]:
    row = {"true": true, **estimate_row(estimate),
           "rel_error": None if true == 0.0 else estimate.value / true - 1.0,
           "z": None if estimate.std_error == 0.0
           else (estimate.value - true) / estimate.std_error}
    lo, hi = row["interval_95"]
    row["covered"] = bool(lo <= true <= hi)
    return row


def comparison(campaign: Campaign, truth: GantryParameters) -> dict[str, Any]:
    """Identified against true: ``{"parameters": {symbol: row}, "measured": {sum: row}}``.

    A row is :func:`estimate_row` with ``"true"``, ``"rel_error"``, ``"z"`` (error over
    standard error) and ``"covered"`` (the truth inside the interval). Parameters the
    experiments cannot separate carry ``"identifiable": false``; the eq. (21) parameters
    carry ``"eq21_error"``, the relative error eq. (21) alone gives them from the true
    bodies, and J_b, J_h ``"eq21_allowance"``: its size plus the cross-term, the rest of
    the interval's half-width relative to the true value (what the masses' own
    uncertainty adds to what eq. (21) multiplies).
    """
    truth_values = true_values(truth)
    eq21 = eq21_errors(truth)
    parameters = {}
    for key in GantryParameters.symbols():
        estimate = campaign.estimates[key]
        entry = _row(truth_values[key], estimate)
        if key in SPLITS:
            entry["identifiable"] = False
        if key in eq21:
            entry["eq21_error"] = eq21[key]
        if key in ("J_b", "J_h"):
            other = sum(v for part, v in estimate.bias_from.items() if part != "eq21")
            entry["eq21_allowance"] = abs(eq21[key]) + interval_spread(
                other, estimate.std_error, estimate.dof) / abs(truth_values[key])
        parameters[key] = entry
    measured = {SUM_LABELS[key]: _row(truth_values[key], campaign.estimates[key])
                for key in SUM_LABELS}
    return {"parameters": parameters, "measured": measured,
            "wall_time_s": campaign.wall_time_s}
