"""One run of a scenario stepped by an agent: what ``gantry_twin.suite``'s environments step.

The twin holds a :class:`LoopPhysics`, whose ``step(n)`` runs ``n`` physics steps of
the closed loop while an :class:`Episode` is attached to it: the controller (the
agent's held forces, alone or added to a base controller's) at every control tick,
the realism, the friction law and the supervision, exactly as ``gantry-twin run``
runs them (``twin.runner.Simulation``). Between two agent steps nothing runs and no
MuJoCo hook is installed.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from dm_control import mujoco as dm_mujoco

from gantry_twin.controllers import BASELINE, DEFAULT_BANDWIDTH, Bandwidth, make_controller
from gantry_twin.controllers.compensation import Compensated, Compensation
from gantry_twin.controllers.feedforward import AgentForces
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from .machine import GantryTwin
from .runner import DEFAULT_CONTROL_RATE_HZ, Fault, Recording, Simulation
from .scenarios import Scenario
from .session import run_metrics
from .supervision import DEFAULT_LIMITS, Limits

__all__ = ["Episode", "LoopPhysics", "Machine"]


class LoopPhysics(dm_mujoco.Physics):
    """The twin's dm_control Physics; with an :attr:`episode` attached, ``step(n)`` runs
    ``n`` physics steps of that episode's closed loop instead of bare ``mj_step``."""

    episode: Episode | None = None

    def step(self, nstep: int = 1) -> None:
        if self.episode is None:
            super().step(nstep)
            return
        self.episode.advance_steps(nstep)


@dataclasses.dataclass(frozen=True)
class Machine:
    """What every episode of one environment runs on: the machine and the loop around it.

    Attributes:
      params: the machine. model_params: what the base controller believes (None: params).
      realism: its phenomena. seed: the noise seed of its first episode (then drawn on).
      base_controller: a registered controller whose forces the agent's add to, or None
        (the agent's forces alone).
      control_rate_hz, bandwidth, compensation, limits: as ``run_scenario``'s.
    """

    params: GantryParameters = TABLE_I
    model_params: GantryParameters | None = None
    realism: Realism = EXACT
    seed: int | None = None
    base_controller: str | None = BASELINE
    control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ
    bandwidth: Bandwidth = DEFAULT_BANDWIDTH
    compensation: Compensation | None = None
    limits: Limits | None = DEFAULT_LIMITS

    def build(self) -> tuple[GantryTwin, AgentForces]:
        """The twin (on a :class:`LoopPhysics`) and the agent's controller, built as
        ``run_scenario`` builds them."""
        twin = GantryTwin(self.params, realism=self.realism, seed=self.seed,
                          physics_class=LoopPhysics)
        believed, dt = self.model_params or self.params, 1.0 / self.control_rate_hz
        base = None
        if self.base_controller is not None:
            base = make_controller(self.base_controller, believed, dt, twin.force_limits,
                                   self.bandwidth)
            if self.compensation is not None:
                base = Compensated(base, self.compensation, believed, dt)
        return twin, AgentForces(base)


class Episode:
    """One run of ``scenario`` on ``twin`` with ``agent`` holding its forces per step."""

    def __init__(self, twin: GantryTwin, agent: AgentForces, scenario: Scenario,
                 machine: Machine) -> None:
        self.twin, self.agent, self.scenario, self.machine = twin, agent, scenario, machine
        self.reference = scenario.reference(machine.control_rate_hz)
        self.rows = self.reference.row_array()
        """The set-point rows the controller reads (``Reference.rows``), (ticks, 9)."""
        self._substeps = round(1.0 / (machine.control_rate_hz * twin.model.opt.timestep))
        self.simulation = Simulation(twin, agent, self.reference,
                                     control_rate_hz=machine.control_rate_hz,
                                     limits=machine.limits)
        self._recording: Recording | None = None
        self._metrics: dict[str, Any] | None = None

    @property
    def ticks_done(self) -> int:
        """Control ticks run so far."""
        return self.simulation.done[0]

    @property
    def fault(self) -> Fault | None:
        """What stopped the episode early (a supervision trip, a MuJoCo warning ...)."""
        return self.simulation.fault

    @property
    def finished(self) -> bool:
        """Every tick of the scenario ran, or a fault stopped it."""
        return self.simulation.finished

    def advance_steps(self, nstep: int) -> None:
        """Runs ``nstep`` physics steps (a whole number of control ticks) of the loop."""
        ticks, rest = divmod(nstep, self._substeps)
        if rest:
            raise ValueError(f"{nstep} physics steps are not a whole number of control "
                             f"ticks of {self._substeps} steps")
        self.simulation.advance(ticks)

    def recording(self) -> Recording:
        """The episode's recording (what ``run`` records), once it is finished or given up."""
        if self._recording is None:
            self._recording = self.simulation.finish()
        return self._recording

    def metrics(self) -> dict[str, Any]:
        """The metrics ``run`` prints, by the same code (``twin.session.run_metrics``)."""
        if self._metrics is None:
            self._metrics = run_metrics(self.scenario, self.recording(), self.twin,
                                        self.machine.control_rate_hz)
        return self._metrics

    def last(self) -> tuple[np.ndarray, np.ndarray]:
        """The last tick's set-point row (9) and encoders (6); before the first tick the
        first set-point and the encoders' true reading at rest."""
        k = self.ticks_done
        if k == 0:
            data = self.twin.data
            sensors = np.asarray(data.sensordata[self.twin.encoder_slice], dtype=float)
            return self.rows[0], sensors
        meas, _ = self.simulation.measured(k - 1, k)
        return self.rows[k - 1], meas[0]
