"""The paper's seven identification experiments (section 2.4), run on the twin.

Each experiment drives the machine under independent-axis PID control (tuned
from a rough prior, as a commissioning engineer would) through the normal
runner, then fits what the encoders and the commanded forces show. Nothing
reads the model: only encoder positions and velocities, commanded forces,
the set-point, the geometry (L_b, L_h) and the drive ratings.

Windows are chosen by rule: steady-state fits use the cruise or hold phases
of the set-point less a settling time of 8 / ω_i (ω_i the loops' integrator
corner); dynamic fits use the accelerating phases and the exact
zero-order-hold pairing of force and mean acceleration (``signals``); every
fit drops samples where an axis involved is slower than the sliding band
(friction there is not c_c sign(v)).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import scipy.signal

from gantry_twin.controllers import DEFAULT_BANDWIDTH, Bandwidth, IndependentAxis
from gantry_twin.controllers.compensation import Compensation
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import Drive
from gantry_twin.twin import GantryTwin, Recording, simulate
from gantry_twin.twin.supervision import saturated_time

from .fit import Estimate, Fit, least_squares
from .program import Move, Program
from .signals import Signals, coulomb_sign
from .windows import oscillation_columns
from .windows import rows as _rows
from .windows import without_detent as _without_detent

__all__ = ["Bench", "ExperimentResult", "Known", "RunFaultError", "SaturationError"]

Known = Mapping[str, Estimate]
"""Estimates from earlier experiments, by Table I symbol (k_b = k_b1 + k_b2 ...)."""


@dataclasses.dataclass(frozen=True)
class Bench:
    """What the user of the machine has: the machine, its geometry, a rough tuning.

    Attributes:
      twin: the machine to run (only its actuators and encoders are used).
      rail_spacing, payload_length: L_b and L_h, m, measured with a ruler.
      prior: the parameter set the PID loops are tuned from (nameplate data).
      rate_hz: control rate, Hz. bandwidth: the loops' specification.
      stroke: usable half stroke of X1, X2 and Y, m.
      yaw_limit: largest yaw the experiments use, rad (X1 - X2 = +-58 mm at L_b = 0.725 m).
      v_max, a_max: the machine's velocity and acceleration limits, m/s, m/s^2.
      interval: ticks averaged per fitted sample (``Signals.from_recording``);
        1 for exact encoders, more when their noise would bias the fits.
      compensation: detent and friction maps identified first (``identify_maps``).
      drive: the drives' force-loop bandwidth and computation delay, as set in
        the drives (like their peak forces, a setting the user reads off them).
    """

    twin: GantryTwin
    rail_spacing: float
    payload_length: float
    prior: GantryParameters = TABLE_I
    rate_hz: float = 10_000.0
    bandwidth: Bandwidth = DEFAULT_BANDWIDTH
    stroke: float = 0.19
    yaw_limit: float = 0.08
    v_max: float = 2.0
    a_max: float = 20.0
    interval: int = 1
    compensation: Compensation | None = None
    drive: Drive | None = None

    @property
    def settle(self) -> float:
        """Transient cut at the start of a steady-state window: 8 / ω_i, s."""
        omega_i = 2.0 * math.pi * self.bandwidth.crossover_hz / self.bandwidth.integral_ratio
        return 8.0 / omega_i

    def run(self, program: Program) -> Recording:
        """Runs ``program`` under the independent PID loops; refuses saturated or faulted runs."""
        controller = IndependentAxis(self.prior, 1.0 / self.rate_hz, self.twin.force_limits,
                                     self.bandwidth, feedforward=False)
        recording = simulate(self.twin, controller, program.reference(),
                             control_rate_hz=self.rate_hz)
        if recording.fault is not None:
            raise RunFaultError("identification run", recording.fault)
        if saturated_time(recording.force, self.twin.force_limits, 1.0 / self.rate_hz) > 0.0:
            raise SaturationError("a motor saturated during an identification run")
        return recording

    def signals(self, recording: Recording) -> Signals:
        """What the fits see of ``recording``, averaged over ``interval`` ticks; with a
        ``compensation`` (maps identified first) the detent force at each encoder reading
        is taken out of the commanded forces, so no window needs to average it out."""
        return self.signals_at(recording, self.interval)

    def signals_at(self, recording: Recording, interval: int) -> Signals:
        """:meth:`signals` averaged over ``interval`` ticks."""
        if self.compensation is not None:
            recording = _without_detent(recording, self.compensation)
        return Signals.from_recording(recording, self.rail_spacing, interval, self.drive)

    def cycle_accelerations(self, travel: float) -> tuple[float, ...]:
        """Accelerations of constant-acceleration cycles over ``travel`` (m) within the limits.

        A triangular move over ``travel`` peaks at sqrt(a travel), so a stays
        below v_max² / travel as well as a_max; the cycles use 30, 60 and 90 %.
        """
        top = min(self.a_max, self.v_max**2 / travel)
        return tuple(f * top for f in (0.3, 0.6, 0.9))

    def yaw_delta(self, theta_from: float, theta_to: float) -> tuple[float, float, float]:
        """Carriage travel (X1, X2, Y) that turns the cross-arm from one yaw to another."""
        half = self.rail_spacing / 2.0
        step = half * (math.sin(theta_to) - math.sin(theta_from))
        return step, -step, 0.0


class SaturationError(RuntimeError):
    """A motor reached its force limit: the experiment's amplitudes were too large."""


