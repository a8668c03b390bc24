"""The excitation programs of the seven experiments (section 2.4), from the bench's limits.

Speeds, accelerations and travels follow from the stroke, the velocity and
acceleration limits and the loops' settling time: nothing is tuned per machine.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from .bench import Bench
from .program import Move, Program

__all__ = ["SPEED_FRACTIONS", "WINDOW_S", "x_accelerations", "x_velocities", "y_accelerations",
           "y_velocities", "yaw_accelerations", "yaw_angles", "yaw_rates"]

WINDOW_S = 0.12
"""Length of a steady-state window after the settling cut, s."""
SPEED_FRACTIONS = (0.08, 0.15, 0.3, 0.55, 1.0)
"""Cruise speeds as fractions of the fastest that leaves a steady window in the stroke."""
YAW_ANGLES = 7
"""Held yaw angles of experiment 5."""


def _speeds(bench: Bench, accel: float, span: float) -> list[float]:
    """Cruise speeds whose move (cruise settle + WINDOW_S at ``accel``) fits ``span``."""
    cruise = bench.settle + WINDOW_S
    # v cruise + v² / a <= span
    top = (-cruise + math.sqrt(cruise**2 + 4.0 * span / accel)) / (2.0 / accel)
    return [f * top for f in SPEED_FRACTIONS]


def _delta(axes: str, travel: float) -> tuple[float, float, float]:
    return {"x": (travel, travel, 0.0), "y": (0.0, 0.0, travel),
            "yaw": (travel, -travel, 0.0)}[axes]


def _back_and_forth(program: Program, axes: str, speeds: Iterable[float], accel: float,
                    bench: Bench) -> None:
    """For each speed a move forward and back, long enough for a steady cruise window."""
    cruise = bench.settle + WINDOW_S
    for speed in speeds:
        travel = speed * cruise + speed**2 / accel
        for sign in (1.0, -1.0):
            program.add(Move(_delta(axes, sign * travel), speed, accel, hold=0.05))


def _triangles(program: Program, axes: str, accels: Iterable[float], travel: float,
               after: float | None = None) -> None:
    """Constant-acceleration cycles: for each acceleration, a triangular move and back."""
    for accel in accels:
        for sign in (1.0, -1.0):
            program.add(Move(_delta(axes, sign * travel), 1e3, accel, hold=0.05), after=after)
            after = None


def _program(bench: Bench, x1: float = 0.0, x2: float = 0.0, y: float = 0.0) -> Program:
    return Program((x1, x2, y), bench.rate_hz)


def y_velocities(bench: Bench) -> Program:
    """1: Y back and forth at five cruise speeds, X1 and X2 held."""
    accel = 4.0
    program = _program(bench, y=-bench.stroke)
    _back_and_forth(program, "y", _speeds(bench, accel, 2.0 * bench.stroke), accel, bench)
    return program


def x_velocities(bench: Bench) -> Program:
    """3: X1 and X2 together back and forth at five cruise speeds, Y held."""
    accel = 4.0
    program = _program(bench, -bench.stroke, -bench.stroke)
    _back_and_forth(program, "x", _speeds(bench, accel, 2.0 * bench.stroke), accel, bench)
    return program


def yaw_angles(bench: Bench) -> Program:
    """5: the cross-arm held at YAW_ANGLES angles, each approached from below and above
    (the hold's tag is the side: +1 from below, -1 from above)."""
    approach = 0.2 * bench.yaw_limit / (YAW_ANGLES - 1)
    targets = np.linspace(-bench.yaw_limit + approach, bench.yaw_limit - approach, YAW_ANGLES)
    program = _program(bench)
    theta, hold = 0.0, bench.settle + WINDOW_S
    for target in targets:
        for side in (1.0, -1.0):
            staging = float(target) - side * approach
            program.add(Move(bench.yaw_delta(theta, staging), 0.05, 1.0))
            program.add(Move(bench.yaw_delta(staging, float(target)), 0.02, 1.0, hold=hold,
                             tag=side))
            theta = float(target)
    program.add(Move(bench.yaw_delta(theta, 0.0), 0.05, 1.0))
    return program


def yaw_rates(bench: Bench) -> Program:
    """6: the cross-arm turned back and forth at five constant yaw rates (Ẋ1 = -Ẋ2)."""
    accel = 1.0
    span = bench.rail_spacing * math.sin(bench.yaw_limit)
    start = bench.yaw_delta(0.0, -bench.yaw_limit)
    program = _program(bench, start[0], start[1])
    _back_and_forth(program, "yaw", _speeds(bench, accel, span), accel, bench)
    return program


def yaw_accelerations(bench: Bench) -> Program:
    """7: the cross-arm in constant angular-acceleration cycles about the centre."""
    amplitude = 0.5 * bench.yaw_limit  # cos²Θ >= 0.998: the (m_1 + m_2) term barely shrinks
    travel = bench.rail_spacing * math.sin(amplitude)
    start = bench.yaw_delta(0.0, -amplitude)
    program = _program(bench, start[0], start[1])
    # Carriage accelerations a quarter of those of a translation: J α stays within
    # the spring torque K Θ, which the fit removes with the known k_b. Each level runs
    # twice: 24 windows instead of 12 give the jackknife 23 degrees of freedom (t 2.07,
    # not 2.20) for J_Θ, which m_b, m_1, m_2 and J_b inherit, for 1.8 s more.
    accels = [0.25 * a for a in bench.cycle_accelerations(travel)]
    _triangles(program, "yaw", accels * 2, travel)
    return program


def x_accelerations(bench: Bench) -> Program:
    """4: X1 and X2 together in constant-acceleration cycles over the stroke."""
    program = _program(bench, -bench.stroke, -bench.stroke)
    _triangles(program, "x", bench.cycle_accelerations(2.0 * bench.stroke), 2.0 * bench.stroke)
    return program


def y_accelerations(bench: Bench) -> Program:
    """2: Y in constant-acceleration cycles while X1 and X2 glide at a slow constant speed.

    At standstill the carriages' static friction would absorb the reaction
    torque m_h d Ÿ (it is below c_c at these accelerations) and F1, F2 would not show it.
    """
    program = _program(bench, -bench.stroke, -bench.stroke, -bench.stroke)
    travel = 2.0 * bench.stroke
    accels = bench.cycle_accelerations(travel)
    cycle = sum(2.0 * 2.0 * math.sqrt(travel / a) + 0.1 for a in accels)
    glide_speed = 2.0 * bench.stroke / (cycle + 2.0 * bench.settle + 0.6)
    glide_end = program.add(Move((2.0 * bench.stroke, 2.0 * bench.stroke, 0.0), glide_speed, 0.5))
    _triangles(program, "y", accels, travel, after=glide_end - cycle - 0.2)
    return program
