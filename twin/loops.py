"""What an FRF measurement says: plant modes, loop margins, the MIMO disk margin.

- Modes: the measured X-Θ plant (payload held) inverted to its dynamic
  stiffness P⁻¹(jω) = K - ω² M + jω C, fitted entry by entry below
  ``RIGID_FIT_HZ`` (linear least squares), then the eigenvalues of the fitted
  M, C, K: frequency and damping ratio of the yaw mode, without the frequency
  grid's 1 Hz resolution limiting them. Resonances the lumped model lacks
  (the base) show as peaks of the measured plant over that fit.
- Loops: python-control's ``stability_margins`` on the measured loop
  (an FRD), per channel.
- Disk margin: python-control's definition (balanced, skew 0) evaluated on
  the measured input sensitivity S, with SLICOT's AB13MD for the structured
  singular value (one complex block per channel), the routine python-control
  calls on models.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import control
import numpy as np
import slycot
from scipy import signal

from gantry_twin.models import GantryParameters, mass_matrix, yaw_natural_frequency
from gantry_twin.models.linear import damping_matrix, plant, stiffness_matrix
from gantry_twin.models.realism import Realism

from .frf import CHANNELS, FrfData

__all__ = ["FIT_DOUBTFUL", "RIGID_FIT_HZ", "DiskMargin", "FrfAnalysis", "LoopMargins", "Mode",
           "analyse", "analytic_plant", "disk_margin", "fit_residual", "loop_margins", "modes",
           "rigid_fit"]

RIGID_FIT_HZ = 20.0
"""Upper end of the band the rigid-body (M, C, K) fit uses, Hz: well below the
loops' crossovers and the base mode, well above the yaw mode."""
_PEAK_DB = 3.0
FIT_DOUBTFUL = 0.05
"""Rigid-fit residual above which the yaw mode is reported as doubtful (detent forces
and friction ripple along the stroke disturb the lowest lines)."""


@dataclasses.dataclass(frozen=True)
class Mode:
    """A resonance of the plant: measured beside the analytic model's (Hz, ratio)."""

    name: str
    measured_hz: float
    analytic_hz: float | None
    damping_ratio: float
    analytic_damping_ratio: float | None = None
    fit_residual: float | None = None
    """RMS misfit of the rigid-body fit over the stiffness's size (yaw mode): above
    FIT_DOUBTFUL the low frequencies carry what the fit has no term for."""


@dataclasses.dataclass(frozen=True)
class LoopMargins:
    """Margins of one measured loop (the others closed); None when not in the band.

    Attributes:
      crossover_hz: highest frequency where |L| = 1, Hz.
      phase_margin_deg: 180 deg + arg L there.
      gain_margin_db: -20 log10 |L| at the first -180 deg crossing above it.
      sensitivity_peak_db: 20 log10 max |S| over the band.
    """

    crossover_hz: float | None
    phase_margin_deg: float | None
    gain_margin_db: float | None
    sensitivity_peak_db: float

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class DiskMargin:
    """Balanced MIMO disk margin at the plant input: alpha, and the gain and phase
    changes (dB, deg) every channel may take at once, independently."""

    alpha: float
    gain_db: float
    phase_deg: float
    frequency_hz: float


def _zoh_corrected(data: FrfData, dt: float) -> np.ndarray:
    """The measured X-Θ plant with the zero-order hold's half-period lag taken out."""
    plant_2 = data.plant_xt
    omega = 2.0 * math.pi * data.frequency_hz
    return plant_2 * np.exp(0.5j * omega * dt)[:, None, None]


