"""The identification campaign: the seven experiments in dependency order, then eq. (21).

Execution order differs from the paper's numbering where an experiment needs
another's result: frictions first (1, 3), then the spring (5), the flexure
damping (6), the rotary inertia (7), the masses (4) and the payload (2).
Every value carries a noise standard error (``uncertainty``) and a bias bound
(``bias``); the campaign runs itself again on an exact twin of what it
identified, to measure the method's bias and take it off, and once more on an
exact twin of the corrected values, to bound what is left of it.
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
from .bias import METHOD_FACTOR, RESOLUTION, eq21_bounds, interval_spread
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
      wall_time_s: wall-clock time of the campaign (every pass), s.
      ledger: every value with the covariance of all of them.
      method_bias: the bias b measured on an exact twin of the first pass's values, by
        symbol (None when the campaign ran without the bias passes); ``estimates`` and
        ``identified`` have it taken off.
      bias_change: how b changed from there to an exact twin of the corrected values
        (the method part of the bias bounds is twice it).
    """

    experiments: tuple[ExperimentResult, ...]
    estimates: dict[str, Estimate]
    identified: GantryParameters
    wall_time_s: float
    ledger: Ledger
    method_bias: dict[str, float] | None = None
    bias_change: dict[str, float] | None = None


@dataclasses.dataclass(frozen=True)
class _Found:
    """What one experiment's fits gave, kept to redo its share of the ledger: its values,
    the jackknife's replicates (G, p) over its windows and its sensitivities."""

    values: dict[str, float]
    replicates: np.ndarray | None
    sensitivity: dict[str, dict[str, float]]


def _run(bench: Bench, experiment: Experiment, ledger: Ledger, noise: bool
         ) -> tuple[ExperimentResult, _Found]:
    """One experiment: its run, its fits, and (``noise``) the jackknife over its windows
    and its sensitivities to the values it takes from earlier experiments."""
    program = experiment.program(bench)
    recording = bench.run(program, experiment.run_name)
    signals = bench.signals(recording)
    known = dict(ledger.values)
    first = Selection()
    fits, values = experiment.fit(bench, program, signals, known, first)
    names = list(values)
    groups = experiment.groups(program)
    own = np.zeros((len(names), len(names)))
    replicates = None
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
    ledger.add(values, own, sensitivity, (experiment.name, groups - 1.0) if noise else None)
    estimates = {n: Estimate(values[n], ledger.std_error(n), experiment.name,
                             dof=ledger.dof(n)) for n in names}
    result = ExperimentResult(experiment.name, recording, program, fits, estimates, groups)
    return result, _Found(values, replicates, sensitivity)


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
          ) -> tuple[list[ExperimentResult], Ledger, list[_Found]]:
    """The seven experiments and eq. (21): every value in a ledger."""
    ledger = Ledger()
    results: list[ExperimentResult] = []
    found: list[_Found] = []
    for experiment in EXPERIMENTS:
        try:
            result, one = _run(bench, experiment, ledger, noise)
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
        found.append(one)
        if progress is not None:
            progress(result.name)
    _bar_inertias(ledger, bench)
    return results, ledger, found


def _identified(ledger: Ledger, bench: Bench) -> GantryParameters:
    values = {**ledger.values, "L_b": bench.rail_spacing, "L_h": bench.payload_length}
    return GantryParameters(**{key: values[key] for key in GantryParameters.symbols()})


def _exact_pass(bench: Bench, params: GantryParameters, noise: bool
                ) -> tuple[Ledger, list[_Found]]:
    """The campaign on an exact twin of ``params``: what the user states of the machine
    (the drives' settings and ratings), noise-free encoders, the bench's averaging, no maps
    (the twin has no detent)."""
    realism = bench.twin.realism.only(("drive", "saturation"))
    twin = GantryTwin(params, realism=realism, seed=0)  # no encoder noise to seed
    _, ledger, found = _pass(bench.simulated(twin, compensation=None), noise, None)
    return ledger, found


def _less(ledger: Ledger, params: GantryParameters) -> dict[str, float]:
    return {k: v - _value(params, k) for k, v in ledger.values.items()}


