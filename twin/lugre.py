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
"""

from __future__ import annotations

import mujoco

from gantry_twin.models.phenomena import LuGre

from .friction import JOINTS, Factor

__all__ = ["LuGreFriction"]


class LuGreFriction:
    """Bristle states of X1, X2, Y and the physics step that carries them.

    Args:
      model, data: the twin. The joints' ``dof_frictionloss`` is read as c_c
        (the Coulomb level of g) and then set to zero.
      lugre: the model's parameters.
      factor: Coulomb level's variation along the stroke, or None.
    """

    replaying = False
    """Never: LuGre friction is smooth, no step is rolled back (the runner asks)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, lugre: LuGre,
                 factor: Factor | None = None) -> None:
        self._model, self._data = model, data
        self._dofs = [int(model.joint(name).dofadr[0]) for name in JOINTS]
        self._qpos = [int(model.joint(name).qposadr[0]) for name in JOINTS]
        self.coulomb = tuple(float(model.dof_frictionloss[dof]) for dof in self._dofs)
        """Coulomb levels c_c1, c_c2, c_cy of g(v), N."""
        for dof in self._dofs:
            model.dof_frictionloss[dof] = 0.0
        self.lugre = lugre
        self._factor = factor
        self.z = [0.0, 0.0, 0.0]
        """Bristle deflections at the start of the current step, m."""
        self._q0 = [0.0, 0.0, 0.0]

    def set_coulomb(self, coulomb: list[float]) -> None:
        """New Coulomb levels, N (0 switches an axis's friction off)."""
        self.coulomb = tuple(coulomb)

    def stick_all(self) -> None:
        """Bristles relaxed, at the current positions (after a reset)."""
        self.z = [0.0, 0.0, 0.0]
        self._q0 = [float(self._data.qpos[a]) for a in self._qpos]

    def _level(self, i: int, q: float, v: float) -> float:
        """g(v) of axis ``i`` at position ``q``, N."""
        c = self.coulomb[i] if self._factor is None else self.coulomb[i] * self._factor(i, q)
        return self.lugre.level(c, v)

    def _deflection(self, i: int, q: float, g: float) -> float:
        return self.lugre.advance(self.z[i], q - self._q0[i], g)

    def force(self, i: int, q: float, v: float) -> float:
        """Friction on axis ``i`` at this stage's position ``q`` and velocity ``v``, N."""
        if self.coulomb[i] == 0.0:
            return 0.0
        g = self._level(i, q, v)
        z = self._deflection(i, q, g)
        return -self.lugre.force(z, self.lugre.rate(z, v, g))

    def step(self) -> None:
        """One physics step; the bristles' deflection carried to its end."""
        data = self._data
        qpos, qvel = data.qpos, data.qvel
        self._q0 = [float(qpos[a]) for a in self._qpos]
        mujoco.mj_step(self._model, data)
        for i in range(3):
            if self.coulomb[i] == 0.0:
                continue
            q, v = float(qpos[self._qpos[i]]), float(qvel[self._dofs[i]])
            self.z[i] = self._deflection(i, q, self._level(i, q, v))
