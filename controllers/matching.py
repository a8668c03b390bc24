"""Loops predicted on the linear model, and tuning matched channel by channel.

A controller's feedback is measured offline, as the pure function it is:
periodic multisine errors on the encoders (positions and velocities, in the
channels X, yaw, Y, one at a time) around an operating point at rest, its
forces' spectra over the errors' (the feedforward is constant there and drops
out). With the linearised plant under a zero-order hold
(``models.linear.plant``, python-control) that gives the loop the twin's FRF
measurement sees: the input sensitivity S = (I + K P)⁻¹ and the
loop-at-a-time L_j = 1/S_jj - 1 of each channel, and its crossover
(python-control's ``stability_margins``).

Matched tuning: the baseline keeps its industrial design; another controller
gets per-channel crossovers (``Bandwidth.channels``) corrected until its
predicted crossover in each channel equals the baseline's predicted one
(``twin.frf`` then measures both on the twin).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gantry_twin.models import GantryParameters

from .base import Controller
from .kit import CHANNELS, Bandwidth

__all__ = ["PREDICTION_PERIOD_S", "DesignError", "Prediction", "crossovers", "match", "predict"]


class DesignError(ValueError):
    """A matched design that fails for the parameters it is given (a loop with no
    crossover, a NaN in the prediction): bad input, the parameter set's."""


def _designed(what: str, design: Callable[[], Any]) -> Any:
    """``design()``, its numerical failures as a :class:`DesignError` naming ``what``."""
    try:
        return design()
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
        raise DesignError(f"the matched design of {what} fails for these parameters: "
                          f"{error}") from None

PREDICTION_PERIOD_S = 0.1
"""Period of the offline multisine, s: lines every 10 Hz from 10 to 500 Hz (the crossover is
interpolated between them by python-control's FRD spline, to 0.1 %)."""
_F_MAX_HZ = 500.0
_AMPLITUDE = (1e-7, 1e-7, 1e-7)  # m, rad, m: far below any saturation
_TOLERANCE = 0.005
_ITERATIONS = 10


@dataclasses.dataclass(frozen=True)
class Prediction:
    """The predicted loops of a controller at the excited lines.

    Attributes:
      frequency_hz: lines, Hz, (F,).
      sensitivity: input sensitivity S = (I + K P)⁻¹ in channels, (F, 3, 3).
    """

    frequency_hz: np.ndarray
    sensitivity: np.ndarray

    @property
    def loops(self) -> np.ndarray:
        """Loop-at-a-time L_j = 1/S_jj - 1, (F, 3)."""
        return 1.0 / np.diagonal(self.sensitivity, axis1=1, axis2=2) - 1.0

    def crossover_hz(self, channel: str) -> float:
        """Highest frequency where |L_j| = 1 (python-control on the FRD), Hz; nan if none."""
        import control  # a second to import: only when a loop is predicted
        omega = 2.0 * math.pi * self.frequency_hz
        loop = control.frd(self.loops[:, CHANNELS.index(channel)], omega)
        wc = control.stability_margins(loop, returnall=True)[4]
        return float(np.max(wc) / (2.0 * math.pi)) if len(wc) else math.nan


