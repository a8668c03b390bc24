"""The bench: the machine the experiments run on and what its user knows about it."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import MutableMapping
from typing import Any, Protocol

from gantry_twin.controllers import (
    DEFAULT_BANDWIDTH,
    DEFAULT_CONTROL_RATE_HZ,
    Bandwidth,
    IndependentAxis,
)
from gantry_twin.controllers.compensation import Compensation
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import Drive
from gantry_twin.twin import GantryTwin, Recording, simulate
from gantry_twin.twin.supervision import RunFaultError, SaturationError, saturated_time

from .program import Program
from .signals import Signals
from .windows import without_detent

__all__ = ["Bench", "Captured", "Logged"]


class Logged(Protocol):
    """Recordings a drive's scope made on the machine (``identification.logs.Logs``)."""

    def recording(self, name: str, reference: Reference) -> Recording:
        """The logged run ``name`` of the program ``reference``, on its ticks."""
        ...


@dataclasses.dataclass(frozen=True)
class Captured:
    """One run as it happened: its set-points' controller and recording (``--save-logs``,
    ``--export-program`` write them)."""

    controller: Any
    recording: Recording


@dataclasses.dataclass(frozen=True)
class Bench:
    """What the user of the machine has: the machine, its geometry, a rough tuning.

    Attributes:
      twin: the machine to run (only its actuators and encoders are used).
      rail_spacing, payload_length: L_b and L_h, m, measured with a ruler.
      prior: the parameter set the PID loops are tuned from (nameplate data).
      rate_hz: control rate, Hz. bandwidth: the loops' specification.
      stroke: usable half stroke of X1, X2 and Y, m.
      yaw_limit: largest yaw the experiments use, rad (X1 - X2 = +-58 mm at L_b = 0.725 m).
      v_max, a_max: the machine's velocity and acceleration limits, m/s, m/s^2.
      interval: ticks averaged per fitted sample (``Signals.from_recording``);
        1 for exact encoders, more when their noise would bias the fits.
      compensation: detent and friction maps identified first (``identify_maps``).
      drive: the drives' force-loop bandwidth and computation delay, as set in
        the drives (like their peak forces, a setting the user reads off them).
      bar_tolerance: how far J_b and J_h may be from the uniform bars m L²/12 that
        eq. (21) assumes, relative (|J / (m L²/12) - 1|), as the design drawings state
        it; None takes it from the twin's own bodies (on a twin its parameter file is
        the drawing). The experiments cannot see it: it enters the bias bounds only.
      logs: the machine's runs as its drive logged them (the twin then runs nothing of
        the campaign's own runs; its exact passes still do).
      captured: where each run is kept by name as it runs, or None.
    """

    twin: GantryTwin
    rail_spacing: float
    payload_length: float
    prior: GantryParameters = TABLE_I
    rate_hz: float = DEFAULT_CONTROL_RATE_HZ
    bandwidth: Bandwidth = DEFAULT_BANDWIDTH
    stroke: float = 0.19
    yaw_limit: float = 0.08
    v_max: float = 2.0
    a_max: float = 20.0
    interval: int = 1
    compensation: Compensation | None = None
    drive: Drive | None = None
    bar_tolerance: tuple[float, float] | None = None
    logs: Logged | None = None
    captured: MutableMapping[str, Captured] | None = None

    @property
    def settle(self) -> float:
        """Transient cut at the start of a steady-state window: 8 / ω_i, s."""
        omega_i = 2.0 * math.pi * self.bandwidth.crossover_hz / self.bandwidth.integral_ratio
        return 8.0 / omega_i

    @property
    def lag(self) -> float:
        """The loops' velocity lag per set-point acceleration, s: 2 / ω_c. With the set-point
        speed above 5 mm/s plus this times the acceleration, no row of the campaigns on
        Table I's and another machine's twins is below 5 mm/s (at 1 / ω_c, up to 2 are)."""
        return 2.0 / (2.0 * math.pi * self.bandwidth.crossover_hz)

    def bar_deviations(self) -> tuple[float, float]:
        """:attr:`bar_tolerance`, or the twin's J_b and J_h against their bars."""
        if self.bar_tolerance is not None:
            return self.bar_tolerance
        p = self.twin.params
        return (abs(p.J_b / (p.m_b * p.L_b**2 / 12.0) - 1.0),
                abs(p.J_h / (p.m_h * p.L_h**2 / 12.0) - 1.0))

    def loops(self, feedforward: bool = False) -> IndependentAxis:
        """The independent PID loops tuned from the nameplate values (``prior``)."""
        return IndependentAxis(self.prior, 1.0 / self.rate_hz, self.twin.force_limits,
                               self.bandwidth, feedforward=feedforward)

    def run(self, program: Program, name: str) -> Recording:
        """Runs ``program`` (the run ``name``) under the independent PID loops; refuses
        saturated or faulted runs."""
        recording = self.record(name, self.loops(), program.reference(), "identification run")
        if saturated_time(recording.force, self.twin.force_limits, 1.0 / self.rate_hz) > 0.0:
            raise SaturationError("a motor saturated during an identification run")
        return recording

    def record(self, name: str, controller: Any, reference: Reference, what: str) -> Recording:
        """The run ``name`` of ``controller`` along ``reference``: the logged one when the
        bench has ``logs``, else run on the twin (``what`` names a fault), kept in
        ``captured``."""
        if self.logs is not None:
            return self.logs.recording(name, reference)
        recording = simulate(self.twin, controller, reference, control_rate_hz=self.rate_hz)
        if recording.fault is not None:
            raise RunFaultError(what, recording.fault)
        if self.captured is not None:
            self.captured[name] = Captured(controller, recording)
        return recording

    def simulated(self, twin: GantryTwin, **changes: Any) -> Bench:
        """This bench on ``twin``, running every run there, keeping none (``changes``: other
        fields)."""
        return dataclasses.replace(self, twin=twin, logs=None, captured=None, **changes)

    def signals(self, recording: Recording) -> Signals:
        """What the fits see of ``recording``, averaged over ``interval`` ticks; with a
        ``compensation`` (maps identified first) the detent force at each encoder reading
        is taken out of the commanded forces, so no window needs to average it out."""
        return self.signals_at(recording, self.interval)

    def signals_at(self, recording: Recording, interval: int) -> Signals:
        """:meth:`signals` averaged over ``interval`` ticks."""
        if self.compensation is not None:
            recording = without_detent(recording, self.compensation)
        return Signals.from_recording(recording, self.rail_spacing, interval, self.drive)

    def cycle_accelerations(self, travel: float) -> tuple[float, ...]:
        """Accelerations of constant-acceleration cycles over ``travel`` (m) within the limits.

        A triangular move over ``travel`` peaks at sqrt(a travel), so a stays
        below v_max² / travel as well as a_max; the cycles use 30, 60 and 90 %.
        """
        top = min(self.a_max, self.v_max**2 / travel)
        return tuple(f * top for f in (0.3, 0.6, 0.9))

    def yaw_delta(self, theta_from: float, theta_to: float) -> tuple[float, float, float]:
        """Carriage travel (X1, X2, Y) that turns the cross-arm from one yaw to another."""
        half = self.rail_spacing / 2.0
        step = half * (math.sin(theta_to) - math.sin(theta_from))
        return step, -step, 0.0
