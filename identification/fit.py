"""Least-squares fits with standard errors from the residuals."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

__all__ = ["Estimate", "Fit", "combine", "least_squares", "propagate"]


@dataclasses.dataclass(frozen=True)
class Estimate:
    """An identified value.

    Attributes:
      value: the estimate, SI units.
      std_error: its standard error from the regression residuals (samples
        treated as independent, so on correlated data a lower bound).
      source: which experiment (or relation) gave it.
    """

    value: float
    std_error: float
    source: str


@dataclasses.dataclass(frozen=True)
class Fit:
    """Result of b ≈ A x.

    Attributes:
      names: one per column of A. values, std_errors: per column.
      residual_rms: RMS of b - A x, in the units of b. samples: rows of A.
      regressor: the column to plot the fit against (``names[plot]``).
      target, prediction: b and A x, for plotting the fit.
    """

    names: tuple[str, ...]
    values: np.ndarray
    std_errors: np.ndarray
    residual_rms: float
    samples: int
    regressor: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))
    target: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))
    prediction: np.ndarray = dataclasses.field(repr=False, default_factory=lambda: np.zeros(0))
    plot: int = 0

    def __getitem__(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def estimate(self, name: str, source: str, scale: float = 1.0) -> Estimate:
        """Column ``name`` times ``scale`` as an :class:`Estimate`."""
        index = self.names.index(name)
        return Estimate(scale * float(self.values[index]),
                        abs(scale) * float(self.std_errors[index]), source)


def least_squares(columns: Mapping[str, np.ndarray], target: np.ndarray,
                  plot: str | None = None,
                  instruments: Mapping[str, np.ndarray] | None = None) -> Fit:
    """Fits ``target`` as a linear combination of ``columns`` (name -> regressor).

    ``plot`` names the column a plot of the fit uses as abscissa (the first by default).
    ``instruments`` (name -> instrument) makes it an instrumental-variable fit,
    x = (Z^T A)^-1 Z^T b, for regressors measured with errors: an acceleration
    differentiated from encoder counts, or disturbed by a base mode the
    encoders see, biases least squares (errors in variables); the set-point's
    acceleration is correlated with the true one and not with those errors.
    A column without an instrument is its own.

    Raises:
      ValueError: fewer samples than unknowns, collinear regressors, or an
        instrument for no column.
    """
    names = tuple(columns)
    a = np.column_stack([np.asarray(columns[name], dtype=float) for name in names])
    b = np.asarray(target, dtype=float)
    n, p = a.shape
    if n <= p:
        raise ValueError(f"{n} samples cannot fit {p} unknowns ({', '.join(names)})")
    scale = np.linalg.norm(a, axis=0)
    if np.any(scale == 0.0):
        raise ValueError(f"regressor '{names[int(np.argmin(scale))]}' is zero in every sample")
    unknown = set(instruments or {}) - set(names)
    if unknown:
        raise ValueError(f"instrument for no regressor: {', '.join(sorted(unknown))}")
    z = np.column_stack([np.asarray((instruments or {}).get(name, columns[name]), dtype=float)
                         for name in names])
    x, _, rank, _ = np.linalg.lstsq(a / scale, b, rcond=None)
    if rank < p:
        raise ValueError(f"regressors {', '.join(names)} are collinear in this experiment")
    if instruments:
        x = np.linalg.solve(z.T @ (a / scale), z.T @ b)
    x = x / scale
    residual = b - a @ x
    sigma2 = float(residual @ residual) / (n - p)
    # IV: sigma^2 (Z^T A)^-1 Z^T Z (A^T Z)^-1; with Z = A the least-squares sigma^2 (A^T A)^-1.
    za = np.linalg.inv(z.T @ a)
    covariance = sigma2 * za @ (z.T @ z) @ za.T
    index = names.index(plot) if plot is not None else 0
    return Fit(names, x, np.sqrt(np.diag(covariance)), math.sqrt(float(np.mean(residual**2))), n,
               regressor=a[:, index], target=b, prediction=a @ x, plot=index)


def combine(values: Sequence[Estimate], weights: Sequence[float], source: str) -> Estimate:
    """Σ w_i x_i with the standard errors added in quadrature (independent inputs)."""
    value = sum(w * e.value for w, e in zip(weights, values, strict=True))
    error = math.sqrt(sum((w * e.std_error) ** 2 for w, e in zip(weights, values, strict=True)))
    return Estimate(value, error, source)


def propagate(function: Callable[..., float], inputs: Sequence[Estimate], source: str
              ) -> Estimate:
    """f(inputs) with a first-order (finite-difference) standard error, inputs independent."""
    values = [e.value for e in inputs]
    value = function(*values)
    variance = 0.0
    for i, e in enumerate(inputs):
        step = 1e-6 * max(abs(values[i]), 1e-9)
        shifted = list(values)
        shifted[i] += step
        variance += ((function(*shifted) - value) / step * e.std_error) ** 2
    return Estimate(float(value), math.sqrt(variance), source)