def _unit_multisine(lines: np.ndarray, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit-peak-line multisine and its exact time derivative (per unit of 1/period)."""
    count = len(lines)
    phases = -math.pi * np.arange(count) * (np.arange(count) - 1) / count
    spectrum = np.zeros(samples // 2 + 1, dtype=complex)
    spectrum[lines] = np.exp(1j * phases)
    value = np.fft.irfft(spectrum, n=samples)
    rate = np.fft.irfft(spectrum * 2j * math.pi * np.arange(samples // 2 + 1), n=samples)
    scale = 1.0 / np.max(np.abs(value))
    return value * scale, rate * scale


def _feedback(controller: Controller, params: GantryParameters, y: float, dt: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lines Hz, K_position, K_velocity): channel forces over channel errors, (F, 3, 3)."""
    samples = round(PREDICTION_PERIOD_S / dt)
    lines = np.arange(1, math.floor(_F_MAX_HZ * PREDICTION_PERIOD_S) + 1)
    value, rate = _unit_multisine(lines, samples)
    rate = rate / PREDICTION_PERIOD_S
    half = params.L_b / 2.0
    ref = (0.0, 0.0, y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    gains = np.zeros((2, len(lines), 3, 3), dtype=complex)
    for kind in range(2):  # 0: position errors, 1: velocity errors
        for j in range(3):
            amplitude = _AMPLITUDE[j]
            error = np.zeros((2 * samples, 6))
            column = (value if kind == 0 else rate) * amplitude
            error[:, 3 * kind + j] = np.tile(column, 2)
            forces = _drive(controller, ref, error, half)
            spectrum = np.fft.rfft(forces[samples:], axis=0)[lines]
            excitation = np.fft.rfft(column)[lines]
            gains[kind, :, :, j] = spectrum / excitation[:, None]
    return lines / PREDICTION_PERIOD_S, gains[0], gains[1]


def _drive(controller: Controller, ref: Sequence[float], error: np.ndarray, half: float
           ) -> np.ndarray:
    """Channel forces (F_X, F_Θ, F_Y) for channel errors (X, Θ, Y and their rates)."""
    controller.reset()
    out = np.zeros((len(error), 3))
    for k, (ex, et, ey, rx, rt, ry) in enumerate(error.tolist()):
        meas = (ref[0] - ex - half * et, ref[1] - ex + half * et, ref[2] - ey,
                -rx - half * rt, -rx + half * rt, -ry)
        f1, f2, fy = controller.update(ref, meas)
        out[k] = (f1 + f2, (f1 - f2) * half, fy)
    controller.reset()
    return out


def predict(controller: Controller, params: GantryParameters, dt: float, y: float = 0.0
            ) -> Prediction:
    """The loops of ``controller`` on the linear model of ``params`` (payload at ``y``)."""
    import control

    from gantry_twin.models.linear import plant
    frequency, k_position, k_velocity = _feedback(controller, params, y, dt)
    model = plant(params, y)
    n = 3
    both = control.ss(model.A, model.B, np.vstack([model.C, model.C @ model.A]),
                      np.zeros((2 * n, n)))
    discrete = control.sample_system(both, dt, method="zoh")
    response = discrete.frequency_response(2.0 * math.pi * frequency).complex
    p_position = np.moveaxis(response[:n], -1, 0)
    p_velocity = np.moveaxis(response[n:], -1, 0)
    loop = k_position @ p_position + k_velocity @ p_velocity
    sensitivity = np.linalg.inv(np.eye(n)[None] + loop)
    return Prediction(frequency, sensitivity)


def crossovers(controller: Controller, params: GantryParameters, dt: float, y: float = 0.0
               ) -> tuple[float, float, float]:
    """Predicted crossovers of the X, yaw and Y channels, Hz."""
    prediction = predict(controller, params, dt, y)
    return tuple(prediction.crossover_hz(c) for c in CHANNELS)  # type: ignore[return-value]


Build = Callable[[Bandwidth], Controller]


def match(build: Build, targets: Sequence[float], params: GantryParameters, dt: float,
          bandwidth: Bandwidth, free: Sequence[str] = CHANNELS) -> Bandwidth:
    """Per-channel crossovers that put ``build``'s predicted crossovers on ``targets``.

    Secant steps in log-log, channel by channel: each design crossover in
    ``free`` moves by the log-ratio of target over predicted divided by the
    elasticity seen in the last step (1 at first: a loop's crossover moves with
    its design's), until each is within 0.5 %; the other channels keep their
    targets as designs.
    """
    design = np.log(np.asarray(targets, dtype=float))
    goal = design.copy()
    index = [CHANNELS.index(c) for c in free]
    previous: tuple[np.ndarray, np.ndarray] | None = None
    for _ in range(_ITERATIONS):
        spec = dataclasses.replace(bandwidth, channels=tuple(float(f) for f in np.exp(design)))
        predicted = np.log(crossovers(build(spec), params, dt))
        miss = goal - predicted
        if np.all(np.abs(miss[index]) <= _TOLERANCE):
            return spec
        slope = np.ones(3)
        if previous is not None:
            step = design - previous[0]
            with np.errstate(divide="ignore", invalid="ignore"):
                seen = (predicted - previous[1]) / step
            slope = np.where(np.abs(step) > 1e-12, np.clip(seen, 0.1, 3.0), 1.0)
        previous = (design.copy(), predicted)
        design[index] += miss[index] / slope[index]
    return dataclasses.replace(bandwidth, channels=tuple(float(f) for f in np.exp(design)))


@functools.lru_cache(maxsize=64)
def baseline_crossovers(params: GantryParameters, dt: float, bandwidth: Bandwidth
                        ) -> tuple[float, float, float]:
    """Predicted channel crossovers of the baseline (independent) with ``bandwidth``, Hz."""
    from .independent import IndependentAxis

    limits = (math.inf, math.inf, math.inf)
    return crossovers(IndependentAxis(params, dt, limits, bandwidth), params, dt)


Factory = Callable[..., Controller]


@functools.lru_cache(maxsize=64)
def _matched_spec(factory: Factory, params: GantryParameters, dt: float, bandwidth: Bandwidth,
                  free: tuple[str, ...]) -> Bandwidth:
    targets = bandwidth.channels or baseline_crossovers(params, dt, bandwidth)
    limits = (math.inf, math.inf, math.inf)
    return match(lambda spec: factory(params, dt, limits, spec), targets, params, dt, bandwidth,
                 free)


def matched(factory: Factory, free: tuple[str, ...] = CHANNELS) -> Factory:
    """``factory`` with the crossovers of channels ``free`` matched to the baseline's
    (see :func:`match`)."""

    @functools.wraps(factory)
    def build(params: GantryParameters, dt: float, force_limits: Sequence[float],
              bandwidth: Bandwidth) -> Controller:
        spec = _designed(getattr(factory, "__name__", "a controller"),
                         lambda: _matched_spec(factory, params, dt, bandwidth, free))
        controller = factory(params, dt, force_limits, spec)
        controller.design += (f"; {', '.join(free)} matched to the baseline's predicted "
                              "crossovers")
        return controller

    return build


MATCHED_COUPLING_INTEGRAL = 1.0
"""Integral gain of the matched cross-coupling over the mean X loop's: the
differential mode's integral action tripled, below the crossover."""


@functools.lru_cache(maxsize=64)
def _coupling_ratio(params: GantryParameters, dt: float, bandwidth: Bandwidth) -> float:
    from scipy.optimize import brentq

    from .schemes import CrossCoupled

    target = baseline_crossovers(params, dt, bandwidth)[1]
    limits = (math.inf, math.inf, math.inf)

    def excess(kp_ratio: float) -> float:
        build = CrossCoupled(params, dt, limits, bandwidth,
                             ratios=(kp_ratio, MATCHED_COUPLING_INTEGRAL, 0.0))
        return predict(build, params, dt).crossover_hz("yaw") / target - 1.0

    return float(brentq(excess, 0.0, 1.0, xtol=1e-3))


def matched_cross_coupled(params: GantryParameters, dt: float, force_limits: Sequence[float],
                          bandwidth: Bandwidth) -> Controller:
    """Cross-coupling with the baseline's yaw crossover: a PI coupling whose
    proportional ratio is solved so the predicted yaw crossover is the baseline's
    (its integral ``MATCHED_COUPLING_INTEGRAL``); X and Y are the baseline's loops."""
    from .schemes import CrossCoupled

    ratio = _designed("cross-coupling", lambda: _coupling_ratio(params, dt, bandwidth))
    controller = CrossCoupled(params, dt, force_limits, bandwidth,
                              ratios=(ratio, MATCHED_COUPLING_INTEGRAL, 0.0))
    controller.design += "; coupling kp solved for the baseline's predicted yaw crossover"
    return controller
