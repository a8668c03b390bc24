"""Which samples the estimators fit, and the commanded forces they fit them to.

- :func:`rows`: the intervals of a program's phases, cut by rule (settling,
  standstill, whole detent pitches);
- :func:`taper`: the weights of the steady-state fits, zero at each window's edges;
- :func:`without_detent`: the commanded forces plus the mapped detent force,
  so that no window needs to average the detent out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

import numpy as np
import scipy.signal

from gantry_twin.controllers.compensation import Compensation
from gantry_twin.twin import Recording

from .program import Phase, Program
from .signals import STANDSTILL_M_S, Signals

__all__ = [
    "lomb_scargle",
    "oscillation_columns",
    "phases",
    "ringing_frequency",
    "rows",
    "taper",
    "whole_pitches",
    "without_detent",
]


def phases(program: Program, kinds: Iterable[str], axes: tuple[int, ...]) -> list[Phase]:
    """The phases of ``kinds`` of the moves of ``axes``: the windows a fit uses, in order."""
    kinds = set(kinds)
    return [p for p in program.phases if p.kind in kinds and p.axes == axes]


def rows(signals: Signals, program: Program, kinds: Iterable[str], axes: tuple[int, ...],
         settle: float, moving: tuple[int, ...] = (), pitch: tuple[int, float] | None = None,
         drop: int | None = None, lag: float = 0.0) -> np.ndarray:
    """Intervals of the phases of ``kinds`` for moves of ``axes``, cut by rule.

    Every rule reads the set-point, never a measurement: a selection on noisy
    readings would keep or drop rows by their noise. ``moving`` lists axes that
    must slide: set-point speed of at least STANDSTILL_M_S + |set-point
    acceleration| ``lag`` (s), the loops' velocity lag where an acceleration starts.
    ``pitch`` (axis, m): each window that spans a detent pitch of that axis is cut
    to whole pitches (:func:`whole_pitches`). ``drop``: the index (in :func:`phases`) of a
    window left out, for the jackknife.
    """
    picked = [signals.window(p.start, p.end, settle)
              for i, p in enumerate(phases(program, kinds, axes)) if i != drop]
    if pitch is not None:
        picked = [whole_pitches(signals, window, *pitch) for window in picked]
    index = np.concatenate(picked) if picked else np.arange(0)
    for axis in moving:
        band = STANDSTILL_M_S + np.abs(signals.set_acceleration[index, axis]) * lag
        index = index[np.abs(signals.set_velocity[index, axis]) >= band]
    if len(index) < 50:
        raise ValueError("an identification window kept fewer than 50 samples")
    return index


def taper(index: np.ndarray) -> np.ndarray:
    """Hann weights sin²(π (k + 1)/(n + 1)) over each run of consecutive samples of
    ``index`` (a window of n samples), for the steady-state fits.

    A loop's D term acts on the change of the reading error, so over a window its
    force sums to k_d times the error's change between the window's first and last
    samples: two readings' noise, about 1 mN per window at the campaign's settings,
    which a uniformly weighted mean keeps whole. Weights that vanish at both edges
    spread it over the window instead (the spread of c_cy and c_y over 48 seeds of
    ``--realism encoder``: three times smaller).
    """
    if len(index) == 0:
        return np.zeros(0)
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    parts = []
    for run in np.split(np.arange(len(index)), breaks):
        k = np.arange(1, len(run) + 1)
        parts.append(np.sin(np.pi * k / (len(run) + 1)) ** 2)
    return np.concatenate(parts)


def whole_pitches(signals: Signals, window: np.ndarray, axis: int, pitch: float
                   ) -> np.ndarray:
    """``window`` cut to the longest whole number of detent pitches it travels, if any.

    At cruise the set-point does not accelerate, but the detent force the loops
    only partly reject makes the axis do, at the pitch's passing frequency, and
    no friction fit has an inertia term: over whole pitches that motion is
    periodic and its inertia force averages out of the fit; over a fraction of
    one it leaks into c_c and c_g (+3 % on c_g). A window shorter than a pitch is
    a slow cruise, where the loops reject the detent force with no motion to speak of.
    """
    if len(window) == 0:
        return window
    travel = np.abs(signals.set_position[window, axis] - signals.set_position[window[0], axis])
    whole = math.floor(travel[-1] / pitch)
    return window if whole < 1 else window[travel < whole * pitch]


def without_detent(recording: Recording, compensation: Compensation) -> Recording:
    """The commanded forces plus the mapped detent force over each hold interval.

    Newton's law pairs the held command with the interval's mean acceleration, so
    the detent force is taken at the interval's mid position (the mean of the two
    encoder readings), tick by tick, before any averaging over ticks.
    """
    force = recording.force.copy()
    middle = recording.position.copy()
    middle[:-1] = 0.5 * (recording.position[1:] + recording.position[:-1])
    for i, detent in enumerate(compensation.cogging):
        if detent is not None:
            force[:, i] += detent.force(middle[:, i])
    return dataclasses.replace(recording, force=force)


def ringing_frequency(time: np.ndarray, residual: np.ndarray, band: tuple[float, float] = (
        10.0, 150.0), significance: float = 30.0) -> float | None:
    """Frequency of a lightly damped mode ringing through constant-velocity windows, Hz.

    A base mode the accelerations excite (the encoders read against the base) still rings
    when a cruise window starts; over a window of a few periods its force does not average
    out of a friction fit. Its frequency is the highest peak of the residual's
    Lomb-Scargle periodogram (the windows have gaps) in ``band``, if it stands
    ``significance`` times above the median; None without such a peak.
    """
    frequency = np.linspace(*band, 2000)
    power = lomb_scargle(time, residual - residual.mean(), frequency)
    peak = int(np.argmax(power))
    if power[peak] < significance * float(np.median(power)):
        return None
    return float(frequency[peak])


def lomb_scargle(time: np.ndarray, values: np.ndarray, frequency: np.ndarray) -> np.ndarray:
    """scipy's ``lombscargle`` power (no floating mean, "power" units) at ``frequency``
    (Hz, a uniform grid) of samples at ``time`` (s) on a uniform grid with gaps.

    The periodogram's sums over the samples, Σ y e^(iωt) and Σ e^(2iωt), are Fourier
    sums of the gap-filled series at uniformly spaced frequencies: a chirp z-transform
    gives all of them in O(N log N) instead of scipy's N x M matrices (a campaign's
    residuals hold 10^5 samples: 2.3 s a call against 0.01 s, the same power to 1e-8).
    Times off a uniform grid go to scipy.
    """
    step = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    ticks = np.rint((time - time[0]) / step).astype(np.int64) if step > 0.0 else None
    uniform = len(frequency) > 1 and np.allclose(np.diff(frequency), frequency[1] - frequency[0])
    if ticks is None or not uniform or np.max(np.abs(time - time[0] - ticks * step)) > (
            1e-6 * step):
        return scipy.signal.lombscargle(time, values, 2.0 * math.pi * frequency)
    omega = 2.0 * math.pi * frequency
    weight = 1.0 / len(time)

    def sums(samples: np.ndarray, scale: float) -> np.ndarray:
        series = np.zeros(int(ticks[-1]) + 1)
        series[ticks] = samples
        start = np.exp(-1j * scale * omega[0] * step)
        ratio = np.exp(1j * scale * (omega[1] - omega[0]) * step)
        return (scipy.signal.czt(series, len(omega), ratio, start)
                * np.exp(1j * scale * omega * time[0]) * weight)

    moment = sums(values, 1.0)  # Σ w y e^(iωt)
    double = sums(np.ones(len(time)), 2.0)  # Σ w e^(2iωt)
    tau = 0.5 * np.arctan2(double.imag, double.real)
    cos, sin = np.cos(tau), np.sin(tau)
    yc = cos * moment.real + sin * moment.imag
    ys = cos * moment.imag - sin * moment.real
    floor = np.finfo(float).epsneg
    cc = np.maximum(0.5 + 0.5 * np.abs(double), floor)
    ss = np.maximum(1.0 - cc, floor)
    return 2.0 * (yc * yc / cc + ys * ys / ss) * len(time) / 4.0


def oscillation_columns(time: np.ndarray, frequency: float | None) -> dict[str, np.ndarray]:
    """Nuisance columns of a mode at ``frequency`` (Hz; None: no columns): each window
    (a run of ``time`` without gaps) gets its own sine and cosine, and the same times t
    for the decay."""
    if frequency is None:
        return {}
    omega = 2.0 * math.pi * frequency
    breaks = np.flatnonzero(np.diff(time) > 1.5 * float(np.median(np.diff(time)))) + 1
    columns = {}
    for w, part in enumerate(np.split(np.arange(len(time)), breaks)):
        t = time[part] - time[part[0]]
        for name, wave in (("sin", np.sin(omega * t)), ("cos", np.cos(omega * t))):
            for order, envelope in ((0, 1.0), (1, t / max(float(t[-1]), 1e-12))):
                column = np.zeros(len(time))
                column[part] = envelope * wave
                columns[f"mode {w} {name} {order}"] = column
    return columns
