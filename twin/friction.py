"""Coulomb friction as the paper's law, outside MuJoCo's constraint solver.

MuJoCo's ``frictionloss`` is a soft velocity constraint: at a velocity
reversal its force flips sign about half a ``solreffriction`` time constant
early (an impulse error of 2 c_c x 0.074 ms per reversal, 3-31 um in open
loop), and below breakaway it creeps. :class:`IdealCoulomb` replaces it with
the law of eq. (6) on X1, X2 and Y, exactly:

- **sliding** (sign s = +-1): the force is -c_c s, held constant over the
  physics step, so RK4 integrates a smooth right-hand side;
- **stuck** (s = 0): a joint equality ``stick_<joint>`` holds the joint at the
  position where it stopped. It is a position constraint, so nothing creeps;
  its force is the static friction the contact has to supply;
- **reversal**: a step in which a sliding joint's velocity changes sign is
  rolled back and split at the zero crossing (located by secant on the
  velocity); there the joint sticks if the static force it needs is within
  +-c_c, or slides on the other way;
- **breakaway**: a step that ends with a stuck joint's holding force beyond
  c_c is rolled back to where that force reaches c_c (interpolated between the
  step's start and end), and the joint slides from there.

The Coulomb forces are the model's ``frictionloss`` values, which the twin
takes over (and zeroes) so that the MJCF stays the single source of them. A
rolled-back step is replayed: the control callback must not tick again while
:attr:`IdealCoulomb.replaying` is set (``twin.runner`` checks it).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from .native_mujoco import (
    CONTEXT,
    STATUS,
    field_offset,
    kernels,
    mujoco_function,
    native_compiles,
    python_hook_installed,
)

__all__ = ["FRICTION_MODES", "JOINTS", "NO_TICKS", "STICK_EQUALITIES", "IdealCoulomb"]

JOINTS = ("x1", "x2", "y")
"""The three driven joints, in actuator order."""
STICK_EQUALITIES = tuple(f"stick_{joint}" for joint in JOINTS)
"""The joint equalities of models/gantry.xml that hold a stuck joint (inactive otherwise)."""
FRICTION_MODES = ("ideal", "soft")
"""``ideal``: :class:`IdealCoulomb`; ``soft``: MuJoCo's frictionloss as the MJCF states it.
(The realism section ``lugre`` replaces either with ``twin.lugre.LuGreFriction``.)"""

_STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_WARMSTART
             | mujoco.mjtState.mjSTATE_EQ_ACTIVE | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
_MAX_EVENTS = 8
"""Friction events resolved within one physics step; more than a handful means chatter."""
_SECANT_ITERATIONS = 3
_MIN_SPAN = 1e-9
"""Shortest sub-step integrated, as a fraction of the timestep; shorter ones are skipped."""
_VELOCITY_TOLERANCE = 1e-10
"""|v| at a located reversal below which it counts as zero, m/s (1e-10 m/s x 0.1 ms = 1e-14 m)."""

Factor = Callable[[int, float], float]
"""Coulomb force scale (1 for the nominal value) of axis i at joint position q."""


class IdealCoulomb:
    """Stick-slip state of X1, X2, Y, and the physics step that honours it.

    Args:
      model, data: the twin's MuJoCo model (with the ``stick_*`` equalities)
        and state. The joints' ``dof_frictionloss`` is read as c_c, then set
        to zero in ``model``.
      factor: the Coulomb force's variation along the stroke (realism), or
        None for constant c_c.
      owns_applied: write the sliding forces into ``qfrc_applied`` (nothing
        else writes it); False when an integrator-stage hook adds
        :meth:`force` itself.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData,
                 factor: Factor | None = None, owns_applied: bool = True) -> None:
        self._model, self._data = model, data
        self._dofs = [int(model.joint(name).dofadr[0]) for name in JOINTS]
        self._qpos = [int(model.joint(name).qposadr[0]) for name in JOINTS]
        self._eq = [_equality_id(model, name) for name in STICK_EQUALITIES]
        self.coulomb: tuple[float, ...] = ()
        """Nominal Coulomb forces c_c1, c_c2, c_cy, N (the MJCF's frictionloss)."""
        self._free: list[int] = []
        self.set_coulomb([float(model.dof_frictionloss[dof]) for dof in self._dofs])
        for dof in self._dofs:
            model.dof_frictionloss[dof] = 0.0
        self._factor = factor
        self._owns_applied = owns_applied
        self._saved = np.zeros(mujoco.mj_stateSize(model, _STATE))
        self._qvel_at = 1 + model.nq  # qvel's offset in the saved state (after time, qpos)
        self._qvel = data.qvel  # a view made once: MuJoCo never moves qvel
        self._first_row = _rows_before_sticks(model, self._eq[0])
        self._dt = float(model.opt.timestep)
        self.sign = [0, 0, 0]
        """Sliding direction of X1, X2, Y: +1, -1, or 0 while stuck."""
        self.replaying = False
        """True while a rolled-back step is integrated again (no control tick)."""
        self.events = 0
        """Reversals and breakaways resolved since the last :meth:`stick_all`."""
        self._rows: list[tuple[int, int]] = []
        self._checks: list[tuple[int, int, float]] = []
        self._sliding: list[tuple[int, int, int]] = []
        self._sliding_array = np.zeros((0, 2))
        self._checks_array = np.zeros((0, 2))
        self._compiled: tuple[Callable[..., int], np.ndarray, np.ndarray] | bool | None = None

    def set_coulomb(self, coulomb: list[float]) -> None:
        """New nominal Coulomb forces, N; an axis with c_c = 0 slides freely, never sticking.

        Takes effect at the next :meth:`stick_all` (the twin's reset).
        """
        if len(coulomb) != 3 or any(not c >= 0.0 for c in coulomb):
            raise ValueError(f"Coulomb forces must be three values >= 0, got {coulomb!r}")
        self.coulomb = tuple(coulomb)
        self._free = [i for i, c in enumerate(coulomb) if c == 0.0]

    def threshold(self, i: int) -> float:
        """The Coulomb force of axis ``i`` at its current position, N."""
        c = self.coulomb[i]
        if self._factor is None:
            return c
        return c * self._factor(i, float(self._data.qpos[self._qpos[i]]))

    def force(self, i: int, q: float, v: float = 0.0) -> float:
        """Sliding friction on axis ``i`` at position ``q`` (0 while stuck), N; ``v`` unused."""
        s = self.sign[i]
        if not s:
            return 0.0
        c = self.coulomb[i] if self._factor is None else self.coulomb[i] * self._factor(i, q)
        return -c * s

    def stick_all(self) -> None:
        """Every axis at rest and stuck where it is (after a reset); frictionless ones free."""
        for i in range(3):
            self._stick(i)
        for i in self._free:
            self._data.eq_active[self._eq[i]] = 0
        self._update_rows()
        self.events = 0

    def holding_forces(self) -> list[float | None]:
        """Static friction each stuck axis supplies, N (None while sliding), as last computed."""
        held: list[float | None] = [None, None, None]
        for i, row in self._rows:
            held[i] = float(self._data.efc_force[row])
        return held

    def step(self) -> None:
        """One physics step of the model's timestep, friction events resolved inside it."""
        model, data = self._model, self._data
        if len(self._free) == 3:
            mujoco.mj_step(model, data)
            return
        saved, qvel = self._saved, self._qvel
        mujoco.mj_getState(model, data, saved, _STATE)
        mujoco.mj_step(model, data)
        # The hot path, once per step: no event (no sign change, no holding force
        # beyond c_c) leaves the step as MuJoCo took it, time included.
        for _, dof, s in self._sliding:
            if qvel[dof] * s < 0.0:
                break
        else:
            if self._factor is None:
                force = data.efc_force
                for _, row, limit in self._checks:
                    if not -limit <= force[row] <= limit:
                        break
                else:
                    return
            elif not self._released():
                return
        self._events(float(saved[0]))

    def steps(self, nstep: int) -> None:
        """``nstep`` calls of :meth:`step`, the hot path compiled where it can be.

        Compiled (``twin.native_kernels``) when numba compiles, the Coulomb forces are
        constant along the stroke and no Python control callback is installed (a raw
        ``mj_step`` cannot carry a Python exception); the events themselves are resolved
        here in Python either way, so the result is the same to the last bit.
        """
        if self._factor is not None or len(self._free) == 3 or python_hook_installed() or (
                self._native() is None):
            for _ in range(nstep):
                self.step()
            return
        self.native_steps(nstep, NO_TICKS)

    def native_steps(self, nstep: int, context: np.ndarray) -> int:
        """``nstep`` steps through the compiled kernel (``compiled`` must be True), the
        events resolved here; stops early after a step whose control tick faulted
        (``context``'s status). Returns the steps taken."""
        kernel, functions, pointers = self._native()  # type: ignore[misc]
        saved, left = self._saved, nstep
        while left > 0:
            done = kernel(functions, pointers, left, self._sliding_array, self._checks_array,
                          context)
            left -= done
            if left:  # step ``done`` holds an event or a fault
                left -= 1
                if context[STATUS]:
                    return nstep - left
                self._events(float(saved[0]))
        return nstep

    @property
    def free_running(self) -> bool:
        """True when every axis slides freely (c_c = 0): a step is a bare ``mj_step``."""
        return len(self._free) == 3

    @property
    def compiled(self) -> bool:
        """True when :meth:`steps` runs its hot path compiled (see there)."""
        return self._factor is None and len(self._free) < 3 and self._native() is not None

    def _native(self) -> tuple[Callable[..., int], np.ndarray, np.ndarray] | None:
        if self._compiled is None:
            module, offset = kernels(), field_offset("efc_force")
            if python_hook_installed():
                return None  # the offset was not searched for: next time
            self._compiled = False
            if module is not None and offset is not None:
                data = self._data
                functions = np.array([mujoco_function("mj_getState"),
                                      mujoco_function("mj_step")], dtype=np.intp)
                pointers = np.array([self._model._address, data._address,
                                     self._saved.ctypes.data, _STATE, self._qvel.ctypes.data,
                                     data._address + offset], dtype=np.intp)
                kernel = module.physics_steps
                if native_compiles(lambda: kernel(functions, pointers, 0, self._sliding_array,
                                                  self._checks_array, NO_TICKS)):  # no step
                    self._compiled = (kernel, functions, pointers)
        return self._compiled or None

    def _events(self, start: float) -> None:
        """Resolves the events of the step just taken from ``start`` (saved, s)."""
        model, data, dt = self._model, self._data, self._dt
        saved, qvel, span = self._saved, data.qvel, dt
        self.replaying = True
        for attempt in range(_MAX_EVENTS):
            if attempt:
                mujoco.mj_getState(model, data, saved, _STATE)
                _advance(model, data, span, dt)
            crossed = [i for i, dof, s in self._sliding if qvel[dof] * s < 0.0]
            if crossed:
                tau = self._to_reversal(crossed, span)
            else:
                released = self._released()
                if not released:
                    break
                tau = self._to_breakaway(released, span)
            self.events += 1
            span -= tau
            if span <= _MIN_SPAN * dt:
                break
        data.time = start + dt  # the grid of ticks stays exact
        self.replaying = False

    def _released(self) -> list[tuple[int, float]]:
        force = self._data.efc_force
        if self._factor is None:  # the hot path: constant thresholds, no method calls
            return [(i, float(force[row])) for i, row, limit in self._checks
                    if not -limit <= force[row] <= limit]
        return [(i, float(force[row])) for i, row, _ in self._checks
                if abs(force[row]) > self.threshold(i)]

    def _restore_and_advance(self, tau: float) -> None:
        mujoco.mj_setState(self._model, self._data, self._saved, _STATE)
        if tau > _MIN_SPAN * self._dt:
            _advance(self._model, self._data, tau, self._dt)

    def _to_reversal(self, crossed: list[int], span: float) -> float:
        """Rolls back, integrates to the first zero crossing, resolves it; returns its time."""
        data, saved = self._data, self._saved
        v0 = {i: float(saved[self._qvel_at + self._dofs[i]]) for i in crossed}
        v1 = {i: float(data.qvel[self._dofs[i]]) for i in crossed}
        first = min(crossed, key=lambda i: v0[i] / (v0[i] - v1[i]))
        dof = self._dofs[first]
        lo, v_lo, hi, v_hi = 0.0, v0[first], span, v1[first]
        tau = span * v_lo / (v_lo - v_hi)  # 0 when it started at rest: it sticks again there
        for _ in range(_SECANT_ITERATIONS if tau > 0.0 else 1):
            self._restore_and_advance(tau)
            v = float(data.qvel[dof])
            if abs(v) <= _VELOCITY_TOLERANCE or tau == 0.0:
                break
            if v * v_lo > 0.0:
                lo, v_lo = tau, v
            else:
                hi, v_hi = tau, v
            tau = lo + (hi - lo) * v_lo / (v_lo - v_hi)
        at_rest = [i for i, s in enumerate(self.sign)
                   if s and (i == first or data.qvel[self._dofs[i]] * s <= _VELOCITY_TOLERANCE)]
        self._resolve(at_rest)
        return tau

    def _to_breakaway(self, released: list[tuple[int, float]], span: float) -> float:
        """Rolls back to where the first stuck axis's holding force reaches c_c; slides it there.

        The holding force is interpolated linearly between the step's start
        (one forward evaluation with this tick's forces) and its end.
        """
        mujoco.mj_setState(self._model, self._data, self._saved, _STATE)
        mujoco.mj_forward(self._model, self._data)  # the callback sees replaying
        at_start = self.holding_forces()
        fractions = []
        for i, held_end in released:
            held_start = at_start[i]
            assert held_start is not None  # stuck at the start: it has a row
            limit = math.copysign(self.threshold(i), held_end)
            fraction = 0.0
            if abs(held_start) < abs(limit) and held_start != held_end:
                fraction = min(max((limit - held_start) / (held_end - held_start), 0.0), 1.0)
            fractions.append((fraction, i, held_end))
        fraction, i, held = min(fractions)
        tau = fraction * span
        self._restore_and_advance(tau)
        self._slide(i, -1 if held > 0.0 else 1)
        self._update_rows()
        return tau

    def _resolve(self, at_rest: list[int]) -> None:
        """Stick or slide the axes that came to rest: Coulomb's law as a small complementarity.

        All of them stick; while the static force of any stuck one exceeds its
        Coulomb force, the one furthest beyond slides in the direction it is pushed.
        """
        for i in at_rest:
            self._stick(i)  # a free axis never slides with a sign, so never comes here
        while True:
            self._update_rows()
            mujoco.mj_forward(self._model, self._data)  # the callback sees replaying
            excess = [(abs(held) - self.threshold(i), i, held)
                      for i, held in enumerate(self.holding_forces()) if held is not None]
            over = max(excess, default=(0.0, -1, 0.0))
            if over[0] <= 0.0:
                return
            self._slide(over[1], -1 if over[2] > 0.0 else 1)

    def _stick(self, i: int) -> None:
        model, data, dof = self._model, self._data, self._dofs[i]
        model.eq_data[self._eq[i], 0] = data.qpos[self._qpos[i]]
        data.eq_active[self._eq[i]] = 1
        data.qvel[dof] = 0.0
        self.sign[i] = 0
        if self._owns_applied:
            data.qfrc_applied[dof] = 0.0

    def _slide(self, i: int, s: int) -> None:
        self._data.eq_active[self._eq[i]] = 0
        self.sign[i] = s
        if self._owns_applied:
            self._data.qfrc_applied[self._dofs[i]] = -self.threshold(i) * s

    def _update_rows(self) -> None:
        # Equality rows come first in MuJoCo's constraint order, by equality id.
        stuck = [i for i in range(3) if not self.sign[i] and i not in self._free]
        self._rows = [(i, self._first_row + k) for k, i in enumerate(stuck)]
        # What step() tests every physics step, rebuilt only when the state changes.
        self._checks = [(i, row, self.coulomb[i]) for i, row in self._rows]
        self._sliding = [(i, self._dofs[i], s) for i, s in enumerate(self.sign) if s]
        self._sliding_array = np.array([(dof, s) for _, dof, s in self._sliding],
                                       dtype=float).reshape(-1, 2)
        self._checks_array = np.array([(row, limit) for _, row, limit in self._checks],
                                      dtype=float).reshape(-1, 2)


