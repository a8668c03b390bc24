"""The paper's seven identification experiments (section 2.4), run on the twin.

Each experiment drives the machine under independent-axis PID control (tuned
from a rough prior, as a commissioning engineer would) through the normal
runner (its program in ``excitations``), then fits what the encoders and the
commanded forces show. Nothing reads the model: only encoder positions and
velocities, commanded forces, the set-point, the geometry (L_b, L_h) and the
drive ratings.

Windows are chosen by rule, from the set-point: steady-state fits use the
cruise or hold phases less a settling time of 8 / ω_i (ω_i the loops'
integrator corner), each window's rows weighted by a taper (``windows.taper``);
dynamic fits use the accelerating phases and the exact zero-order-hold pairing
of force and mean acceleration (``signals``); every fit drops samples where an
axis involved is commanded slower than the sliding band (friction there is not
c_c sign(v)).

An experiment's fit is a function of its recording and of the values earlier
experiments found (``Known``); the campaign re-runs it with one window left out
at a time (the jackknife of ``uncertainty``) and with each known value nudged
(the sensitivities that carry earlier uncertainties into later fits).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from gantry_twin.models.laws import coulomb_friction, coulomb_sign
from gantry_twin.twin import Recording

from . import excitations
from .bench import Bench
from .fit import Estimate, Fit, least_squares
from .program import Program
from .signals import STANDSTILL_M_S, Signals
from .windows import oscillation_columns, phases, ringing_frequency, taper
from .windows import rows as _rows

__all__ = ["EXPERIMENTS", "Bench", "Experiment", "ExperimentResult", "Known", "Selection"]

Known = Mapping[str, float]
"""Values from earlier experiments, by Table I symbol (k_b = k_b1 + k_b2 ...)."""
Fitted = tuple[dict[str, Fit], dict[str, float]]
"""An experiment's fits by name and its values by symbol."""


