"""The realism phenomena that act in the control loop rather than in the MJCF.

The base mode and saturation are MJCF structure
(``twin.build.apply_realism``). What is here runs from the control callback:

- :class:`Encoders`: quantised, noisy readings and velocities by backward
  difference, once per tick;
- :class:`CommandDelay`: the drives apply a command whole control periods late;
- :class:`ForceLoop`: the drives' first-order force loop, applied as its exact
  mean over each control period;
- :class:`AxisForces`: detent force and the position-dependent part of the
  friction, evaluated at every integrator stage (RK4 calls the hook at each),
  written to ``qfrc_applied`` (and, with MuJoCo's soft friction, ``dof_frictionloss``);
- :func:`in_loop`: all of these for one run of a twin, with the hooks of registered
  phenomena (``Phenomenon.measure`` after the encoders, ``stage_force`` at every stage).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.models.compiled import compiled
from gantry_twin.models.laws import detent_first, ripple
from gantry_twin.models.phenomena import Cogging, Drive, Encoder, FrictionVariation, Phenomenon

from .friction import JOINTS, IdealCoulomb
from .lugre import LUGRE, LuGreFriction, lugre_stage_force

if TYPE_CHECKING:
    from .machine import GantryTwin

FrictionLaw = IdealCoulomb | LuGreFriction
Read = Callable[[int, list[float]], list[float]]
"""Tick k's measurement from the true joint positions and velocities."""

__all__ = ["JOINTS", "STAGE", "AxisForces", "CommandDelay", "Encoders", "ForceLoop", "in_loop",
           "stage_forces"]

STAGE = ("qpos1", "qpos2", "qposy", "dof1", "dof2", "dofy", "cogging", "amplitude1",
         "amplitude2", "amplitudey", "pitch", "phase1", "phase2", "phasey", "ripple",
         "ripple_amplitude", "ripple_wavelength", "ripple_phase1", "ripple_phase2",
         "ripple_phasey", "c_g1", "c_g2", "c_y", "c_c1", "c_c2", "c_cy", "law")
"""The words of :class:`AxisForces`' compiled stage (``stage_forces``): the joints' qpos and
dof indices, 1 with the detent force, its amplitudes (N), pitch (m) and phases (rad), 1 with
the friction's ripple, its amplitude, wavelength (m) and phases (rad), the viscous (N s/m)
and Coulomb (N) coefficients, the friction law: 0 MuJoCo's soft friction (its
``dof_frictionloss`` scaled by the ripple), 1 LuGre's (its force added here), 2 the exact
Coulomb law (its force added by the Python hook)."""
_COGGING, _AMPLITUDE, _PITCH, _PHASE = 6, 7, 10, 11
_RIPPLE, _RAMP, _RWAVE, _RPHASE, _VISCOUS, _COULOMB, _LAW = 14, 15, 16, 17, 20, 23, 26
_SOFT, _LUGRE_LAW, _PYTHON_LAW = 0.0, 1.0, 2.0


@compiled
def stage_forces(stage: np.ndarray, lugre: np.ndarray, qpos: np.ndarray, qvel: np.ndarray,
                 applied: np.ndarray, frictionloss: np.ndarray) -> None:
    """:meth:`AxisForces.apply` of the built-in phenomena (``stage``: ``STAGE``'s words,
    ``lugre``: ``twin.lugre.LUGRE``'s): Python's stage hook calls it, and so does the
    native control callback at every stage."""
    for i in range(3):
        q, dof = qpos[int(stage[i])], int(stage[3 + i])
        force = 0.0
        if stage[_COGGING]:
            force = detent_first(q, stage[_PITCH], stage[_AMPLITUDE + i], stage[_PHASE + i])
        if stage[_RIPPLE]:
            change = ripple(q, stage[_RAMP], stage[_RWAVE], stage[_RPHASE + i]) - 1.0
            force -= stage[_VISCOUS + i] * change * qvel[dof]
            if stage[_LAW] == _SOFT:
                frictionloss[dof] = stage[_COULOMB + i] * (1.0 + change)
        if stage[_LAW] == _LUGRE_LAW:
            force += lugre_stage_force(lugre, i, q, qvel[dof])
        applied[dof] = force


