"""LuGre friction (realism): pre-sliding and the Stribeck effect on X1, X2 and Y.

The bristle deflection z of each axis obeys dz/dt = v - sigma0 |v| z / g(v).
While sliding it relaxes at sigma0 |v| / g, about 1e6 per second at 2 m/s, far
too stiff for explicit RK4 at 0.1 ms. Written per unit of displacement,
dz/dq = 1 - sigma0 sign(v) z / g, it has an exact solution for g held fixed::

    z(q) = z_inf + (z0 - z_inf) exp(-sigma0 |q - q0| / g),   z_inf = sign(q - q0) g / sigma0

which reduces to z0 + (q - q0) in pre-sliding and to the steady deflection
g / sigma0 while sliding, stable for any step (the law and its parameters are
:class:`gantry_twin.models.phenomena.LuGre`, the controllers' LuGre feedforward uses the
same). Each integrator stage evaluates it from the step's start (q0, z0) to the
stage's position with g at the stage's velocity (:meth:`LuGreFriction.force`,
called by the stage hook ``twin.plant.AxisForces``); the end of each step
carries z over (:meth:`LuGreFriction.step`).

The state and constants live in one float64 array (``LUGRE`` names its words) that
the compiled laws here read: Python calls them, and so do the native control callback
(``twin.native_control``) at every stage and the compiled physics step
(``twin.native_kernels.lugre_steps``), one source for every loop.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gantry_twin.models.compiled import compiled
from gantry_twin.models.laws import lugre_advance1, lugre_force1, lugre_level1, lugre_rate1, ripple
from gantry_twin.models.phenomena import FrictionVariation, LuGre

from .friction import JOINTS
from .native_mujoco import kernels, mujoco_function, python_hook_installed

__all__ = ["LUGRE", "LuGreFriction", "lugre_carry", "lugre_stage_force", "lugre_start"]

LUGRE = ("c_c1", "c_c2", "c_cy", "z1", "z2", "zy", "q01", "q02", "q0y", "sigma0", "sigma1",
         "static_ratio", "stribeck", "ripple", "ripple_amplitude", "ripple_wavelength",
         "ripple_phase1", "ripple_phase2", "ripple_phasey", "qpos1", "qpos2", "qposy")
"""The words of a :class:`LuGreFriction`'s array: Coulomb levels (N), bristle deflections
at the step's start (m), positions at the step's start (m), sigma0 (N/m), sigma1 (N s/m),
F_s / c_c, v_s (m/s), 1 when the Coulomb level ripples along the stroke, the ripple's
amplitude, wavelength (m) and phases (rad), the joints' qpos indices."""
_Z, _Q0, _S0, _S1, _RATIO, _VS = 3, 6, 9, 10, 11, 12
_RIPPLE, _RAMP, _RWAVE, _RPHASE, _QPOS = 13, 14, 15, 16, 19


@compiled
def _level(s: np.ndarray, i: int, q: float, v: float) -> float:
    c = s[i]
    if s[_RIPPLE]:
        c = c * ripple(q, s[_RAMP], s[_RWAVE], s[_RPHASE + i])
    return lugre_level1(c, v, s[_RATIO], s[_VS])


@compiled
def lugre_stage_force(s: np.ndarray, i: int, q: float, v: float) -> float:
    """Friction on axis ``i`` at a stage's position ``q`` (m) and velocity ``v`` (m/s) of
    the step the array ``s`` (``LUGRE``) starts, N."""
    if s[i] == 0.0:
        return 0.0
    g = _level(s, i, q, v)
    sigma0 = s[_S0]
    z = lugre_advance1(s[_Z + i], q - s[_Q0 + i], g, sigma0)
    return -lugre_force1(z, lugre_rate1(z, v, g, sigma0), sigma0, s[_S1])


@compiled
def lugre_start(s: np.ndarray, qpos: np.ndarray) -> None:
    """A step starts: its positions are the bristles' reference."""
    for i in range(3):
        s[_Q0 + i] = qpos[int(s[_QPOS + i])]


