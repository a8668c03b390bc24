"""Exact stick-slip of the linearised gantry under zero-order-hold forces: the reference.

The twin's friction (``twin/friction.py``) is checked against this module,
which shares no code with it: the lumped model of eqs. (11)-(17) with the
full mass matrix, linearised at Θ = 0 and written in the encoder coordinates
q = (X1, X2, Y), in which the motor forces and the friction of eq. (6) act
one per coordinate::

    M q'' + C q' + K q = u + f,   f_i = -c_c,i sign(q_i')  while sliding,
                                  |f_i| <= c_c,i and q_i' = 0  while stuck.

Between events the motion is an affine linear ODE in the free coordinates,
solved exactly with the matrix exponential over each control period (the
force is held constant over it). Events are found by root-finding on that
exact solution: a sliding coordinate's velocity reaching zero (it sticks if
the force the contact must then supply is within +-c_c, else it slides on the
other way) and a stuck coordinate's static force reaching +-c_c (breakaway).
With more than one coordinate at rest, all stick and the one whose static
force exceeds its limit most is released, until every stuck one holds.

Pure numpy and scipy: nothing here imports MuJoCo.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from .analytic import mass_matrix
from .parameters import GantryParameters

__all__ = ["LinearGantry", "stick_slip_response"]

_MAX_EVENTS_PER_PERIOD = 16


@dataclasses.dataclass(frozen=True)
class LinearGantry:
    """M, C, K in encoder coordinates (X1, X2, Y) and the Coulomb forces c_c.

    Attributes:
      mass: kg, (3, 3). damping: N s/m, (3, 3). stiffness: N/m, (3, 3).
      coulomb: c_c1, c_c2, c_cy, N (0: the coordinate slides freely).
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    coulomb: np.ndarray

    @classmethod
    def from_parameters(cls, p: GantryParameters, y: float = 0.0) -> LinearGantry:
        """The gantry of ``p`` with the payload near ``y`` (m), yaw near 0.

        (X, Θ, Y) = T (X1, X2, Y) with Θ = (X1 - X2) / L_b; the motor forces
        then act one per coordinate (Tᵀ B = I for eq. (6)'s B).
        """
        t = np.array([[0.5, 0.5, 0.0], [1.0 / p.L_b, -1.0 / p.L_b, 0.0], [0.0, 0.0, 1.0]])
        yaw = np.diag([0.0, 1.0, 0.0])
        damping = np.diag([p.c_g1, p.c_g2, p.c_y]) + t.T @ ((p.c_b1 + p.c_b2) * yaw) @ t
        return cls(mass=t.T @ mass_matrix(p, y) @ t, damping=damping,
                   stiffness=t.T @ ((p.k_b1 + p.k_b2) * yaw) @ t,
                   coulomb=np.array([p.c_c1, p.c_c2, p.c_cy]))