def _noise_ledger(bench: Bench, found: list[_Found], exact: list[_Found],
                  bias: dict[str, float]) -> Ledger:
    """The ledger again with the method's bias taken off each measured value, each
    experiment's jackknife taken over its replicates less the exact twin's where the twin
    explains part of their spread.

    Leaving a window out moves the estimate even without noise (each window carries its
    own share of the method's misfit); where the exact twin of θ̂ moves it the same way,
    the difference of the replicates, window by window, is what the noise alone does.
    The twin cannot know everything that shapes that misfit (how the flexure splits its
    sum, for one): where the difference spreads more than the replicates themselves
    (their variances' mean ratio above 1), or where the windows differ (mapped detents
    cut them to whole pitches, the twin has none), the experiment keeps its own
    jackknife, which then holds both.
    """
    ledger = Ledger()
    for experiment, mine, twin in zip(EXPERIMENTS, found, exact, strict=True):
        assert mine.replicates is not None and twin.replicates is not None
        own = jackknife_covariance(mine.replicates)
        if mine.replicates.shape == twin.replicates.shape:
            less = jackknife_covariance(mine.replicates - twin.replicates)
            ratio = np.diag(less) / np.maximum(np.diag(own), 1e-300)
            if float(np.mean(ratio)) < 1.0:
                own = less
        ledger.add({n: v - bias[n] for n, v in mine.values.items()}, own, mine.sensitivity,
                   (experiment.name, mine.replicates.shape[0] - 1.0))
    _bar_inertias(ledger, bench)
    return ledger


def _value(p: GantryParameters, key: str) -> float:
    sums = {"k_b": p.k_b1 + p.k_b2, "c_b": p.c_b1 + p.c_b2, "M": p.total_mass,
            "m_1-m_2": p.m_1 - p.m_2,
            "J_theta": m22(p, 0.0)}  # eq. (20): M22 at Y = 0
    return sums[key] if key in sums else float(getattr(p, key))


def _estimates(ledger: Ledger, bench: Bench, sources: dict[str, str],
               bias: dict[str, float] | None, change: dict[str, float] | None
               ) -> dict[str, Estimate]:
    """Every value with its standard error, the method's bias taken off it and its bias
    bound, part by part."""
    parts: dict[str, dict[str, float]] = {k: {} for k in ledger.values}
    if change is not None:
        for key in parts:
            parts[key]["method"] = (METHOD_FACTOR * abs(change[key])
                                    + RESOLUTION * abs(ledger.values[key]))
    spread = {k: interval_spread(sum(parts[k].values()), ledger.std_error(k), ledger.dof(k))
              for k in ("m_b", "m_h")}
    for key, bound in eq21_bounds(ledger.values, spread, bench.bar_deviations(),
                                  bench.rail_spacing, bench.payload_length).items():
        parts[key]["eq21"] = bound
    for key in SPLITS:  # any split of the sum between the two flexures fits F1, F2 alike
        parts[key]["split"] = abs(ledger.values[key])
    out = {k: Estimate(v, ledger.std_error(k), sources[k], sum(parts[k].values()), parts[k],
                       0.0 if bias is None else bias[k], ledger.dof(k))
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
      bias: take the method's bias off (:mod:`bias`): the campaign again on an exact twin
        of what it identified (its bias b there, and its windows' spread without noise),
        then on an exact twin of the corrected values (how b changes, the bound); about
        twice as long as the first pass. Without it the values are the first pass's and
        the bias bounds hold eq. (21)'s part only.
    """
    start = time.perf_counter()
    results, ledger, found = _pass(bench, True, progress)
    identified = _identified(ledger, bench)
    measured = change = correction = None
    if bias:
        exact, exact_found = _exact_pass(bench, identified, True)
        measured = _less(exact, identified)
        raw, ledger = ledger, _noise_ledger(bench, found, exact_found, measured)
        correction = {k: v - ledger.values[k] for k, v in raw.values.items()}
        identified = _identified(ledger, bench)
        again = _less(_exact_pass(bench, identified, False)[0], identified)
        change = {k: again[k] - measured[k] for k in measured}
    estimates = _estimates(ledger, bench, _sources(results), correction, change)
    return Campaign(tuple(results), estimates, identified, time.perf_counter() - start, ledger,
                    measured, change)
