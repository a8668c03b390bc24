"""One scenario run end to end: twin, controller, reference, metrics."""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any

import numpy as np

from gantry_twin.controllers import (
    BASELINE,
    DEFAULT_BANDWIDTH,
    Bandwidth,
    Controller,
    make_controller,
)
from gantry_twin.controllers.compensation import Compensated, Compensation
from gantry_twin.controllers.feedforward import Feedforward, FeedforwardFile
from gantry_twin.controllers.user import ControllerError, ControllerOutputError
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from . import interrupt
from .frf import DEFAULT_EXCITATION, Excitation, FrfData, measure_frf
from .injection import Injection
from .machine import GantryTwin
from .metrics import compute_metrics
from .runner import DEFAULT_CONTROL_RATE_HZ, Fault, Recording, simulate
from .scenarios import MAX_DURATION_S, Scenario
from .supervision import DEFAULT_LIMITS, Limits, saturated_time

__all__ = ["FrfResult", "FrfRunError", "RunResult", "measure_loops", "run_metrics",
           "run_scenario", "scenario_table"]


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What a scenario run produced.

    Attributes:
      scenario: the scenario run.
      controller: the controller instance (its ``gains`` are the tuning).
      params: the machine's parameters.
      recording: per-tick data up to the end or the fault.
      metrics: :func:`twin.metrics.compute_metrics` of the recording.
      realism: the phenomena the machine had.
    """

    scenario: Scenario
    controller: Controller
    params: GantryParameters
    recording: Recording
    metrics: dict[str, Any]
    realism: Realism = EXACT

    def as_json(self) -> dict[str, Any]:
        """``{"scenario", "controller", "params", "realism", "seed", "metrics"[, "fault"]}``."""
        out: dict[str, Any] = {
            "scenario": self.scenario.name,
            "controller": self.controller.name,
            "params": self.params.as_dict(),
            "realism": self.realism.as_dict(),
            "seed": self.recording.seed,
            "metrics": self.metrics,
        }
        if self.recording.fault is not None:
            out["fault"] = dataclasses.asdict(self.recording.fault)
        return out


def run_scenario(scenario: Scenario, controller: str | Controller = BASELINE, *,
                 params: GantryParameters = TABLE_I,
                 model_params: GantryParameters | None = None,
                 control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                 bandwidth: Bandwidth = DEFAULT_BANDWIDTH, realism: Realism = EXACT,
                 seed: int | None = None, limits: Limits | None = DEFAULT_LIMITS,
                 injection: Injection | None = None,
                 max_duration: float = MAX_DURATION_S,
                 compensation: Compensation | None = None,
                 feedforward: FeedforwardFile | np.ndarray | None = None) -> RunResult:
    """Runs ``scenario`` on the twin built from ``params``, supervised.

    Args:
      scenario: what to run.
      controller: a registered name (``controllers.CONTROLLERS``), ``FILE.py:NAME``
        or ``package.module:NAME`` (built for ``model_params``), or a controller
        instance (used as it is: ``update(ref, meas)`` and ``reset()``).
      params: the machine (the twin's ground truth).
      model_params: what the controller believes; ``params`` by default.
      control_rate_hz: control rate, Hz.
      bandwidth: feedback specification of the controller.
      realism: un-modelled phenomena of the machine. seed: its noise seed
        (drawn and recorded when None and realism is on).
      limits: supervision limits (None: unsupervised). injection: a fault to inject.
      max_duration: longest scenario run, s; refused before anything is allocated.
      compensation: detent and friction maps fed forward to the controller.
      feedforward: (F1, F2, Fy) per tick added to the controller's forces, N: samples
        (ticks, 3) or a file ``learn --save`` wrote (refused for another scenario,
        rate or duration).
    """
    bound = scenario.duration_bound()
    if not bound <= max_duration:
        raise ValueError(f"scenario '{scenario.name}' lasts up to {bound:.4g} s, more than the "
                         f"{max_duration:g} s allowed (--max-duration)")
    twin = GantryTwin(params, realism=realism, seed=seed)
    if isinstance(controller, str):
        controller = make_controller(controller, model_params or params,
                                     1.0 / control_rate_hz, twin.force_limits, bandwidth)
    if compensation is not None:
        controller = Compensated(controller, compensation, model_params or params,
                                 1.0 / control_rate_hz)
    reference = scenario.reference(control_rate_hz)
    if feedforward is not None:
        controller = _with_feedforward(controller, feedforward, scenario, len(reference.time),
                                       control_rate_hz)
    if injection is not None and injection.time > reference.time[-1]:
        raise ValueError(f"--inject {injection.name}@{injection.time:g}: after the scenario's "
                         f"end at {reference.time[-1]:.4g} s")
    recording = simulate(twin, controller, reference, control_rate_hz=control_rate_hz,
                         limits=limits, injection=injection)
    return RunResult(scenario, controller, params, recording,
                     run_metrics(scenario, recording, twin, control_rate_hz), realism)


def run_metrics(scenario: Scenario, recording: Recording, twin: GantryTwin,
                control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ) -> dict[str, Any]:
    """The metrics ``run`` prints of ``recording``, a run of ``scenario`` on ``twin``."""
    metrics = compute_metrics(recording, scenario.settle_window)
    metrics["saturated_s"] = saturated_time(recording.force, twin.force_limits,
                                            1.0 / control_rate_hz)
    metrics.update(scenario.metrics(recording, twin.rail_spacing))
    return metrics


def scenario_table(scenario: Scenario) -> dict[str, Any]:
    """Every field of ``scenario``'s definition and its kind (what a file records)."""
    return {"kind": scenario.kind, **dataclasses.asdict(scenario)}


def _with_feedforward(controller: Controller, feedforward: FeedforwardFile | np.ndarray,
                      scenario: Scenario, ticks: int, rate_hz: float) -> Controller:
    if isinstance(feedforward, FeedforwardFile):
        feedforward.check_matches(scenario_table(scenario), ticks, rate_hz)
        return Feedforward(controller, feedforward.samples, feedforward.describe())
    if feedforward.shape != (ticks, 3):
        raise ValueError(f"feedforward samples {feedforward.shape}, the run needs ({ticks}, 3)")
    return Feedforward(controller, feedforward, "learned feedforward")


@dataclasses.dataclass(frozen=True)
class FrfResult:
    """One ``frf`` measurement: the data, what they say, the controller measured."""

    data: FrfData
    analysis: Any  # twin.loops.FrfAnalysis, imported with python-control when measured
    controller: Controller
    params: GantryParameters


def measure_loops(controller: str | Controller = BASELINE, *,
                  params: GantryParameters = TABLE_I,
                  model_params: GantryParameters | None = None, y: float = 0.0,
                  control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
                  bandwidth: Bandwidth = DEFAULT_BANDWIDTH, realism: Realism = EXACT,
                  seed: int | None = None,
                  excitation: Excitation = DEFAULT_EXCITATION,
                  compensation: Compensation | None = None,
                  analysed: bool = True) -> FrfResult:
    """Measures plant and loops of ``controller`` on the twin with the payload at ``y`` (m).

    Arguments as :func:`run_scenario`'s; the design crossovers are those the
    controller's feedback predicts on the linear model of what it believes.
    ``analysed`` False leaves the analysis (margins, crossovers) out: None.
    """
    twin = GantryTwin(params, realism=realism, seed=seed)
    dt = 1.0 / control_rate_hz
    believed = model_params or params
    if isinstance(controller, str):
        controller = make_controller(controller, believed, dt, twin.force_limits, bandwidth)
    design = _predicted_crossovers(controller, believed, dt, y) if analysed else None
    if compensation is not None:
        controller = Compensated(controller, compensation, believed, dt)
    data = measure_frf(twin, controller, y, excitation, control_rate_hz)
    if data.fault is not None:
        raise FrfRunError(data.fault)
    if not analysed:
        return FrfResult(data, None, controller, params)
    from .loops import analyse

    analysis = analyse(data, controller.name, params, dt, design, realism)
    return FrfResult(data, analysis, controller, params)


class _Counted:
    """A controller whose calls are counted, for the watchdog of the offline prediction."""

    def __init__(self, controller: Controller) -> None:
        self.inner, self.calls = controller, [0]
        self.name, self.loops = controller.name, controller.loops

    def reset(self) -> None:
        self.calls[0] += 1
        self.inner.reset()

    def update(self, ref: Any, meas: Any) -> Any:
        self.calls[0] += 1
        return self.inner.update(ref, meas)


def _predicted_crossovers(controller: Controller, believed: GantryParameters, dt: float,
                          y: float) -> tuple[float, float, float]:
    """The design crossovers, the controller called offline: what its code raises or a
    call over the tick limit is the measurement's fault, as in the run."""
    from gantry_twin.controllers.matching import crossovers  # python-control, slycot

    counted = _Counted(controller)
    limit = interrupt.tick_timeout_s()
    watch = contextlib.nullcontext() if limit is None else interrupt.watching(
        interrupt.stall_probe(counted.calls, limit, lambda k: f"offline call {k}",
                             from_start=False))
    try:
        with watch:
            return crossovers(counted, believed, dt, y)  # type: ignore[arg-type]
    except (ControllerError, ControllerOutputError, interrupt.ControllerTimeout) as error:
        name = {ControllerOutputError: "bad_controller_output",
                interrupt.ControllerTimeout: "controller_timeout"}.get(type(error),
                                                                       "controller_error")
        reason = str(error) if isinstance(error, RuntimeError) else \
            f"controller {controller.name}: {error}"
        raise FrfRunError(Fault(reason, 0.0, name), "predicting its loops") from None


class FrfRunError(RuntimeError):
    """The measurement faulted (a loop unstable, a limit tripped, the controller raised)."""

    def __init__(self, fault: Fault, during: str = "the FRF run") -> None:
        super().__init__(f"{fault.name} {during} at {fault.time:.4g} s: {fault.reason}")
        self.fault = fault
