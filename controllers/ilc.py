"""Iterative learning control: a feedforward learned from trial to trial of one move.

f_{k+1} = Q (f_k + L e_k), one sample per control tick, in the coordinates of
one of three structures (:data:`STRUCTURES`):

- ``per-axis``: a learning loop per motor on its own tracking error, X1, X2, Y
  (the industrial master/master drive with ILC);
- ``modal``: the decoupled coordinates η1 (X common, at the centre of mass),
  η2 (yaw) and Y, with φ12(Y) of the parameters the controller believes,
  recomputed from the payload set-point every tick (eq. 39; forces back
  through eq. 43);
- ``cross-coupled``: the synchronisation error X1 - X2 alone, its force fed
  to the motors with opposite signs (+f/2 on F1, -f/2 on F2; Van Dijk, Tinsel
  and Schrijver's scheme).

The design (:func:`design_ilc`) takes the process sensitivity P S measured in
closed loop (``twin.frf``: T_yd, the encoder output over a force added at the
plant input, which is where the feedforward enters) and its coherence:

- L of channel j is gain / (P S)_jj over the band where the coherence is at
  least ``coherence_min`` (lines in between that fall short are interpolated),
  held at its lowest line's value below the band (a PID loop's P S falls as
  ω there: learning slows but does not turn) and zero above. It is a
  frequency-sampled FIR (inverse FFT of that response on the measurement's
  line spacing, Tukey window), centred on its middle tap and applied
  non-causally with ``scipy.signal.fftconvolve``: the whole trial is known.
- Q is a Butterworth low-pass run forwards and backwards
  (``scipy.signal.sosfiltfilt``): zero phase, magnitude |H|².

Before learning, the monotonic-convergence figure max |Q (1 - L (P S)_jj)| over
the band is evaluated per channel on the measured FRF with the FIR actually
built, and the largest singular value of Q (I - L P S) over the lines every
channel shares (``mimo``: what the coupling between channels does to it). A
figure of 1 or more fails the condition (:attr:`IlcDesign.warnings`).

Pure numpy/scipy: no MuJoCo, no twin import.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

from gantry_twin.models import GantryParameters, ModalModel

from .kit import common_yaw, motor_forces

__all__ = ["CHANNEL_NAMES", "DEFAULT_COHERENCE", "DEFAULT_GAIN", "DEFAULT_Q_CUTOFF_HZ",
           "DEFAULT_Q_ORDER", "STRUCTURES", "IlcDesign", "channel_errors", "channel_maps",
           "coherence_per_channel", "design_ilc", "motor_feedforward", "process_sensitivity",
           "zero_feedforward"]

STRUCTURES = ("per-axis", "modal", "cross-coupled")
CHANNEL_NAMES = {"per-axis": ("X1", "X2", "Y"), "modal": ("X", "yaw", "Y"),
                 "cross-coupled": ("sync",)}
"""The learning channels of each structure (the keys of the convergence figures)."""
DEFAULT_GAIN = 0.5
"""Learning gain: the share of a repeating error removed per trial where L P S = gain.
Half leaves a factor two of margin on the measured P S's magnitude and adds to the
error floor at most 1 + gain/(2 - gain) = 1.33 times the noise's variance."""
DEFAULT_Q_CUTOFF_HZ = 100.0
"""Cut-off of Q's Butterworth, Hz: what the measured, linear loop does not show sets it.
A stage starting from rest breaks away from its bristles, and a feedforward learned
above about 100 Hz there over-learns the breakaway from trial to trial: on the
ballbar under a realism nothing was tuned for (tests/test_ilc.py) the maximum radius
error falls to 35 % of trial 0's by trial 7 with 300 Hz and then grows again (60 % at
trial 10), ends at 24 % with 150 Hz and at 20 % with 100 Hz, still falling. The cost:
the detent's first harmonic at 2 m/s on a 24 mm pitch (83 Hz) is learned at
|Q| = 0.68, so about half of it stays."""
DEFAULT_Q_ORDER = 2
"""Order of Q's Butterworth (run twice by filtfilt: |H|², a fourth-order roll-off)."""
DEFAULT_COHERENCE = 0.9
"""Lowest coherence of the output with the excitation of a line L inverts P S at."""
_TUKEY_ALPHA = 0.5