def rigid_fit(data: FrfData, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of the X-Θ plant fitted to its measured dynamic stiffness below RIGID_FIT_HZ."""
    band = data.frequency_hz <= RIGID_FIT_HZ
    omega = 2.0 * math.pi * data.frequency_hz[band]
    stiffness = np.linalg.inv(_zoh_corrected(data, dt)[band])
    m, c, k = (np.zeros((2, 2)) for _ in range(3))
    basis = np.column_stack([np.ones_like(omega), -omega**2])
    for a in range(2):
        for b in range(2):
            z = stiffness[:, a, b]
            k[a, b], m[a, b] = np.linalg.lstsq(basis, z.real, rcond=None)[0]
            c[a, b] = np.linalg.lstsq(omega[:, None], z.imag, rcond=None)[0][0]
    return tuple((x + x.T) / 2.0 for x in (m, c, k))  # type: ignore[return-value]


def fit_residual(data: FrfData, dt: float, fit: tuple[np.ndarray, np.ndarray, np.ndarray]
                 ) -> float:
    """RMS of (measured - fitted) dynamic stiffness over the RMS measured one, fit band."""
    m, c, k = fit
    band = data.frequency_hz <= RIGID_FIT_HZ
    omega = 2.0 * math.pi * data.frequency_hz[band]
    measured = np.linalg.inv(_zoh_corrected(data, dt)[band])
    fitted = k[None] - omega[:, None, None] ** 2 * m[None] + 1j * omega[:, None, None] * c[None]
    return float(np.sqrt(np.mean(np.abs(measured - fitted) ** 2) / np.mean(np.abs(measured) ** 2)))


def _oscillatory(m: np.ndarray, c: np.ndarray, k: np.ndarray) -> tuple[float, float]:
    """(natural frequency Hz, damping ratio) of the one complex eigenvalue pair."""
    inverse = np.linalg.inv(m)
    n = len(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse @ k, -inverse @ c]])
    poles = np.linalg.eigvals(a)
    complex_poles = poles[poles.imag > 1e-9]
    if not len(complex_poles):
        raise ValueError("the fitted plant has no oscillatory mode")
    pole = complex_poles[np.argmax(np.abs(complex_poles))]
    return abs(pole) / (2.0 * math.pi), -pole.real / abs(pole)


def modes(data: FrfData, params: GantryParameters, dt: float, realism: Realism | None = None
          ) -> list[Mode]:
    """The yaw mode from the rigid fit, and resonances above the fit found in X."""
    m, c, k = rigid_fit(data, dt)
    measured, zeta = _oscillatory(m, c, k)
    keep = np.ix_([0, 1], [0, 1])
    _, analytic_zeta = _oscillatory(mass_matrix(params, data.y)[keep],
                                    damping_matrix(params)[keep], stiffness_matrix(params)[keep])
    analytic_hz = yaw_natural_frequency(params, data.y) / (2.0 * math.pi)
    residual = fit_residual(data, dt, (m, c, k))
    found = [Mode("yaw", measured, analytic_hz, zeta, analytic_zeta, residual)]
    base = None if realism is None or realism.base is None else realism.base.frequency_hz
    for hz, ratio in _extra_resonances(data, m, c, k, dt):
        near_base = base is not None and abs(hz - base) < 0.2 * base
        found.append(Mode("base" if near_base else "X resonance", hz,
                          base if near_base else None, ratio))
    return found


def _extra_resonances(data: FrfData, m: np.ndarray, c: np.ndarray, k: np.ndarray, dt: float
                      ) -> list[tuple[float, float]]:
    """Peaks of |P_XX measured / P_XX fitted| of at least _PEAK_DB: (Hz, damping ratio)."""
    omega = 2.0 * math.pi * data.frequency_hz
    fitted = np.linalg.inv(k[None] - omega[:, None, None] ** 2 * m[None]
                           + 1j * omega[:, None, None] * c[None])
    ratio_db = 20.0 * np.log10(np.abs(_zoh_corrected(data, dt)[:, 0, 0] / fitted[:, 0, 0]))
    ratio_db[data.frequency_hz <= RIGID_FIT_HZ] = 0.0
    peaks, _ = signal.find_peaks(ratio_db, prominence=_PEAK_DB)
    found = []
    for i in peaks:
        if 0 < i < len(ratio_db) - 1:
            hz = _parabolic_peak(data.frequency_hz[i - 1:i + 2], ratio_db[i - 1:i + 2])
            widths = signal.peak_widths(ratio_db, [i], rel_height=0.5)[0][0]
            step = float(data.frequency_hz[1] - data.frequency_hz[0])
            found.append((hz, widths * step / (2.0 * hz)))
    return found


def _parabolic_peak(freq: np.ndarray, values: np.ndarray) -> float:
    """Vertex of the parabola through three equally spaced points."""
    left, centre, right = values
    denominator = left - 2.0 * centre + right
    offset = 0.0 if denominator == 0.0 else 0.5 * (left - right) / denominator
    return float(freq[1] + offset * (freq[1] - freq[0]))


def loop_margins(data: FrfData, channel: str) -> LoopMargins:
    """Crossover, phase and gain margin and |S| peak of one channel's measured loop."""
    j = CHANNELS.index(channel)
    omega = 2.0 * math.pi * data.frequency_hz
    frd = control.frd(data.loops[:, j], omega)
    gm, pm, _, w180, wc, _ = control.stability_margins(frd, returnall=True)
    peak = float(20.0 * np.log10(np.max(np.abs(data.sensitivity[:, j]))))
    if not len(wc):
        return LoopMargins(None, None, None, peak)
    top = int(np.argmax(wc))
    above = [g for g, w in zip(gm, w180, strict=True) if w > wc[top]]
    gain = None if not above else float(20.0 * np.log10(above[0]))
    return LoopMargins(float(wc[top] / (2.0 * math.pi)), float(pm[top]), gain, peak)


def _alpha(matrix: np.ndarray) -> float:
    """1 / mu(S - I/2) for one complex block per channel (upper bound of mu)."""
    n = len(matrix)
    if n == 1:
        return 1.0 / abs(matrix[0, 0] - 0.5)
    mu = slycot.ab13md(matrix - 0.5 * np.eye(n), np.ones(n, dtype=int),
                       2 * np.ones(n, dtype=int))[0]
    return 1.0 / mu


def disk_margin(sensitivity: np.ndarray, frequency_hz: np.ndarray) -> DiskMargin:
    """The balanced disk margin of input sensitivities ``sensitivity`` (F, n, n)."""
    alphas = np.array([_alpha(s) for s in sensitivity])
    i = int(np.argmin(alphas))
    alpha = float(alphas[i])
    half = alpha / 2.0
    gain = math.inf if half >= 1.0 else 20.0 * math.log10((1.0 + half) / (1.0 - half))
    return DiskMargin(alpha, gain, math.degrees(2.0 * math.atan(half)), float(frequency_hz[i]))


def analytic_plant(params: GantryParameters, y: float, frequency_hz: np.ndarray, dt: float
                   ) -> np.ndarray:
    """P_XX, P_ΘΘ (payload held) and P_YY (arm held) of the linear model under a ZOH, (F, 3).

    The conditions of ``FrfData.plant``: the X-Θ model with the payload held,
    and the payload alone, 1/(m_h s² + c_y s), on an arm its loops hold.
    """
    omega = 2.0 * math.pi * frequency_hz
    held = control.sample_system(plant(params, y, y_locked=True), dt, method="zoh")
    payload = control.sample_system(control.tf([1.0], [params.m_h, params.c_y, 0.0]), dt,
                                    method="zoh")
    xt = held.frequency_response(omega).complex
    yy = payload.frequency_response(omega).complex
    return np.column_stack([xt[0, 0], xt[1, 1], np.ravel(yy)])


@dataclasses.dataclass(frozen=True)
class FrfAnalysis:
    """Everything ``gantry-twin frf`` reports for one controller.

    Attributes:
      controller: its name. y: payload position, m.
      modes: plant resonances, measured and analytic.
      loops: margins per channel (X, yaw, Y).
      design_crossover_hz: crossovers predicted on the linear model per channel, Hz.
      disk: the MIMO disk margin at the plant input.
      coherence_min: the lowest coherence of the excited channels' signals.
      checks: the measurement's linearity checks (``FrfData.checks``).
    """

    controller: str
    y: float
    modes: list[Mode]
    loops: dict[str, LoopMargins]
    design_crossover_hz: dict[str, float]
    disk: DiskMargin
    coherence_min: float
    checks: dict[str, float]

    def as_json(self) -> dict[str, Any]:
        """The ``frf --json`` document (see docs/frequency.md)."""
        loops = {}
        for channel, margins in self.loops.items():
            loops[channel] = {**margins.as_json(),
                              "design_crossover_hz": self.design_crossover_hz[channel]}
        return {"controller": self.controller, "y": self.y,
                "modes": [dataclasses.asdict(m) for m in self.modes], "loops": loops,
                "disk_margin": {"alpha": self.disk.alpha, "gain_db": self.disk.gain_db,
                                "phase_deg": self.disk.phase_deg,
                                "frequency_hz": self.disk.frequency_hz},
                "coherence_min": self.coherence_min, "checks": self.checks}


def analyse(data: FrfData, name: str, params: GantryParameters, dt: float,
            design: Sequence[float], realism: Realism | None = None) -> FrfAnalysis:
    """Modes, margins and disk margin of one measurement; ``design``: predicted crossovers."""
    return FrfAnalysis(
        controller=name, y=data.y, modes=modes(data, params, dt, realism),
        loops={c: loop_margins(data, c) for c in CHANNELS},
        design_crossover_hz=dict(zip(CHANNELS, (float(f) for f in design), strict=True)),
        disk=disk_margin(data.t_ud, data.frequency_hz),
        coherence_min=float(np.min(data.coherence)), checks=data.checks)
