"""The other schemes of the paper's survey (section 1), built from the kit.

- :class:`MasterSlave`: X1 follows the set-point, X2 follows X1's measured
  position (Giam, Tan and Huang, 2007);
- :class:`CrossCoupled`: independent loops plus a coupling loop on the
  synchronisation error, fed to both motors in opposite senses (Koren's
  cross-coupled control, 1980);
- :class:`YawLoop`: the industrial "gantry mode" of Beckhoff and Aerotech
  drives: a common-mode loop on X = (X1 + X2)/2 and a yaw loop on
  Θ = (X1 - X2)/L_b, with per-axis feedforward and no payload model.

Every loop follows the same specification (:class:`Bandwidth`) on the inertia it sees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gantry_twin.models import GantryParameters, ModalModel
from gantry_twin.models.compiled import compiled

from .base import FeedbackLoops
from .independent import IndependentAxis
from .kit import (
    DEFAULT_BANDWIDTH,
    AxisFeedforward,
    Bandwidth,
    as_row,
    axis_feedforward,
    clamp,
    common_yaw_errors,
    motor_forces,
)
from .pid import PID, PIDGains, pid_bank, pid_propose, pid_update

__all__ = ["COUPLING_RATIO", "CrossCoupled", "MasterSlave", "YawLoop", "cross_coupled_law",
           "master_slave_law", "yaw_loop_law"]

COUPLING_RATIO = 0.5
"""Cross-coupling gains over the mean X loop's: 0.5 doubles the differential-mode gain."""


