"""Bristle stiffness and damping from a multisine at standstill, as drives measure it.

Held at rest by the bench's loops, an axis whose guides are in pre-sliding is a
mass on the bristles: F = m x'' + sigma1 x' + sigma0 x for displacements well
inside the pre-sliding range. A Schroeder multisine of a few newtons (far
below break-away) is added to the loops' command; from the commanded force
(the drives' lag undone) and the encoder, the dynamic stiffness
K(jw) = F(jw) / X(jw) = sigma0 - m w^2 + j sigma1 w at the excited lines gives
sigma0 and m from its real part and sigma1 from its imaginary part, by linear
least squares. The loops do not enter: K is the plant's, whatever holds it.
Coherent averaging over whole periods takes the encoder's counts and noise
out (0.2 um of motion against 0.1 um counts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gantry_twin.controllers import IndependentAxis
from gantry_twin.controllers.setpoint import Reference

from .bench import Bench
from .signals import applied_force

__all__ = ["AMPLITUDE_N", "LINES_HZ", "bristles"]

PERIOD_S = 0.5
LINES_HZ = np.arange(60.0, 400.0, 2.0)
"""Excited lines, Hz: above the base mode and the loops' crossover, around the bristle modes
(sqrt(sigma0 / m): 100-160 Hz here)."""
AMPLITUDE_N = 2.0
"""Peak of the multisine, N: a tenth of the break-away force, so the bristles stay linear."""
_SETTLE_S = 0.3
_PERIODS = 4


def _multisine(rate_hz: float) -> np.ndarray:
    """One period of a Schroeder-phased multisine at LINES_HZ, peak AMPLITUDE_N."""
    t = np.arange(round(PERIOD_S * rate_hz)) / rate_hz
    k = np.arange(1, len(LINES_HZ) + 1)
    phases = -math.pi * k * (k - 1) / len(LINES_HZ)
    signal = np.sum(np.sin(2.0 * math.pi * LINES_HZ[:, None] * t + phases[:, None]), axis=0)
    return AMPLITUDE_N * signal / np.max(np.abs(signal))


class _Excited:
    """The bench's loops with the multisine added on ``axes`` after the settling time."""

    def __init__(self, loops: IndependentAxis, axes: Sequence[int], rate_hz: float) -> None:
        self._loops = loops
        # X1 and X2 in opposition: the net force on the base is zero, so its mode (which the
        # encoders read against) stays still; the cross-arm's yaw spring is 1/300 of sigma0.
        self._axes = tuple((i, -1.0 if i == 1 else 1.0) for i in axes)
        self._signal = _multisine(rate_hz).tolist()
        self._start = round(_SETTLE_S * rate_hz)
        self._k = 0
        self.name, self.loops, self.design = "standstill", loops.loops, loops.design

    def reset(self) -> None:
        self._loops.reset()
        self._k = 0

    def excitation(self, ticks: int) -> np.ndarray:
        """The forces added to the loops' at each of ``ticks`` ticks, N, (ticks, 3)."""
        out = np.zeros((ticks, 3))
        signal = np.array(self._signal)
        k = np.arange(ticks) - self._start
        for i, sign in self._axes:
            out[:, i] = np.where(k >= 0, sign * signal[k % len(signal)], 0.0)
        return out

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        forces = list(self._loops.update(ref, meas))
        k = self._k - self._start
        self._k += 1
        if k >= 0:
            for i, sign in self._axes:
                forces[i] += sign * self._signal[k % len(self._signal)]
        return forces[0], forces[1], forces[2]


def bristles(bench: Bench, axes: Sequence[int]) -> dict[int, tuple[float, float] | None]:
    """(sigma0 in N/m, sigma1 in N s/m) of each axis in ``axes``, excited together; None
    for an axis that shows no mass on a spring (a contact that does not deflect, as
    Coulomb's ideal law: the multisine then moves it by less than the encoder resolves)."""
    rate = bench.rate_hz
    n_period = round(PERIOD_S * rate)
    ticks = round(_SETTLE_S * rate) + (_PERIODS + 1) * n_period
    zeros = np.zeros((ticks, 3))
    reference = Reference(np.arange(ticks) / rate, zeros, zeros.copy(), zeros.copy(), 0.0,
                          (ticks - 1) / rate)
    recording = bench.record(f"standstill_{'y' if 2 in axes else 'x'}",
                             _Excited(bench.loops(), axes, rate), reference,
                             "standstill excitation")
    force = (recording.force if bench.drive is None
             else applied_force(recording.force, bench.drive, 1.0 / rate))
    # The force of a tick acts over its interval: pair it with the mid-interval position.
    position = 0.5 * (recording.position[1:] + recording.position[:-1])
    used = slice(ticks - 1 - _PERIODS * n_period, ticks - 1)
    bins = np.round(LINES_HZ * PERIOD_S).astype(int)
    omega = 2.0 * math.pi * LINES_HZ
    out: dict[int, tuple[float, float] | None] = {}
    for i in axes:
        f = np.fft.rfft(force[used, i].reshape(_PERIODS, n_period).mean(axis=0))[bins]
        x = np.fft.rfft(position[used, i].reshape(_PERIODS, n_period).mean(axis=0))[bins]
        stiffness = f / x
        basis = np.column_stack([np.ones_like(omega), -omega**2])
        real = np.linalg.lstsq(basis, stiffness.real, rcond=None)[0]
        damping = float(np.sum(stiffness.imag * omega) / np.sum(omega**2))
        model = basis @ real + 1j * damping * omega
        # 0.2-0.5 on LuGre contacts (the base and the cross-arm add what the model lacks),
        # 0.998 on a rigid stick, where F/X is the encoder's noise.
        misfit = float(np.linalg.norm(stiffness - model) / np.linalg.norm(stiffness))
        plausible = real[0] > 0.0 and real[1] > 0.0 and damping >= 0.0 and misfit < 0.8
        out[i] = (float(real[0]), damping) if plausible else None
    return out
