"""Iterative learning control on the twin: trials of one scenario, each a new run from rest.

The learning filter comes from the process sensitivity of the loop it sits on,
measured once before the first trial (``twin.frf``, :data:`LEARNING_EXCITATION`,
the payload at the middle of the scenario's Y travel, the controller and
compensation as they will run). Trial 0 is the controller alone (the same run
as ``gantry-twin run``); trial k adds the feedforward learned from trials
0 .. k-1 (``controllers.ilc``).

Under realism the machine stays the machine: its detent and friction phases
are the realism's (a study that draws them from its seed draws them once per
machine, before learning), while every trial draws new encoder noise from the
machine's seed and the trial number (:func:`trial_seed`), so learning is not
credited with memorising noise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE, DEFAULT_BANDWIDTH, Bandwidth
from gantry_twin.controllers.compensation import Compensation
from gantry_twin.controllers.ilc import (
    DEFAULT_GAIN,
    DEFAULT_Q_CUTOFF_HZ,
    IlcDesign,
    channel_errors,
    coherence_per_channel,
    design_ilc,
    motor_feedforward,
    zero_feedforward,
)
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from . import interrupt
from .frf import QUICK_EXCITATION, FrfData
from .machine import resolve_seed
from .runner import DEFAULT_CONTROL_RATE_HZ, Recording
from .scenarios import MAX_DURATION_S, Scenario, get_scenario
from .session import RunResult, measure_loops, run_scenario
from .supervision import DEFAULT_LIMITS, Limits

__all__ = ["LEARNING_EXCITATION", "ROW_METRICS", "Learning", "Trial", "error_2norm",
           "frf_position", "learn", "learning_row", "session_row", "trial_seed"]

LEARNING_EXCITATION = QUICK_EXCITATION
"""2-500 Hz at 2 Hz, two measured periods per channel: 4.5 s simulated before trial 0."""
ROW_METRICS = ("peak_tracking_error_m", "peak_sync_error_m", "rms_tracking_error_m",
               "peak_y_error_m", "max_radius_error_m", "iso_circular_deviation_m")
"""The metrics a study row reports for trial 0 and the last trial (when the run has them)."""


def trial_seed(seed: int | None, trial: int) -> int | None:
    """Encoder-noise seed of ``trial``: the machine's ``seed`` for trial 0 (what ``run
    --seed`` sees), then one drawn from (seed, trial); None stays None (exact twin)."""
    if seed is None or trial == 0:
        return seed
    state = np.random.SeedSequence([seed, trial]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))  # 0 .. 2**63 - 1, as --seed takes


def frf_position(scenario: Scenario, control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ
                 ) -> float:
    """Payload position the FRF is measured at: the middle of the scenario's Y travel, m."""
    y = scenario.reference(control_rate_hz).position[:, 2]
    return float(0.5 * (y.min() + y.max()))


def error_2norm(recording: Recording) -> float:
    """2-norm of the tracking errors X1, X2, Y over every tick of the trial, m."""
    return float(np.linalg.norm(recording.before_fault().tracking_error))


@dataclasses.dataclass(frozen=True)
class Trial:
    """One trial: its run, the feedforward it ran with (ticks, 3) in N, and its noise seed."""

    trial: int
    noise_seed: int | None
    run: RunResult
    feedforward: np.ndarray
    error_2norm_m: float

    def as_json(self) -> dict[str, Any]:
        """``{"trial", "noise_seed", "metrics", "error_2norm_m"[, "fault"]}``."""
        out = {"trial": self.trial, "noise_seed": self.noise_seed, "metrics": self.run.metrics,
               "error_2norm_m": self.error_2norm_m}
        if self.run.recording.fault is not None:
            out["fault"] = self.run.recording.fault.reason
        return out


@dataclasses.dataclass(frozen=True)
class Learning:
    """What a learning session produced."""

    scenario: Scenario
    controller: str
    design: IlcDesign
    trials: list[Trial]
    frf_y: float
    seed: int | None
    realism: Realism = EXACT

    @property
    def last(self) -> Trial:
        """The last trial run."""
        return self.trials[-1]

    def as_json(self) -> dict[str, Any]:
        """``{"scenario", "controller", "ilc", "trials", "convergence", ...}`` (issue 22)."""
        return {"scenario": self.scenario.name, "controller": self.controller,
                "ilc": self.design.structure, "seed": self.seed,
                "realism": self.realism.as_dict(), "frf_y_m": self.frf_y,
                "design": self.design.as_dict(), "warnings": self.design.warnings,
                "trials": [trial.as_json() for trial in self.trials],
                "convergence": self.design.convergence}


def _design(controller: str, structure: str, scenario: Scenario, believed: GantryParameters,
            frf: FrfData | None, gain: float, q_cutoff_hz: float, control_rate_hz: float,
            measure: dict[str, Any]) -> tuple[IlcDesign, float]:
    if frf is None:
        frf = measure_loops(controller, y=frf_position(scenario, control_rate_hz),
                            excitation=LEARNING_EXCITATION, analysed=False,
                            control_rate_hz=control_rate_hz, **measure).data
    design = design_ilc(structure, believed, frf.frequency_hz, frf.t_yd,
                        coherence_per_channel(frf.coherence), frf.y, control_rate_hz,
                        gain=gain, q_cutoff_hz=q_cutoff_hz)
    return design, frf.y


