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
    """Every value found so far with the covariance of all of them together."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.values: dict[str, float] = {}
        self._cov = np.zeros((0, 0))

    def std_error(self, name: str) -> float:
        i = self.names.index(name)
        return math.sqrt(max(float(self._cov[i, i]), 0.0))

    def covariance(self, names: Sequence[str]) -> np.ndarray:
        """The covariance matrix of ``names``."""
        index = [self.names.index(n) for n in names]
        return self._cov[np.ix_(index, index)]

    def add(self, values: Mapping[str, float], own: np.ndarray,
            sensitivity: Mapping[str, Mapping[str, float]]) -> None:
        """New ``values`` with their own covariance ``own`` (order of ``values``) and
        ``sensitivity[new][known]`` = d new / d known to values already in the ledger."""
        new = list(values)
        old = len(self.names)
        s = np.zeros((len(new), old))
        for i, name in enumerate(new):
            for known, derivative in sensitivity.get(name, {}).items():
                s[i, self.names.index(known)] = derivative
        cross = s @ self._cov
        cov = np.zeros((old + len(new), old + len(new)))
        cov[:old, :old] = self._cov
        cov[old:, :old] = cross
        cov[:old, old:] = cross.T
        cov[old:, old:] = own + cross @ s.T
        self._cov = cov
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
