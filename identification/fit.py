"""Least-squares and instrumental-variable fits, and the identified values they give."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import scipy.stats

__all__ = ["Z_95", "Estimate", "Fit", "least_squares", "quantile_95"]


Z_95 = 1.96
"""Two-sided 95 % quantile of the normal distribution."""


def quantile_95(dof: float) -> float:
    """Two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom (Z_95 for an
    exact standard error, ``dof`` infinite).

    A jackknife over G windows estimates its variance from G - 1 independent contrasts:
    a value over its standard error is then t-distributed, and ±1.96 standard errors
    hold 92 % of it at G = 10, not 95 %.
    """
    if not dof > 0.0:
        raise ValueError(f"degrees of freedom must be positive, got {dof}")
    return Z_95 if math.isinf(dof) else float(scipy.stats.t.ppf(0.975, dof))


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
      dof: the degrees of freedom of ``std_error`` (its experiments' windows less one,
        combined by Welch-Satterthwaite where it is carried from several; infinite when
        exact).
    """

    value: float
    std_error: float
    source: str
    bias_bound: float = 0.0
    bias_from: Mapping[str, float] = dataclasses.field(default_factory=dict)
    correction: float = 0.0
    dof: float = math.inf

    @property
    def interval_95(self) -> tuple[float, float]:
        """value ± (bias_bound + t std_error), t Student's 95 % quantile at ``dof``."""
        half = self.bias_bound + quantile_95(self.dof) * self.std_error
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
                  instruments: Mapping[str, np.ndarray] | None = None,
                  weights: np.ndarray | None = None) -> Fit:
    """Fits ``target`` as a linear combination of ``columns`` (name -> regressor).

    ``plot`` names the column a plot of the fit uses as abscissa (the first by default).
    ``instruments`` (name -> instrument) makes it an instrumental-variable fit,
    x = (Z^T A)^-1 Z^T b, for regressors measured with errors: an acceleration
    differentiated from encoder counts, or disturbed by a base mode the
    encoders see, biases least squares (errors in variables); the set-point's
    acceleration is correlated with the true one and not with those errors.
    A column without an instrument is its own. ``weights`` (one per sample, >= 0) make
    it a weighted fit: each row counts with its weight (``windows.taper``).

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
    root = np.ones((n, 1)) if weights is None else np.sqrt(_weights(weights, n))[:, None]
    aw, bw, zw = a * root, b * root.ravel(), z * root
    x, _, rank, _ = np.linalg.lstsq(aw / scale, bw, rcond=None)
    if rank < p:
        raise ValueError(f"regressors {', '.join(names)} are collinear in this experiment")
    if instruments:
        x = np.linalg.solve(zw.T @ (aw / scale), zw.T @ bw)
    x = x / scale
    residual = bw - aw @ x
    sigma2 = float(residual @ residual) / (n - p)
    # IV: sigma^2 (Z^T A)^-1 Z^T Z (A^T Z)^-1; with Z = A the least-squares sigma^2 (A^T A)^-1.
    za = np.linalg.inv(zw.T @ aw)
    covariance = sigma2 * za @ (zw.T @ zw) @ za.T
    index = names.index(plot) if plot is not None else 0
    return Fit(names, x, np.sqrt(np.diag(covariance)),
               math.sqrt(float(np.mean((b - a @ x) ** 2))), n,
               regressor=a[:, index], target=b, prediction=a @ x, plot=index)


def _weights(weights: np.ndarray, n: int) -> np.ndarray:
    w = np.asarray(weights, dtype=float)
    if w.shape != (n,) or np.any(~np.isfinite(w)) or np.any(w < 0.0) or not np.any(w > 0.0):
        raise ValueError(f"weights must be {n} finite values >= 0, not all zero")
    return w
