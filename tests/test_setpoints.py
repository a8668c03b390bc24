"""Set-point generation: closed forms, ruckig against an independent oracle, the ballbar."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gantry_twin.controllers import (
    BallbarPath,
    PiecewiseJerk,
    ballbar,
    jerk_limited,
    point_to_point,
    s_curve_ramp,
    trapezoid,
)


def _integrates(profile: PiecewiseJerk, t: np.ndarray) -> None:
    """Trapezoidal-rule integration of a and v reproduces v and p."""
    p, v, a = profile.sample(t)
    dt = t[1] - t[0]
    v_int = v[0] + np.concatenate([[0.0], np.cumsum((a[1:] + a[:-1]) / 2.0) * dt])
    p_int = p[0] + np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2.0) * dt])
    assert np.max(np.abs(v_int - v)) < np.max(np.abs(a)) * dt + 1e-12
    assert np.max(np.abs(p_int - p)) < 1e-6


def test_trapezoid_timing_matches_closed_form() -> None:
    profile = trapezoid(0.4, v_max=2.0, a_max=20.0)
    # 0.1 s to 2 m/s covers 0.1 m; 0.2 m at 2 m/s takes 0.1 s; 0.1 s to stop.
    assert profile.duration == pytest.approx(0.3)
    p, v, a = profile.sample(np.array([-0.01, 0.05, 0.15, 0.25, profile.duration]))
    np.testing.assert_allclose(p, [0.0, 0.025, 0.2, 0.375, 0.4], atol=1e-15)
    np.testing.assert_allclose(v, [0.0, 1.0, 2.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a, [0.0, 20.0, 0.0, -20.0, 0.0])
    _integrates(profile, np.linspace(-0.01, 0.31, 30_001))


def test_short_trapezoid_is_triangular() -> None:
    profile = trapezoid(0.05, v_max=2.0, a_max=20.0)
    assert profile.duration == pytest.approx(2.0 * math.sqrt(0.05 / 20.0))
    assert profile.final_position == pytest.approx(0.05)


def test_s_curve_ramp_reaches_speed_over_half_its_time() -> None:
    ramp = s_curve_ramp(1.3, 0.8)
    assert ramp.final_velocity == pytest.approx(1.3)
    assert ramp.final_position == pytest.approx(1.3 * 0.8 / 2.0)
    _, _, a = ramp.sample(np.array([0.0, 0.4, 0.8]))
    np.testing.assert_allclose(a, [0.0, 2.0 * 1.3 / 0.8, 0.0], atol=1e-12)
    _integrates(ramp, np.linspace(0.0, 0.8, 20_001))


def _box_filtered_trapezoid(t: np.ndarray, distance: float, v_max: float, a_max: float,
                            jerk_time: float) -> np.ndarray:
    """Oracle: the jerk-time profile is the trapezoid averaged over a sliding window."""
    profile = trapezoid(distance, v_max, a_max)
    fine = np.linspace(0.0, jerk_time, 2001)
    windows = t[:, None] - fine[None, :]
    p, _, _ = profile.sample(np.minimum(windows, profile.duration))
    p = np.where(windows >= profile.duration, distance, p)
    return np.trapezoid(p, fine, axis=1) / jerk_time


@pytest.mark.parametrize(("distance", "jerk_time"), [(0.4, 0.0265), (0.3, 0.05)])
def test_ruckig_jerk_time_profile_is_the_box_filtered_trapezoid(distance: float,
                                                                jerk_time: float) -> None:
    trajectory = jerk_limited([distance], 2.0, 20.0, jerk_time)
    # Limits reached: T = D / v + v / a + T_j, the trapezoid's time plus the jerk time.
    assert trajectory.duration == pytest.approx(distance / 2.0 + 0.1 + jerk_time, rel=1e-9)
    t = np.linspace(0.0, trajectory.duration, 301)
    ruckig = np.array([trajectory.at_time(float(ti))[0][0] for ti in t])
    oracle = _box_filtered_trapezoid(t, distance, 2.0, 20.0, jerk_time)
    np.testing.assert_allclose(ruckig, oracle, atol=1e-9)


def test_jerk_limited_move_respects_limits_and_jerk() -> None:
    reference = point_to_point((-0.2, 0.2), (0.2, 0.2), v_max=2.0, a_max=20.0,
                               jerk_time=0.0265, dwell=0.05, rate_hz=1e4)
    assert np.max(np.abs(reference.velocity)) <= 2.0 + 1e-9
    assert np.max(np.abs(reference.acceleration)) <= 20.0 + 1e-9
    jerk = np.diff(reference.acceleration[:, 0]) / 1e-4
    assert np.max(np.abs(jerk)) == pytest.approx(20.0 / 0.0265, rel=1e-6)
    assert reference.motion_end == pytest.approx(0.01 + 0.3265)
    np.testing.assert_array_equal(reference.position[:, 2], 0.2)


@pytest.mark.parametrize("jerk_time", [0.0, 0.01])
def test_point_to_point_is_a_straight_synchronised_line(jerk_time: float) -> None:
    reference = point_to_point((-0.2, -0.1), (0.2, 0.1), v_max=2.0, a_max=20.0,
                               jerk_time=jerk_time, dwell=0.1, rate_hz=1e4)
    x1, x2, y = reference.position.T
    np.testing.assert_array_equal(x1, x2)
    np.testing.assert_allclose(y, (x1 + 0.2) / 2.0 - 0.1, atol=1e-12)
    assert reference.motion_end == pytest.approx(0.01 + 0.3 + jerk_time)
    assert reference.time[-1] >= reference.motion_end + 0.1 - 1e-12
    np.testing.assert_allclose(reference.position[-1], [0.2, 0.2, 0.1], atol=1e-12)


def test_lead_in_is_at_rest() -> None:
    reference = point_to_point((-0.2, 0.0), (0.2, 0.0), v_max=2.0, a_max=20.0,
                               jerk_time=0.0, dwell=0.0, rate_hz=1e4, lead_in=0.01)
    assert np.all(reference.acceleration[:100] == 0.0)
    assert np.all(reference.velocity[:101] == 0.0)
    assert reference.acceleration[100, 0] == 20.0


def test_hold_acceleration_lands_on_the_next_velocity() -> None:
    reference = point_to_point((-0.2, -0.2), (0.2, 0.2), v_max=2.0, a_max=20.0,
                               jerk_time=0.0265, dwell=0.01, rate_hz=1e4)
    held = reference.hold_acceleration()
    np.testing.assert_allclose(reference.velocity[:-1] + held[:-1] * 1e-4,
                               reference.velocity[1:], atol=1e-15)
    rows = reference.rows()
    assert rows[2500] == pytest.approx([*reference.position[2500], *reference.velocity[2500],
                                        *held[2500]])


def test_ballbar_follows_the_specification() -> None:
    path = BallbarPath(center=(0.02, -0.01), radius=0.1, speed=1.3, laps=3)
    reference = ballbar(path, a_max=20.0, dwell=0.1, rate_hz=1e4)
    x, y = reference.position[:, 0], reference.position[:, 2]
    vx, vy = reference.velocity[:, 0], reference.velocity[:, 2]
    np.testing.assert_array_equal(reference.position[:, 0], reference.position[:, 1])
    np.testing.assert_allclose(np.hypot(x - 0.02, y + 0.01), 0.1, atol=1e-15)
    speed = np.hypot(vx, vy)
    lap_time = 2.0 * math.pi * 0.1 / 1.3
    ramp = 2.0 * lap_time  # each ramp covers one lap at half the final speed on average
    assert reference.motion_end == pytest.approx(0.01 + 2.0 * ramp + lap_time)
    cruise = (reference.time > 0.01 + ramp + 1e-3) & (reference.time < 0.01 + ramp + lap_time)
    np.testing.assert_allclose(speed[cruise], 1.3, rtol=1e-12)
    assert np.max(speed) == pytest.approx(1.3, rel=1e-12)
    # Clockwise: the angular momentum about the centre is negative while moving.
    moving = speed > 1e-6
    assert np.all((x - 0.02)[moving] * vy[moving] - (y + 0.01)[moving] * vx[moving] < 0.0)
    # Peak axis acceleration: the centripetal v² / R = 16.9 m/s² (Fig. 7: about 16).
    assert np.max(np.abs(reference.acceleration)) == pytest.approx(1.3**2 / 0.1, rel=1e-6)
    # Each speed ramp covers exactly one lap: back at the start when the cruise begins.
    at_lap_ends, _, _ = path.sample(np.array([0.0, ramp, ramp + lap_time]))
    np.testing.assert_allclose(at_lap_ends, [at_lap_ends[0]] * 3, atol=1e-12)
    np.testing.assert_allclose(reference.position[-1, [0, 2]], [0.02, 0.09], atol=1e-12)
    assert np.all(reference.velocity[-10:] == 0.0)


def test_ballbar_rejects_an_acceleration_it_cannot_meet() -> None:
    with pytest.raises(ValueError, match="more than 'a_max'"):
        ballbar(BallbarPath((0.0, 0.0), 0.1, 1.3), a_max=16.0, dwell=0.0, rate_hz=1e4)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"radius": 0.0}, "'radius' must be > 0"),
    ({"speed": -1.0}, "'speed' must be > 0"),
    ({"laps": 1}, "'laps' must be a whole number >= 2"),
    ({"laps": 2.5}, "'laps' must be a whole number >= 2"),
])
def test_ballbar_path_validates(kwargs: dict, message: str) -> None:
    values = {"center": (0.0, 0.0), "radius": 0.1, "speed": 1.3, "laps": 3, **kwargs}
    with pytest.raises(ValueError, match=message):
        BallbarPath(**values)


@pytest.mark.parametrize(("args", "message"), [
    ((0.4, 0.0, 20.0, 0.0), "'v_max' must be > 0"),
    ((0.4, 2.0, -1.0, 0.0), "'a_max' must be > 0"),
    ((math.nan, 2.0, 20.0, 0.0), "'distance' must be finite"),
])
def test_profiles_reject_bad_limits(args: tuple, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        trapezoid(*args[:3])