class Encoders:
    """Linear encoders: counts of ``resolution`` after additive white noise.

    Args:
      encoder: resolution and noise.
      noise: the noise of every tick, m, shape (n, 3), drawn before the run.
      dt: control period, s (velocity = count difference / dt).
    """

    def __init__(self, encoder: Encoder, noise: np.ndarray, dt: float) -> None:
        self._resolution = encoder.resolution
        self._noise = noise.tolist()
        self._dt = dt
        self._last: list[float] | None = None

    def read(self, k: int, true: Sequence[float]) -> list[float]:
        """Tick ``k``: [x1, x2, y, vx1, vx2, vy] from the true joint positions."""
        res, noise = self._resolution, self._noise[k]
        position = [math.floor((true[i] + noise[i]) / res) * res for i in range(3)]
        last = position if self._last is None else self._last
        self._last = position
        return position + [(position[i] - last[i]) / self._dt for i in range(3)]


class CommandDelay:
    """A first-in first-out line of ``ticks`` control periods, initially zero force."""

    def __init__(self, ticks: int) -> None:
        self._line: deque[list[float]] = deque([[0.0, 0.0, 0.0]] * ticks)

    def push(self, force: list[float]) -> list[float]:
        """Enters this tick's command; returns the one the drives apply now."""
        self._line.append(force)
        return self._line.popleft()


class ForceLoop:
    """The drives: ``delay_ticks`` periods of computation delay, then a first-order force loop.

    Over one control period of held input u the loop's output moves from f_k
    to f_k+1 = u + (f_k - u) e, e = exp(-dt / tau); the motors apply its mean
    over the period, u + (f_k - u) tau (1 - e) / dt, so the impulse of every
    period is the continuous loop's. (MuJoCo's filter dynamics would apply the
    period's starting value instead under RK4: 73 us more lag than the stated
    one at 1 kHz, which the identification would read as yaw damping.)
    """

    def __init__(self, drive: Drive, dt: float) -> None:
        self._delay = CommandDelay(drive.delay_ticks) if drive.delay_ticks else None
        self._decay, self._mean = drive.period_factors(dt)
        self._state = [0.0, 0.0, 0.0]

    def push(self, force: list[float]) -> list[float]:
        """Enters this tick's command; returns the mean force the motors apply until the next."""
        u = force if self._delay is None else self._delay.push(force)
        state, decay, mean = self._state, self._decay, self._mean
        applied = [u[i] + (state[i] - u[i]) * mean for i in range(3)]
        self._state = [u[i] + (state[i] - u[i]) * decay for i in range(3)]
        return applied


