"""Probes that measure the twin like a test bench, for comparison with the analytic model.

Each probe drives the MuJoCo twin and reads its state; ``fidelity_report``
puts the measurements beside eq. (12), eq. (28) and the friction law so a
user can check any parameter set (``gantry-twin verify``).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from gantry_twin.controllers import IndependentAxis, point_to_point
from gantry_twin.models import (
    GantryParameters,
    actuator_to_generalised,
    coulomb_viscous_force,
    mass_matrix,
    yaw_natural_frequency,
)
from gantry_twin.models.stickslip import LinearGantry, stick_slip_response

from .build import build_spec
from .machine import GantryTwin
from .runner import simulate

__all__ = [
    "CREEP_FRACTIONS",
    "PAYLOAD_POSITIONS",
    "SINE_TESTS",
    "creep",
    "fidelity_report",
    "loop_closure_error",
    "measured_mass_matrix",
    "steady_friction_forces",
    "stick_slip_error",
    "twin_with_y_held",
    "yaw_frequency",
]

PAYLOAD_POSITIONS = (-0.2, 0.0, 0.2)
"""Payload positions Y at which the probes run, m: both ends and the centre."""


def _pid(params: GantryParameters, twin: GantryTwin) -> IndependentAxis:
    """PID loops alone: the force they settle on is what the axis needs."""
    return IndependentAxis(params, 1e-4, twin.force_limits, feedforward=False)


SINE_TESTS = {"x1": (1.8, 10.0, 0.8), "x2": (1.8, 10.0, 0.8), "y": (30.0 / 11.6, 2.0, 1.5)}
"""Per axis: sine force amplitude in units of its c_c, frequency Hz, duration s. Y is the
audit's test (30 N at 2 Hz on Table I); X1 and X2 run at 10 Hz, clear of the yaw mode."""
CREEP_FRACTIONS = (0.95, 0.99, 0.999)
"""Constant forces below breakaway, as fractions of c_c, for :func:`creep`."""
_AXIS = {"x1": 0, "x2": 1, "y": 2}


def _open_loop(params: GantryParameters, forces: np.ndarray, friction: str,
               warmstart: bool) -> np.ndarray:
    """Encoder positions X1, X2, Y at each tick of ``forces`` held per physics step, from rest."""
    twin = GantryTwin(params, friction=friction)
    if not warmstart:
        twin.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
    twin.reset(0.0, 0.0, 0.0)
    # qpos, not sensordata: between steps the sensors still hold the last step's start.
    joints = [int(twin.model.joint(name).qposadr[0]) for name in _AXIS]
    qpos = twin.data.qpos
    out = np.empty((len(forces), 3))
    for k, force in enumerate(forces):
        out[k] = qpos[joints]
        twin.data.ctrl[:] = force
        twin.step()
    return out


def _axis_force(params: GantryParameters, axis: str, profile: np.ndarray) -> np.ndarray:
    coulomb = (params.c_c1, params.c_c2, params.c_cy)[_AXIS[axis]]
    forces = np.zeros((len(profile), 3))
    forces[:, _AXIS[axis]] = coulomb * profile
    return forces


def stick_slip_error(params: GantryParameters, axis: str, friction: str = "ideal",
                     warmstart: bool = True, timestep: float = 1e-4) -> float:
    """Largest |q_twin - q_exact| over X1, X2, Y under a sine force on ``axis``, m.

    The force (:data:`SINE_TESTS`) starts from rest and reverses the axis
    several times, sticking it near each zero of the force; the other motors
    are off, so their axes stick or are dragged as Coulomb's law says. The
    exact solution is :func:`~gantry_twin.models.stickslip.stick_slip_response`.
    """
    amplitude, frequency, duration = SINE_TESTS[axis]
    t = np.arange(round(duration / timestep)) * timestep
    forces = _axis_force(params, axis, amplitude * np.sin(2.0 * math.pi * frequency * t))
    exact, _ = stick_slip_response(LinearGantry.from_parameters(params), forces, timestep)
    return float(np.max(np.abs(_open_loop(params, forces, friction, warmstart) - exact)))


def creep(params: GantryParameters, axis: str, fraction: float, friction: str = "ideal",
          warmstart: bool = True, duration: float = 1.5, timestep: float = 1e-4) -> float:
    """Largest displacement of X1, X2, Y (m) while ``axis`` is pushed at ``fraction`` of c_c.

    Coulomb's law says nothing moves below breakaway: the exact answer is 0.
    """
    profile = np.full(round(duration / timestep), fraction)
    positions = _open_loop(params, _axis_force(params, axis, profile), friction, warmstart)
    return float(np.max(np.abs(positions)))


