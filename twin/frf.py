"""Frequency responses measured on the twin as a drive's FRF tool measures them.

The stage runs in closed loop under its controller (the X axes are free:
there is no open-loop operating point to measure at), and a periodic
multisine force d is added at the plant input of one channel at a time, in
the same coordinates for every controller:

- ``X``: the common force F_X = F1 + F2 (d/2 on each motor);
- ``yaw``: the torque F_Θ = (F1 - F2) L_b/2 (+-d/L_b on the motors);
- ``Y``: the payload motor's force.

Outputs are the encoders in the same coordinates, X = (X1 + X2)/2,
Θ = (X1 - X2)/L_b and Y. From the cross and auto spectra (``scipy.signal``,
one segment per period, H1) each experiment gives a column of T_ud (plant
input over d: the input sensitivity) and of T_yd (output over d); the plant is
P = T_yd T_ud⁻¹ (the indirect method) and the loop of channel j, broken at the
plant input with the other loops closed, is L_j = 1/T_ud[j, j] - 1.

Friction is beaten by motion, not by amplitude: both X axes slide at a bias
velocity through the whole measurement, so their Coulomb force is a constant
that drops out of the spectra, and the payload slides during its own
experiment; while X and yaw are measured it stays at ``y``, held by static
friction (the paper's stiction is a lock, so the X-Θ plant is measured with Y
locked, which is what eq. (33)'s J(Y) describes). The excitation is sized so
that its velocity stays well under the bias (no reversal: checked, reported)
and its force a few per cent of the ratings (linear drives).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers.base import Controller
from gantry_twin.controllers.feedforward import Feedforward
from gantry_twin.controllers.profiles import s_curve_ramp
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.models.validation import check_fields

from .machine import GantryTwin
from .runner import DEFAULT_CONTROL_RATE_HZ, Fault, simulate
from .scenarios import STROKE_M
from .supervision import DEFAULT_LIMITS

__all__ = ["CHANNELS", "DEFAULT_EXCITATION", "QUICK_EXCITATION", "Excitation", "FrfData",
           "measure_frf", "multisine"]

CHANNELS = ("X", "yaw", "Y")
"""Measurement channels: common mode, yaw, payload (forces N, N m, N; outputs m, rad, m)."""
_RAMP_S = 0.2


@dataclasses.dataclass(frozen=True)
class Excitation:
    """A periodic multisine at the plant input, one channel after the other.

    Attributes:
      f_min_hz, f_max_hz: band of the excited lines, Hz (lines at multiples of
        1/period_s).
      period_s: period of the multisine, s (the frequency resolution's inverse).
      periods: periods measured per channel (spectral averages).
      settle_periods: periods run before, per channel, for transients to die.
      rms: RMS of the force per channel X, yaw, Y: N, N m, N. 40 N on X is
        2.7 % of one motor's 1500 N per motor, and moves X by a few um around crossover.
      bias_velocity: sliding speed of X (always) and of Y (in its experiment), m/s.
    """

    f_min_hz: float = 1.0
    f_max_hz: float = 500.0
    period_s: float = 1.0
    periods: int = 3
    settle_periods: int = 1
    rms: tuple[float, float, float] = (40.0, 8.0, 10.0)
    bias_velocity: float = 0.015

    def __post_init__(self) -> None:
        check_fields(self, positive=("f_min_hz", "f_max_hz", "period_s", "bias_velocity"),
                     context="excitation ")
        if not self.f_min_hz < self.f_max_hz:
            raise ValueError("excitation f_min_hz must be below f_max_hz")
        if not (isinstance(self.periods, int) and self.periods >= 2):
            raise ValueError(f"excitation periods must be an integer >= 2, got {self.periods!r}")
        if not (isinstance(self.settle_periods, int) and self.settle_periods >= 1):
            raise ValueError("excitation settle_periods must be an integer >= 1")
        if len(self.rms) != 3 or not all(r > 0.0 for r in self.rms):
            raise ValueError(f"excitation rms must be three values > 0, got {self.rms!r}")

    @property
    def segment_s(self) -> float:
        """Duration of one channel's experiment, s."""
        return (self.settle_periods + self.periods) * self.period_s

    def lines(self) -> np.ndarray:
        """Excited harmonics of 1/period_s: the integers k with f_min <= k/T <= f_max."""
        first = math.ceil(self.f_min_hz * self.period_s - 1e-9)
        last = math.floor(self.f_max_hz * self.period_s + 1e-9)
        return np.arange(first, last + 1)


DEFAULT_EXCITATION = Excitation()
"""1-500 Hz at 1 Hz, three measured periods after one of settling, per channel."""
QUICK_EXCITATION = Excitation(f_min_hz=2.0, period_s=0.5, periods=2)
"""2-500 Hz at 2 Hz, two measured periods: crossovers to a fraction of a per cent, in
4.5 s simulated (compare and paper print them)."""


def multisine(lines: np.ndarray, samples: int) -> np.ndarray:
    """One period of a unit-RMS multisine over harmonics ``lines`` with Schroeder phases.

    Equal amplitudes, phases -π k (k - 1)/K: a crest factor near 1.7 instead of
    the sqrt(2 K) of equal phases, so the same RMS stays further from the ratings.
    """
    count = len(lines)
    k = np.arange(1, count + 1)
    phases = -math.pi * k * (k - 1) / count
    spectrum = np.zeros(samples // 2 + 1, dtype=complex)
    spectrum[lines] = np.exp(1j * phases)
    period = np.fft.irfft(spectrum, n=samples)
    return period / np.sqrt(np.mean(period**2))


@dataclasses.dataclass(frozen=True)
class FrfData:
    """What one measurement produced, at the excited frequencies.

    Attributes:
      frequency_hz: excited lines, Hz, (F,).
      t_ud: plant input over excitation, [f, i, j] for output channel i and
        excited channel j (the input sensitivity S_i), (F, 3, 3).
      t_yd: encoder output over excitation, m/N, rad/(N m) ..., (F, 3, 3).
      coherence: coherence of the plant input and of the output with the
        excitation in the excited channel, [f, 0 or 1, j], (F, 2, 3).
      y: payload position while X and yaw were measured, m.
      checks: what the linearity depends on: the slowest X speed over the bias
        (> 0: X never reversed), the payload's largest speed while it should
        be held, the largest force over its rating.
      fault: why the run stopped early, or None.
    """

    frequency_hz: np.ndarray
    t_ud: np.ndarray
    t_yd: np.ndarray
    coherence: np.ndarray
    y: float
    checks: dict[str, float]
    fault: Fault | None = None

    @property
    def plant_xt(self) -> np.ndarray:
        """The X-Θ plant P = T_yd T_ud⁻¹ (the indirect method), payload held, (F, 2, 2)."""
        return self.t_yd[:, :2, :2] @ np.linalg.inv(self.t_ud[:, :2, :2])

    @property
    def plant(self) -> np.ndarray:
        """Diagonal of the plant, P_XX, P_ΘΘ (payload held) and P_YY (arm held by its
        loops: T_yd / T_ud of the Y experiment), (F, 3)."""
        xt = self.plant_xt
        return np.column_stack([xt[:, 0, 0], xt[:, 1, 1],
                                self.t_yd[:, 2, 2] / self.t_ud[:, 2, 2]])

    @property
    def sensitivity(self) -> np.ndarray:
        """Loop-at-a-time input sensitivity S_j = T_ud[j, j], (F, 3)."""
        return np.diagonal(self.t_ud, axis1=1, axis2=2)

    @property
    def loops(self) -> np.ndarray:
        """Loop-at-a-time open loops L_j = 1/S_j - 1 (the others closed), (F, 3)."""
        return 1.0 / self.sensitivity - 1.0


def _ramp(v: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return s_curve_ramp(v, _RAMP_S).sample(t)


def _plan(excitation: Excitation, y: float, rate_hz: float, rail_spacing: float
          ) -> tuple[Reference, np.ndarray, np.ndarray]:
    """Set-points, per-tick excitation in channels (n, 3) and in motor forces (n, 3)."""
    per_period = round(excitation.period_s * rate_hz)
    if abs(per_period - excitation.period_s * rate_hz) > 1e-6:
        raise ValueError("excitation period_s must be a whole number of control periods")
    segment = per_period * (excitation.settle_periods + excitation.periods)
    n = 3 * segment
    t = np.arange(n) / rate_hz
    v = excitation.bias_velocity
    x, vx, ax = _ramp(v, t)
    x -= x[-1] / 2.0  # the X stroke is centred on 0
    sense = -1.0 if y > 0.0 else 1.0  # the payload slides away from the nearer stroke end
    yy, vy, ay = _ramp(sense * v, t - 2 * segment / rate_hz)
    travel = v * excitation.segment_s
    if abs(y) > STROKE_M or abs(y + sense * travel) > STROKE_M:
        raise ValueError(f"--y {y:g} m: the payload must stay within +-{STROKE_M} m while it "
                         f"slides {travel * 1e3:.0f} mm for the Y experiment")
    position = np.column_stack([x, x, y + yy])
    reference = Reference(time=t, position=position, velocity=np.column_stack([vx, vx, vy]),
                          acceleration=np.column_stack([ax, ax, ay]), motion_start=0.0,
                          motion_end=float(t[-1]))
    unit = multisine(excitation.lines(), per_period)
    channels = np.zeros((n, 3))
    for j, rms in enumerate(excitation.rms):
        start = j * segment
        channels[start:start + segment, j] = rms * np.tile(unit, segment // per_period)
    inv = 1.0 / rail_spacing
    motors = np.column_stack([channels[:, 0] / 2 + channels[:, 1] * inv,
                              channels[:, 0] / 2 - channels[:, 1] * inv, channels[:, 2]])
    return reference, channels, motors


def _spectra(d: np.ndarray, z: np.ndarray, per_period: int, lines: np.ndarray,
             coherence: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """H1 = S_dz / S_dd at ``lines``, and the coherence of z with d when asked."""
    from scipy import signal  # half a second to import: only when measuring
    options: dict[str, Any] = {"fs": 1.0, "window": "boxcar", "nperseg": per_period,
                               "noverlap": 0, "detrend": "constant"}
    _, s_dd = signal.welch(d, **options)
    _, s_dz = signal.csd(d, z, **options)
    if not coherence:
        return s_dz[lines] / s_dd[lines], None
    with np.errstate(invalid="ignore", divide="ignore"):  # bins without excitation
        _, gamma = signal.coherence(d, z, **options)
    return s_dz[lines] / s_dd[lines], gamma[lines]


def measure_frf(twin: GantryTwin, controller: Controller, y: float = 0.0,
                excitation: Excitation = DEFAULT_EXCITATION,
                control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ) -> FrfData:
    """Measures T_ud and T_yd of ``controller`` on ``twin`` with the payload at ``y`` (m).

    One run of three experiments (X, yaw, Y), each ``excitation.settle_periods``
    periods of settling and ``excitation.periods`` measured ones. A fault stops
    the run; the data are then empty and ``fault`` says why.
    """
    length = twin.rail_spacing
    reference, channels, motors = _plan(excitation, y, control_rate_hz, length)
    recording = simulate(twin, Feedforward(controller, motors, "FRF excitation"), reference,
                         control_rate_hz=control_rate_hz, limits=DEFAULT_LIMITS)
    lines = excitation.lines()
    frequency = lines / excitation.period_s
    per_period = round(excitation.period_s * control_rate_hz)
    segment = len(reference.time) // 3
    if recording.fault is not None:
        empty = np.zeros((0, 3, 3), dtype=complex)
        return FrfData(frequency[:0], empty, empty, np.zeros((0, 2, 3)), y, {},
                       recording.fault)
    f = recording.force
    u = np.column_stack([f[:, 0] + f[:, 1], (f[:, 0] - f[:, 1]) * length / 2, f[:, 2]])
    e = recording.tracking_error
    out = -np.column_stack([(e[:, 0] + e[:, 1]) / 2, (e[:, 0] - e[:, 1]) / length, e[:, 2]])
    t_ud = np.zeros((len(lines), 3, 3), dtype=complex)
    t_yd = np.zeros_like(t_ud)
    coherence = np.zeros((len(lines), 2, 3))
    for j in range(3):
        window = slice(j * segment + excitation.settle_periods * per_period, (j + 1) * segment)
        d = channels[window, j]
        for i in range(3):
            t_ud[:, i, j], gamma_u = _spectra(d, u[window, i], per_period, lines, i == j)
            t_yd[:, i, j], gamma_y = _spectra(d, out[window, i], per_period, lines, i == j)
            if gamma_u is not None and gamma_y is not None:
                coherence[:, 0, j], coherence[:, 1, j] = gamma_u, gamma_y
    checks = _checks(recording.velocity, f, twin.force_limits, excitation.bias_velocity,
                     round(2 * _RAMP_S * control_rate_hz), 2 * segment)
    return FrfData(frequency, t_ud, t_yd, coherence, y, checks)


def _checks(velocity: np.ndarray, force: np.ndarray, limits: Sequence[float], bias: float,
            ramp_ticks: int, held_ticks: int) -> dict[str, float]:
    """The linearity conditions of the measurement, measured (ramps left out)."""
    x_speed = velocity[ramp_ticks:, :2].min() / bias
    held = np.abs(velocity[:held_ticks, 2]).max()
    usage = float(np.max(np.abs(force) / np.asarray(limits)))
    return {"x_speed_min_over_bias": float(x_speed), "y_held_speed_max_m_s": float(held),
            "force_max_over_rating": usage}
