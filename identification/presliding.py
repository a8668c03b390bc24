"""Friction dynamics (LuGre) from slow moves and reversals, for the feedforward.

A position map knows the friction's level along the stroke, not what it does
where an axis starts from rest or reverses: there the contact deflects a few
micrometres before it slides (pre-sliding) and, slower than the Stribeck
velocity, holds up to the break-away force. A circle that starts at rest
shows it as its largest radius error. Each axis group (X1 and X2 together,
then Y) moves forth and back at speeds from 0.25 to 16 mm/s under the bench's
PID loops, resting between moves; on 1 ms intervals the commanded force (the
drives' lag undone, the mapped detent force added back) less the inertia
force (the low-passed encoder's acceleration: where the axis sticks it is not
the set-point's) is what friction took. The LuGre law of
:class:`~gantry_twin.models.realism.LuGre` is run along
the encoder's displacements (low-passed) and c_c, the static ratio and the
Stribeck velocity (c_g tied to c_c by the maps' traverse friction) are fitted
to that force by nonlinear least squares, per axis; the bristles' stiffness
and damping are measured first at standstill (``standstill.bristles``), since
these moves cannot resolve the damping through the encoder's noise. The
feedforward keeps the shape (ratio, velocity, bristles) and takes c_c from
what the controller believes, which the campaign identifies more closely.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import scipy.signal
from scipy.optimize import least_squares

from gantry_twin.controllers.compensation import AXES, Compensation, lugre_table
from gantry_twin.controllers.kit import axis_masses
from gantry_twin.models.realism import LuGre

from .experiments import Bench
from .maps import MAP_SPEED_M_S, identify_maps
from .program import Move, Program
from .standstill import bristles

__all__ = ["SPEEDS_M_S", "identify_compensation", "identify_friction_dynamics"]

SPEEDS_M_S = (2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 8e-3, 1.6e-2)
"""Cruise speeds of the moves, m/s: across the Stribeck region of rolling guides."""
_ACCEL = 0.2
_CRUISE_S = 0.3
_HOLD_S = 0.1
_INTERVAL = 10
_AXES_NAME = {(0, 1): "x", (2,): "y"}
"""The run names' axes: X1 and X2 together, Y."""
_LOWPASS = scipy.signal.butter(4, 300.0, fs=10_000.0, output="sos")


def _program(bench: Bench, axes: tuple[int, ...]) -> Program:
    program = Program((0.0, 0.0, 0.0), bench.rate_hz)
    for speed in SPEEDS_M_S:
        travel = speed * _CRUISE_S + speed**2 / _ACCEL
        for sign in (1.0, -1.0):
            delta = tuple(sign * travel if i in axes else 0.0 for i in range(3))
            program.add(Move(delta, speed, _ACCEL, hold=_HOLD_S))  # type: ignore[arg-type]
    return program


def _predict(x: np.ndarray, dq: np.ndarray, dt: float, factor: np.ndarray, level: float,
             bristles: tuple[float, float]) -> np.ndarray:
    """Friction force of each interval under the LuGre law with constants ``x``.

    c_g is tied to c_c by the maps' traverse friction c_c + c_g v_map = ``level``:
    at these speeds c_g v is a few tenths of a newton and would trade against c_c.
    """
    coulomb, ratio, stribeck = x
    stiffness, damping = bristles
    viscous = (level - coulomb) / MAP_SPEED_M_S
    model = LuGre(static_ratio=max(ratio, 1.0), stribeck_velocity=stribeck,
                  bristle_stiffness=stiffness, bristle_damping=max(damping, 0.0))
    out = np.empty(len(dq))
    z = 0.0
    for k, step in enumerate(dq.tolist()):
        v = step / dt
        z1 = model.advance(z, step, factor[k] * model.level(coulomb, v))
        out[k] = factor[k] * (model.mean_force(z, z1, dt) + viscous * v)
        z = z1
    return out


def _acceleration(smooth: np.ndarray, edges: np.ndarray, rate_hz: float) -> np.ndarray:
    """Mean acceleration over each interval from the low-passed encoder, m/s^2: where the
    axis sticks it is not the set-point's, and that is where the bristles show."""
    velocity = np.gradient(smooth) * rate_hz
    at_edges = velocity[: len(edges) * _INTERVAL : _INTERVAL][: len(edges)]
    return np.diff(at_edges) * rate_hz / _INTERVAL


