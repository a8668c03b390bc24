"""Model-based decoupling control (section 3 of the paper).

Per tick: references and measurements go to modal coordinates (eq. 39),
η1 = X - φ12(Y) Θ (translation of the centre of mass) and η2 = Θ (rotation
about it), with φ12 = [m_h Y - (m_1 - m_2) L_b/2] / M recomputed from the
payload reference. Feedforward inverts the modal model (eqs. 40-42, with the
off-diagonal modal damping of eq. 34 kept instead of neglected as in eq. 37),
a PID acts on each of η1, η2 and Y, and the modal forces go back to F1, F2
(eq. 43). The payload's reaction torque is anticipated with
(F1 - F2) L_b/2 = -m_h d Ÿ_ref (eq. 24 with the sign of the notes).
"""

from __future__ import annotations

from collections.abc import Sequence

from gantry_twin.models import GantryParameters, yaw_modal_inertia

from .base import FeedbackLoops
from .independent import DEFAULT_BANDWIDTH, Bandwidth, coulomb
from .pid import NO_FEEDBACK, PID

__all__ = ["Decoupled"]


class Decoupled(FeedbackLoops):
    """Decoupling feedforward and modal PID feedback.

    Args:
      params: parameter set the controller believes.
      dt: control period, s.
      force_limits: motor force ranges F1, F2, Fy, N.
      bandwidth: feedback specification, the same as the baseline's.
      anticipation: sign of the payload-torque anticipation, +1 as derived,
        -1 to reproduce the printed eq. (24), 0 to switch it off.
      feedback: False leaves the feedforward alone (all gains zero), for tests.
    """

    name = "decoupled"

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, anticipation: float = 1.0,
                 feedback: bool = True) -> None:
        p = params
        self._mass = p.total_mass
        self._inertia_design = yaw_modal_inertia(p, 0.0)
        inertias = (("eta1", self._mass), ("eta2", self._inertia_design), ("Y", p.m_h))
        # eta2's gains are designed at Y = 0 and scaled by J(Y) / J(0) every tick.
        loops = tuple((name, bandwidth.gains(inertia) if feedback else NO_FEEDBACK)
                      for name, inertia in inertias)
        super().__init__(loops, tuple(PID(g, dt) for _, g in loops), bandwidth.describe())
        self._limits = tuple(force_limits)
        self._half_dt = dt / 2.0
        self._L = p.L_b
        self._mh = p.m_h
        self._unbalance = (p.m_1 - p.m_2) * p.L_b / 2.0
        self._inertia_fixed = p.J_b + p.J_h + (p.m_1 + p.m_2) * p.L_b**2 / 4.0 + p.m_h * p.d**2
        self._cg_sum, self._cg_diff = p.c_g1 + p.c_g2, p.c_g1 - p.c_g2
        self._cb, self._k = p.c_b1 + p.c_b2, p.k_b1 + p.k_b2
        self._cy = p.c_y
        self._coulomb = (p.c_c1, p.c_c2, p.c_cy)
        self._anticipation = anticipation * p.m_h * p.d

    def phi12(self, y: float) -> float:
        """Modal coupling φ12 at payload position ``y`` (m), m."""
        return (self._mh * y - self._unbalance) / self._mass

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        x1r, x2r, yr, v1r, v2r, vyr, a1r, a2r, ayr = ref
        x1, x2, y, v1, v2, vy = meas
        inv_l, half_dt = 1.0 / self._L, self._half_dt
        phi = self.phi12(yr)
        # (X1, X2) -> (X, Θ) -> (η1, η2), eq. (39); one φ12 for reference and measurement.
        theta_r, theta = (x1r - x2r) * inv_l, (x1 - x2) * inv_l
        omega_r, omega = (v1r - v2r) * inv_l, (v1 - v2) * inv_l
        alpha_r = (a1r - a2r) * inv_l
        eta1_r = 0.5 * (x1r + x2r) - phi * theta_r
        deta1_r = 0.5 * (v1r + v2r) - phi * omega_r
        eta1 = 0.5 * (x1 + x2) - phi * theta
        deta1 = 0.5 * (v1 + v2) - phi * omega
        # Feedforward on hold-interval means: velocity v + a dt/2, acceleration as given.
        ddeta1_r = 0.5 * (a1r + a2r) - phi * alpha_r
        veta1 = deta1_r + ddeta1_r * half_dt
        veta2 = omega_r + alpha_r * half_dt
        inertia = self._inertia_fixed + self._mh * yr * yr - self._mass * phi * phi
        c11 = self._cg_sum
        c12 = c11 * phi + self._cg_diff * self._L * 0.5
        # Eq. (34) expanded from Φᵀ C_s Φ (the print has c_g1 + c_g2 on the L_b φ12 term).
        c22 = (self._cb + c11 * (self._L * self._L * 0.25 + phi * phi)
               + self._cg_diff * self._L * phi)
        ff1 = self._mass * ddeta1_r + c11 * veta1 + c12 * veta2
        ff2 = inertia * alpha_r + c12 * veta1 + c22 * veta2 + self._k * (theta_r + veta2 * half_dt)
        pid1, pid2, pidy = self._pids
        f_eta1 = ff1 + pid1.propose(eta1_r - eta1, deta1_r - deta1)
        f_eta2 = ff2 + inertia / self._inertia_design * pid2.propose(theta_r - theta,
                                                                      omega_r - omega)
        # Modal forces back to the motors, eq. (43), with the payload anticipation.
        f_x = f_eta1
        f_theta = f_eta2 - phi * f_eta1 - self._anticipation * ayr
        vy_mean = vyr + ayr * half_dt
        c1, c2, cy = self._coulomb
        f1 = 0.5 * f_x + f_theta * inv_l + coulomb(c1, v1r + a1r * half_dt)
        f2 = 0.5 * f_x - f_theta * inv_l + coulomb(c2, v2r + a2r * half_dt)
        fy = (self._mh * ayr + self._cy * vy_mean + coulomb(cy, vy_mean)
              + pidy.propose(yr - y, vyr - vy))
        return self._saturate(f1, f2, fy, yr - y)

    def _saturate(self, f1: float, f2: float, fy: float, y_error: float
                  ) -> tuple[float, float, float]:
        """Clamps to the motor ranges; integrators hold while their output saturates."""
        l1, l2, ly = self._limits
        pid1, pid2, pidy = self._pids
        if -l1 <= f1 <= l1 and -l2 <= f2 <= l2:
            pid1.commit()
            pid2.commit()
        if -ly <= fy <= ly or (fy > ly and y_error < 0.0) or (fy < -ly and y_error > 0.0):
            pidy.commit()
        return (min(max(f1, -l1), l1), min(max(f2, -l2), l2), min(max(fy, -ly), ly))