class AxisForces:
    """Detent force, friction along the stroke or LuGre's, the stage forces of registered
    phenomena (``staged``) and injected forces on X1, X2, Y.

    Evaluated at every integrator stage and written to ``qfrc_applied``. The
    viscous part of the variation is exact at each stage. The Coulomb part:
    with a friction law (``law``: ideal Coulomb or LuGre) its force at this
    stage's position and velocity; with MuJoCo's soft friction,
    ``dof_frictionloss`` scaled, which MuJoCo reads when it builds the
    constraints, one stage (25 us) before the callback: the factor moves by far
    less than 0.1 % in that time.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: GantryParameters,
                 cogging: Cogging | None, friction: FrictionVariation | None,
                 law: FrictionLaw | None = None, staged: tuple[Phenomenon, ...] = ()) -> None:
        self._qpos = [int(model.joint(name).qposadr[0]) for name in JOINTS]
        self._dofs = [int(model.joint(name).dofadr[0]) for name in JOINTS]
        self._data = data
        self._frictionloss = model.dof_frictionloss
        self._coulomb = (params.c_c1, params.c_c2, params.c_cy)
        self._law = law
        self._staged = staged
        self.external: Callable[[float, int], float] | None = None
        """Extra force on a joint, N, as a function of (time, axis index): fault injection."""
        self._stage = _stage_array(self._qpos, self._dofs, params, cogging, friction, law)
        self._lugre = law.array if isinstance(law, LuGreFriction) else np.zeros(len(LUGRE))

    def native(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The arrays of :func:`stage_forces` (``STAGE``, ``twin.lugre.LUGRE``) when it is
        all this stage does (the built-in phenomena, LuGre's friction or MuJoCo's soft
        one); None with the exact Coulomb law, a registered phenomenon's stage force or an
        injected one (Python's)."""
        if self._staged or self.external is not None or isinstance(self._law, IdealCoulomb):
            return None
        return self._stage, self._lugre

    def reset(self) -> None:
        """Nominal soft friction back in the model (before a run or after it)."""
        if self._law is not None:
            return  # the friction laws keep frictionloss at zero
        for i, dof in enumerate(self._dofs):
            self._frictionloss[dof] = self._coulomb[i]

    def apply(self) -> None:
        """Writes this stage's forces; called at every control-callback invocation."""
        d = self._data
        qpos, qvel, applied = d.qpos, d.qvel, d.qfrc_applied
        stage_forces(self._stage, self._lugre, qpos, qvel, applied, self._frictionloss)
        if self.native() is not None:
            return
        # What only Python knows, added in the order the compiled part would have gone on.
        exact = self._law if isinstance(self._law, IdealCoulomb) else None
        staged, external = self._staged, self.external
        for i in range(3):
            q, dof = qpos[self._qpos[i]], self._dofs[i]
            force = applied[dof]
            if exact is not None:
                force += exact.force(i, q, qvel[dof])
            if staged:
                for phenomenon in staged:
                    force += phenomenon.stage_force(i, q, qvel[dof], d.time)
            if external is not None:
                force += external(d.time, i)
            applied[dof] = force


def _stage_array(qpos: list[int], dofs: list[int], params: GantryParameters,
                 cogging: Cogging | None, friction: FrictionVariation | None,
                 law: FrictionLaw | None) -> np.ndarray:
    stage = np.zeros(len(STAGE))
    stage[:6] = qpos + dofs
    if cogging is not None:
        stage[_COGGING:_RIPPLE] = (1.0, *cogging.amplitude, cogging.pitch, *cogging.phase)
    if friction is not None:
        stage[_RIPPLE:_VISCOUS] = (1.0, friction.amplitude, friction.wavelength, *friction.phase)
    stage[_VISCOUS:_LAW] = (params.c_g1, params.c_g2, params.c_y,
                              params.c_c1, params.c_c2, params.c_cy)
    stage[_LAW] = (_SOFT if law is None else _LUGRE_LAW if isinstance(law, LuGreFriction)
                  else _PYTHON_LAW)
    return stage


def in_loop(twin: GantryTwin, dt: float, ticks: int,
            external: Callable[[float, int], float] | None
            ) -> tuple[Read | None, Callable[[list[float]], list[float]] | None, AxisForces | None]:
    """What ``twin``'s realism does in a run of ``ticks`` control periods ``dt`` (s): the
    measurement (encoders, then each phenomenon that measures), the drives' delay and lag,
    and the forces at every integrator stage (with the ``external`` injected one)."""
    realism = twin.realism
    read: Read | None = None
    if realism.encoder is not None:
        noise = twin.rng.normal(0.0, realism.encoder.noise, (ticks, 3))
        read = Encoders(realism.encoder, noise, dt).read
    for phenomenon in realism.sections:
        if phenomenon.measures():
            read = _measured(read, phenomenon.measure)
    delay = ForceLoop(realism.drive, dt).push if realism.drive is not None else None
    staged = tuple(phenomenon for phenomenon in realism.sections if phenomenon.stage)
    forces = None
    if staged or any(phenomenon is not None for phenomenon in
                     (realism.cogging, realism.friction, realism.lugre, external)):
        forces = AxisForces(twin.model, twin.data, twin.params, realism.cogging,
                            realism.friction, twin.friction, staged)
        forces.external = external
    return read, delay, forces


def _measured(inner: Read | None, measure: Read) -> Read:
    if inner is None:
        return measure
    return lambda k, values: measure(k, inner(k, values))
