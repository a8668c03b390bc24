"""A second, independent method: MuJoCo's own system identification (``mujoco.sysid``).

One rich closed-loop excitation is recorded on the twin (X1 and X2 on
different accelerations, so the cross-arm also yaws, while the payload
cycles). ``mujoco.sysid`` then fits the MJCF's masses, dampings,
frictionlosses and flexure stiffness by open-loop rollouts of the recorded
motor forces, starting from values 30 % off. Only the sums k_b1 + k_b2 and
c_b1 + c_b2 are fitted (each applied half to either flexure): the forces
cannot tell the flexures apart. J_b, J_h, d and the lengths stay at their
nominal values (known from the drawings).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any

import mujoco
import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.twin import apply_parameters, build_spec

from .experiments import Bench
from .program import Move, Program
from .signals import STANDSTILL_M_S

__all__ = ["FITTED", "SysidResult", "excitation", "paper_values", "sysid_cross_check",
           "sysid_table"]

FITTED = ("m_1", "m_2", "m_b", "m_h", "c_g1", "c_g2", "c_y", "c_b", "c_c1", "c_c2", "c_cy",
          "k_b")
"""What mujoco.sysid fits (c_b and k_b are the flexure sums)."""


# Residual units: 1 µm of position and 1 mm/s of velocity weigh the same; the
# force sensors (equal to the replayed controls) are left out.
_SCALE = np.array([1e6] * 3 + [1e3] * 3 + [0.0] * 3)


def _physical_residual(params: Any, predicted: Any, measured: Any, model: mujoco.MjModel,
                       return_pred_all: bool, **_: Any) -> tuple[np.ndarray, Any, Any]:
    """Residual in physical units, instead of sysid's per-chunk normalisation."""
    from mujoco import sysid

    inside = (measured.times >= predicted.times[0]) & (measured.times <= predicted.times[-1])
    measured = sysid.TimeSeries(measured.times[inside], measured.data[inside],
                                measured.signal_mapping)
    predicted = predicted.resample(measured.times)
    return (predicted.data - measured.data) * _SCALE, predicted, measured


def _expand(values: dict[str, float], fixed: GantryParameters) -> GantryParameters:
    """A full parameter set from the fitted values and ``fixed`` for the rest."""
    split = {"c_b1": values["c_b"] / 2, "c_b2": values["c_b"] / 2,
             "k_b1": values["k_b"] / 2, "k_b2": values["k_b"] / 2}
    direct = {k: v for k, v in values.items() if k not in ("c_b", "k_b")}
    return fixed.replace(**direct, **split)


def _fitted_values(p: GantryParameters) -> dict[str, float]:
    sums = {"c_b": p.c_b1 + p.c_b2, "k_b": p.k_b1 + p.k_b2}
    return {k: sums[k] if k in sums else getattr(p, k) for k in FITTED}