def measured_mass_matrix(twin: GantryTwin, y: float, theta: float = 0.0) -> np.ndarray:
    """M in (X, Θ, Y) from accelerations under unit motor forces, at rest, friction off.

    q̈ = M⁻¹ B u + (the flexures' spring) with B the map (F1, F2, Fy) ->
    (F_X, F_Θ, F_Y): unit forces less the response to no force give the
    columns G of M⁻¹ B, hence M = B G⁻¹. At yaw ``theta`` (rad) X1 - X2 =
    L_b sin Θ. The twin's model keeps friction disabled afterwards.
    """
    twin.disable_coulomb()
    offset = math.sin(theta) * twin.rail_spacing / 2.0
    responses = []
    for actuator in (None, 0, 1, 2):
        twin.reset(offset, -offset, y)
        twin.data.ctrl[:] = 0.0
        if actuator is not None:
            twin.data.ctrl[actuator] = 1.0
        mujoco.mj_forward(twin.model, twin.data)
        qacc = twin.physics.named.data.qacc
        a1, a2, ay = (float(qacc[joint][0]) for joint in ("x1", "x2", "y"))
        # At rest Θ̈ = (Ẍ1 - Ẍ2) / (L_b cos Θ), from X1 - X2 = L_b sin Θ.
        responses.append([(a1 + a2) / 2.0, (a1 - a2) / (twin.rail_spacing * math.cos(theta)),
                          ay])
    columns = np.array(responses[1:]) - np.array(responses[0])
    # The geometry is the model's own: the rail spacing read from the compiled twin.
    b = actuator_to_generalised(twin.params.replace(L_b=twin.rail_spacing), theta)
    return b @ np.linalg.inv(columns.T)


def twin_with_y_held(spec: mujoco.MjSpec, params: GantryParameters, y: float) -> GantryTwin:
    """Twin compiled from ``spec`` with the payload locked at ``y`` (eq. 28 holds Y)."""
    lock = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name="hold_y", name1="y")
    lock.data[:5] = [y, 0.0, 0.0, 0.0, 0.0]
    lock.solref = spec.equality("loop_closure").solref
    lock.solimp = spec.equality("loop_closure").solimp
    return GantryTwin(params, model=spec.compile())


def yaw_frequency(twin: GantryTwin, y: float, theta0: float = 1e-4,
                  duration: float = 1.5) -> float:
    """Yaw frequency (rad/s) of the free response from Θ0 at rest, damping and friction off.

    The frequency comes from the mean spacing of downward zero crossings of Θ,
    each located by linear interpolation between steps.
    """
    model, data = twin.model, twin.data
    twin.disable_coulomb()
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
    offset = math.sin(theta0) * twin.rail_spacing / 2.0
    twin.reset(offset, -offset, y)
    steps = int(duration / model.opt.timestep)
    yaw_adr = int(model.joint("flex1").qposadr[0])
    theta = np.empty(steps)
    for i in range(steps):
        twin.step()
        theta[i] = data.qpos[yaw_adr]
    t = (np.arange(steps) + 1) * model.opt.timestep
    down = np.flatnonzero((theta[:-1] > 0.0) & (theta[1:] <= 0.0))
    crossings = t[down] + (t[down + 1] - t[down]) * theta[down] / (theta[down] - theta[down + 1])
    return 2.0 * math.pi / float(np.mean(np.diff(crossings)))


