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

from collections.abc import Sequence

from gantry_twin.models import GantryParameters, ModalModel

from .base import FeedbackLoops
from .independent import IndependentAxis
from .kit import (
    DEFAULT_BANDWIDTH,
    AxisFeedforward,
    Bandwidth,
    clamp,
    commit_within,
    common_yaw_errors,
    motor_forces,
)
from .pid import PID, PIDGains

__all__ = ["COUPLING_RATIO", "CrossCoupled", "MasterSlave", "YawLoop"]

COUPLING_RATIO = 0.5
"""Cross-coupling gains over the mean X loop's: 0.5 doubles the differential-mode gain."""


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

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, share_correction: bool = True) -> None:
        super().__init__(params, dt, force_limits, bandwidth)
        self.name = "master-slave"
        self._share = share_correction
        self._limits = tuple(force_limits)
        self.design += "; X2's set-point is X1's encoder (master X1, slave X2)"
        if share_correction:
            self.design += ", X1's correction force fed to X2 as well"

    def axis_bandwidths(self, bandwidth: Bandwidth) -> tuple[Bandwidth, Bandwidth, Bandwidth]:
        """Master X1 on the X channel's crossover, slave X2 on the yaw channel's, Y on Y's."""
        return bandwidth.channel("X"), bandwidth.channel("yaw"), bandwidth.channel("Y")

    def errors(self, ref: Sequence[float], meas: Sequence[float]
               ) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """X2's error is against X1's measurement; X1 and Y against the set-point."""
        return ((ref[0] - meas[0], ref[3] - meas[3]), (meas[0] - meas[1], meas[3] - meas[4]),
                (ref[2] - meas[2], ref[5] - meas[5]))

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        if not self._share:
            return super().update(ref, meas)
        ff = self.feedforward(ref)
        (e1, r1), (e2, r2), (ey, ry) = self.errors(ref, meas)
        pid1, pid2, pidy = self._pids
        master = pid1.propose(e1, r1)
        f1, f2 = ff[0] + master, ff[1] + master + pid2.propose(e2, r2)
        l1, l2, _ = self._limits
        commit_within((pid1, pid2), (f1, f2), (l1, l2))
        return clamp(f1, l1), clamp(f2, l2), pidy.update(ey, ry, ff[2])


class CrossCoupled(IndependentAxis):
    """Independent loops plus a coupling PID C on e_s = e1 - e2: F1 += C(e_s), F2 -= C(e_s).

    Rule: C's (kp, ki, kd) are ``ratios`` times the mean of the X1 and X2
    loops' gains, so the differential (synchronising) mode sees
    (1 + 2 ratio) times the per-axis gain, while the common mode is untouched.
    ``COUPLING_RATIO`` on all three doubles it (the unmatched design); the
    matched design keeps the yaw crossover with a PI coupling
    (``controllers.matching``).
    """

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
        self._coupling = PID(coupling, dt)
        self._pids = (*self._pids, self._coupling)
        self._limits = tuple(force_limits)
        self.design += (f"; coupling PID on e1 - e2 with {rp:.3g}, {ri:.3g}, {rd:.3g} x the "
                        "mean X kp, ki, kd, + to F1 and - to F2 (Koren)")

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        ff = self.feedforward(ref)
        (e1, r1), (e2, r2), (ey, ry) = self.errors(ref, meas)
        pid1, pid2, pidy, _ = self._pids
        c = self._coupling.propose(e1 - e2, r1 - r2)
        f1 = pid1.update(e1, r1, ff[0] + c)
        f2 = pid2.update(e2, r2, ff[1] - c)
        l1, l2, _ = self._limits
        if abs(f1) < l1 and abs(f2) < l2:  # either motor at its rating holds the coupling
            self._coupling.commit()
        return f1, f2, pidy.update(ey, ry, ff[2])


class YawLoop(FeedbackLoops):
    """Gantry mode: PID on X (total mass) and on Θ (yaw inertia at Y = 0), per-axis FF.

    The yaw loop is tuned on J_b + J_h + (m_1 + m_2) L_b²/4 + m_h d², the yaw
    inertia with the payload at the centre: the drive knows no payload position.
    """

    name = "yaw-loop"

    def __init__(self, params: GantryParameters, dt: float, force_limits: Sequence[float],
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH) -> None:
        modal = ModalModel.of(params)
        loops = (("X", bandwidth.channel("X").gains(modal.total_mass)),
                 ("yaw", bandwidth.channel("yaw").gains(modal.inertia_fixed)),
                 ("Y", bandwidth.channel("Y").gains(params.m_h)))
        pids = (PID(loops[0][1], dt), PID(loops[1][1], dt), PID(loops[2][1], dt, force_limits[2]))
        super().__init__(loops, pids, bandwidth.describe()
                         + "; X on the total mass, yaw on the yaw inertia at Y = 0")
        self._feedforward = AxisFeedforward(params, dt)
        self._inv_length = 1.0 / params.L_b
        self._limits = tuple(force_limits)

    def feedforward(self, ref: Sequence[float]) -> tuple[float, float, float]:
        """The tick's per-axis feedforward alone (F1, F2, Fy), N."""
        return self._feedforward.forces(ref)

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """Forces (F1, F2, Fy) in N (see ``controllers.base.Controller``)."""
        e_x, e_theta, r_x, r_theta = common_yaw_errors(ref, meas, self._inv_length)
        pid_x, pid_yaw, pid_y = self._pids
        ff1, ff2, ffy = self._feedforward.forces(ref)
        f1, f2 = motor_forces(pid_x.propose(e_x, r_x), pid_yaw.propose(e_theta, r_theta),
                              self._inv_length)
        f1, f2 = f1 + ff1, f2 + ff2
        l1, l2, _ = self._limits
        commit_within((pid_x, pid_yaw), (f1, f2), (l1, l2))
        fy = pid_y.update(ref[2] - meas[2], ref[5] - meas[5], ffy)
        return clamp(f1, l1), clamp(f2, l2), fy