@compiled
def lugre_carry(s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, dofs: np.ndarray) -> None:
    """A step ended: the bristle deflections carried to its end (``dofs``: the joints' dof
    indices)."""
    for i in range(3):
        if s[i] == 0.0:
            continue
        q, v = qpos[int(s[_QPOS + i])], qvel[dofs[i]]
        s[_Z + i] = lugre_advance1(s[_Z + i], q - s[_Q0 + i], _level(s, i, q, v), s[_S0])


class LuGreFriction:
    """Bristle states of X1, X2, Y and the physics step that carries them.

    Args:
      model, data: the twin. The joints' ``dof_frictionloss`` is read as c_c
        (the Coulomb level of g) and then set to zero.
      lugre: the model's parameters.
      variation: the Coulomb level's variation along the stroke, or None.
    """

    replaying = False
    """Never: LuGre friction is smooth, no step is rolled back (the runner asks)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, lugre: LuGre,
                 variation: FrictionVariation | None = None) -> None:
        self._model, self._data = model, data
        self.dofs = np.array([int(model.joint(name).dofadr[0]) for name in JOINTS])
        """The joints' dof indices."""
        qpos = [int(model.joint(name).qposadr[0]) for name in JOINTS]
        self.array = np.zeros(len(LUGRE))
        """State and constants, ``LUGRE``'s words (the compiled laws read it)."""
        self.array[:3] = [float(model.dof_frictionloss[dof]) for dof in self.dofs]
        for dof in self.dofs:
            model.dof_frictionloss[dof] = 0.0
        self.lugre = lugre
        self.array[_S0:_RIPPLE] = (lugre.bristle_stiffness, lugre.bristle_damping,
                                   lugre.static_ratio, lugre.stribeck_velocity)
        if variation is not None:
            self.array[_RIPPLE:_QPOS] = (1.0, variation.amplitude, variation.wavelength,
                                         *variation.phase)
        self.array[_QPOS:] = qpos
        self._native: tuple[object, np.ndarray, np.ndarray] | None = None

    @property
    def coulomb(self) -> tuple[float, float, float]:
        """Coulomb levels c_c1, c_c2, c_cy of g(v), N."""
        return tuple(self.array[:3].tolist())  # type: ignore[return-value]

    @property
    def z(self) -> list[float]:
        """Bristle deflections at the start of the current step, m."""
        return self.array[_Z:_Q0].tolist()

    def set_coulomb(self, coulomb: list[float]) -> None:
        """New Coulomb levels, N (0 switches an axis's friction off)."""
        self.array[:3] = coulomb

    def stick_all(self) -> None:
        """Bristles relaxed, at the current positions (after a reset)."""
        self.array[_Z:_Q0] = 0.0
        lugre_start(self.array, self._data.qpos)

    def force(self, i: int, q: float, v: float) -> float:
        """Friction on axis ``i`` at this stage's position ``q`` and velocity ``v``, N."""
        return lugre_stage_force(self.array, i, q, v)

    def step(self) -> None:
        """One physics step; the bristles' deflection carried to its end."""
        data = self._data
        lugre_start(self.array, data.qpos)
        mujoco.mj_step(self._model, data)
        lugre_carry(self.array, data.qpos, data.qvel, self.dofs)

    def steps(self, nstep: int) -> None:
        """``nstep`` calls of :meth:`step`, in compiled code where it can be (no Python
        callback installed, numba at hand)."""
        if python_hook_installed() or kernels() is None:
            for _ in range(nstep):
                self.step()
            return
        self.native_steps(nstep, np.zeros(4, dtype=np.int64))

    def native_steps(self, nstep: int, context: np.ndarray) -> None:
        """``nstep`` steps in the compiled kernel (``native_kernels.lugre_steps``), which
        arms the native control tick as ``context`` (``native_mujoco.CONTEXT``) says."""
        if self._native is None:
            functions = np.array([mujoco_function("mj_step")], dtype=np.intp)
            pointers = np.array([self._model._address, self._data._address], dtype=np.intp)
            self._native = (kernels().lugre_steps, functions, pointers)  # type: ignore[union-attr]
        kernel, functions, pointers = self._native
        kernel(functions, pointers, nstep, self.array, self._data.qpos, self._data.qvel,
               self.dofs, context)