class _Mode:
    """The affine ODE of the free coordinates while the others are stuck."""

    def __init__(self, system: LinearGantry, stuck: tuple[bool, ...], dt: float) -> None:
        self.free = np.flatnonzero(~np.array(stuck))
        self.held = np.flatnonzero(np.array(stuck))
        f, s = self.free, self.held
        n = len(f)
        self.m_ff_inv = np.linalg.inv(system.mass[np.ix_(f, f)]) if n else np.zeros((0, 0))
        self.a = np.block([[np.zeros((n, n)), np.eye(n)],
                           [-self.m_ff_inv @ system.stiffness[np.ix_(f, f)],
                            -self.m_ff_inv @ system.damping[np.ix_(f, f)]]])
        self.system = system
        self._full = self.propagator(dt)
        self._dt = dt
        del s

    def propagator(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Φ(t) and Ψ(t) = ∫₀ᵗ Φ: x(t) = Φ x0 + Ψ b for x' = A x + b."""
        n2 = self.a.shape[0]
        big = np.zeros((2 * n2, 2 * n2))
        big[:n2, :n2], big[:n2, n2:] = self.a, np.eye(n2)
        e = expm(big * t)
        return e[:n2, :n2], e[:n2, n2:]

    def rhs(self, q: np.ndarray, u: np.ndarray, friction: np.ndarray) -> np.ndarray:
        """b of x' = A x + b for the free coordinates (the stuck ones' spring included)."""
        f, s = self.free, self.held
        load = u[f] + friction[f] - self.system.stiffness[np.ix_(f, s)] @ q[s]
        return np.concatenate([np.zeros(len(f)), self.m_ff_inv @ load])

    def advance(self, q: np.ndarray, v: np.ndarray, b: np.ndarray, t: float
                ) -> tuple[np.ndarray, np.ndarray]:
        phi, psi = self._full if t == self._dt else self.propagator(t)
        f = self.free
        x = phi @ np.concatenate([q[f], v[f]]) + psi @ b
        q, v = q.copy(), v.copy()
        q[f], v[f] = x[: len(f)], x[len(f):]
        return q, v

    def static_force(self, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                     friction: np.ndarray) -> np.ndarray:
        """Force the contact supplies on each stuck coordinate (zero acceleration there), N."""
        system, f, s = self.system, self.free, self.held
        a_f = self.m_ff_inv @ (u[f] + friction[f] - system.damping[np.ix_(f, f)] @ v[f]
                               - system.stiffness[f] @ q)
        return (system.mass[np.ix_(s, f)] @ a_f + system.damping[np.ix_(s, f)] @ v[f]
                + system.stiffness[s] @ q - u[s])


class _State:
    def __init__(self, system: LinearGantry, q0: np.ndarray, dt: float) -> None:
        self.system, self.dt = system, dt
        self.q, self.v = q0.astype(float).copy(), np.zeros(3)
        self.free_axis = system.coulomb == 0.0
        self.stuck = ~self.free_axis  # at rest, held by static friction
        self.sign = np.zeros(3)
        self._modes: dict[tuple[bool, ...], _Mode] = {}

    def mode(self) -> _Mode:
        key = tuple(bool(s) for s in self.stuck)
        if key not in self._modes:
            self._modes[key] = _Mode(self.system, key, self.dt)
        return self._modes[key]

    def friction(self) -> np.ndarray:
        return -self.system.coulomb * self.sign * ~self.stuck

    def at(self, u: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        mode = self.mode()
        return mode.advance(self.q, self.v, mode.rhs(self.q, u, self.friction()), t)

    def events(self, u: np.ndarray, t: float) -> list[float]:
        """Event functions at time t into the span: > 0 once an event has happened."""
        q, v = self.at(u, t) if t > 0.0 else (self.q, self.v)
        mode = self.mode()
        held = mode.static_force(q, v, u, self.friction())
        out = [float(abs(force) - self.system.coulomb[i]) for i, force in zip(mode.held, held,
                                                                               strict=True)]
        out += [float(-v[i] * self.sign[i]) for i in mode.free if not self.free_axis[i]]
        return out

    def event_axes(self) -> list[int]:
        """The coordinate behind each entry of :meth:`events`."""
        mode = self.mode()
        return [int(i) for i in mode.held] + [int(i) for i in mode.free
                                               if not self.free_axis[i]]

    def fire(self, axis: int, u: np.ndarray) -> None:
        """The event of ``axis`` happened now: it breaks away, or comes to rest."""
        if self.stuck[axis]:
            mode = self.mode()
            held = mode.static_force(self.q, self.v, u, self.friction())
            force = held[list(mode.held).index(axis)]
            self.stuck[axis], self.sign[axis] = False, -np.sign(force)
        else:
            self.v[axis], self.stuck[axis] = 0.0, True
        self.release_overloaded(u)

    def release_overloaded(self, u: np.ndarray) -> None:
        """While a stuck coordinate needs more than c_c, the most overloaded one slides."""
        while True:
            mode = self.mode()
            held = mode.static_force(self.q, self.v, u, self.friction())
            excess = np.abs(held) - self.system.coulomb[mode.held]
            if not len(excess) or excess.max() <= 0.0:
                return
            j = int(np.argmax(excess))
            i = mode.held[j]
            self.stuck[i], self.sign[i] = False, -np.sign(held[j])


def stick_slip_response(system: LinearGantry, forces: np.ndarray, dt: float,
                        q0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities at each tick t_k = k dt, forces u_k held over [t_k, t_k+1).

    Args:
      system: the linear gantry.
      forces: (F1, F2, F_y) per control period, N, shape (n, 3).
      dt: control period, s.
      q0: starting position (at rest, stuck), m; zeros by default.

    Returns:
      q, v: (n, 3), row k the state at t_k (before u_k acts), m and m/s.
    """
    state = _State(system, np.zeros(3) if q0 is None else np.asarray(q0, float), dt)
    n = len(forces)
    q_out, v_out = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        q_out[k], v_out[k] = state.q, state.v
        u = np.asarray(forces[k], float)
        left = dt
        for _ in range(_MAX_EVENTS_PER_PERIOD):
            g_end = state.events(u, left)
            if not g_end or max(g_end) <= 0.0:
                state.q, state.v = state.at(u, left)
                break
            g_start = state.events(u, 0.0)
            when, j = min((_first_root(state, u, j, left, g_start[j]), j)
                          for j, g in enumerate(g_end) if g > 0.0)
            axis = state.event_axes()[j]
            if when > 0.0:
                state.q, state.v = state.at(u, when)
            state.fire(axis, u)
            left -= when
            if left <= 1e-15:
                break
        else:
            raise RuntimeError(f"more than {_MAX_EVENTS_PER_PERIOD} friction events in period {k}")
    return q_out, v_out


def _first_root(state: _State, u: np.ndarray, j: int, span: float, at_start: float) -> float:
    if at_start >= 0.0:
        return 0.0
    return float(brentq(lambda t: state.events(u, t)[j], 0.0, span, xtol=1e-16, rtol=1e-15))