def _fit(dq: np.ndarray, force: np.ndarray, dt: float, factor: np.ndarray,
         level: float, bristles: tuple[float, float]) -> LuGre:
    start = np.array([0.9 * level, 1.2, 2e-3])
    lower = [0.5 * level, 1.0, 1e-5]
    upper = [level, 3.0, 0.1]
    fit = least_squares(lambda x: _predict(x, dq, dt, factor, level, bristles) - force, start,
                        bounds=(lower, upper), x_scale=start)
    _, ratio, stribeck = fit.x  # c_c: the campaign identifies it better
    return LuGre(static_ratio=float(max(ratio, 1.0)), stribeck_velocity=float(stribeck),
                 bristle_stiffness=bristles[0], bristle_damping=max(bristles[1], 0.0))


Found = tuple[LuGre | None, LuGre | None, LuGre | None]


def identify_friction_dynamics(bench: Bench, levels: tuple[float, float, float]) -> Found:
    """The LuGre constants of X1, X2 and Y on ``bench``'s machine; None for an axis whose
    contact shows no pre-sliding at standstill (the Coulomb feedforward then stays).

    Args:
      bench: the machine, with the maps identified first as its ``compensation``
        (their detent force is added back to the commands, their ripple divides
        the friction) and its drives' settings.
      levels: the maps' mean traverse friction per axis, c_c + c_g v at MAP_SPEED_M_S, N.
    """
    found: list[LuGre | None] = []
    masses = axis_masses(bench.prior)
    dt = _INTERVAL / bench.rate_hz
    for axes in ((0, 1), (2,)):
        springs = bristles(bench, axes)
        program = _program(bench, axes)
        recording = bench.run(program, f"presliding_{_AXES_NAME[axes]}")
        signals = bench.signals_at(recording, _INTERVAL)
        # Zero-phase low-pass of the encoder before differencing: the counts' noise would
        # otherwise move the bristle state at rest (|dq| relaxes it) and bias sigma0 low.
        smooth = scipy.signal.sosfiltfilt(_LOWPASS, recording.position, axis=0)
        edges = smooth[: len(signals.time) * _INTERVAL + 1 : _INTERVAL]
        for i in axes:
            spring = springs[i]
            if spring is None:
                found.append(None)
                continue
            dq = np.diff(edges[:, i])
            ripple = None if bench.compensation is None else bench.compensation.friction[i]
            factor = (np.ones(len(dq)) if ripple is None
                      else ripple.factor(signals.position[:, i]))
            target = signals.force[:, i] - masses[i] * _acceleration(smooth[:, i], edges[:, i],
                                                                     bench.rate_hz)
            found.append(_fit(dq, target, dt, factor, levels[i], spring))
    return found[0], found[1], found[2]


def identify_compensation(bench: Bench) -> tuple[Compensation, dict[str, Any]]:
    """Maps, then friction dynamics, then the drives' lead: the whole feedforward.

    Returns the compensation and its JSON document (``MapFits.as_json`` plus
    ``"lugre"`` per axis and ``"drive"``), true values beside them when the
    bench's twin knows them.
    """
    fits = identify_maps(bench)
    mapped = dataclasses.replace(bench, compensation=fits.compensation)
    lugre = identify_friction_dynamics(mapped, fits.friction_mean_N)
    drive = bench.drive
    lead = 0.0 if drive is None else drive.delay_ticks / bench.rate_hz + drive.time_constant
    compensation = dataclasses.replace(fits.compensation, lugre=lugre, lead_s=lead)
    realism = bench.twin.realism
    document = fits.as_json(realism)
    document["lugre"] = {axis: lugre_table(model)
                         for axis, model in zip(AXES, lugre, strict=True) if model is not None}
    truth = realism.lugre
    if truth is not None:
        for axis in document["lugre"]:
            document["lugre"][axis]["true"] = lugre_table(truth)
    document["drive"] = {"lead_s": lead}
    return compensation, document
