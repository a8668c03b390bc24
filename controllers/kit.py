"""The pieces a gantry control law is made of, each written once.

- :class:`Ref`, :class:`Meas`: what the runner hands a controller each tick
  (named, and still indexable like the plain sequences of earlier versions).
- Coordinate maps (X1, X2) <-> (X, Θ) <-> modal (η1, η2), eqs. (39) and (43),
  small-angle as the paper writes them; φ12(Y) and J(Y) come from
  :class:`gantry_twin.models.ModalModel`.
- :class:`AxisFeedforward`: per-axis rigid-body and friction feedforward, what a
  per-axis drive can know (the payload counted at the centre of the cross-arm).
- :class:`ModelFeedforward`: the paper's model inversion (eqs. 40-43 with the
  payload anticipation of eq. 24), payload-scheduled.
- :func:`clamp` and :func:`commit_within`: saturation at the drive ratings with
  conditional integration (anti-windup) for loops whose outputs are mixed.

Every feedforward works on hold-interval means: the set-point velocity
v + a T/2 and the mean acceleration over [t_k, t_k+1) (``Reference.rows``), so
a zero-order-hold force is exact for the rigid body. The per-tick arithmetic is
compiled (``models.compiled``) on coefficient arrays, so the native control
callback evaluates the same functions (``controllers.flat``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from gantry_twin.models import GantryParameters, ModalModel
from gantry_twin.models.analytic import modal_inertia, modal_phi12
from gantry_twin.models.compiled import compiled
from gantry_twin.models.laws import coulomb_force
from gantry_twin.models.laws import coulomb_friction as coulomb  # the controllers' name for it
from gantry_twin.models.validation import check_fields

from .pid import NO_FEEDBACK, PID, PIDGains

__all__ = [
    "CHANNELS",
    "DEFAULT_BANDWIDTH",
    "AxisFeedforward",
    "Bandwidth",
    "Meas",
    "ModelFeedforward",
    "Ref",
    "as_row",
    "axis_feedforward",
    "axis_masses",
    "clamp",
    "commit_within",
    "common_yaw",
    "common_yaw_errors",
    "coulomb",
    "model_feedforward",
    "model_modal_forces",
    "model_motors",
    "motor_forces",
]


CHANNELS = ("X", "yaw", "Y")
"""The channels loops are matched in: common mode X = (X1 + X2)/2, yaw Θ = (X1 - X2)/L_b, Y."""


@dataclasses.dataclass(frozen=True)
class Bandwidth:
    """Feedback specification shared by all loops of every controller.

    Attributes:
      crossover_hz: open-loop crossover frequency, Hz.
      phase_margin_deg: phase margin, degrees.
      integral_ratio: crossover over integrator corner frequency.
      channels: crossovers of the X (common), yaw and Y channels, Hz, for
        controllers whose loops act on channels (matched tuning); None: every
        loop at ``crossover_hz``.
    """

    crossover_hz: float = 40.0
    phase_margin_deg: float = 45.0
    integral_ratio: float = 5.0
    channels: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        check_fields(self, positive=("crossover_hz", "integral_ratio"), context="bandwidth ")
        if not 0.0 < self.phase_margin_deg < 90.0:
            raise ValueError(f"bandwidth phase_margin_deg must be in (0, 90), got "
                             f"{self.phase_margin_deg!r}")
        if self.channels is not None and (len(self.channels) != 3 or not all(
                math.isfinite(f) and f > 0.0 for f in self.channels)):
            raise ValueError(f"bandwidth channels must be three crossovers > 0 Hz, got "
                             f"{self.channels!r}")

    def channel(self, name: str) -> Bandwidth:
        """The specification of channel ``name`` (X, yaw or Y): its own crossover if set."""
        if self.channels is None:
            return self
        crossover = self.channels[CHANNELS.index(name)]
        return dataclasses.replace(self, crossover_hz=crossover, channels=None)

    def gains(self, inertia: float, on: bool = True) -> PIDGains:
        """PID gains for a loop that sees ``inertia`` (kg or kg m^2); zero when not ``on``."""
        if not on:
            return NO_FEEDBACK
        return PIDGains.from_bandwidth(inertia, self.crossover_hz, self.phase_margin_deg,
                                       self.integral_ratio)

    def describe(self) -> str:
        """The design rule with its numbers, one line."""
        if self.channels is not None:
            x, yaw, y = self.channels
            crossover = f"crossovers X {x:.1f}, yaw {yaw:.1f}, Y {y:.1f} Hz"
        else:
            crossover = f"crossover {self.crossover_hz:g} Hz"
        return (f"{crossover}, phase margin {self.phase_margin_deg:g} deg, "
                f"integrator at crossover/{self.integral_ratio:g}: kp = J wc^2 cos(PM), "
                f"kd = kp (tan(PM) + 1/{self.integral_ratio:g}) / wc, "
                f"ki = kp wc / {self.integral_ratio:g}, J the inertia the loop sees")


DEFAULT_BANDWIDTH = Bandwidth()
"""40 Hz crossover, 45 degrees of phase margin, integrator a fifth of the crossover."""


class Ref(NamedTuple):
    """Set-point of one tick: positions (m) and velocities (m/s) at t_k, and the mean
    accelerations (m/s²) over [t_k, t_k+1), of X1, X2 and Y."""

    x1: float
    x2: float
    y: float
    vx1: float
    vx2: float
    vy: float
    ax1: float
    ax2: float
    ay: float


class Meas(NamedTuple):
    """Encoder readings at t_k: positions (m) and velocities (m/s) of X1, X2 and Y."""

    x1: float
    x2: float
    y: float
    vx1: float
    vx2: float
    vy: float


def as_row(values: Sequence[float]) -> np.ndarray:
    """A set-point or encoder row as the float64 array the compiled laws take."""
    return np.asarray(values, dtype=np.float64)


@compiled
def common_yaw(a1: float, a2: float, inv_length: float) -> tuple[float, float]:
    """(X1, X2) -> (X, Θ): the common mode (a1 + a2)/2 and the yaw (a1 - a2)/L_b.

    Works alike on positions, velocities and accelerations (eq. 39's T).
    """
    return 0.5 * (a1 + a2), (a1 - a2) * inv_length


@compiled
def common_yaw_errors(ref: Sequence[float], meas: Sequence[float], inv_length: float
                      ) -> tuple[float, float, float, float]:
    """Set-point minus encoder in (X, Θ): e_X, e_Θ and their rates, m, rad, m/s, rad/s."""
    e1, e2 = ref[0] - meas[0], ref[1] - meas[1]
    r1, r2 = ref[3] - meas[3], ref[4] - meas[4]
    return 0.5 * (e1 + e2), (e1 - e2) * inv_length, 0.5 * (r1 + r2), (r1 - r2) * inv_length


@compiled
def motor_forces(f_x: float, f_theta: float, inv_length: float) -> tuple[float, float]:
    """(F_X, F_Θ) -> (F1, F2) = (F_X/2 + F_Θ/L_b, F_X/2 - F_Θ/L_b), eq. (43)'s P⁻¹."""
    return 0.5 * f_x + f_theta * inv_length, 0.5 * f_x - f_theta * inv_length


def axis_masses(p: GantryParameters) -> tuple[float, float, float]:
    """Constant mass each motor moves, X1, X2, Y, kg: the payload counted at the centre.

    A per-axis drive knows no payload position, so cross-arm and payload are
    shared equally by X1 and X2.
    """
    shared = (p.m_b + p.m_h) / 2.0
    return p.m_1 + shared, p.m_2 + shared, p.m_h


@compiled
def clamp(force: float, limit: float) -> float:
    """``force`` clamped to +-``limit``."""
    return min(max(force, -limit), limit)


def commit_within(pids: Sequence[PID], forces: Sequence[float], limits: Sequence[float]
                  ) -> None:
    """Accepts the integration of ``pids`` (after ``propose``) when no force saturates.

    For loops whose outputs are mixed into several motors: one saturated motor
    holds every integrator that feeds it.
    """
    if all(-limit <= force <= limit for force, limit in zip(forces, limits, strict=True)):
        for pid in pids:
            pid.commit()


AXIS_FIELDS = ("m_1", "m_2", "m_y", "c_g1", "c_g2", "c_y", "c_c1", "c_c2", "c_cy", "half_dt")
"""Coefficients of :func:`axis_feedforward`: the masses each motor moves (kg), viscous
(N s/m) and Coulomb (N) friction of X1, X2, Y, and half the control period (s)."""
_AXIS_HALF_DT = AXIS_FIELDS.index("half_dt")


@compiled
def axis_feedforward(c: np.ndarray, i: int, velocity: float, acceleration: float) -> float:
    """m_i a + c_g,i v + c_c,i sign(v) of axis ``i`` (0, 1, 2: X1, X2, Y) at the hold
    interval's mean velocity, N; ``c`` in ``AXIS_FIELDS`` order."""
    mean = velocity + acceleration * c[_AXIS_HALF_DT]
    return c[i] * acceleration + c[3 + i] * mean + coulomb_force(c[6 + i], mean)


class AxisFeedforward:
    """Per-axis rigid-body and friction feedforward: m_i a + c_g,i v + c_c,i sign(v).

    Args:
      params: the parameter set the controller believes.
      dt: control period, s.
    """

    def __init__(self, params: GantryParameters, dt: float) -> None:
        p = params
        self.coefficients = np.array((*axis_masses(p), p.c_g1, p.c_g2, p.c_y, p.c_c1, p.c_c2,
                                      p.c_cy, dt / 2.0))
        """In ``AXIS_FIELDS`` order."""

    def axis(self, i: int, velocity: float, acceleration: float) -> float:
        """Feedforward of axis ``i`` (0, 1, 2: X1, X2, Y) for a set-point motion, N."""
        return axis_feedforward(self.coefficients, i, velocity, acceleration)

    def forces(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """(F1, F2, Fy) feedforward for the tick's set-point, N."""
        c = self.coefficients
        return (axis_feedforward(c, 0, ref[3], ref[6]), axis_feedforward(c, 1, ref[4], ref[7]),
                axis_feedforward(c, 2, ref[5], ref[8]))


MODEL_FIELDS = ("total_mass", "unbalance", "payload_mass", "inertia_fixed", "L_b", "inv_L_b",
                "half_dt", "c_g_sum", "c_g_diff", "c_b", "k_b", "m_h", "c_y", "c_c1", "c_c2",
                "c_cy", "anticipation")
"""Coefficients of the model inversion: the modal model (``ModalModel.coefficients``),
L_b and 1/L_b (m, 1/m), T/2 (s), c_g1 + c_g2 and c_g1 - c_g2, c_b1 + c_b2 (N s/m, N m
s/rad), k_b1 + k_b2 (N m/rad), m_h (kg), c_y (N s/m), the Coulomb forces (N) and the
anticipation's sign times m_h d (kg m)."""
_M = {name: i for i, name in enumerate(MODEL_FIELDS)}
_LENGTH, _INV_LENGTH, _HALF_DT = _M["L_b"], _M["inv_L_b"], _M["half_dt"]
_CG_SUM, _CG_DIFF, _CB, _KB = _M["c_g_sum"], _M["c_g_diff"], _M["c_b"], _M["k_b"]
_MH, _CY, _CC1, _ANTICIPATION = _M["m_h"], _M["c_y"], _M["c_c1"], _M["anticipation"]


@compiled
def model_modal_forces(m: np.ndarray, ref: np.ndarray) -> tuple[float, float, float, float]:
    """(F_η1, F_η2, φ12, J) of the tick's set-point: modal forces (N, N m), m, kg m²
    (``ModelFeedforward``; ``m`` in ``MODEL_FIELDS`` order)."""
    half_dt, length, inv_length = m[_HALF_DT], m[_LENGTH], m[_INV_LENGTH]
    phi = modal_phi12(m[0], m[1], m[2], ref[2])
    _, omega = common_yaw(ref[3], ref[4], inv_length)
    common_a, alpha = common_yaw(ref[6], ref[7], inv_length)
    _, theta = common_yaw(ref[0], ref[1], inv_length)
    deta1 = 0.5 * (ref[3] + ref[4]) - phi * omega
    ddeta1 = common_a - phi * alpha
    veta1, veta2 = deta1 + ddeta1 * half_dt, omega + alpha * half_dt
    inertia = modal_inertia(m[0], m[1], m[2], m[3], ref[2])
    c11 = m[_CG_SUM]
    c12 = c11 * phi + m[_CG_DIFF] * length * 0.5
    c22 = m[_CB] + c11 * (length * length * 0.25 + phi * phi) + m[_CG_DIFF] * length * phi
    f_eta1 = m[0] * ddeta1 + c11 * veta1 + c12 * veta2
    f_eta2 = inertia * alpha + c12 * veta1 + c22 * veta2 + m[_KB] * (theta + veta2 * half_dt)
    return f_eta1, f_eta2, phi, inertia


@compiled
def model_motors(m: np.ndarray, f_eta1: float, f_eta2: float, phi: float, ref: np.ndarray
                 ) -> tuple[float, float, float]:
    """Modal forces to (F1, F2, Fy): eq. (43), anticipation, Y model and Coulomb, N."""
    half_dt = m[_HALF_DT]
    f_theta = f_eta2 - phi * f_eta1 - m[_ANTICIPATION] * ref[8]
    f1, f2 = motor_forces(f_eta1, f_theta, m[_INV_LENGTH])
    vy = ref[5] + ref[8] * half_dt
    return (f1 + coulomb_force(m[_CC1], ref[3] + ref[6] * half_dt),
            f2 + coulomb_force(m[_CC1 + 1], ref[4] + ref[7] * half_dt),
            m[_MH] * ref[8] + m[_CY] * vy + coulomb_force(m[_CC1 + 2], vy))


@compiled
def model_feedforward(m: np.ndarray, ref: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of the model inversion for the tick's set-point, N."""
    f_eta1, f_eta2, phi, _ = model_modal_forces(m, ref)
    return model_motors(m, f_eta1, f_eta2, phi, ref)


class ModelFeedforward:
    """The paper's feedforward by model inversion, in modal coordinates.

    Per tick: φ12 and J from the payload set-point, the modal forces of eqs.
    (40)-(41) (with the off-diagonal modal damping of eq. 34 kept instead of
    neglected as in eq. 37, and its (2,2) entry expanded from Φᵀ C_s Φ), eq.
    (42) for Y, back to the motors with eq. (43), plus the payload anticipation
    (F1 - F2) L_b/2 = -m_h d Ÿ (eq. 24, sign derived) and per-axis Coulomb.

    Args:
      params: the parameter set the controller believes.
      dt: control period, s.
      anticipation: sign of the payload-torque anticipation (+1 as derived, -1
        the printed eq. 24, 0 off).
    """

    def __init__(self, params: GantryParameters, dt: float, anticipation: float = 1.0) -> None:
        p = params
        self.modal = ModalModel.of(p)
        self.length = p.L_b
        self.coefficients = np.array((
            *self.modal.coefficients(), p.L_b, 1.0 / p.L_b, dt / 2.0, p.c_g1 + p.c_g2,
            p.c_g1 - p.c_g2, p.c_b1 + p.c_b2, p.k_b1 + p.k_b2, p.m_h, p.c_y, p.c_c1, p.c_c2,
            p.c_cy, anticipation * p.m_h * p.d))
        """In ``MODEL_FIELDS`` order."""

    def modal_forces(self, ref: Sequence[float]) -> tuple[float, float, float, float]:
        """(F_η1, F_η2, φ12, J) of the tick's set-point: modal forces (N, N m), m, kg m²."""
        return model_modal_forces(self.coefficients, as_row(ref))

    def motors(self, f_eta1: float, f_eta2: float, phi: float, ref: Sequence[float]
               ) -> tuple[float, float, float]:
        """Modal forces to (F1, F2, Fy): eq. (43), anticipation, Y model and Coulomb, N.

        Feedback added to ``f_eta1``, ``f_eta2`` goes through the same map.
        """
        return model_motors(self.coefficients, f_eta1, f_eta2, phi, as_row(ref))

    def forces(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """(F1, F2, Fy) feedforward for the tick's set-point, N."""
        return model_feedforward(self.coefficients, as_row(ref))