def steady_friction_forces(params: GantryParameters, velocity: float, a_max: float = 20.0,
                           model: mujoco.MjModel | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Mean (F1, F2, Fy) and velocities while X1, X2, Y cruise at ``velocity`` (m/s).

    The stage crosses the stroke diagonally under the independent PID; the
    window skips the first 0.15 s of cruise (integrator transient) and its
    last 0.02 s. ``model`` replaces the twin built from ``params``.
    """
    twin = GantryTwin(params, model=model)
    side = math.copysign(0.2, velocity)
    speed = abs(velocity)
    reference = point_to_point((-side, -side), (side, side), v_max=speed, a_max=a_max,
                               jerk_time=0.0, dwell=0.0, rate_hz=1e4)
    recording = simulate(twin, _pid(params, twin), reference)
    cruise_start = reference.motion_start + speed / a_max + 0.15
    cruise_end = reference.motion_end - speed / a_max - 0.02
    window = (recording.time > cruise_start) & (recording.time < cruise_end)
    if window.sum() < 300:
        raise ValueError(f"velocity {velocity!r} m/s leaves too short a cruise in the stroke")
    return recording.force[window].mean(axis=0), recording.velocity[window].mean(axis=0)


def loop_closure_error(params: GantryParameters, a_max: float = 20.0,
                       model: mujoco.MjModel | None = None) -> tuple[float, float]:
    """Largest gap (m) and angle (rad) of the cut flexure joint during a p2p-sync move.

    Runs X1, X2 -0.2 -> +0.2 m at 2 m/s and ``a_max`` under the independent
    PID, then replays its forces step by step to measure the weld between
    the cross-arm's end and the flexure-2 body. ``model`` replaces the twin
    built from ``params``.
    """
    twin = GantryTwin(params, model=model)
    reference = point_to_point((-0.2, 0.2), (0.2, 0.2), v_max=2.0, a_max=a_max,
                               jerk_time=0.0, dwell=0.05, rate_hz=1e4)
    recording = simulate(twin, _pid(params, twin), reference)
    twin.reset(*reference.position[0])
    model, data, named = twin.model, twin.data, twin.physics.named.data
    tip = np.array([0.0, twin.rail_spacing / 2.0, 0.0])  # flexure 2 in the cross-arm frame
    gap, angle = 0.0, 0.0
    for force in recording.force:
        arm = named.xmat["crossarm"].reshape(3, 3)
        attach = named.xpos["crossarm"] + arm @ tip
        gap = max(gap, float(np.linalg.norm((named.xpos["flexure2"] - attach)[:2])))
        angle = max(angle, abs(float(named.qpos["flex2"][0] - named.qpos["flex1"][0])))
        data.ctrl[:] = force
        twin.step()
    return gap, angle


def fidelity_report(params: GantryParameters) -> dict[str, Any]:
    """Twin against analytic model: mass matrix, yaw frequency, friction, loop closure.

    Returns:
      ``mass_matrix_max_rel_error`` (largest |ΔM_ij| / sqrt(M_ii M_jj) over
      the three payload positions), ``yaw_frequency`` (per Y: twin and eq. 28,
      rad/s), ``friction`` (per velocity: twin and c_c sign(v) + c_g v, N),
      ``loop_closure_gap_m`` and ``loop_closure_angle_rad``; per axis
      ``stick_slip_error`` (:func:`stick_slip_error`) and ``creep`` at 0.99 c_c
      (:func:`creep`), m, for the ideal friction and MuJoCo's soft frictionloss.
    """
    worst = 0.0
    frequencies = []
    for y in PAYLOAD_POSITIONS:
        expected = mass_matrix(params, y)
        error = np.abs(measured_mass_matrix(GantryTwin(params), y) - expected)
        worst = max(worst, float(np.max(error / np.sqrt(np.outer(np.diag(expected),
                                                                 np.diag(expected))))))
        measured = yaw_frequency(twin_with_y_held(build_spec(params), params, y), y)
        frequencies.append({"y_m": y, "twin_rad_s": measured,
                            "eq28_rad_s": yaw_natural_frequency(params, y)})
    friction = []
    for velocity in (0.1, -0.4, 1.2):
        forces, _ = steady_friction_forces(params, velocity)
        friction.append({"velocity_m_s": velocity, "twin_N": forces.tolist(), "law_N": [
            coulomb_viscous_force(params.c_c1, params.c_g1, velocity),
            coulomb_viscous_force(params.c_c2, params.c_g2, velocity),
            coulomb_viscous_force(params.c_cy, params.c_y, velocity)]})
    gap, angle = loop_closure_error(params)
    reversal = [{"axis": axis, **{f"{mode}_m": stick_slip_error(params, axis, mode)
                                  for mode in ("ideal", "soft")}} for axis in SINE_TESTS]
    creeping = [{"axis": axis, "fraction": 0.99,
                 **{f"{mode}_m": creep(params, axis, 0.99, mode) for mode in ("ideal", "soft")}}
                for axis in SINE_TESTS]
    return {"mass_matrix_max_rel_error": worst, "yaw_frequency": frequencies,
            "friction": friction, "loop_closure_gap_m": gap, "loop_closure_angle_rad": angle,
            "stick_slip_error": reversal, "creep": creeping}
