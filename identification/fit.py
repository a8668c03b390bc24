"""Least-squares and instrumental-variable fits, and the identified values they give."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["Z_95", "Estimate", "Fit", "least_squares"]


Z_95 = 1.96
"""Two-sided 95 % quantile of the normal distribution."""


@dataclasses.dataclass(frozen=True)
class Estimate:
    """An identified value and its two parts of uncertainty.

    Attributes:
      value: the estimate, SI units.
      std_error: its noise standard error (``uncertainty``: a jackknife over the
        experiment's windows, carried through later fits and derived values).
      source: which experiment (or relation) gave it.
      bias_bound: what the method cannot resolve even without noise, same units
        (``bias``); the parts it is the sum of in ``bias_from``.
      correction: the method's bias already taken off ``value`` (0 without the campaign's
        bias passes), same units.
    """

    value: float
    std_error: float
    source: str
    bias_bound: float = 0.0
    bias_from: Mapping[str, float] = dataclasses.field(default_factory=dict)
    correction: float = 0.0

    @property
    def interval_95(self) -> tuple[float, float]:
        """value ± (bias_bound + 1.96 std_error)."""
        half = self.bias_bound + Z_95 * self.std_error
        return self.value - half, self.value + half


@dataclasses.dataclass(frozen=True)
class Fit:
    """Result of b ≈ A x.

    Attributes:
      names: one per column of A. values: per column.
      std_errors: per column, with the residuals taken as independent samples (what one
        fit alone can say; the campaign's standard errors come from ``uncertainty``).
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
