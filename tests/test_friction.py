"""Coulomb friction is the paper's law at every reversal, at breakaway and at standstill.

The twin (``twin/friction.py``) is run open loop against the exact stick-slip
solution of the linearised gantry (``models/stickslip.py``, which shares no
code with it); that reference is itself checked against the closed-form
piecewise solution of a block. MuJoCo's soft frictionloss fails the same
tests, so they can fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gantry_twin.controllers import IndependentAxis, point_to_point
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.stickslip import LinearGantry, stick_slip_response
from gantry_twin.twin import GantryTwin, simulate
from gantry_twin.twin.fidelity import CREEP_FRACTIONS, SINE_TESTS, creep, stick_slip_error

AXES = tuple(SINE_TESTS)


def _block(force: np.ndarray, m: float, c: float, coulomb: float, dt: float) -> np.ndarray:
    """m y'' = F - c y' - c_c sign(y'), F held per period: solved in closed form, piece by piece."""
    y = v = 0.0
    out = np.empty(len(force))
    rate = c / m
    for k, f in enumerate(force):
        out[k] = y
        left = dt
        while left > 0.0:
            if v == 0.0 and abs(f) <= coulomb:
                break  # stuck for the rest of the period
            s = math.copysign(1.0, v if v != 0.0 else f)
            v_end = (f - coulomb * s) / c  # the velocity it relaxes towards
            t_stop = math.log((v - v_end) / -v_end) / rate if v != 0.0 and v_end * s < 0 else None
            span = left if t_stop is None or t_stop >= left else t_stop
            decay = math.exp(-rate * span)
            y += v_end * span + (v - v_end) * (1.0 - decay) / rate
            v = 0.0 if span == t_stop else v_end + (v - v_end) * decay
            left -= span
    return out


def test_the_reference_is_the_closed_form_stick_slip_of_a_block() -> None:
    """d = 0, carriages off: Y is a block, and the reference must agree to rounding."""
    p = TABLE_I.replace(d=0.0)
    t = np.arange(15_000) * 1e-4
    forces = np.zeros((len(t), 3))
    forces[:, 2] = 30.0 * np.sin(2.0 * math.pi * 2.0 * t)
    q, _ = stick_slip_response(LinearGantry.from_parameters(p), forces, 1e-4)
    exact = _block(forces[:, 2], p.m_h, p.c_y, p.c_cy, 1e-4)
    assert np.max(np.abs(exact)) > 0.03  # it travels 34 mm, stopping six times
    np.testing.assert_allclose(q[:, 2], exact, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(q[:, :2], 0.0)  # the carriages stay stuck


def test_the_reference_holds_below_breakaway_and_slides_above() -> None:
    system = LinearGantry.from_parameters(TABLE_I)
    for fraction, moves in ((0.999, False), (1.001, True)):
        forces = np.tile([0.0, 0.0, fraction * TABLE_I.c_cy], (2000, 1))
        q, _ = stick_slip_response(system, forces, 1e-4)
        # Above breakaway: y = v (t - (1 - e^{-r t}) / r), v = (F - c_c) / c_y, r = c_y / m_h
        # (21.5 um after 0.2 s at 1.001 c_c); below it nothing moves at all.
        t, rate = 0.1999, TABLE_I.c_y / TABLE_I.m_h
        v = (fraction - 1.0) * TABLE_I.c_cy / TABLE_I.c_y
        expected = v * (t - (1.0 - math.exp(-rate * t)) / rate) if moves else 0.0
        assert q[-1, 2] == pytest.approx(expected, rel=1e-9, abs=0.0)


@pytest.mark.parametrize("warmstart", [True, False])
@pytest.mark.parametrize("axis", AXES)
def test_reversals_follow_the_exact_stick_slip_law(params: GantryParameters, axis: str,
                                                   warmstart: bool) -> None:
    """A sine force through breakaway, sliding, reversal and sticking, several times.

    Issue bound 0.3 um (1 % of the soft law's 30.7 um on Y); measured 0.0001 um
    on Y, 0.02 um on X1 (the cross-arm's yaw couples the carriages).
    """
    assert stick_slip_error(params, axis, warmstart=warmstart) < 0.1e-6


@pytest.mark.parametrize("axis", AXES)
def test_mujoco_soft_frictionloss_fails_the_reversal_test(axis: str) -> None:
    """The test sees the old law: 0.49, 0.44 and 30.7 um off on X1, X2, Y."""
    assert stick_slip_error(TABLE_I, axis, friction="soft") > 0.3e-6


@pytest.mark.parametrize("warmstart", [True, False])
@pytest.mark.parametrize("fraction", CREEP_FRACTIONS)
@pytest.mark.parametrize("axis", AXES)
def test_nothing_creeps_below_breakaway(axis: str, fraction: float, warmstart: bool) -> None:
    """Issue bound 5 nm in 1.5 s; the stick equality's static offset is picometres."""
    assert creep(TABLE_I, axis, fraction, warmstart=warmstart) < 5e-9


def test_mujoco_soft_frictionloss_creeps() -> None:
    assert creep(TABLE_I, "y", 0.99, friction="soft") > 100e-9


def test_an_axis_without_coulomb_friction_never_sticks() -> None:
    p = TABLE_I.replace(c_c1=0.0, c_c2=0.0, c_cy=0.0, d=0.0)
    twin = GantryTwin(p)
    twin.reset(0.0, 0.0, 0.0)
    twin.data.ctrl[:] = (0.0, 0.0, 1e-3)
    twin.step(1000)  # 0.1 s
    y = float(twin.physics.named.data.qpos["y"][0])
    rate = p.c_y / p.m_h  # y = (F / c) (t - (1 - e^{-rate t}) / rate)
    assert y == pytest.approx(1e-3 / p.c_y * (0.1 - (1 - math.exp(-rate * 0.1)) / rate),
                              rel=1e-6)
    assert twin.friction is not None and twin.friction.events == 0


def test_friction_events_in_closed_loop_do_not_tick_the_controller_twice() -> None:
    class Counting(IndependentAxis):
        calls = 0

        def update(self, ref, meas):  # type: ignore[no-untyped-def]
            Counting.calls += 1
            return super().update(ref, meas)

    twin = GantryTwin()
    reference = point_to_point((-0.2, 0.2), (-0.19, 0.2), v_max=0.05, a_max=1.0,
                               jerk_time=0.0, dwell=0.05, rate_hz=1e4)
    recording = simulate(twin, Counting(TABLE_I, 1e-4, twin.force_limits), reference)
    assert twin.friction is not None and twin.friction.events > 2  # breakaway, stops
    assert Counting.calls == recording.ticks == len(reference.time)
    assert twin.data.time == pytest.approx(recording.ticks * 1e-4, abs=1e-12)


def test_soft_and_ideal_twins_agree_while_sliding() -> None:
    """Away from reversals the two laws are the same force: the velocities agree."""
    velocity = {}
    for mode in ("ideal", "soft"):
        twin = GantryTwin(friction=mode)
        twin.reset(-0.2, -0.2, -0.2)
        twin.data.ctrl[:] = (40.0, 45.0, 20.0)
        twin.step(2000)
        velocity[mode] = np.array(twin.physics.named.data.qvel[["x1", "x2", "y"]])
    np.testing.assert_allclose(velocity["ideal"], velocity["soft"], rtol=1e-5)