NO_TICKS = np.zeros(len(CONTEXT), dtype=np.int64)
"""A native context with no control tick."""


def _advance(model: mujoco.MjModel, data: mujoco.MjData, span: float, dt: float) -> None:
    if span == dt:
        mujoco.mj_step(model, data)
        return
    model.opt.timestep = span
    try:
        mujoco.mj_step(model, data)
    finally:
        model.opt.timestep = dt


def _equality_id(model: mujoco.MjModel, name: str) -> int:
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, name)
    if index < 0:
        raise ValueError(f"the model has no equality '{name}': ideal Coulomb friction holds a "
                         "stuck joint with it (models/gantry.xml defines stick_x1, stick_x2, "
                         "stick_y)")
    if int(model.eq_type[index]) != int(mujoco.mjtEq.mjEQ_JOINT):
        raise ValueError(f"equality '{name}' must be a joint equality")
    return index


def _rows_before_sticks(model: mujoco.MjModel, first_stick: int) -> int:
    """Constraint rows of the equalities listed before the stick equalities."""
    rows = {int(mujoco.mjtEq.mjEQ_WELD): 6, int(mujoco.mjtEq.mjEQ_CONNECT): 3,
            int(mujoco.mjtEq.mjEQ_JOINT): 1}
    ids = np.flatnonzero(model.eq_active0[:first_stick])
    try:
        return sum(rows[int(model.eq_type[i])] for i in ids)
    except KeyError as error:
        raise ValueError("only weld, connect and joint equalities may precede the stick "
                         "equalities") from error