def channel_maps(structure: str, params: GantryParameters, y: np.ndarray | float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(E, G) with channel error = E (e1, e2, ey) and motor forces = G f_channel.

    E is (..., c, 3) and G (..., 3, c) for the payload positions ``y`` (m), c the
    structure's channels; built from ``kit``'s maps applied to unit vectors.
    """
    if structure not in STRUCTURES:
        raise ValueError(f"ILC structure must be one of {', '.join(STRUCTURES)}, "
                         f"got {structure!r}")
    y = np.asarray(y, dtype=float)
    inv = 1.0 / params.L_b
    to_xt = np.array(common_yaw(np.eye(2)[0], np.eye(2)[1], inv))  # (X, Θ) from (x1, x2)
    to_motors = np.array(motor_forces(np.eye(2)[0], np.eye(2)[1], inv))  # (F1, F2) from (F_X, F_Θ)
    shape = y.shape
    e = np.zeros((*shape, 3, 3))
    g = np.zeros((*shape, 3, 3))
    e[..., 2, 2] = g[..., 2, 2] = 1.0
    if structure == "per-axis":
        e[..., :2, :2] = g[..., :2, :2] = np.eye(2)
        return e, g
    if structure == "modal":
        phi = ModalModel.of(params).phi12(y)
        modal = np.zeros((*shape, 2, 2))  # η = T (X, Θ), T = [[1, -φ12], [0, 1]]
        modal[..., 0, 0] = modal[..., 1, 1] = 1.0
        modal[..., 0, 1] = -phi
        e[..., :2, :2] = modal @ to_xt
        # (F_X, F_Θ) = Tᵀ (F_η1, F_η2): F_Θ = F_η2 - φ12 F_η1, as the decoupled controller maps them
        g[..., :2, :2] = to_motors @ np.swapaxes(modal, -1, -2)
        return e, g
    sync_e = np.zeros((*shape, 1, 3))
    sync_g = np.zeros((*shape, 3, 1))
    sync_e[..., 0, :2] = (1.0, -1.0)
    sync_g[..., :2, 0] = (0.5, -0.5)
    return sync_e, sync_g


def process_sensitivity(structure: str, params: GantryParameters, t_yd: np.ndarray,
                        y: float) -> np.ndarray:
    """P S in the structure's channels, (F, c, c), from the measured T_yd (F, 3, 3)
    in the FRF's channels X, yaw, Y (``twin.frf``) with the payload at ``y`` (m)."""
    inv = 1.0 / params.L_b
    x_from = np.linalg.inv(np.array(common_yaw(np.eye(2)[0], np.eye(2)[1], inv)))
    f_from = np.linalg.inv(np.array(motor_forces(np.eye(2)[0], np.eye(2)[1], inv)))
    out_map = np.eye(3)
    in_map = np.eye(3)
    out_map[:2, :2] = x_from  # (x1, x2) from (X, Θ)
    in_map[:2, :2] = f_from  # (F_X, F_Θ) from (F1, F2)
    motors = out_map @ t_yd @ in_map
    e, g = channel_maps(structure, params, y)
    return e @ motors @ g


def channel_errors(structure: str, params: GantryParameters, tracking_error: np.ndarray,
                   y_ref: np.ndarray) -> np.ndarray:
    """The structure's channel errors, (n, c), from motor tracking errors (n, 3), m."""
    e, _ = channel_maps(structure, params, y_ref)
    return np.einsum("ncj,nj->nc", e, tracking_error)


def motor_feedforward(structure: str, params: GantryParameters, channels: np.ndarray,
                      y_ref: np.ndarray) -> np.ndarray:
    """Motor forces (F1, F2, Fy), (n, 3), of channel forces (n, c), N."""
    _, g = channel_maps(structure, params, y_ref)
    return np.einsum("njc,nc->nj", g, channels)


@dataclasses.dataclass(frozen=True)
class IlcDesign:
    """The learning filters of one structure and what they promise.

    Attributes:
      structure: one of :data:`STRUCTURES`. channels: its channel names.
      rate_hz: control rate, Hz. gain: learning gain. q_cutoff_hz, q_order: Q's Butterworth.
      taps: L's FIR per channel, (c, m), centred on tap m // 2.
      band_hz: (lowest, highest) coherent line per channel, Hz.
      convergence: max over the band of |Q (1 - L P S)| per channel, and ``mimo``.
    """

    structure: str
    channels: tuple[str, ...]
    rate_hz: float
    gain: float
    q_cutoff_hz: float
    q_order: int
    taps: np.ndarray
    band_hz: tuple[tuple[float, float], ...]
    convergence: dict[str, float]

    @property
    def warnings(self) -> list[str]:
        """One line per figure of 1 or more: learning may grow the error there."""
        return [f"ILC {self.structure}: max |Q (1 - L P S)| of {name} is {value:.3g} >= 1 "
                "over the band: monotonic convergence is not guaranteed"
                for name, value in self.convergence.items() if not value < 1.0]

    @property
    def convergent(self) -> bool:
        """Every figure below 1."""
        return not self.warnings

    def q_filter(self, values: np.ndarray) -> np.ndarray:
        """Q applied along the trial (axis 0): zero phase."""
        sos = signal.butter(self.q_order, self.q_cutoff_hz, fs=self.rate_hz, output="sos")
        return signal.sosfiltfilt(sos, values, axis=0)

    def learning_filter(self, errors: np.ndarray) -> np.ndarray:
        """L applied to channel errors (n, c) along the trial, non-causally."""
        centre = self.taps.shape[1] // 2
        n = errors.shape[0]
        return np.column_stack([
            signal.fftconvolve(errors[:, j], self.taps[j])[centre:centre + n]
            for j in range(errors.shape[1])])

    def update(self, feedforward: np.ndarray, errors: np.ndarray) -> np.ndarray:
        """f_{k+1} = Q (f_k + L e_k) in the channels, (n, c), N (N m for none: every
        channel of every structure is a force)."""
        return self.q_filter(feedforward + self.learning_filter(errors))

    def as_dict(self) -> dict[str, object]:
        """The design's figures (no taps), for JSON and the saved file."""
        return {"structure": self.structure, "gain": self.gain,
                "q_cutoff_hz": self.q_cutoff_hz, "q_order": self.q_order,
                "band_hz": {name: list(band) for name, band in
                            zip(self.channels, self.band_hz, strict=True)},
                "convergence": self.convergence}


def _fir(frequency: np.ndarray, inverse: np.ndarray, coherent: np.ndarray, rate_hz: float
         ) -> tuple[np.ndarray, tuple[float, float]]:
    """Frequency-sampled FIR of ``inverse`` at the coherent lines: (taps, band)."""
    good = np.flatnonzero(coherent)
    if len(good) < 2:
        raise ValueError("ILC: fewer than two lines of the FRF are coherent enough to invert")
    lo, hi = frequency[good[0]], frequency[good[-1]]
    spacing = float(np.min(np.diff(frequency)))
    m = 2 * round(rate_hz / spacing / 2.0)
    grid = np.fft.rfftfreq(m, 1.0 / rate_hz)
    f_good, v_good = frequency[good], inverse[good]
    inside = (grid >= lo) & (grid <= hi)
    response = np.zeros(len(grid), dtype=complex)
    response[inside] = (np.interp(grid[inside], f_good, v_good.real)
                        + 1j * np.interp(grid[inside], f_good, v_good.imag))
    response[grid < lo] = v_good[0]
    response[0] = response[0].real  # the DC line of a real filter
    taps = np.fft.fftshift(np.fft.irfft(response, m)) * signal.windows.tukey(m, _TUKEY_ALPHA)
    return taps, (float(lo), float(hi))


def _centred_response(taps: np.ndarray, frequency: np.ndarray, rate_hz: float) -> np.ndarray:
    """The response of a filter centred on tap m // 2 (non-causal), at ``frequency``."""
    _, h = signal.freqz(taps, worN=frequency, fs=rate_hz)
    return h * np.exp(2j * np.pi * frequency * (len(taps) // 2) / rate_hz)


def design_ilc(structure: str, params: GantryParameters, frequency_hz: np.ndarray,
               t_yd: np.ndarray, coherence: np.ndarray, y: float, rate_hz: float, *,
               gain: float = DEFAULT_GAIN, q_cutoff_hz: float = DEFAULT_Q_CUTOFF_HZ,
               q_order: int = DEFAULT_Q_ORDER,
               coherence_min: float = DEFAULT_COHERENCE) -> IlcDesign:
    """L and Q of ``structure`` from a measured FRF, and the convergence figures.

    Args:
      structure: one of :data:`STRUCTURES`.
      params: what the controller believes (L_b, and φ12 for ``modal``).
      frequency_hz: the measured lines, Hz, (F,).
      t_yd: encoder output over the force added at the plant input in the FRF's
        channels X, yaw, Y, (F, 3, 3) (``FrfData.t_yd``).
      coherence: per line, the coherence of the encoder output with the
        excitation of channel X, yaw, Y, (F, 3) (:func:`coherence_per_channel`).
      y: payload position of the measurement, m.
      rate_hz: control rate, Hz.
      gain: learning gain (0, 2); q_cutoff_hz, q_order: Q; coherence_min: see the module.
    """
    if not 0.0 < gain < 2.0:
        raise ValueError(f"ILC learning gain must be within (0, 2), got {gain!r}")
    if not 0.0 < q_cutoff_hz < rate_hz / 2.0:
        raise ValueError(f"ILC Q cut-off must be within (0, {rate_hz / 2.0:g}) Hz, "
                         f"got {q_cutoff_hz!r}")
    ps = process_sensitivity(structure, params, t_yd, y)
    names = CHANNEL_NAMES[structure]
    # X1, X2, X, yaw and sync mix the X and yaw experiments; Y is its own.
    xt_ok = np.min(coherence[:, :2], axis=1) >= coherence_min
    masks = [coherence[:, 2] >= coherence_min if name == "Y" else xt_ok for name in names]
    taps, bands, responses = [], [], []
    for j, mask in enumerate(masks):
        fir, band = _fir(frequency_hz, gain / ps[:, j, j], mask, rate_hz)
        taps.append(fir)
        bands.append(band)
        responses.append(_centred_response(fir, frequency_hz, rate_hz))
    sos = signal.butter(q_order, q_cutoff_hz, fs=rate_hz, output="sos")
    _, h = signal.sosfreqz(sos, worN=frequency_hz, fs=rate_hz)
    q = np.abs(h) ** 2
    learned = np.stack(responses, axis=1)  # (F, c)
    figures: dict[str, float] = {}
    for j, (name, mask) in enumerate(zip(names, masks, strict=True)):
        within = mask & (frequency_hz >= bands[j][0]) & (frequency_hz <= bands[j][1])
        figures[name] = float(np.max(q[within] * np.abs(1.0 - learned[within, j]
                                                           * ps[within, j, j])))
    if len(names) > 1:
        shared = np.logical_and.reduce(masks)
        residual = np.eye(len(names)) - learned[:, :, None] * ps
        sigma = np.linalg.svd(residual[shared], compute_uv=False)[:, 0]
        figures["mimo"] = float(np.max(q[shared] * sigma))
    return IlcDesign(structure, names, rate_hz, gain, q_cutoff_hz, q_order, np.array(taps),
                     tuple(bands), figures)


def zero_feedforward(structure: str, ticks: int) -> np.ndarray:
    """The feedforward of trial 0: nothing learned yet, (ticks, c)."""
    return np.zeros((ticks, len(CHANNEL_NAMES[structure])))


def coherence_per_channel(coherence: np.ndarray) -> np.ndarray:
    """(F, 3): the coherence of the encoder output with the excitation per excited
    channel, from ``FrfData.coherence`` (F, 2, 3). P S = T_yd is the output over the
    excitation; the plant input's coherence is low wherever the loop rejects the
    excitation (S small), which says nothing of T_yd."""
    return np.asarray(coherence)[:, 1, :]
