"""The gantry domain: a dm_control task over the twin's closed loop.

Action (``action_spec``): (F1, F2, Fy) in N within the drives' force limits
(clipped to them), held over the agent's step; anything but three finite numbers is
refused (``ValueError``) before anything moves. ``forces``: the motors' forces. ``residual``: added
to the base controller's forces, which keeps running at every control tick.

Observation (an ordered dict of float64 arrays, scaled to order one):

- ``setpoint`` (9): the set-point the loop used at the step's last tick,
  positions X1, X2, Y over :data:`POSITION_SCALE_M`, velocities over
  :data:`VELOCITY_SCALE_M_S`, hold accelerations over :data:`ACCELERATION_SCALE_M_S2`;
- ``encoders`` (6): the encoders' positions and velocities at that tick, scaled alike;
- ``errors`` (4): the tracking errors X1, X2, Y (set-point minus encoder) and the
  synchronisation error (the measured X1 - X2 minus its set-point) over
  :data:`ERROR_SCALE_M`;
- ``time_left`` (1): the share of the scenario's ticks still to run, 1 to 0;
- ``fault`` (1): 1 once the supervision (or a MuJoCo warning) stopped the episode.

Before the first step the set-point is the first one and the encoders the true
reading at rest.

Reward, in (0, 1]: 1 / (1 + (e/E)^2 + (s/E)^2 + (du)^2), with e the RMS tracking error
of the three axes and s the RMS synchronisation error over the step's ticks,
E = :data:`REWARD_SCALE_M`, and du the RMS change of the agent's forces from its
previous step over the force limits (a force-rate penalty).

The episode ends at the scenario's last tick (discount 1) or at a fault (discount 0,
the fault in ``fault`` and :attr:`GantryTask.fault`).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from dm_control.suite import base
from dm_env import specs

from gantry_twin.twin.episode import Episode, LoopPhysics, Machine
from gantry_twin.twin.runner import Fault
from gantry_twin.twin.scenarios import Scenario

__all__ = ["ACCELERATION_SCALE_M_S2", "ACTIONS", "ERROR_SCALE_M", "POSITION_SCALE_M",
           "REWARD_SCALE_M", "VELOCITY_SCALE_M_S", "GantryTask"]

ACTIONS = ("residual", "forces")
POSITION_SCALE_M = 0.2
VELOCITY_SCALE_M_S = 2.0
ACCELERATION_SCALE_M_S2 = 20.0
ERROR_SCALE_M = 100e-6
REWARD_SCALE_M = 10e-6
_SCALES = np.array([POSITION_SCALE_M] * 3 + [VELOCITY_SCALE_M_S] * 3
                   + [ACCELERATION_SCALE_M_S2] * 3)


class GantryTask(base.Task):
    """Episodes of the scenarios ``scenarios`` draws, on the machine ``machine``.

    Args:
      scenarios: the scenario of each episode, from the task's random state.
      machine: the machine and loop (``machine.base_controller`` None for ``forces``).
      random: seed or ``numpy.random.RandomState`` of the scenarios drawn.
    """

    def __init__(self, scenarios: Callable[[np.random.RandomState], Scenario],
                 machine: Machine, random: int | np.random.RandomState | None = None) -> None:
        super().__init__(random)
        self._scenarios, self.machine = scenarios, machine
        self.twin, self.agent = machine.build()
        self.limits = np.array(self.twin.force_limits)
        self.episode: Episode | None = None
        self._previous = np.zeros(3)
        self._change = self._reward = 0.0
        self._start = 0

    @property
    def physics(self) -> LoopPhysics:
        """The twin's Physics (the environment's)."""
        physics = self.twin.physics
        assert isinstance(physics, LoopPhysics)
        return physics

    def reseed(self, seed: int) -> None:
        """Seeds the scenarios drawn and the encoder noise from the next episode on."""
        self._random = np.random.RandomState(seed)
        self.twin.seed = seed
        self.twin.rng = np.random.default_rng(seed)

    @property
    def fault(self) -> Fault | None:
        """What stopped the current episode early, or None."""
        return None if self.episode is None else self.episode.fault

    def metrics(self) -> dict[str, Any]:
        """The metrics ``gantry-twin run`` prints for the current episode (the ticks run)."""
        if self.episode is None:
            raise RuntimeError("no episode yet: reset the environment first")
        return self.episode.metrics()

    def initialize_episode(self, physics: LoopPhysics) -> None:
        if self.episode is not None:
            self.episode.recording()  # its loop closed before the next one builds
        physics.episode = None
        self.episode = Episode(self.twin, self.agent, self._scenarios(self.random), self.machine)
        physics.episode = self.episode
        self._previous[:] = 0.0
        self.agent.action[:] = 0.0
        self._change, self._reward, self._start = 0.0, 1.0, 0

    def action_spec(self, physics: LoopPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((3,), np.float64, -self.limits, self.limits,
                                  name="F1_F2_Fy_N")

    def before_step(self, action: Any, physics: LoopPhysics) -> None:
        forces = np.asarray(action, dtype=float)
        if forces.shape != (3,) or not np.isfinite(forces).all():
            raise ValueError(f"action must be three finite forces (F1, F2, Fy, N), got "
                             f"{np.asarray(action).tolist()!r}")
        forces = np.minimum(np.maximum(forces, -self.limits), self.limits)
        change = (forces - self._previous) / self.limits
        self._change = math.sqrt(float(change @ change) / 3.0)
        self._previous = forces
        self.agent.action[:] = forces
        self._start = self.episode.ticks_done if self.episode is not None else 0

    def after_step(self, physics: LoopPhysics) -> None:
        assert self.episode is not None
        stop = self.episode.ticks_done
        if stop <= self._start:
            self._reward = 0.0
            return
        meas, _ = self.episode.simulation.measured(self._start, stop)
        error = self.episode.rows[self._start:stop, :3] - meas[:, :3]
        sync = error[:, 1] - error[:, 0]  # (x1 - x2) measured less its set-point
        e2 = float(np.vdot(error, error)) / error.size
        s2 = float(sync @ sync) / len(sync)
        self._reward = 1.0 / (1.0 + (e2 + s2) / REWARD_SCALE_M ** 2 + self._change ** 2)

    def get_reward(self, physics: LoopPhysics) -> float:
        return self._reward

    def get_termination(self, physics: LoopPhysics) -> float | None:
        assert self.episode is not None
        if self.episode.fault is not None:
            return 0.0
        return 1.0 if self.episode.finished else None

    def get_observation(self, physics: LoopPhysics) -> collections.OrderedDict[str, np.ndarray]:
        assert self.episode is not None
        row, meas = self.episode.last()
        error = row[:3] - meas[:3]
        ticks = len(self.episode.rows)
        return collections.OrderedDict([
            ("setpoint", row / _SCALES),
            ("encoders", meas / _SCALES[:6]),
            ("errors", np.array([*error, error[1] - error[0]]) / ERROR_SCALE_M),
            ("time_left", np.array([(ticks - self.episode.ticks_done) / ticks])),
            ("fault", np.array([0.0 if self.episode.fault is None else 1.0]))])

    def observation_spec(self, physics: LoopPhysics) -> collections.OrderedDict[str, Any]:
        sizes = {"setpoint": 9, "encoders": 6, "errors": 4, "time_left": 1, "fault": 1}
        return collections.OrderedDict(
            (name, specs.Array((size,), np.float64, name=name)) for name, size in sizes.items())
