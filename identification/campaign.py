"""The identification campaign: the seven experiments in dependency order, then eq. (21).

Execution order differs from the paper's numbering where an experiment needs
another's result: frictions first (1, 3), then the spring (5), the flexure
damping (6), the rotary inertia (7), the masses (4) and the payload (2).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

from gantry_twin.models import GantryParameters
from gantry_twin.twin import interrupt

from . import experiments as exp
from .experiments import Bench, ExperimentResult
from .fit import Estimate, propagate

__all__ = ["EXPERIMENTS", "Campaign", "run_campaign"]

EXPERIMENTS: tuple[Callable[[Bench, exp.Known], ExperimentResult], ...] = (
    exp.y_constant_velocity,
    exp.x_constant_velocity,
    exp.yaw_fixed_angles,
    exp.yaw_constant_rate,
    exp.yaw_constant_acceleration,
    exp.x_constant_acceleration,
    exp.y_constant_acceleration,
)
"""The seven experiments in the order they run."""

EQ21 = "eq. (21) from 4, 7, 2"
SPLIT = "half the sum"
GEOMETRY = "geometry (given)"


@dataclasses.dataclass(frozen=True)
class Campaign:
    """What the campaign found.

    Attributes:
      experiments: raw recordings, fits and estimates of each experiment.
      estimates: every Table I symbol (and the sums k_b, c_b, J_theta, M) with
        standard errors and source.
      identified: the identified parameter set (loadable like any other).
      wall_time_s: wall-clock time of the campaign, s.
    """

    experiments: tuple[ExperimentResult, ...]
    estimates: dict[str, Estimate]
    identified: GantryParameters
    wall_time_s: float


def _bar_inertias(known: dict[str, Estimate], bench: Bench) -> dict[str, Estimate]:
    """m_b, m_1, m_2, J_b, J_h from M, m_1 - m_2, J_Θ, m_h, d with J = m L²/12 (eq. 21)."""
    L, L_h = bench.rail_spacing, bench.payload_length
    inputs = [known[k] for k in ("M", "m_1-m_2", "J_theta", "m_h", "d")]

    def m_b(total: float, diff: float, j_theta: float, m_h: float, d: float) -> float:
        # J_Θ = m_b L²/12 + m_h L_h²/12 + (M - m_b - m_h) L²/4 + m_h d², solved for m_b.
        return ((total - m_h) * L**2 / 4 + m_h * d**2 + m_h * L_h**2 / 12 - j_theta) / (L**2 / 6)

    def m_1(*args: float) -> float:
        return (args[0] - m_b(*args) - args[3] + args[1]) / 2.0

    def m_2(*args: float) -> float:
        return (args[0] - m_b(*args) - args[3] - args[1]) / 2.0

    out = {
        "m_b": propagate(m_b, inputs, EQ21),
        "m_1": propagate(m_1, inputs, EQ21),
        "m_2": propagate(m_2, inputs, EQ21),
        "J_h": propagate(lambda m_h: m_h * L_h**2 / 12, [known["m_h"]], EQ21),
    }
    out["J_b"] = propagate(lambda m: m * L**2 / 12, [out["m_b"]], EQ21)
    return out


def _split(total: Estimate) -> Estimate:
    return Estimate(total.value / 2.0, total.std_error / 2.0, f"{SPLIT} ({total.source})")


def run_campaign(bench: Bench, progress: Callable[[str], None] | None = None) -> Campaign:
    """Runs the seven experiments on ``bench`` and derives every Table I parameter.

    Args:
      bench: the machine and what its user knows.
      progress: called with each experiment's name when it is done.
    """
    start = time.perf_counter()
    known: dict[str, Estimate] = {}
    results = []
    for experiment in EXPERIMENTS:
        try:
            result = experiment(bench, known)
        except (Exception, interrupt.Stopped):  # Stopped: the signal's deadline, in a fit
            if interrupt.received() is None:
                raise
            result = None  # its run was cut short: the fit's failure is the signal's
        signum = interrupt.received()
        if signum is not None:  # keep what is finished, not the experiment cut short
            raise interrupt.Interrupted(signum, (tuple(results), dict(known)))
        assert result is not None
        known.update(result.estimates)
        results.append(result)
        if progress is not None:
            progress(result.name)
    known.update(_bar_inertias(known, bench))
    known["k_b1"] = known["k_b2"] = _split(known["k_b"])
    known["c_b1"] = known["c_b2"] = _split(known["c_b"])
    known["L_b"] = Estimate(bench.rail_spacing, 0.0, GEOMETRY)
    known["L_h"] = Estimate(bench.payload_length, 0.0, GEOMETRY)
    identified = GantryParameters(**{key: known[key].value for key in GantryParameters.symbols()})
    return Campaign(tuple(results), known, identified, time.perf_counter() - start)


def _true_sums(p: GantryParameters) -> dict[str, float]:
    return {"k_b": p.k_b1 + p.k_b2, "c_b": p.c_b1 + p.c_b2, "M": p.total_mass,
            "m_1-m_2": p.m_1 - p.m_2,
            "J_theta": p.J_b + p.J_h + (p.m_1 + p.m_2) * p.L_b**2 / 4 + p.m_h * p.d**2}


SUM_LABELS = {"k_b": "k_b1 + k_b2", "c_b": "c_b1 + c_b2", "M": "M (total mass)",
              "m_1-m_2": "m_1 - m_2", "J_theta": "J_Θ (eq. 20)"}
"""What the experiments measure directly, beside the Table I symbols."""


def eq21_allowance(p: GantryParameters) -> dict[str, float]:
    """How far J_b and J_h of ``p`` are from the bar inertias eq. (21) assumes (relative)."""
    return {"J_b": abs(p.m_b * p.L_b**2 / 12 / p.J_b - 1.0),
            "J_h": abs(p.m_h * p.L_h**2 / 12 / p.J_h - 1.0)}


def comparison(campaign: Campaign, truth: GantryParameters) -> dict[str, Any]:
    """Identified against true: ``{"parameters": {symbol: row}, "measured": {sum: row}}``.

    A row is ``{"true", "identified", "rel_error", "std_error", "source"}``;
    parameters the experiments cannot separate carry ``"identifiable": false``,
    J_b and J_h carry ``"eq21_allowance"``, the error eq. (21) alone implies.
    """
    def row(true: float, estimate: Estimate) -> dict[str, Any]:
        rel = None if true == 0.0 else estimate.value / true - 1.0
        return {"true": true, "identified": estimate.value, "rel_error": rel,
                "std_error": estimate.std_error, "source": estimate.source}

    parameters = {}
    allowance = eq21_allowance(truth)
    for key in GantryParameters.symbols():
        entry = row(getattr(truth, key), campaign.estimates[key])
        if key in ("k_b1", "k_b2", "c_b1", "c_b2"):
            entry["identifiable"] = False
        if key in allowance:
            entry["eq21_allowance"] = allowance[key]
        parameters[key] = entry
    sums = _true_sums(truth)
    measured = {SUM_LABELS[key]: row(sums[key], campaign.estimates[key]) for key in sums}
    return {"parameters": parameters, "measured": measured,
            "wall_time_s": campaign.wall_time_s}
