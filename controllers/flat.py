"""The built-in control laws as flat functions of arrays, one source for two loops.

Each law is a compiled function (``models.compiled``) of its coefficients, its loops'
gains and state banks (``controllers.pid``), the tick's set-point row and its encoder
row, returning (F1, F2, Fy) in N. The controller's Python ``update`` calls it on its
own arrays; the twin's native control callback calls the same function, through
:func:`flat_law`, on the same arrays (``NativeLaw``), so the integrators the
compiled loop moves are the controller's.
"""

from __future__ import annotations

import numpy as np

from gantry_twin.models.compiled import compiled

from .decoupled import decoupled_law
from .independent import independent_law
from .schemes import cross_coupled_law, master_slave_law, yaw_loop_law

__all__ = ["LAWS", "flat_law"]

LAWS = (independent_law, decoupled_law, master_slave_law, cross_coupled_law, yaw_loop_law)
"""The flat laws by index (``NativeLaw.law``, a class's ``flat``)."""


@compiled
def flat_law(law: int, c: np.ndarray, gains: np.ndarray, state: np.ndarray, ref: np.ndarray,
             meas: np.ndarray) -> tuple[float, float, float]:
    """(F1, F2, Fy) of flat law number ``law`` in ``LAWS``, N."""
    if law == 0:
        return independent_law(c, gains, state, ref, meas)
    if law == 1:
        return decoupled_law(c, gains, state, ref, meas)
    if law == 2:
        return master_slave_law(c, gains, state, ref, meas)
    if law == 3:
        return cross_coupled_law(c, gains, state, ref, meas)
    return yaw_loop_law(c, gains, state, ref, meas)