@compiled
def master_slave_law(c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
                     meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of :class:`MasterSlave`, N: ``c`` is 1 when X1's correction is shared
    (0: the classic scheme), the force limits F1, F2 (N), the per-axis feedforward's
    coefficients; X2's error is against X1's measurement."""
    axis = c[3:]
    ff1 = axis_feedforward(axis, 0, ref[3], ref[6])
    ff2 = axis_feedforward(axis, 1, ref[4], ref[7])
    ffy = axis_feedforward(axis, 2, ref[5], ref[8])
    e1, r1, e2, r2 = ref[0] - meas[0], ref[3] - meas[3], meas[0] - meas[1], meas[3] - meas[4]
    fy = pid_update(gains, state, 2, ref[2] - meas[2], ref[5] - meas[5], ffy)
    if c[0] == 0.0:  # the classic scheme: each loop on its own error alone
        return (pid_update(gains, state, 0, e1, r1, ff1), pid_update(gains, state, 1, e2, r2, ff2),
                fy)
    master = pid_propose(gains, state, 0, e1, r1)
    f1, f2 = ff1 + master, ff2 + master + pid_propose(gains, state, 1, e2, r2)
    l1, l2 = c[1], c[2]
    if -l1 <= f1 <= l1 and -l2 <= f2 <= l2:  # one saturated motor holds both integrators
        state[0, 0], state[1, 0] = state[0, 1], state[1, 1]
    return clamp(f1, l1), clamp(f2, l2), fy


@compiled
def cross_coupled_law(c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
                      meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of :class:`CrossCoupled`, N: ``c`` is the force limits F1, F2 (N) and
    the per-axis feedforward's coefficients; loop 3 of the banks is the coupling."""
    axis = c[2:]
    e1, r1, e2, r2 = ref[0] - meas[0], ref[3] - meas[3], ref[1] - meas[1], ref[4] - meas[4]
    coupling = pid_propose(gains, state, 3, e1 - e2, r1 - r2)
    f1 = pid_update(gains, state, 0, e1, r1, axis_feedforward(axis, 0, ref[3], ref[6]) + coupling)
    f2 = pid_update(gains, state, 1, e2, r2, axis_feedforward(axis, 1, ref[4], ref[7]) - coupling)
    if abs(f1) < c[0] and abs(f2) < c[1]:  # either motor at its rating holds the coupling
        state[3, 0] = state[3, 1]
    return f1, f2, pid_update(gains, state, 2, ref[2] - meas[2], ref[5] - meas[5],
                              axis_feedforward(axis, 2, ref[5], ref[8]))


@compiled
def yaw_loop_law(c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
                 meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of :class:`YawLoop`, N: ``c`` is 1/L_b (1/m), the force limits F1, F2
    (N) and the per-axis feedforward's coefficients."""
    inv_length, l1, l2, axis = c[0], c[1], c[2], c[3:]
    e_x, e_theta, r_x, r_theta = common_yaw_errors(ref, meas, inv_length)
    f1, f2 = motor_forces(pid_propose(gains, state, 0, e_x, r_x),
                          pid_propose(gains, state, 1, e_theta, r_theta), inv_length)
    f1 = f1 + axis_feedforward(axis, 0, ref[3], ref[6])
    f2 = f2 + axis_feedforward(axis, 1, ref[4], ref[7])
    if -l1 <= f1 <= l1 and -l2 <= f2 <= l2:  # one saturated motor holds both integrators
        state[0, 0], state[1, 0] = state[0, 1], state[1, 1]
    fy = pid_update(gains, state, 2, ref[2] - meas[2], ref[5] - meas[5],
                    axis_feedforward(axis, 2, ref[5], ref[8]))
    return clamp(f1, l1), clamp(f2, l2), fy


class MasterSlave(IndependentAxis):
    """Per-axis loops; the slave X2's position and velocity set-point is X1's measurement.

    Both axes keep the set-point's per-axis feedforward, so the slave is not
    late by a loop's lag in the rigid-body force, only in its correction. With
    ``share_correction`` (the built-in) the master's correction force goes to
    the slave's motor too, as gantry drives in master-slave mode feed the
    master's force command to the slave: the master's loop then moves the whole
    gantry (the X channel) and the slave's loop only its yaw, so each channel
    has a loop of its own. Without it (the classic scheme) the slave's one loop
    serves both channels, and no pair of X loops gives the baseline's X and yaw
    crossovers at once (yaw over X stays above 2.7 against the baseline's 1.65).
    Channel crossovers (matched tuning), when set, design the master from the
    X channel's and the slave from the yaw channel's.
    """

    flat = staticmethod(master_slave_law)

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, share_correction: bool = True) -> None:
        super().__init__(params, dt, force_limits, bandwidth)
        self.name = "master-slave"
        self.design += "; X2's set-point is X1's encoder (master X1, slave X2)"
        if share_correction:
            self.design += ", X1's correction force fed to X2 as well"
        axis = AxisFeedforward(params, dt).coefficients
        self._law = np.array((float(share_correction), *force_limits[:2], *axis))

    def axis_bandwidths(self, bandwidth: Bandwidth) -> tuple[Bandwidth, Bandwidth, Bandwidth]:
        """Master X1 on the X channel's crossover, slave X2 on the yaw channel's, Y on Y's."""
        return bandwidth.channel("X"), bandwidth.channel("yaw"), bandwidth.channel("Y")

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        return master_slave_law(self._law, *self._bank, as_row(ref), as_row(meas))


class CrossCoupled(IndependentAxis):
    """Independent loops plus a coupling PID C on e_s = e1 - e2: F1 += C(e_s), F2 -= C(e_s).

    Rule: C's (kp, ki, kd) are ``ratios`` times the mean of the X1 and X2
    loops' gains, so the differential (synchronising) mode sees
    (1 + 2 ratio) times the per-axis gain, while the common mode is untouched.
    ``COUPLING_RATIO`` on all three doubles it (the unmatched design); the
    matched design keeps the yaw crossover with a PI coupling
    (``controllers.matching``).
    """

    flat = staticmethod(cross_coupled_law)

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH,
                 ratios: tuple[float, float, float] = (COUPLING_RATIO,) * 3) -> None:
        super().__init__(params, dt, force_limits, bandwidth)
        self.name = "cross-coupled"
        (_, g1), (_, g2) = self.loops[0], self.loops[1]
        rp, ri, rd = ratios
        coupling = PIDGains(kp=rp * (g1.kp + g2.kp) / 2, ki=ri * (g1.ki + g2.ki) / 2,
                            kd=rd * (g1.kd + g2.kd) / 2)
        self.loops = (*self.loops, ("X1-X2", coupling))
        self._bank = pid_bank(self.gains, dt, (*force_limits, math.inf))
        self._pids = tuple(PID(g, dt, bank=self._bank, index=i) for i, g in enumerate(self.gains))
        self._law = np.array((*force_limits[:2], *AxisFeedforward(params, dt).coefficients))
        self.design += (f"; coupling PID on e1 - e2 with {rp:.3g}, {ri:.3g}, {rd:.3g} x the "
                        "mean X kp, ki, kd, + to F1 and - to F2 (Koren)")

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        return cross_coupled_law(self._law, *self._bank, as_row(ref), as_row(meas))


class YawLoop(FeedbackLoops):
    """Gantry mode: PID on X (total mass) and on Θ (yaw inertia at Y = 0), per-axis FF.

    The yaw loop is tuned on J_b + J_h + (m_1 + m_2) L_b²/4 + m_h d², the yaw
    inertia with the payload at the centre: the drive knows no payload position.
    """

    name = "yaw-loop"
    flat = staticmethod(yaw_loop_law)

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH) -> None:
        modal = ModalModel.of(params)
        loops = (("X", bandwidth.channel("X").gains(modal.total_mass)),
                 ("yaw", bandwidth.channel("yaw").gains(modal.inertia_fixed)),
                 ("Y", bandwidth.channel("Y").gains(params.m_h)))
        self._bank = pid_bank(tuple(g for _, g in loops), dt,
                              (math.inf, math.inf, force_limits[2]))
        pids = tuple(PID(g, dt, bank=self._bank, index=i) for i, (_, g) in enumerate(loops))
        super().__init__(loops, pids, bandwidth.describe()
                         + "; X on the total mass, yaw on the yaw inertia at Y = 0")
        self._feedforward = AxisFeedforward(params, dt)
        self._law = np.array((1.0 / params.L_b, *force_limits[:2],
                              *self._feedforward.coefficients))

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's per-axis feedforward alone (F1, F2, Fy), N."""
        return self._feedforward.forces(ref)

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        return yaw_loop_law(self._law, *self._bank, as_row(ref), as_row(meas))
