"""PID loops and the two controllers: closed forms first, then on the twin."""

from __future__ import annotations

import ast
import cmath
import math
import pathlib

import numpy as np
import pytest
from conftest import other_machine

from gantry_twin.controllers import (
    PID,
    Decoupled,
    IndependentAxis,
    PIDGains,
    axis_masses,
    make_controller,
    point_to_point,
)
from gantry_twin.models import TABLE_I, GantryParameters, phi12, yaw_modal_inertia
from gantry_twin.twin import GantryTwin, simulate
from gantry_twin.twin.fidelity import measured_mass_matrix

CONTROLLERS_DIR = pathlib.Path(__file__).resolve().parents[1] / "controllers"
LIMITS = (1500.0, 1500.0, 800.0)


def test_controllers_import_nothing_from_mujoco() -> None:
    for path in CONTROLLERS_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] in ("mujoco", "dm_control") for n in names), path


@pytest.mark.parametrize(("crossover", "margin"), [(40.0, 45.0), (15.0, 60.0), (100.0, 30.0)])
def test_bandwidth_rule_gives_the_crossover_and_phase_margin(crossover: float,
                                                             margin: float) -> None:
    inertia = 26.65
    gains = PIDGains.from_bandwidth(inertia, crossover, margin)
    s = 2j * math.pi * crossover
    loop = (gains.kp + gains.ki / s + gains.kd * s) / (inertia * s**2)
    assert abs(loop) == pytest.approx(1.0, rel=1e-12)
    assert math.degrees(cmath.phase(loop)) + 180.0 == pytest.approx(margin, abs=1e-9)


def test_bandwidth_rule_rejects_bad_specifications() -> None:
    with pytest.raises(ValueError, match="phase_margin_deg"):
        PIDGains.from_bandwidth(1.0, 10.0, 95.0)
    with pytest.raises(ValueError, match="must be > 0"):
        PIDGains.from_bandwidth(-1.0, 10.0, 45.0)
    with pytest.raises(ValueError, match="gain 'kp' must be >= 0"):
        PIDGains(kp=-1.0, ki=0.0, kd=0.0)


def test_integrator_holds_while_saturated() -> None:
    loop = PID(PIDGains(kp=1e3, ki=1e5, kd=0.0), dt=1e-3, force_limit=10.0)
    for _ in range(1000):
        assert loop.update(1.0, 0.0) == 10.0
    # Unwound integrator: the output follows the error at once when it reverses.
    assert loop.update(-0.005, 0.0) == pytest.approx(-5.0 - 1e5 * 0.005e-3, rel=1e-9)


def test_integrator_accumulates_when_not_saturated() -> None:
    loop = PID(PIDGains(kp=0.0, ki=2.0, kd=0.0), dt=0.5)
    loop.update(1.0, 0.0)
    assert loop.update(1.0, 0.0) == pytest.approx(2.0)
    loop.reset()
    assert loop.update(0.0, 0.0) == 0.0


def test_same_crossover_for_every_loop_of_both_controllers() -> None:
    """Gains scale with the inertia each loop sees, so kp / inertia is common."""
    independent = make_controller("independent", TABLE_I, 1e-4, LIMITS)
    decoupled = make_controller("decoupled-unmatched", TABLE_I, 1e-4, LIMITS)
    inertias = [*axis_masses(TABLE_I), TABLE_I.total_mass, yaw_modal_inertia(TABLE_I, 0.0),
                TABLE_I.m_h]
    gains = [*independent.gains, *decoupled.gains]
    ratios = [g.kp / inertia for g, inertia in zip(gains, inertias, strict=True)]
    assert ratios == pytest.approx([ratios[0]] * len(ratios), rel=1e-12)
    assert "crossover 40 Hz" in independent.design == decoupled.design


def test_independent_feedforward_is_per_axis_rigid_body_and_friction() -> None:
    controller = IndependentAxis(TABLE_I, 1e-4, LIMITS, feedback=False)
    ref = [0.0, 0.0, 0.1, 1.0, 1.0, -0.5, 10.0, 10.0, -4.0]
    f1, f2, fy = controller.update(ref, [0.0] * 6)
    m1, m2, my = axis_masses(TABLE_I)
    v1, vy = 1.0 + 10.0 * 0.5e-4, -0.5 - 4.0 * 0.5e-4  # mean over the hold interval
    assert f1 == pytest.approx(m1 * 10.0 + TABLE_I.c_g1 * v1 + TABLE_I.c_c1)
    assert f2 == pytest.approx(m2 * 10.0 + TABLE_I.c_g2 * v1 + TABLE_I.c_c2)
    assert fy == pytest.approx(my * -4.0 + TABLE_I.c_y * vy - TABLE_I.c_cy)
    pid_only = IndependentAxis(TABLE_I, 1e-4, LIMITS, feedforward=False)
    assert pid_only.name == "independent-pid"
    assert pid_only.update(ref, [0.0, 0.0, 0.1, 1.0, 1.0, -0.5]) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("y", np.linspace(-0.2, 0.2, 5))
