"""The identification campaign: the seven experiments in dependency order, then eq. (21).

Execution order differs from the paper's numbering where an experiment needs
another's result: frictions first (1, 3), then the spring (5), the flexure
damping (6), the rotary inertia (7), the masses (4) and the payload (2).
Every value carries a noise standard error (``uncertainty``) and a bias bound
(``bias``); the campaign runs itself a second time, on an exact twin of what
it identified, to measure the method's bias.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.models.laws import m22
from gantry_twin.twin import GantryTwin, interrupt

from .bench import Bench
from .bias import METHOD_FACTOR, eq21_bounds, interval_spread
from .experiments import EXPERIMENTS, Experiment, ExperimentResult, Selection
from .fit import Estimate
from .uncertainty import Ledger, jackknife_covariance, sensitivities

__all__ = ["EXPERIMENTS", "Campaign", "run_campaign"]

EQ21 = "eq. (21) from 4, 7, 2"
SPLIT = "half the sum"
GEOMETRY = "geometry (given)"
SPLITS = {"k_b1": "k_b", "k_b2": "k_b", "c_b1": "c_b", "c_b2": "c_b"}
"""Table I symbols the experiments see only as sums on F1, F2."""


@dataclasses.dataclass(frozen=True)
class Campaign:
    """What the campaign found.

    Attributes:
      experiments: raw recordings, fits and estimates of each experiment.
      estimates: every Table I symbol (and the sums k_b, c_b, J_theta, M, m_1-m_2)
        with standard errors, bias bounds and source.
      identified: the identified parameter set (loadable like any other).
      wall_time_s: wall-clock time of the campaign (both passes), s.
      ledger: every value with the covariance of all of them.
      method_bias: the bias measured on the exact twin of the identified parameters,
        by symbol (None when the campaign ran without that pass).
    """

    experiments: tuple[ExperimentResult, ...]
    estimates: dict[str, Estimate]
    identified: GantryParameters
    wall_time_s: float
    ledger: Ledger
    method_bias: dict[str, float] | None = None


def _run(bench: Bench, experiment: Experiment, ledger: Ledger, noise: bool
         ) -> ExperimentResult:
    """One experiment: its run, its fits, and (``noise``) the jackknife over its windows
    and its sensitivities to the values it takes from earlier experiments."""
    program = experiment.program(bench)
    recording = bench.run(program)
    signals = bench.signals(recording)
    known = dict(ledger.values)
    first = Selection()
    fits, values = experiment.fit(bench, program, signals, known, first)
    names = list(values)
    groups = experiment.groups(program)
    own = np.zeros((len(names), len(names)))
    sensitivity: dict[str, dict[str, float]] = {}
    if noise:
        replicates = np.array([
            [v[n] for n in names] for v in (
                experiment.fit(bench, program, signals, known, Selection(g, first.memo))[1]
                for g in range(groups))])
        own = jackknife_covariance(replicates)
        sensitivity = sensitivities(
            lambda k: experiment.fit(bench, program, signals, k, Selection(None, first.memo))[1],
            known, values)
    ledger.add(values, own, sensitivity)
    estimates = {n: Estimate(values[n], ledger.std_error(n), experiment.name) for n in names}
    return ExperimentResult(experiment.name, recording, program, fits, estimates, groups)


def _bar_inertias(ledger: Ledger, bench: Bench) -> None:
    """m_b, m_1, m_2, J_b, J_h from M, m_1 - m_2, J_Θ, m_h, d with J = m L²/12 (eq. 21)."""
    L, L_h = bench.rail_spacing, bench.payload_length
    inputs = ("M", "m_1-m_2", "J_theta", "m_h", "d")

    def m_b(total: float, diff: float, j_theta: float, m_h: float, d: float) -> float:
        # J_Θ = m_b L²/12 + m_h L_h²/12 + (M - m_b - m_h) L²/4 + m_h d², solved for m_b.
        return ((total - m_h) * L**2 / 4 + m_h * d**2 + m_h * L_h**2 / 12 - j_theta) / (L**2 / 6)

    ledger.derive("m_b", m_b, inputs)
    ledger.derive("m_1", lambda *a: (a[0] - m_b(*a) - a[3] + a[1]) / 2.0, inputs)
    ledger.derive("m_2", lambda *a: (a[0] - m_b(*a) - a[3] - a[1]) / 2.0, inputs)
    ledger.derive("J_h", lambda m_h: m_h * L_h**2 / 12, ("m_h",))
    ledger.derive("J_b", lambda m: m * L**2 / 12, ("m_b",))
    for key, total in SPLITS.items():
        ledger.derive(key, lambda s: s / 2.0, (total,))


def _sources(results: list[ExperimentResult]) -> dict[str, str]:
    out = {n: r.name for r in results for n in r.estimates}
    out.update({k: EQ21 for k in ("m_b", "m_1", "m_2", "J_b", "J_h")})
    out.update({k: f"{SPLIT} ({out[total]})" for k, total in SPLITS.items()})
    return out


def _pass(bench: Bench, noise: bool, progress: Callable[[str], None] | None
          ) -> tuple[list[ExperimentResult], Ledger]:
    """The seven experiments and eq. (21): every value in a ledger."""
    ledger = Ledger()
    results: list[ExperimentResult] = []
    for experiment in EXPERIMENTS:
        try:
            result = _run(bench, experiment, ledger, noise)
        except (Exception, interrupt.Stopped):  # Stopped: the signal's deadline, in a fit
            if interrupt.received() is None:
                raise
            result = None  # its run was cut short: the fit's failure is the signal's
        signum = interrupt.received()
        if signum is not None:  # keep what is finished, not the experiment cut short
            raise interrupt.Interrupted(signum, (tuple(results), {
                n: e for r in results for n, e in r.estimates.items()}))
        assert result is not None
        results.append(result)
        if progress is not None:
            progress(result.name)
    _bar_inertias(ledger, bench)
    return results, ledger


def _identified(ledger: Ledger, bench: Bench) -> GantryParameters:
    values = {**ledger.values, "L_b": bench.rail_spacing, "L_h": bench.payload_length}
    return GantryParameters(**{key: values[key] for key in GantryParameters.symbols()})


def method_bias(bench: Bench, identified: GantryParameters) -> dict[str, float]:
    """θ̂ on an exact twin of ``identified`` less ``identified``'s values: the method's bias.

    The twin keeps only what the user states of the machine (the drives' settings and
    ratings); the bench keeps its averaging; no maps (the twin has no detent).
    """
    realism = bench.twin.realism.only(("drive", "saturation"))
    twin = GantryTwin(identified, realism=realism, seed=0)  # no encoder noise to seed
    _, ledger = _pass(dataclasses.replace(bench, twin=twin, compensation=None), False, None)
    return {k: v - _value(identified, k) for k, v in ledger.values.items()}


def _value(p: GantryParameters, key: str) -> float:
    sums = {"k_b": p.k_b1 + p.k_b2, "c_b": p.c_b1 + p.c_b2, "M": p.total_mass,
            "m_1-m_2": p.m_1 - p.m_2,
            "J_theta": m22(p, 0.0)}  # eq. (20): M22 at Y = 0
    return sums[key] if key in sums else float(getattr(p, key))


def _estimates(ledger: Ledger, bench: Bench, sources: dict[str, str],
               bias: dict[str, float] | None) -> dict[str, Estimate]:
    """Every value with its standard error and its bias bound, part by part."""
    parts: dict[str, dict[str, float]] = {k: {} for k in ledger.values}
    if bias is not None:
        for key in parts:
            parts[key]["method"] = METHOD_FACTOR * abs(bias[key])
    spread = {k: interval_spread(sum(parts[k].values()), ledger.std_error(k))
              for k in ("m_b", "m_h")}
    for key, bound in eq21_bounds(ledger.values, spread, bench.bar_deviations(),
                                  bench.rail_spacing, bench.payload_length).items():
        parts[key]["eq21"] = bound
    for key in SPLITS:  # any split of the sum between the two flexures fits F1, F2 alike
        parts[key]["split"] = abs(ledger.values[key])
    out = {k: Estimate(v, ledger.std_error(k), sources[k], sum(parts[k].values()), parts[k])
           for k, v in ledger.values.items()}
    out["L_b"] = Estimate(bench.rail_spacing, 0.0, GEOMETRY)
    out["L_h"] = Estimate(bench.payload_length, 0.0, GEOMETRY)
    return out


def run_campaign(bench: Bench, progress: Callable[[str], None] | None = None,
                 bias: bool = True) -> Campaign:
    """Runs the seven experiments on ``bench`` and derives every Table I parameter.

    Args:
      bench: the machine and what its user knows.
      progress: called with each experiment's name when it is done.
      bias: measure the method's bias with a second pass on an exact twin of the
        identified parameters (about as long as the first); without it the bias
        bounds hold eq. (21)'s part only.
    """
    start = time.perf_counter()
    results, ledger = _pass(bench, True, progress)
    identified = _identified(ledger, bench)
    measured = method_bias(bench, identified) if bias else None
    estimates = _estimates(ledger, bench, _sources(results), measured)
    return Campaign(tuple(results), estimates, identified, time.perf_counter() - start, ledger,
                    measured)
