"""Detent and friction maps from slow traverses, as a drive's commissioning does.

Each axis traverses its stroke at constant speed forth and back under the
bench's PID loops (X1 and X2 together, the payload held; then the payload,
the carriages held), and the commanded force is read against the encoder.
At constant speed and far below the loops' crossover the command balances
what the axis meets: F(q, ±v) = -F_detent(q) ± c(q) with c(q) = c_c(q) + c_g(q) v.
So, on a common position grid,

- the half sum (F+ + F-)/2 = -F_detent(q): its pitch is the strongest peak of
  the spatial spectrum (not assumed), refined with amplitude, phase and a second
  harmonic by nonlinear least squares;
- the half difference (F+ - F-)/2 = c(q): its mean, and the relative ripple
  with the wavelength found the same way.

A map (and a second detent harmonic) is kept only when its peak is significant
against the noise (``spectral``: Fisher's test over the band at level 1e-3):
a machine without detent gets no detent map, one without ripple no ripple map.

For X1 and X2 this is exact in the quasi-static limit: the two motors must
cancel the disturbances' total force and their torque, two equations for two
forces, so each motor's command is its own axis' disturbance.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from gantry_twin.controllers.compensation import AXES, Compensation, DetentMap, FrictionMap
from gantry_twin.controllers.setpoint import Reference

from .bench import Bench
from .spectral import LEVEL, harmonic_p_value, strongest_peak

__all__ = ["MAP_SPEED_M_S", "MapFits", "identify_maps"]

MAP_SPEED_M_S = 0.0405
"""Traverse speed, m/s: a 24 mm pitch then passes at 1.7 Hz, far below the loops' 40 Hz.

Not 0.04: at the 10 kHz control rate that is 40 encoder counts (0.1 µm) a tick, so the
reading's quantisation error barely changes from tick to tick and drifts with the loops'
nanometre tracking error into a slow pattern locked to position, which the loops answer
with a force the traverse reads as a map (an X1 ripple of 0.004 % at 6 mm, p = 4·10⁻⁵,
on one seed of 16 under encoder noise alone; gone with the quantisation removed).
At 40.5 counts a tick the error alternates from tick to tick, and each 0.1 mm cell's
mean (about 25 ticks) averages it out."""
_GRID_M = 1e-4
_RAMP_S = 0.3
_MIN_PERIODS = 2.0


@dataclasses.dataclass(frozen=True)
class MapFits:
    """What the traverses gave: the compensation (only the harmonics the data show), per
    axis the mean friction force, and the significance test of each map by axis."""

    compensation: Compensation
    friction_mean_N: tuple[float, float, float]
    speed_m_s: float
    significance: dict[str, dict[str, dict[str, Any]]] = dataclasses.field(
        default_factory=dict)

    def as_json(self, truth: Any = None) -> dict[str, Any]:
        """``{"cogging": {axis: {...}}, "friction": {axis: {...}}, "significance": {...}}``
        with ``"true"`` beside each map when ``truth`` (a ``models.realism.Realism``) is
        given; ``"significance"`` has every axis's test, kept or not."""
        out = self.compensation.as_dict()
        out["significance"] = self.significance
        for i, axis in enumerate(AXES):
            if axis in out["friction"]:
                out["friction"][axis]["mean_N"] = self.friction_mean_N[i]
        if truth is None:
            return out
        cogging, friction = truth.cogging, truth.friction
        for i, axis in enumerate(AXES):
            if cogging is not None and axis in out["cogging"]:
                out["cogging"][axis]["true"] = {"pitch_m": cogging.pitch,
                                                "amplitude_N": cogging.amplitude[i],
                                                "phase_rad": cogging.phase[i]}
            if friction is not None and axis in out["friction"]:
                out["friction"][axis]["true"] = {"wavelength_m": friction.wavelength,
                                                 "amplitude": friction.amplitude,
                                                 "phase_rad": friction.phase[i]}
        return out