def learn(scenario: Scenario, controller: str = BASELINE, structure: str = "per-axis",
          trials: int = 10, *, params: GantryParameters = TABLE_I,
          model_params: GantryParameters | None = None,
          control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
          bandwidth: Bandwidth = DEFAULT_BANDWIDTH, realism: Realism = EXACT,
          seed: int | None = None, compensation: Compensation | None = None,
          gain: float = DEFAULT_GAIN, q_cutoff_hz: float = DEFAULT_Q_CUTOFF_HZ,
          frf: FrfData | None = None, limits: Limits | None = DEFAULT_LIMITS,
          max_duration: float = MAX_DURATION_S,
          on_design: Callable[[IlcDesign], None] | None = None,
          on_trial: Callable[[Trial], None] | None = None) -> Learning:
    """Trials 0 .. ``trials`` of ``scenario`` with ``controller`` learning in ``structure``.

    Args:
      scenario, controller, params, model_params, control_rate_hz, bandwidth,
        realism, compensation, limits, max_duration: as :func:`run_scenario`'s.
      structure: ``per-axis``, ``modal`` or ``cross-coupled`` (``controllers.ilc``).
      trials: learning trials after trial 0.
      seed: the machine's noise seed (drawn when None and realism is on); trial k
        runs on :func:`trial_seed` (seed, k).
      gain, q_cutoff_hz: the learning gain and Q's cut-off.
      frf: a measured FRF of the same loop to design from (measured when None).
      on_design, on_trial: called with the design before trial 0, with each trial.

    A trial that faults ends the session (it is the last in ``trials``).
    """
    if not (isinstance(trials, int) and trials >= 1):
        raise ValueError(f"trials must be a whole number >= 1, got {trials!r}")
    seed = resolve_seed(realism, seed)
    believed = model_params or params
    run_options: dict[str, Any] = {"params": params, "model_params": model_params,
                                   "bandwidth": bandwidth, "realism": realism,
                                   "compensation": compensation}
    design, frf_y = _design(controller, structure, scenario, believed, frf, gain, q_cutoff_hz,
                            control_rate_hz, {**run_options, "seed": seed})
    if on_design is not None:
        on_design(design)
    y_ref = scenario.reference(control_rate_hz).position[:, 2]
    learned = zero_feedforward(structure, len(y_ref))
    done: list[Trial] = []
    for k in range(trials + 1):
        motors = motor_feedforward(structure, believed, learned, y_ref)
        noise = trial_seed(seed, k)
        run = run_scenario(scenario, controller, control_rate_hz=control_rate_hz, seed=noise,
                           limits=limits, max_duration=max_duration,
                           feedforward=motors if k else None, **run_options)
        trial = Trial(k, noise, run, motors, error_2norm(run.recording))
        done.append(trial)
        if on_trial is not None:
            on_trial(trial)
        if run.recording.fault is not None or interrupt.received() is not None:
            break
        errors = channel_errors(structure, believed, run.recording.tracking_error, y_ref)
        learned = design.update(learned, errors)
    return Learning(scenario, controller, design, done, frf_y, seed, realism)


def learning_row(scenario: str, controller: str, structure: str, trials: int = 10, *,
                 params: GantryParameters = TABLE_I,
                 model_params: GantryParameters | None = None, realism: Realism = EXACT,
                 seed: int | None = None, compensation: Compensation | None = None,
                 **options: Any) -> dict[str, Any]:
    """One learning case as a flat row (a study's row): the convergence figures, trial 0's
    and the last trial's :data:`ROW_METRICS`, their ratio, and every trial's error 2-norm.

    ``options`` go to :func:`learn` (gain, q_cutoff_hz, frf ...).
    """
    session = learn(get_scenario(scenario), controller, structure, trials, params=params,
                    model_params=model_params, realism=realism, seed=seed,
                    compensation=compensation, **options)
    return session_row(session)


def session_row(session: Learning) -> dict[str, Any]:
    """The flat row of :func:`learning_row` for a session already run."""
    first, last = session.trials[0], session.last
    fault = last.run.recording.fault
    row: dict[str, Any] = {"scenario": session.scenario.name, "controller": session.controller,
                           "ilc": session.design.structure, "seed": session.seed,
                           "trials": last.trial,
                           "status": "ok" if fault is None else f"fault:{fault.name}",
                           "convergent": session.design.convergent}
    row.update({f"convergence.{name}": value
                for name, value in session.design.convergence.items()})
    for key in ROW_METRICS:
        if key in first.run.metrics:
            before, after = first.run.metrics[key], last.run.metrics[key]
            row[f"trial0.{key}"], row[f"last.{key}"] = before, after
            row[f"ratio.{key}"] = after / before if before else math.nan
    row.update({f"error_2norm_m.{t.trial}": t.error_2norm_m for t in session.trials})
    return row
