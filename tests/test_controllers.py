"""Set-points and PID loops: pure Python, checked against closed forms."""

from __future__ import annotations

import ast
import cmath
import math
import pathlib

import numpy as np
import pytest

from gantry_twin.controllers import (
    PID,
    IndependentPID,
    PIDGains,
    TrapezoidalProfile,
    axis_masses,
    point_to_point,
)
from gantry_twin.models import TABLE_I

CONTROLLERS_DIR = pathlib.Path(__file__).resolve().parents[1] / "controllers"


def test_controllers_import_nothing_from_mujoco() -> None:
    for path in CONTROLLERS_DIR.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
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


def test_independent_pid_tunes_each_axis_on_its_mass() -> None:
    controller = IndependentPID(TABLE_I, 1e-4, (1500.0, 1500.0, 800.0))
    m1, m2, my = axis_masses(TABLE_I)
    assert m1 + m2 + my - TABLE_I.m_h == pytest.approx(TABLE_I.total_mass)
    ratios = [g.kp / m for g, m in zip(controller.gains, (m1, m2, my), strict=True)]
    assert ratios == pytest.approx([ratios[0]] * 3)
    forces = controller.update([0.001, 0.0, 0.0, 0, 0, 0, 0, 0, 0], [0.0] * 6)
    assert forces[0] > 0.0 and forces[1] == 0.0 and forces[2] == 0.0
    saturated = controller.update([1.0, -1.0, 1.0, 0, 0, 0, 0, 0, 0], [0.0] * 6)
    assert saturated == (1500.0, -1500.0, 800.0)


@pytest.mark.parametrize("jerk_time", [0.0, 0.0265, 0.1])
@pytest.mark.parametrize("distance", [0.4, 0.05, 0.0])
def test_profile_is_consistent_and_within_limits(distance: float, jerk_time: float) -> None:
    profile = TrapezoidalProfile(distance, v_max=2.0, a_max=20.0, jerk_time=jerk_time)
    t = np.linspace(-0.05, profile.duration + 0.05, 40_001)
    p, v, a = profile.sample(t)
    dt = t[1] - t[0]
    assert np.max(np.abs(v)) <= 2.0 + 1e-12 and np.max(np.abs(a)) <= 20.0 + 1e-12
    # Trapezoidal-rule integration of a and v reproduces v and p.
    v_int = np.concatenate([[0.0], np.cumsum((a[1:] + a[:-1]) / 2.0) * dt])
    p_int = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2.0) * dt])
    assert np.max(np.abs(v_int - v)) < 20.0 * dt
    assert np.max(np.abs(p_int - p)) < 1e-6
    assert p[0] == 0.0 and p[-1] == pytest.approx(distance, abs=1e-12)
    assert v[-1] == 0.0 and a[-1] == 0.0
    if jerk_time > 0.0 and distance == 0.4:
        jerk = np.diff(a) / dt
        assert np.max(np.abs(jerk)) == pytest.approx(20.0 / jerk_time, rel=1e-6)


def test_trapezoid_timing_matches_closed_form() -> None:
    profile = TrapezoidalProfile(0.4, v_max=2.0, a_max=20.0)
    # 0.1 s to 2 m/s covers 0.1 m; 0.2 m at 2 m/s takes 0.1 s; 0.1 s to stop.
    assert profile.duration == pytest.approx(0.3)
    p, v, a = profile.sample(np.array([0.05, 0.15, 0.25]))
    np.testing.assert_allclose(p, [0.025, 0.2, 0.375])
    np.testing.assert_allclose(v, [1.0, 2.0, 1.0])
    np.testing.assert_allclose(a, [20.0, 0.0, -20.0])


def test_point_to_point_is_a_straight_synchronised_line() -> None:
    reference = point_to_point((-0.2, -0.1), (0.2, 0.1), v_max=2.0, a_max=20.0,
                               jerk_time=0.01, dwell=0.1, rate_hz=1e4)
    x1, x2, y = reference.position.T
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_allclose(y, (x1 + 0.2) / 2.0 - 0.1, atol=1e-15)
    assert reference.time[1] == 1e-4
    assert reference.motion_end == pytest.approx(0.01 + 0.3 + 0.01)
    assert reference.time[-1] >= reference.motion_end + 0.1 - 1e-12
    rows = reference.rows()
    assert rows[2500] == pytest.approx([*reference.position[2500], *reference.velocity[2500],
                                        *reference.acceleration[2500]])


@pytest.mark.parametrize(("key", "value"), [("v_max", 0.0), ("a_max", -1.0),
                                            ("jerk_time", -0.1), ("distance", math.nan)])
def test_profile_rejects_bad_limits(key: str, value: float) -> None:
    values = {"distance": 0.4, "v_max": 2.0, "a_max": 20.0, "jerk_time": 0.0, key: value}
    with pytest.raises(ValueError, match=f"'{key}'"):
        TrapezoidalProfile(**values)
