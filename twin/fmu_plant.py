"""The twin as a plant stepped from outside: what the exported FMU runs (``twin.fmu_export``).

Forces in, encoders out, once per communication step of a whole number of control ticks:
the forces are held over the step (the agent's forces of a ``forces`` environment,
``controllers.feedforward.AgentForces``, no controller), and the twin's closed loop runs
as ``gantry-twin run`` runs it (``twin.runner.Simulation``): the exact friction, the
realism and the supervision included. The outputs at a communication point t are the
encoders as the twin's tick at t reads them (noise and counts included under realism:
``Simulation.next_reading``), so a master that reads them at t and sets forces for
[t, t + h) closes the loop with the timing of the twin's own controllers.

The supervision watches what a plant can: the desynchronisation, a motor held at its
peak force, non-finite forces, MuJoCo's warnings. The following error needs a set-point
the plant does not have: its limit is set beyond the stroke (:data:`PLANT_LIMITS`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gantry_twin.controllers import Reference
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from .episode import Machine
from .kinds import STROKE_M
from .runner import DEFAULT_CONTROL_RATE_HZ, Simulation
from .supervision import DEFAULT_LIMITS, FAULTS

__all__ = ["FAULT_CODES", "PLANT_LIMITS", "Plant", "StepError"]

PLANT_LIMITS = dataclasses.replace(DEFAULT_LIMITS, following_error=(1.0, 1.0, 1.0))
"""The supervision of a plant with no set-point: the following-error limit (1 m) beyond
the +-0.2 m stroke, every other limit as ``gantry-twin run``'s."""

FAULT_CODES = ("none", *FAULTS)
"""The plant's fault output: its index here (0: none)."""


class StepError(ValueError):
    """A communication step the plant cannot take (its size, its time, its horizon)."""


class Plant:
    """The twin at rest at (``x``, ``y``) (X1 = X2 = ``x``), stepped by held forces.

    Args:
      params: the machine. realism: its phenomena. seed: the encoder noise's seed.
      x, y: where it starts, m. horizon_s: the longest run, s (its recording is sized
        by it). control_rate_hz: the tick the forces are held on.
    """

    def __init__(self, params: GantryParameters = TABLE_I, realism: Realism = EXACT,
                 seed: int | None = None, x: float = 0.0, y: float = 0.0,
                 horizon_s: float = 10.0,
                 control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ) -> None:
        for key, value in (("X", x), ("Y", y)):
            if not abs(value) <= STROKE_M:
                raise ValueError(f"start {key} = {value!r} m leaves the +-{STROKE_M} m stroke")
        if not (math.isfinite(horizon_s) and horizon_s > 0.0):
            raise ValueError(f"horizon {horizon_s!r} s must be a positive time")
        self.dt = 1.0 / control_rate_hz
        machine = Machine(params, None, realism, seed, None, control_rate_hz,
                          limits=PLANT_LIMITS)
        self.twin, self.agent = machine.build()
        ticks = math.ceil(horizon_s / self.dt - 1e-9) + 1
        self.simulation = Simulation(self.twin, self.agent, _hold(x, y, ticks, self.dt),
                                     control_rate_hz=control_rate_hz, limits=PLANT_LIMITS,
                                     read_ahead=True)

    @property
    def ticks(self) -> int:
        """Control ticks run."""
        return self.simulation.done[0]

    @property
    def time(self) -> float:
        """The plant's time, s."""
        return self.ticks * self.dt

    def ticks_of(self, time: float, step: float) -> int:
        """The ticks of a communication step ``step`` (s) from ``time`` (s); ``StepError``
        when the step is not whole ticks, ``time`` is not the plant's, or the step runs
        past the horizon."""
        if not (math.isfinite(step) and math.isfinite(time)):
            raise StepError(f"step of {step!r} s from t = {time!r} s: not a finite time")
        n = round(step / self.dt)
        if n < 1 or not abs(step / self.dt - n) <= 1e-6:
            raise StepError(f"communication step {step!r} s is not a whole number of the "
                            f"twin's {self.dt * 1e3:g} ms ticks")
        if not abs(time / self.dt - self.ticks) <= 1e-6:
            raise StepError(f"step from t = {time!r} s, but the twin is at t = "
                            f"{self.time!r} s")
        if self.ticks + n >= self.simulation.ticks:
            raise StepError(f"step to t = {time + step!r} s runs past the horizon of "
                            f"{(self.simulation.ticks - 1) * self.dt!r} s")
        return n

    def step(self, forces: tuple[float, float, float], ticks: int) -> None:
        """Holds ``forces`` (F1, F2, Fy, N) for ``ticks`` control ticks (fewer on a fault)."""
        self.agent.action[:] = forces
        self.simulation.advance(ticks)

    def encoders(self) -> list[float]:
        """x1, x2, y (m), vx1, vx2, vy (m/s) as the encoders read them now; after a fault,
        as they read at the tick that tripped."""
        if self.simulation.fault is not None:
            meas, _ = self.simulation.measured(self.ticks - 1, self.ticks)
            return [float(v) for v in meas[0]]
        return self.simulation.next_reading()

    def yaw(self) -> float:
        """The cross-arm's true yaw Θ now, rad."""
        return self.twin.yaw()

    def fault_code(self) -> int:
        """0, or the index in :data:`FAULT_CODES` of what stopped the plant."""
        fault = self.simulation.fault
        return 0 if fault is None else FAULT_CODES.index(fault.name)


def _hold(x: float, y: float, ticks: int, dt: float) -> Reference:
    time = np.arange(ticks) * dt
    position = np.tile([x, x, y], (ticks, 1))
    return Reference(time=time, position=position, velocity=np.zeros((ticks, 3)),
                     acceleration=np.zeros((ticks, 3)), motion_start=0.0, motion_end=0.0)