class RunFaultError(RuntimeError):
    """An identification run stopped on a fault (a diverged machine, a limit, a signal)."""

    def __init__(self, what: str, fault: Any) -> None:
        super().__init__(f"{what} faulted: {fault.name} at t = {fault.time:.4f} s: "
                         f"{fault.reason}")
        self.fault = fault


@dataclasses.dataclass(frozen=True)
class ExperimentResult:
    """Raw data and estimates of one experiment.

    Attributes:
      name: the paper's experiment, for example "1: Y constant velocity".
      recording: everything the runner recorded.
      program: the excitation (moves and their phases).
      fits: the least-squares fits, by name.
      estimates: identified values by Table I symbol (sums for k_b, c_b).
    """

    name: str
    recording: Recording
    program: Program
    fits: dict[str, Fit]
    estimates: dict[str, Estimate]


def _pitch(bench: Bench, axis: int) -> tuple[int, float] | None:
    """(axis, pitch) of the mapped detent force of ``axis``; None without a map."""
    maps = None if bench.compensation is None else bench.compensation.cogging[axis]
    return None if maps is None else (axis, maps.pitch_m)


def _ripple(bench: Bench, signals: Signals, axis: int) -> np.ndarray:
    """The mapped friction factor c(q)/c of ``axis`` at each interval (ones without maps)."""
    maps = None if bench.compensation is None else bench.compensation.friction[axis]
    q = signals.position[:, axis]
    if maps is None:
        return np.ones_like(q)
    return 1.0 + maps.amplitude * np.sin(2.0 * math.pi * q / maps.wavelength_m + maps.phase_rad)


def _friction(signals: Signals, known: Known, axis: int, bench: Bench | None = None
              ) -> np.ndarray:
    """c_c sign(v) + c_g v of axis 0 (X1), 1 (X2) or 2 (Y) with the known values (times the
    mapped friction ripple when ``bench`` has maps)."""
    coulomb, viscous = (("c_c1", "c_g1"), ("c_c2", "c_g2"), ("c_cy", "c_y"))[axis]
    v = signals.velocity[:, axis]
    ripple = 1.0 if bench is None else _ripple(bench, signals, axis)
    return ripple * (known[coulomb].value * coulomb_sign(v) + known[viscous].value * v)


def _carriage_friction(signals: Signals, known: Known, bench: Bench | None = None
                       ) -> np.ndarray:
    return np.column_stack([_friction(signals, known, 0, bench),
                            _friction(signals, known, 1, bench)])


def _yaw_residual(signals: Signals, known: Known, inertia: float | np.ndarray = 0.0,
                  bench: Bench | None = None) -> np.ndarray:
    """Motor yaw torque less carriage friction, flexure spring and damping, and J Θ̈, N m."""
    torque = signals.torque - signals.friction_torque(_carriage_friction(signals, known, bench))
    torque = torque - known["k_b"].value * signals.theta - known["c_b"].value * signals.omega
    return torque - inertia * signals.alpha


WINDOW_S = 0.12
"""Length of a steady-state window after the settling cut, s."""
SPEED_FRACTIONS = (0.08, 0.15, 0.3, 0.55, 1.0)
"""Cruise speeds as fractions of the fastest that leaves a steady window in the stroke."""