@dataclasses.dataclass
class Selection:
    """One evaluation of a fit: the window left out (None: all in), and the choices the
    estimator made from the data on its first evaluation, held for the others."""

    drop: int | None = None
    memo: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments.

    Attributes:
      name: for example "1: Y constant velocity".
      program: the excitation on a bench.
      fit: (bench, program, signals, known, selection) -> (fits, values).
      windows: (phase kinds, axes) of the windows the fits use: the jackknife's groups.
    """

    name: str
    program: Callable[[Bench], Program]
    fit: Callable[[Bench, Program, Signals, Known, Selection], Fitted]
    windows: tuple[tuple[str, ...], tuple[int, ...]]

    @property
    def run_name(self) -> str:
        """The name of its run (its exported program's and its log's file), for example
        ``exp1_y_constant_velocity``."""
        number, _, title = self.name.partition(":")
        return "exp" + number.strip() + "_" + re.sub(r"[^a-z0-9]+", "_", title.lower()).strip("_")

    def groups(self, program: Program) -> int:
        """How many windows the fits use in ``program``."""
        return len(phases(program, *self.windows))


@dataclasses.dataclass(frozen=True)
class ExperimentResult:
    """Raw data and estimates of one experiment.

    Attributes:
      name: the paper's experiment, for example "1: Y constant velocity".
      recording: everything the runner recorded.
      program: the excitation (moves and their phases).
      fits: the least-squares fits, by name.
      estimates: identified values by Table I symbol (sums for k_b, c_b), with the
        noise standard errors of the campaign's jackknife and propagation.
      windows: how many windows (the jackknife's groups) the fits used.
    """

    name: str
    recording: Recording
    program: Program
    fits: dict[str, Fit]
    estimates: dict[str, Estimate]
    windows: int = 0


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
    return maps.factor(q)


def _friction(signals: Signals, known: Known, axis: int, bench: Bench) -> np.ndarray:
    """c_c sign(v) + c_g v of axis 0 (X1), 1 (X2) or 2 (Y) with the known values, times the
    mapped friction ripple; sign(v) is 0 below the sliding band."""
    coulomb, viscous = (("c_c1", "c_g1"), ("c_c2", "c_g2"), ("c_cy", "c_y"))[axis]
    v = signals.velocity[:, axis]
    return _ripple(bench, signals, axis) * (coulomb_friction(known[coulomb], v, STANDSTILL_M_S)
                                            + known[viscous] * v)


def _yaw_residual(signals: Signals, known: Known, bench: Bench, inertia: float = 0.0
                  ) -> np.ndarray:
    """Motor yaw torque less carriage friction, flexure spring and damping, and J Θ̈, N m."""
    friction = np.column_stack([_friction(signals, known, 0, bench),
                                _friction(signals, known, 1, bench)])
    torque = signals.torque - signals.friction_torque(friction)
    torque = torque - known["k_b"] * signals.theta - known["c_b"] * signals.omega
    return torque - inertia * signals.alpha


def _y_velocities(bench: Bench, program: Program, signals: Signals, known: Known,
                  sel: Selection) -> Fitted:
    """1: c_cy and c_y from the cruise force of Y."""
    rows = _rows(signals, program, ["cruise"], (2,), bench.settle, moving=(2,),
                 pitch=_pitch(bench, 2), drop=sel.drop, lag=bench.lag)
    v = signals.velocity[rows, 2]
    ripple = _ripple(bench, signals, 2)[rows]
    fit = least_squares({"c_cy": ripple * coulomb_sign(v), "c_y": ripple * v},
                        signals.force[rows, 2], plot="c_y", weights=taper(rows))
    return {"Fy": fit}, {"c_cy": fit["c_cy"], "c_y": fit["c_y"]}


def _x_velocities(bench: Bench, program: Program, signals: Signals, known: Known,
                  sel: Selection) -> Fitted:
    """3: c_c1, c_g1, c_c2, c_g2 from the cruise forces of X1 and X2, and the base
    mode's ringing fitted out (its frequency found on the first evaluation)."""
    fits, values = {}, {}
    for axis, (coulomb, viscous) in enumerate((("c_c1", "c_g1"), ("c_c2", "c_g2"))):
        rows = _rows(signals, program, ["cruise"], (0, 1), bench.settle, moving=(0, 1),
                     pitch=_pitch(bench, axis), drop=sel.drop, lag=bench.lag)
        v = signals.velocity[rows, axis]
        ripple = _ripple(bench, signals, axis)[rows]
        columns = {coulomb: ripple * coulomb_sign(v), viscous: ripple * v}
        if axis not in sel.memo:
            first = least_squares(columns, signals.force[rows, axis], plot=viscous,
                                  weights=taper(rows))
            sel.memo[axis] = ringing_frequency(signals.time[rows], first.target - first.prediction)
        ringing = oscillation_columns(signals.time[rows], sel.memo[axis])
        fit = least_squares({**columns, **ringing}, signals.force[rows, axis], plot=viscous,
                            weights=taper(rows))
        fits[f"F{axis + 1}"] = fit
        values[coulomb], values[viscous] = fit[coulomb], fit[viscous]
    return fits, values


def _yaw_angles(bench: Bench, program: Program, signals: Signals, known: Known,
                sel: Selection) -> Fitted:
    """5: k_b1 + k_b2 from the held yaw torques.

    At standstill the carriages' static friction takes an unknown share of the
    load; approached from below it acts one way, from above the other, so the
    fit τ = K Θ + τ0 + τ_side·side separates the spring from it.
    """
    rows = _rows(signals, program, ["hold"], (0, 1), bench.settle, drop=sel.drop)
    side = np.zeros(len(signals.time))
    for p in phases(program, ["hold"], (0, 1)):
        side[signals.window(p.start, p.end, bench.settle)] = p.tag
    fit = least_squares({"k_b": signals.theta[rows], "offset": np.ones(len(rows)),
                         "side": side[rows]}, signals.torque[rows], weights=taper(rows))
    return {"torque": fit}, {"k_b": fit["k_b"]}


def _yaw_rates(bench: Bench, program: Program, signals: Signals, known: Known,
               sel: Selection) -> Fitted:
    """6: c_b1 + c_b2 from the yaw torque at constant yaw rates."""
    rows = _rows(signals, program, ["cruise"], (0, 1), bench.settle, moving=(0, 1),
                 drop=sel.drop, lag=bench.lag)
    target = _yaw_residual(signals, {**known, "c_b": 0.0, "k_b": 0.0}, bench)[rows]
    # The carriages' Coulomb friction (L_b/2)(c_c1 + c_c2) sign(Θ̇) is 13 N m: a 1 % error in
    # the c_c identified before would read as 3 % of c_b over these yaw rates unless fitted.
    # The spring too: each window sits at its own mean Θ, so a k_b off by 0.02 % set the
    # windows apart by 1.5 % of c_b (the jackknife read it as noise) while the windows, as
    # symmetric in Θ as in Θ̇, keep the spring apart from the damping.
    fit = least_squares({"c_b": signals.omega[rows], "offset": np.ones(len(rows)),
                         "coulomb": coulomb_sign(signals.set_velocity[rows, 0]),
                         "spring": signals.theta[rows]}, target, weights=taper(rows))
    spring = fit["spring"] * signals.theta[rows]  # drawn against Θ̇ alone, as the paper does
    fit = dataclasses.replace(fit, target=fit.target - spring, prediction=fit.prediction - spring)
    return {"torque": fit}, {"c_b": fit["c_b"]}


def _yaw_accelerations(bench: Bench, program: Program, signals: Signals, known: Known,
                       sel: Selection) -> Fitted:
    """7: the total rotary inertia (eq. 20) from the yaw torque in acceleration cycles.

    J_Θ = J_b + J_h + (m_1 + m_2) L_b²/4 + m_h d², with the payload at the centre.
    """
    rows = _rows(signals, program, ["accelerate", "decelerate"], (0, 1), 0.0, moving=(0, 1),
                 drop=sel.drop, lag=bench.lag)
    fit = least_squares({"J_theta": signals.alpha[rows], "offset": np.ones(len(rows))},
                        _yaw_residual(signals, known, bench)[rows],
                        instruments={"J_theta": signals.set_alpha[rows]})
    return {"torque": fit}, {"J_theta": fit["J_theta"]}


def _x_accelerations(bench: Bench, program: Program, signals: Signals, known: Known,
                     sel: Selection) -> Fitted:
    """4: the total mass (eq. 18) and m_1 - m_2 (eq. 19) from X acceleration cycles."""
    rows = _rows(signals, program, ["accelerate", "decelerate"], (0, 1), 0.0, moving=(0, 1),
                 drop=sel.drop, lag=bench.lag)
    friction = _friction(signals, known, 0, bench) + _friction(signals, known, 1, bench)
    accel = signals.acceleration[rows, :2].mean(axis=1)
    instrument = signals.set_acceleration[rows, :2].mean(axis=1)
    ones = np.ones(len(rows))
    total = least_squares({"M": accel, "offset": ones},
                          (signals.force[:, :2].sum(axis=1) - friction)[rows],
                          instruments={"M": instrument})
    # (F1 - F2) L_b/2 = M12 Ẍ + J Θ̈ + c_b Θ̇ + K Θ, M12 = (m_1 - m_2) L_b/2 at Y = 0.
    coupling = least_squares({"M12": accel, "offset": ones},
                             _yaw_residual(signals, known, bench, known["J_theta"])[rows],
                             instruments={"M12": instrument})
    return ({"F1+F2": total, "torque": coupling},
            {"M": total["M"], "m_1-m_2": coupling["M12"] / (bench.rail_spacing / 2.0)})


def _y_accelerations(bench: Bench, program: Program, signals: Signals, known: Known,
                     sel: Selection) -> Fitted:
    """2: m_h from the Y force, and d from the reaction torque (F1 - F2) L_b/2 = -m_h d Ÿ."""
    rows = _rows(signals, program, ["accelerate", "decelerate"], (2,), 0.0, moving=(0, 1, 2),
                 drop=sel.drop, lag=bench.lag)
    rows = rows[np.abs(signals.set_acceleration[rows, :2].mean(axis=1)) < 0.05]  # X gliding
    ones = np.ones(len(rows))
    y_accel = signals.acceleration[rows, 2]
    instrument = {"m_h": signals.set_acceleration[rows, 2]}
    payload = least_squares({"m_h": y_accel, "offset": ones},
                            (signals.force[:, 2] - _friction(signals, known, 2, bench))[rows],
                            instruments=instrument)
    m_h = payload["m_h"]
    # The loops hold the yaw against the reaction torque: J Θ̈ is small, and under noisy
    # encoders Θ̈ is mostly noise. It stays as read: a low-pass over the whole record
    # spreads each window's noise into its neighbours, so the window jackknife no longer
    # sees it and SE(d) came out too small (85 % coverage against 97.5 % as read, over 40
    # seeds of this experiment alone; docs/identification.md).
    inertia = known["J_theta"] + m_h * signals.position[:, 2] ** 2
    alpha = signals.alpha
    torque = _yaw_residual(signals, known, bench) - inertia * alpha
    reaction = least_squares({"m_h d": y_accel, "offset": ones}, torque[rows],
                             instruments={"m_h d": instrument["m_h"]})
    return {"Fy": payload, "torque": reaction}, {"m_h": m_h, "d": -reaction["m_h d"] / m_h}


_ACCELERATING = ("accelerate", "decelerate")

EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment("1: Y constant velocity", excitations.y_velocities, _y_velocities,
               (("cruise",), (2,))),
    Experiment("3: X1, X2 constant velocity", excitations.x_velocities, _x_velocities,
               (("cruise",), (0, 1))),
    Experiment("5: yaw held at fixed angles", excitations.yaw_angles, _yaw_angles,
               (("hold",), (0, 1))),
    Experiment("6: yaw constant rate", excitations.yaw_rates, _yaw_rates,
               (("cruise",), (0, 1))),
    Experiment("7: yaw constant acceleration", excitations.yaw_accelerations,
               _yaw_accelerations, (_ACCELERATING, (0, 1))),
    Experiment("4: X1, X2 constant acceleration", excitations.x_accelerations,
               _x_accelerations, (_ACCELERATING, (0, 1))),
    Experiment("2: Y constant acceleration", excitations.y_accelerations, _y_accelerations,
               (_ACCELERATING, (2,))),
)
"""The seven experiments in the order they run: frictions first (1, 3), then the spring
(5), the flexure damping (6), the rotary inertia (7), the masses (4) and the payload (2)."""
