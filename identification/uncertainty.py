"""Noise standard errors: a jackknife over each experiment's windows, carried forward.

Why a jackknife over windows. The fits' residuals are not independent samples:
differenced encoder counts are negatively correlated (lag-1 about -0.18 at
the campaign's 2 ms intervals) against a piecewise-constant instrument, so
over one window their sum telescopes and the i.i.d. formula overstates the
masses' standard errors 5-11 times; the loops' response to the noise is
correlated over their settling time. Between windows the noise is independent:
each window is cut at least two intervals inside its set-point phase, so no
two windows share an encoder reading. The delete-one-window jackknife uses
exactly that, whatever the correlation inside a window: each window is left
out in turn, every fit of the experiment is redone (the data-driven choices,
such as the ringing frequency of experiment 3, held), and the spread of the
G replicates gives the covariance of all the experiment's values together,
(G - 1)/G Σ (θ_(g) - θ̄)(θ_(g) - θ̄)ᵀ. It is deterministic (no resampling
seed) and needs no re-simulation.

Values taken from earlier experiments enter a later fit as constants; the
sensitivity of the later values to each (the fit redone with the value
nudged, exact since every fit is linear in them) carries their covariance
forward: for new values θ = f(data, κ) with earlier values κ,
Cov(θ) = C_jackknife + S Cov(κ) Sᵀ and Cov(θ, ·) = S Cov(κ, ·). Derived
parameters (eq. 21, the split sums) use the gradient with the whole covariance.

Why Student's t. A jackknife over G windows estimates its variance from G - 1
contrasts (10 to 24 windows here): the estimate is itself uncertain, and a
value over its standard error follows Student's t with G - 1 degrees of
freedom, not the normal law (±1.96 standard errors hold 92 % of it at G = 10).
The ledger keeps each experiment's share of every variance, so a value carried
from several experiments gets Welch-Satterthwaite's degrees of freedom.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

__all__ = ["Ledger", "jackknife_covariance", "sensitivities"]

_STEP = 1e-6
"""Relative finite-difference step of the sensitivities and gradients."""


def jackknife_covariance(replicates: np.ndarray) -> np.ndarray:
    """(G - 1)/G Σ (θ_(g) - θ̄)(θ_(g) - θ̄)ᵀ of ``replicates`` (G, p): delete-one-group."""
    g = replicates.shape[0]
    if g < 2:
        raise ValueError(f"a jackknife needs at least two groups, got {g}")
    centred = replicates - replicates.mean(axis=0)
    return (g - 1) / g * centred.T @ centred


def _step(value: float) -> float:
    return _STEP * max(abs(value), 1e-9)


class Ledger:
    """Every value found so far with the covariance of all of them together, and that
    covariance's share from each source (an experiment's jackknife) with its degrees of
    freedom."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.values: dict[str, float] = {}
        self._cov = np.zeros((0, 0))
        self._parts: dict[str, tuple[np.ndarray, float]] = {}

    def std_error(self, name: str) -> float:
        i = self.names.index(name)
        return math.sqrt(max(float(self._cov[i, i]), 0.0))

    def dof(self, name: str) -> float:
        """Welch-Satterthwaite degrees of freedom of ``name``'s variance, (Σ V_s)² /
        Σ V_s²/ν_s over its sources s (V_s: the variance source s gives it, ν_s: that
        source's); infinite without any."""
        i = self.names.index(name)
        shares = [(max(float(part[i, i]), 0.0), nu) for part, nu in self._parts.values()]
        total = sum(v for v, _ in shares)
        denominator = sum(v * v / nu for v, nu in shares if v > 0.0)
        return math.inf if denominator == 0.0 else total * total / denominator

    def covariance(self, names: Sequence[str]) -> np.ndarray:
        """The covariance matrix of ``names``."""
        index = [self.names.index(n) for n in names]
        return self._cov[np.ix_(index, index)]

    def add(self, values: Mapping[str, float], own: np.ndarray,
            sensitivity: Mapping[str, Mapping[str, float]],
            source: tuple[str, float] | None = None) -> None:
        """New ``values`` with their own covariance ``own`` (order of ``values``) and
        ``sensitivity[new][known]`` = d new / d known to values already in the ledger;
        ``source`` (name, degrees of freedom) is where ``own`` comes from."""
        new = list(values)
        old = len(self.names)
        s = np.zeros((len(new), old))
        for i, name in enumerate(new):
            for known, derivative in sensitivity.get(name, {}).items():
                s[i, self.names.index(known)] = derivative
        self._cov = _extended(self._cov, s, own)
        self._parts = {key: (_extended(part, s, np.zeros_like(own)), nu)
                       for key, (part, nu) in self._parts.items()}
        if source is not None:
            name, nu = source
            if name in self._parts or not nu > 0.0:
                raise ValueError(f"source '{name}': new, with positive degrees of freedom")
            self._parts[name] = (_extended(np.zeros((old, old)), s, own), nu)
        self.names.extend(new)
        self.values.update(values)

    def derive(self, name: str, function: Callable[..., float], inputs: Sequence[str]) -> float:
        """Adds ``name`` = function(*inputs) with its first-order covariance; returns it."""
        x = [self.values[n] for n in inputs]
        value = float(function(*x))
        gradient = {}
        for i, n in enumerate(inputs):
            shifted = list(x)
            h = _step(x[i])
            shifted[i] += h
            gradient[n] = (function(*shifted) - value) / h
        # All of a derived value's variance comes through its inputs: no own part.
        self.add({name: value}, np.zeros((1, 1)), {name: gradient})
        return value


def _extended(cov: np.ndarray, s: np.ndarray, own: np.ndarray) -> np.ndarray:
    """``cov`` of the known values with new ones θ = S κ + (own noise) appended."""
    old, new = cov.shape[0], s.shape[0]
    cross = s @ cov
    out = np.zeros((old + new, old + new))
    out[:old, :old] = cov
    out[old:, :old] = cross
    out[:old, old:] = cross.T
    out[old:, old:] = own + cross @ s.T
    return out


def sensitivities(evaluate: Callable[[Mapping[str, float]], Mapping[str, float]],
                  known: Mapping[str, float], base: Mapping[str, float]
                  ) -> dict[str, dict[str, float]]:
    """d value / d known of every value of ``evaluate(known)`` (``base`` at ``known``), by
    nudging each known value in turn; zeros left out."""
    out: dict[str, dict[str, float]] = {name: {} for name in base}
    for key, value in known.items():
        h = _step(value)
        nudged = evaluate({**known, key: value + h})
        for name in base:
            derivative = (nudged[name] - base[name]) / h
            if derivative != 0.0:
                out[name][key] = derivative
    return out