def test_phi12_and_modal_inertia_match_the_analytic_model_and_the_twin(
        params: GantryParameters, y: float) -> None:
    controller = Decoupled(params, 1e-4, LIMITS)
    assert controller.phi12(y) == pytest.approx(phi12(params, y), rel=1e-12)
    measured = measured_mass_matrix(GantryTwin(params), y)
    # φ12 = -M12/M11 and J = M22 - M12²/M11 from the twin's measured mass matrix.
    # The twin gives M12 to ~1e-4 of its scale: 3e-5 m on φ12, which spans +-0.04 m.
    assert controller.phi12(y) == pytest.approx(-measured[0, 1] / measured[0, 0], abs=1e-4)
    modal = measured[1, 1] - measured[0, 1] ** 2 / measured[0, 0]
    assert yaw_modal_inertia(params, y) == pytest.approx(modal, rel=1e-3)


def test_decoupled_maps_a_pure_translation_to_the_static_load_split() -> None:
    """At Θ = 0, F_Θ = M12 Ẍ: F1 - F2 carries (m1 - m2) - 2 m_h Y / L_b of the mass."""
    p = TABLE_I.replace(c_g1=0.0, c_g2=0.0, c_c1=0.0, c_c2=0.0, c_y=0.0, c_cy=0.0)
    controller = Decoupled(p, 1e-4, LIMITS, feedback=False)
    y, accel = 0.2, 10.0
    f1, f2, fy = controller.update([0.0, 0.0, y, 0.0, 0.0, 0.0, accel, accel, 0.0],
                                   [0.0, 0.0, y, 0.0, 0.0, 0.0])
    assert f1 + f2 == pytest.approx(p.total_mass * accel)
    assert f1 - f2 == pytest.approx(((p.m_1 - p.m_2) - 2.0 * p.m_h * y / p.L_b) * accel)
    assert fy == 0.0


def test_decoupled_respects_force_limits_and_holds_its_integrators() -> None:
    controller = Decoupled(TABLE_I, 1e-4, (100.0, 100.0, 50.0))
    far = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for _ in range(100):
        forces = controller.update(far, [0.0] * 6)
    assert forces == (100.0, 100.0, 50.0)
    # Back on target: an unwound integrator leaves no stored force.
    assert controller.update([0.0] * 9, [0.0] * 6) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def _payload_move() -> object:
    return point_to_point((0.0, -0.2), (0.0, 0.2), v_max=2.0, a_max=20.0, jerk_time=0.0,
                          dwell=0.1, rate_hz=1e4)


def test_anticipation_keeps_the_yaw_unexcited_by_the_payload() -> None:
    """A 20 m/s² payload move with X held: eq. (24) with the notes' sign cancels its torque."""
    peak = {}
    for sign in (1.0, 0.0, -1.0):
        twin = GantryTwin()
        controller = Decoupled(TABLE_I, 1e-4, twin.force_limits, anticipation=sign)
        peak[sign] = float(np.max(np.abs(simulate(twin, controller, _payload_move()).yaw)))
    assert peak[1.0] < 1e-3 * peak[0.0]
    assert peak[-1.0] > 1.8 * peak[0.0]  # the printed sign doubles the disturbance


@pytest.mark.parametrize("params", [TABLE_I, other_machine()], ids=["table1", "other"])
def test_decoupled_feedforward_alone_tracks_fig5_far_better(params: GantryParameters) -> None:
    """Perfect model, Coulomb friction off, no feedback at all: eqs. (39)-(43) invert the twin."""
    machine = params.replace(c_c1=0.0, c_c2=0.0, c_cy=0.0)
    reference = point_to_point((-0.2, 0.2), (0.2, 0.2), v_max=2.0, a_max=20.0,
                               jerk_time=0.0265, dwell=0.1, rate_hz=1e4)
    errors = {}
    for cls in (Decoupled, IndependentAxis):
        twin = GantryTwin(machine)
        recording = simulate(twin, cls(machine, 1e-4, twin.force_limits, feedback=False),
                             reference)
        errors[cls] = float(np.max(np.abs(recording.tracking_error)))
    assert errors[Decoupled] < 1e-7
    assert errors[IndependentAxis] > 1000.0 * errors[Decoupled]