def _encoder_state(model: mujoco.MjModel, position: np.ndarray, velocity: np.ndarray,
                   rail_spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Full qpos, qvel from encoder X1, X2, Y and their velocities (eq. 1 kinematics)."""
    x1, x2, y = position
    v1, v2, vy = velocity
    theta = np.arcsin((x1 - x2) / rail_spacing)
    omega = (v1 - v2) / (rail_spacing * np.cos(theta))
    qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
    joint = {name: (int(model.joint(name).qposadr[0]), int(model.joint(name).dofadr[0]))
             for name in ("x1", "x2", "y", "flex1", "flex2", "transverse2")}
    for name, q, v in (("x1", x1, v1), ("x2", x2, v2), ("y", y, vy), ("flex1", theta, omega),
                       ("flex2", theta, omega),
                       ("transverse2", -rail_spacing * (1.0 - np.cos(theta)),
                        -rail_spacing * np.sin(theta) * omega)):
        qpos[joint[name][0]], qvel[joint[name][1]] = q, v
    return qpos, qvel


def excitation(bench: Bench, cycles: int = 2) -> Program:
    """Translation with X2 lagging X1 (yaw opens), then yaw cycles, the payload moving."""
    program = Program((-bench.stroke, -bench.stroke, -0.5 * bench.stroke), bench.rate_hz)
    travel = 1.5 * bench.stroke
    yaw = bench.yaw_delta(0.0, 0.5 * bench.yaw_limit)[0]
    together = 0.0
    for accel in (3.0, 6.0)[:cycles]:
        for sign in (1.0, -1.0):
            # X1, X2 and Y start together; X2's lower acceleration opens a yaw.
            ends = [program.add(Move((sign * travel, 0.0, 0.0), 1.8, accel, hold=0.05),
                                after=together),
                    program.add(Move((0.0, sign * travel, 0.0), 1.8, 0.8 * accel, hold=0.05),
                                after=together),
                    program.add(Move((0.0, 0.0, sign * bench.stroke), 1.0, 1.5 * accel,
                                     hold=0.02), after=together)]
            together = max(ends)
        for sign in (1.0, -1.0, -1.0, 1.0):  # yaw cycles, ±half the yaw limit
            together = program.add(Move((sign * yaw, -sign * yaw, 0.0), 1.0, 0.5 * accel,
                                        hold=0.02), after=together)
    # Slow glides: Coulomb and viscous friction only separate over several speeds.
    for speed in (0.05, 0.2):
        ends = [program.add(Move((0.5 * travel, 0.5 * travel, 0.0), speed, 2.0),
                            after=together),
                program.add(Move((0.0, 0.0, bench.stroke), 1.5 * speed, 2.0), after=together)]
        together = max(ends)
        ends = [program.add(Move((-0.5 * travel, -0.5 * travel, 0.0), 2.0 * speed, 2.0),
                            after=together),
                program.add(Move((0.0, 0.0, -bench.stroke), 3.0 * speed, 2.0), after=together)]
        together = max(ends)
    return program


@dataclasses.dataclass(frozen=True)
class SysidResult:
    """Start and result of the mujoco.sysid fit.

    Attributes:
      start: the perturbed starting values. fitted: what sysid found.
      iterations: optimizer iteration budget over all stages.
      samples: recorded ticks used. wall_time_s: time of recording and fit, s.
    """

    start: dict[str, float]
    fitted: dict[str, float]
    iterations: int
    samples: int
    wall_time_s: float


STAGES = ((0.03, 0.06, 40),)
"""(rollout length s, rollout spacing s, iterations) of each fit stage. Short
rollouts stay nearly linear in the parameters from 30 % off; a second stage of
longer rollouts (0.08 s) was tried and cost four more minutes without helping."""


def _chunks(model: mujoco.MjModel, recording: Any, rail_spacing: float, chunk: int,
            stride: int) -> tuple[list[np.ndarray], list[Any], list[Any]]:
    """Initial states (from the encoders), forces and sensor readings of each rollout."""
    from mujoco import sysid

    initial, control, measured = [], [], []
    sensors = np.hstack([recording.position, recording.velocity, recording.force])
    for first in range(0, recording.ticks - chunk, stride):
        part = slice(first, first + chunk + 1)
        if np.min(np.linalg.norm(sensors[part], axis=0)) < 1e-9:
            continue  # an axis at rest all along carries nothing to fit
        if _reverses_or_sticks(recording.velocity[part]):
            continue
        qpos, qvel = _encoder_state(model, recording.position[first],
                                    recording.velocity[first], rail_spacing)
        times = recording.time[part]
        state = sysid.create_initial_state(model, qpos, qvel)
        state[0] = times[0]  # mjSTATE_FULLPHYSICS starts with the time
        initial.append(state)
        control.append(sysid.TimeSeries(times, recording.force[part]))
        # mujoco.rollout stamps the sensors it computed at the start of a step with
        # the step's end time: label each recorded tick one step later to match.
        measured.append(sysid.TimeSeries.from_names(times + model.opt.timestep, sensors[part],
                                                    model))
    return initial, control, measured


def _reverses_or_sticks(velocity: np.ndarray) -> bool:
    """True when an axis that moves in the window also slows below the sliding band.

    mujoco.rollout can only simulate MuJoCo's soft frictionloss, which differs
    from the twin's exact stick-slip law at reversals and standstill (micrometres
    per reversal) but not while an axis slides: those windows are fitted only.
    """
    moving = np.max(np.abs(velocity), axis=0) > STANDSTILL_M_S
    return bool(np.any(moving & (np.min(np.abs(velocity), axis=0) < STANDSTILL_M_S)))


def _fit(start: dict[str, float], fixed: GantryParameters, recording: Any, bench: Bench,
         stage: tuple[float, float, int]) -> dict[str, float]:
    """One sysid fit from ``start``; returns the fitted values."""
    from mujoco import sysid

    chunk_s, stride_s, iterations = stage
    spec = build_spec(_expand(start, fixed))
    initial, control, measured = _chunks(spec.compile(), recording, bench.rail_spacing,
                                         round(chunk_s * bench.rate_hz),
                                         round(stride_s * bench.rate_hz))
    nominal = np.array([start[k] for k in FITTED])
    params = sysid.ParameterDict()
    # Fitted as factors on the start values: masses (kg) and stiffness (N m/rad)
    # differ by 10^3, factors are all near 1 for the optimizer.
    params.add(sysid.Parameter(
        "gantry", nominal=np.ones(len(FITTED)), min_value=np.full(len(FITTED), 0.3),
        max_value=np.full(len(FITTED), 3.0),
        modifier=lambda s, p: apply_parameters(
            s, _expand(dict(zip(FITTED, nominal * p.value, strict=True)), fixed))))
    names = [f"chunk{i}" for i in range(len(initial))]
    sequences = sysid.ModelSequences("gantry", spec, names, initial, control, measured)
    # resample_true=False: the recorded forces are already one per physics step;
    # sysid's resampling onto its own time grid shifts them and costs microns.
    residual = sysid.build_residual_fn(models_sequences=[sequences],
                                       modify_residual=_physical_residual, resample_true=False)
    found, _ = sysid.optimize(initial_params=params, residual_fn=residual, optimizer="mujoco",
                              verbose=False, max_iters=iterations, eps=1e-4)
    return dict(zip(FITTED, (float(v) for v in nominal * found["gantry"].value), strict=True))


def sysid_cross_check(bench: Bench, truth: GantryParameters, fixed: GantryParameters,
                      perturbation: float = 0.3, cycles: int = 1,
                      stages: tuple[tuple[float, float, int], ...] = STAGES) -> SysidResult:
    """Records the excitation on ``bench`` and fits ``FITTED`` with mujoco.sysid.

    Args:
      bench: the machine.
      truth: the values the start is perturbed from (+-``perturbation``, alternating).
      fixed: values of everything not fitted (J_b, J_h, d, lengths).
      perturbation: relative offset of the starting values.
      cycles: translation-and-yaw cycles of the excitation (1: at 3 m/s²; 2 adds
        one at 6 m/s², whose longer open-loop drifts slowed the fit down).
      stages: (rollout length s, spacing s, iterations) of each fit stage.
    """
    clock = time.perf_counter()
    logging.getLogger("absl").setLevel(logging.ERROR)
    program = excitation(bench, cycles)
    recording = bench.run(program, "sysid")
    start = {k: v * (1.0 + perturbation * (-1.0) ** i)
             for i, (k, v) in enumerate(_fitted_values(truth).items())}
    fitted = start
    for stage in stages:
        fitted = _fit(fitted, fixed, recording, bench, stage)
    return SysidResult(start, fitted, sum(s[2] for s in stages), recording.ticks,
                       time.perf_counter() - clock)


def paper_values(campaign: Any) -> dict[str, float]:
    """The paper procedure's values of the quantities mujoco.sysid fits."""
    return _fitted_values(campaign.identified)


def sysid_table(result: SysidResult, truth: GantryParameters,
                paper: dict[str, float]) -> dict[str, dict[str, Any]]:
    """Per fitted quantity: true, start, sysid and paper-procedure values with errors."""
    true_values = _fitted_values(truth)
    return {k: {"true": true_values[k], "start": result.start[k], "sysid": result.fitted[k],
                "sysid_rel_error": result.fitted[k] / true_values[k] - 1.0,
                "paper": paper[k], "paper_rel_error": paper[k] / true_values[k] - 1.0}
            for k in FITTED}
