"""A harmonic is kept only where the data show it: a periodogram peak tested against noise.

The test (Fisher's, with a local noise floor): on a uniform grid, the Hann
periodogram P_k of stationary noise is S_k E_k with E_k exponential of mean 1
and S_k the noise spectrum, which varies slowly with k. S_k is estimated as the
running median M_k of P over ±:data:`NEIGHBOURS` bins divided by ln 2 (the
median of E); the statistic is R = max_k P_k ln 2 / M_k over the K bins searched.
The median's own scatter matters in the tail: the median of n exponentials is
Σ_{i<=n/2} X_i/(n - i + 1) (Rényi), so P(P_k ln 2 / M_k > R) is exactly
Π_i (n - i + 1)/(n - i + 1 + R/ln 2), with n the independent bins in the
median (half of them: the Hann window correlates neighbours). Under noise alone
P(max ≥ R) = 1 - (1 - p_1)^K (Bonferroni over the bins, which the window's
overlap makes conservative). A peak is kept when that p-value is below
:data:`LEVEL` (:data:`FAMILY_LEVEL` shared by the identification's tests). A
second harmonic at a known period is one test over the three
bins around it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import scipy.ndimage

from gantry_twin.controllers import AXES

__all__ = ["FAMILY_LEVEL", "LEVEL", "MAP_TESTS", "NEIGHBOURS", "Peak", "harmonic_p_value",
           "strongest_peak"]

FAMILY_LEVEL = 1e-3
"""False-alarm probability of one identification: that a machine without detent or ripple
gets any map."""
MAP_TESTS = 2 * len(AXES)
"""Tests of one identification under that null: a detent and a ripple map on each axis."""
LEVEL = FAMILY_LEVEL / MAP_TESTS
"""Level of each test (Bonferroni over MAP_TESTS): over 16 seeds of a machine without
detent or ripple a spurious map shows with probability below 2 %."""
NEIGHBOURS = 100
"""Half-width of the running median that estimates the noise floor, bins."""
_PAD = 8


@dataclasses.dataclass(frozen=True)
class Peak:
    """The strongest periodogram peak of a signal and its test.

    Attributes:
      period: its period, refined on an 8-times zero-padded spectrum, grid units.
      statistic: R, the peak's power over the noise floor there.
      p_value: probability that noise alone gives a peak as strong in the searched band.
      bins: K, the number of bins searched.
    """

    period: float
    statistic: float
    p_value: float
    bins: int

    @property
    def significant(self) -> bool:
        return self.p_value < LEVEL

    def as_dict(self) -> dict[str, Any]:
        return {"test": "periodogram peak over running-median noise floor (Fisher, "
                        "Bonferroni over the band)", "statistic": self.statistic,
                "p_value": self.p_value, "level": LEVEL, "bins": self.bins,
                "period": self.period}


def _periodogram(signal: np.ndarray, pad: int = 1) -> np.ndarray:
    n = len(signal)
    return np.abs(np.fft.rfft((signal - signal.mean()) * np.hanning(n), pad * n)) ** 2


def _floor(power: np.ndarray) -> np.ndarray:
    """Noise power per bin: running median over ±NEIGHBOURS bins over ln 2."""
    median = scipy.ndimage.median_filter(power, size=2 * NEIGHBOURS + 1, mode="reflect")
    return np.maximum(median, 1e-300) / math.log(2.0)


def _p_value(ratio: float, bins: int) -> float:
    """1 - (1 - p_1)^K with p_1 the one-bin tail against a median of n bins (Rényi)."""
    n = NEIGHBOURS + 1  # independent bins among the median's 2 NEIGHBOURS + 1
    s = ratio / math.log(2.0)
    log_p1 = sum(math.log((n - i + 1) / (n - i + 1 + s)) for i in range(1, n // 2 + 2))
    p1 = min(math.exp(log_p1), 1.0 - 1e-16)
    return float(-math.expm1(bins * math.log1p(-p1)))


def strongest_peak(signal: np.ndarray, step: float, shortest: float, longest: float) -> Peak:
    """The peak of ``signal`` (uniform grid of ``step``) with the highest power over noise,
    among periods from ``shortest`` to ``longest`` (grid units)."""
    n = len(signal)
    power = _periodogram(signal)
    frequency = np.fft.rfftfreq(n, step)
    ratio = power / _floor(power)
    usable = np.flatnonzero((frequency >= 1.0 / longest) & (frequency <= 1.0 / shortest))
    k = int(usable[np.argmax(ratio[usable])])
    padded = _periodogram(signal, _PAD)
    fine = np.fft.rfftfreq(_PAD * n, step)
    lo, hi = max(_PAD * k - _PAD, 1), min(_PAD * k + _PAD, len(padded) - 2)
    j = lo + int(np.argmax(padded[lo:hi + 1]))
    a, b, c = np.log(padded[j - 1:j + 2] + 1e-300)
    shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    period = float(1.0 / (fine[j] + shift * (fine[1] - fine[0])))
    return Peak(period, float(ratio[k]), _p_value(float(ratio[k]), len(usable)), len(usable))


def harmonic_p_value(signal: np.ndarray, step: float, period: float) -> float:
    """p-value of the strongest of the three bins around ``period`` against the noise floor."""
    power = _periodogram(signal)
    frequency = np.fft.rfftfreq(len(signal), step)
    k = int(np.argmin(np.abs(frequency - 1.0 / period)))
    if k < 1 or k + 1 >= len(power):
        return 1.0
    ratio = power / _floor(power)
    return _p_value(float(np.max(ratio[k - 1:k + 2])), 3)