def _speeds(bench: Bench, accel: float, span: float) -> list[float]:
    """Cruise speeds whose move (cruise settle + WINDOW_S at ``accel``) fits ``span``."""
    cruise = bench.settle + WINDOW_S
    # v cruise + v² / a <= span
    top = (-cruise + math.sqrt(cruise**2 + 4.0 * span / accel)) / (2.0 / accel)
    return [f * top for f in SPEED_FRACTIONS]


def _back_and_forth(program: Program, axes: str, speeds: Iterable[float], accel: float,
                    bench: Bench) -> None:
    """For each speed a move forward and back, long enough for a steady cruise window."""
    cruise = bench.settle + WINDOW_S
    for speed in speeds:
        travel = speed * cruise + speed**2 / accel
        for sign in (1.0, -1.0):
            delta = {"x": (sign * travel, sign * travel, 0.0), "y": (0.0, 0.0, sign * travel),
                     "yaw": (sign * travel, -sign * travel, 0.0)}[axes]
            program.add(Move(delta, speed, accel, hold=0.05))


def _triangles(program: Program, axes: str, accels: Iterable[float], travel: float,
               after: float | None = None) -> None:
    """Constant-acceleration cycles: for each acceleration, a triangular move and back."""
    for accel in accels:
        for sign in (1.0, -1.0):
            delta = {"x": (sign * travel, sign * travel, 0.0), "y": (0.0, 0.0, sign * travel),
                     "yaw": (sign * travel, -sign * travel, 0.0)}[axes]
            program.add(Move(delta, 1e3, accel, hold=0.05), after=after)
            after = None


def _program(bench: Bench, x1: float = 0.0, x2: float = 0.0, y: float = 0.0) -> Program:
    return Program((x1, x2, y), bench.rate_hz)


def y_constant_velocity(bench: Bench, known: Known) -> ExperimentResult:
    """1: Y at constant velocities, X1 and X2 held: c_cy and c_y."""
    name = "1: Y constant velocity"
    accel = 4.0
    program = _program(bench, y=-bench.stroke)
    _back_and_forth(program, "y", _speeds(bench, accel, 2.0 * bench.stroke), accel, bench)
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["cruise"], (2,), bench.settle, moving=(2,),
                 pitch=_pitch(bench, 2))
    v = signals.velocity[rows, 2]
    ripple = _ripple(bench, signals, 2)[rows]
    fit = least_squares({"c_cy": ripple * np.sign(v), "c_y": ripple * v},
                        signals.force[rows, 2], plot="c_y")
    return ExperimentResult(name, recording, program, {"Fy": fit},
                            {"c_cy": fit.estimate("c_cy", name), "c_y": fit.estimate("c_y", name)})


def x_constant_velocity(bench: Bench, known: Known) -> ExperimentResult:
    """3: X1 and X2 together at constant velocities, Y held: c_c1, c_g1, c_c2, c_g2."""
    name = "3: X1, X2 constant velocity"
    accel = 4.0
    program = _program(bench, -bench.stroke, -bench.stroke)
    _back_and_forth(program, "x", _speeds(bench, accel, 2.0 * bench.stroke), accel, bench)
    recording = bench.run(program)
    signals = bench.signals(recording)
    fits, estimates = {}, {}
    for axis, (coulomb, viscous) in enumerate((("c_c1", "c_g1"), ("c_c2", "c_g2"))):
        rows = _rows(signals, program, ["cruise"], (0, 1), bench.settle, moving=(0, 1),
                     pitch=_pitch(bench, axis))
        v = signals.velocity[rows, axis]
        ripple = _ripple(bench, signals, axis)[rows]
        columns = {coulomb: ripple * np.sign(v), viscous: ripple * v}
        first = least_squares(columns, signals.force[rows, axis], plot=viscous)
        ringing = oscillation_columns(signals.time[rows], first.target - first.prediction)
        fit = least_squares({**columns, **ringing}, signals.force[rows, axis], plot=viscous)
        fits[f"F{axis + 1}"] = fit
        estimates[coulomb] = fit.estimate(coulomb, name)
        estimates[viscous] = fit.estimate(viscous, name)
    return ExperimentResult(name, recording, program, fits, estimates)