def _traverse(stroke: float, rate_hz: float, moving: tuple[bool, bool, bool]) -> Reference:
    """Forth from -stroke to +stroke and back, at MAP_SPEED_M_S, smooth ramps."""
    from gantry_twin.controllers.profiles import s_curve_ramp

    v = MAP_SPEED_M_S
    cruise = (2.0 * stroke - v * _RAMP_S) / v
    leg = 2.0 * _RAMP_S + cruise
    t = np.arange(0.0, 2.0 * leg + 0.2, 1.0 / rate_hz)
    ramp = s_curve_ramp(v, _RAMP_S)

    def profile(time: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p1, v1, a1 = ramp.sample(time)
        p2, v2, a2 = ramp.sample(time - _RAMP_S - cruise)
        p3, v3, a3 = ramp.sample(time - leg)
        p4, v4, a4 = ramp.sample(time - leg - _RAMP_S - cruise)
        return p1 - p2 - p3 + p4 - stroke, v1 - v2 - v3 + v4, a1 - a2 - a3 + a4

    p, vel, acc = profile(t)
    zeros = np.zeros_like(t)
    cols = [(p, vel, acc) if m else (zeros, zeros, zeros) for m in moving]
    return Reference(time=t, position=np.column_stack([c[0] for c in cols]),
                     velocity=np.column_stack([c[1] for c in cols]),
                     acceleration=np.column_stack([c[2] for c in cols]),
                     motion_start=0.0, motion_end=float(t[-1]))


def _passes(position: np.ndarray, force: np.ndarray, velocity: np.ndarray, stroke: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(grid, F forth, F back) on a common grid over the cruise parts of both passes."""
    margin = MAP_SPEED_M_S * _RAMP_S
    grid = np.arange(-stroke + margin, stroke - margin, _GRID_M)
    out = []
    for sense in (1.0, -1.0):
        cruise = sense * velocity > 0.9 * MAP_SPEED_M_S
        out.append(cell_means(grid, _GRID_M, position[cruise], force[cruise]))
    return grid, out[0], out[1]


def cell_means(grid: np.ndarray, cell: float, q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The mean of the samples ``f`` whose positions ``q`` fall in each cell of width
    ``cell`` (m) centred on ``grid``; a cell no sample reaches is interpolated.

    At the traverse speed about 25 control ticks cross each cell: their mean keeps all
    of them, where interpolating at the cell centre keeps the two nearest and their
    noise (a detent amplitude 1.5 % off on one seed of ``--realism paper``, 0.01 % with
    the means).
    """
    index = np.floor((q - grid[0]) / cell + 0.5).astype(int)
    inside = (index >= 0) & (index < len(grid))
    counts = np.bincount(index[inside], minlength=len(grid))
    sums = np.bincount(index[inside], weights=f[inside], minlength=len(grid))
    reached = counts > 0
    if reached.sum() < 2:
        raise ValueError("a map traverse reached fewer than two cells of its grid")
    means = np.zeros(len(grid))
    means[reached] = sums[reached] / counts[reached]
    return np.interp(grid, grid[reached], means[reached])


def _fit_detent(grid: np.ndarray, detent: np.ndarray) -> tuple[DetentMap | None, dict[str, Any]]:
    """The detent map where the half sum shows one (:mod:`spectral`), and the test."""
    span = grid[-1] - grid[0]
    peak = strongest_peak(detent, _GRID_M, 4 * _GRID_M, span / _MIN_PERIODS)
    test = {**peak.as_dict(), "kept": peak.significant}
    if not peak.significant:
        return None, test
    second = harmonic_p_value(detent, _GRID_M, peak.period / 2.0)
    test["second_harmonic_p_value"] = second
    orders = (1, 2) if second < LEVEL else (1,)

    def model(x: np.ndarray) -> np.ndarray:
        angle = 2.0 * math.pi * grid / x[0]
        return x[-1] + sum(x[2 * i - 1] * np.sin(i * angle + x[2 * i]) for i in orders)

    start = [peak.period, *(v for i in orders for v in _harmonic(grid, detent, peak.period, i)),
             float(detent.mean())]
    x = least_squares(lambda x: model(x) - detent, start, x_scale="jac").x
    a1, f1 = _positive(x[1], x[2])
    a2, f2 = _positive(x[3], x[4]) if len(orders) == 2 else (0.0, 0.0)
    return DetentMap(pitch_m=float(x[0]), amplitude_N=a1, phase_rad=f1, amplitude2_N=a2,
                     phase2_rad=f2), test


def _harmonic(grid: np.ndarray, signal: np.ndarray, period: float, order: int
              ) -> tuple[float, float]:
    """(amplitude, phase) of A sin(2π order q/period + φ) by linear least squares."""
    angle = 2.0 * math.pi * order * grid / period
    basis = np.column_stack([np.sin(angle), np.cos(angle), np.ones_like(grid)])
    s, c, _ = np.linalg.lstsq(basis, signal, rcond=None)[0]
    return float(math.hypot(s, c)), float(math.atan2(c, s))


def _positive(amplitude: float, phase: float) -> tuple[float, float]:
    if amplitude < 0.0:
        amplitude, phase = -amplitude, phase + math.pi
    return float(amplitude), float(math.remainder(phase, 2.0 * math.pi))


def _fit_friction(grid: np.ndarray, friction: np.ndarray
                  ) -> tuple[FrictionMap | None, float, dict[str, Any]]:
    """The friction ripple where the half difference shows one, its mean, and the test."""
    mean = float(friction.mean())
    span = grid[-1] - grid[0]
    peak = strongest_peak(friction, _GRID_M, 10 * _GRID_M, span / _MIN_PERIODS)
    test = {**peak.as_dict(), "kept": peak.significant}
    if not peak.significant:
        return None, mean, test
    amplitude, phase = _harmonic(grid, friction, peak.period, 1)
    return FrictionMap(wavelength_m=peak.period, amplitude=float(amplitude / mean),
                       phase_rad=phase), mean, test


def identify_maps(bench: Bench) -> MapFits:
    """Both traverses on ``bench``'s machine, and the maps they show."""
    stroke = bench.stroke - 0.005
    cogging: list[DetentMap | None] = [None] * 3
    friction: list[FrictionMap | None] = [None] * 3
    means = [0.0, 0.0, 0.0]
    tests: dict[str, dict[str, dict[str, Any]]] = {"cogging": {}, "friction": {}}
    for moving, axes in (((True, True, False), (0, 1)), ((False, False, True), (2,))):
        reference = _traverse(stroke, bench.rate_hz, moving)
        recording = bench.record(f"traverse_{'y' if moving[2] else 'x'}",
                                 bench.loops(feedforward=True), reference, "map traverse")
        for i in axes:
            grid, forth, back = _passes(recording.position[:, i], recording.force[:, i],
                                        recording.velocity[:, i], stroke)
            cogging[i], tests["cogging"][AXES[i]] = _fit_detent(grid, -(forth + back) / 2.0)
            friction[i], means[i], tests["friction"][AXES[i]] = _fit_friction(
                grid, (forth - back) / 2.0)
    return MapFits(Compensation(tuple(cogging), tuple(friction)),  # type: ignore[arg-type]
                   tuple(means), MAP_SPEED_M_S, tests)  # type: ignore[arg-type]


def significance_lines(document: dict[str, Any]) -> str:
    """One line per axis and map of the tests behind ``document`` (``MapFits.as_json``):
    what was kept, the peak's period and p-value, the level; for a compensation file."""
    lines = []
    for kind, label in (("cogging", "detent"), ("friction", "friction ripple")):
        for axis, test in document.get("significance", {}).get(kind, {}).items():
            verdict = "kept" if test["kept"] else "none (not significant)"
            lines.append(f"{axis} {label}: {verdict}; strongest peak at "
                         f"{test['period'] * 1e3:.3f} mm, p = {test['p_value']:.3g} "
                         f"(level {test['level']:g}, {test['bins']} bins)")
    return "\n".join(lines)