def yaw_fixed_angles(bench: Bench, known: Known, angles: int = 7) -> ExperimentResult:
    """5: cross-arm held at fixed yaw angles, approached from both sides: k_b1 + k_b2.

    At standstill the carriages' static friction takes an unknown share of the
    load; approached from below it acts one way, from above the other, so the
    fit τ = K Θ + τ0 + τ_side·side separates the spring from it.
    """
    name = "5: yaw held at fixed angles"
    approach = 0.2 * bench.yaw_limit / (angles - 1)
    targets = np.linspace(-bench.yaw_limit + approach, bench.yaw_limit - approach, angles)
    program = _program(bench)
    theta, hold = 0.0, bench.settle + WINDOW_S
    for target in targets:
        for side in (1.0, -1.0):
            staging = target - side * approach
            program.add(Move(bench.yaw_delta(theta, staging), 0.05, 1.0))
            program.add(Move(bench.yaw_delta(staging, target), 0.02, 1.0, hold=hold, tag=side))
            theta = target
    program.add(Move(bench.yaw_delta(theta, 0.0), 0.05, 1.0))
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["hold"], (0, 1), bench.settle)
    side = np.concatenate([np.full(len(signals.window(p.start, p.end, bench.settle)), p.tag)
                           for p in program.phases if p.kind == "hold" and p.axes == (0, 1)])
    fit = least_squares({"k_b": signals.theta[rows], "offset": np.ones(len(rows)),
                         "side": side}, signals.torque[rows])
    return ExperimentResult(name, recording, program, {"torque": fit},
                            {"k_b": fit.estimate("k_b", name)})


def yaw_constant_rate(bench: Bench, known: Known) -> ExperimentResult:
    """6: cross-arm rotated at constant yaw rates (Ẋ1 = -Ẋ2): c_b1 + c_b2."""
    name = "6: yaw constant rate"
    accel = 1.0
    span = bench.rail_spacing * math.sin(bench.yaw_limit)
    start = bench.yaw_delta(0.0, -bench.yaw_limit)
    program = _program(bench, start[0], start[1])
    _back_and_forth(program, "yaw", _speeds(bench, accel, span), accel, bench)
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["cruise"], (0, 1), bench.settle, moving=(0, 1))
    target = _yaw_residual(signals, {**known, "c_b": Estimate(0.0, 0.0, "")}, bench=bench)[rows]
    # The carriages' Coulomb friction (L_b/2)(c_c1 + c_c2) sign(Θ̇) is 13 N m: a 1 % error in
    # the c_c identified before would read as 3 % of c_b over these yaw rates unless fitted.
    fit = least_squares({"c_b": signals.omega[rows], "offset": np.ones(len(rows)),
                         "coulomb": np.sign(signals.omega[rows])}, target)
    return ExperimentResult(name, recording, program, {"torque": fit},
                            {"c_b": fit.estimate("c_b", name)})


def yaw_constant_acceleration(bench: Bench, known: Known) -> ExperimentResult:
    """7: cross-arm in constant angular-acceleration cycles: total rotary inertia (eq. 20).

    J_Θ = J_b + J_h + (m_1 + m_2) L_b²/4 + m_h d², with the payload at the centre.
    """
    name = "7: yaw constant acceleration"
    amplitude = 0.5 * bench.yaw_limit  # cos²Θ >= 0.998: the (m_1 + m_2) term barely shrinks
    travel = bench.rail_spacing * math.sin(amplitude)
    start = bench.yaw_delta(0.0, -amplitude)
    program = _program(bench, start[0], start[1])
    # Carriage accelerations a quarter of those of a translation: J α stays within
    # the spring torque K Θ, which the fit removes with the known k_b.
    _triangles(program, "yaw", [0.25 * a for a in bench.cycle_accelerations(travel)], travel)
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["accelerate", "decelerate"], (0, 1), 0.0, moving=(0, 1))
    fit = least_squares({"J_theta": signals.alpha[rows], "offset": np.ones(len(rows))},
                        _yaw_residual(signals, known, bench=bench)[rows],
                        instruments={"J_theta": signals.set_alpha[rows]})
    return ExperimentResult(name, recording, program, {"torque": fit},
                            {"J_theta": fit.estimate("J_theta", name)})


def x_constant_acceleration(bench: Bench, known: Known) -> ExperimentResult:
    """4: X1 and X2 in constant-acceleration cycles: total mass (eq. 18) and m_1 - m_2 (eq. 19)."""
    name = "4: X1, X2 constant acceleration"
    program = _program(bench, -bench.stroke, -bench.stroke)
    _triangles(program, "x", bench.cycle_accelerations(2.0 * bench.stroke), 2.0 * bench.stroke)
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["accelerate", "decelerate"], (0, 1), 0.0, moving=(0, 1))
    friction = _carriage_friction(signals, known, bench)
    accel = signals.acceleration[rows, :2].mean(axis=1)
    instrument = signals.set_acceleration[rows, :2].mean(axis=1)
    ones = np.ones(len(rows))
    total = least_squares({"M": accel, "offset": ones},
                          (signals.force[:, :2].sum(axis=1) - friction.sum(axis=1))[rows],
                          instruments={"M": instrument})
    # (F1 - F2) L_b/2 = M12 Ẍ + J Θ̈ + c_b Θ̇ + K Θ, M12 = (m_1 - m_2) L_b/2 at Y = 0.
    coupling = least_squares({"M12": accel, "offset": ones},
                             _yaw_residual(signals, known, known["J_theta"].value, bench)[rows],
                             instruments={"M12": instrument})
    half = bench.rail_spacing / 2.0
    return ExperimentResult(name, recording, program, {"F1+F2": total, "torque": coupling},
                            {"M": total.estimate("M", name),
                             "m_1-m_2": coupling.estimate("M12", name, scale=1.0 / half)})


def y_constant_acceleration(bench: Bench, known: Known) -> ExperimentResult:
    """2: Y in constant-acceleration cycles: m_h, and d from the reaction forces F1, F2.

    The carriages glide at a slow constant speed meanwhile: at standstill their
    static friction would absorb the reaction torque m_h d Ÿ (it is below
    c_c at these accelerations) and F1, F2 would not show it.
    """
    name = "2: Y constant acceleration"
    program = _program(bench, -bench.stroke, -bench.stroke, -bench.stroke)
    travel = 2.0 * bench.stroke
    accels = bench.cycle_accelerations(travel)
    cycle = sum(2.0 * 2.0 * math.sqrt(travel / a) + 0.1 for a in accels)
    glide_speed = 2.0 * bench.stroke / (cycle + 2.0 * bench.settle + 0.6)
    glide_end = program.add(Move((2.0 * bench.stroke, 2.0 * bench.stroke, 0.0), glide_speed, 0.5))
    _triangles(program, "y", accels, travel, after=glide_end - cycle - 0.2)
    recording = bench.run(program)
    signals = bench.signals(recording)
    rows = _rows(signals, program, ["accelerate", "decelerate"], (2,), 0.0, moving=(0, 1, 2))
    rows = rows[np.abs(signals.acceleration[rows, :2].mean(axis=1)) < 0.05]  # X gliding
    ones = np.ones(len(rows))
    y_accel = signals.acceleration[rows, 2]
    instrument = {"m_h": signals.set_acceleration[rows, 2]}
    payload = least_squares({"m_h": y_accel, "offset": ones},
                            (signals.force[:, 2] - _friction(signals, known, 2, bench))[rows],
                            instruments=instrument)
    m_h = payload["m_h"]
    # The loops hold the yaw against the reaction torque: J Θ̈ is small and slow, while noisy
    # encoders' Θ̈ (the bench then averages intervals) is mostly noise: a 50 Hz zero-phase
    # low-pass keeps the first (d +3.9 % to 0.0 % on one machine). Exact encoders: as read.
    inertia = known["J_theta"].value + m_h * signals.position[:, 2] ** 2
    alpha = signals.alpha
    if bench.interval > 1:
        interval_hz = 1.0 / float(signals.time[1] - signals.time[0])
        alpha = scipy.signal.sosfiltfilt(scipy.signal.butter(4, 50.0, fs=interval_hz,
                                                             output="sos"), alpha)
    torque = _yaw_residual(signals, known, bench=bench) - inertia * alpha
    reaction = least_squares({"m_h d": y_accel, "offset": ones}, torque[rows],
                             instruments={"m_h d": instrument["m_h"]})
    moment = reaction.estimate("m_h d", name, scale=-1.0)
    d = Estimate(moment.value / m_h, moment.std_error / abs(m_h), name)
    return ExperimentResult(name, recording, program, {"Fy": payload, "torque": reaction},
                            {"m_h": payload.estimate("m_h", name), "d": d})
