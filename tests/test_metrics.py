"""Metrics on recordings with known answers: settling, ISO 230-4 ballbar, faulted runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gantry_twin.controllers import point_to_point
from gantry_twin.twin import Fault, Recording, get_scenario, run_scenario
from gantry_twin.twin.metrics import (
    SETTLE_CONFIRM_S,
    circle_metrics,
    compute_metrics,
    least_squares_circle,
    settling,
)


def _recording(offset: np.ndarray, velocity: np.ndarray | None = None,
               fault: Fault | None = None) -> Recording:
    """A p2p move whose encoders read the set-point plus ``offset`` (m, (n, 3))."""
    reference = point_to_point((0.0, 0.0), (0.01, 0.0), v_max=0.1, a_max=1.0, jerk_time=0.0,
                               dwell=0.1, rate_hz=1e4)
    n = len(reference.time)
    position = reference.position + offset[:n]
    return Recording(reference=reference, time=reference.time, position=position,
                     velocity=reference.velocity if velocity is None else velocity,
                     force=np.zeros((n, 3)), yaw=np.zeros(n), fault=fault)


def _ticks() -> int:
    return len(_recording(np.zeros((100_000, 3))).time)


def test_settling_is_the_last_entry_into_the_band_of_the_target() -> None:
    n = _ticks()
    offset = np.zeros((n, 3))
    recording = _recording(offset)
    end = int(np.flatnonzero(recording.time >= recording.reference.motion_end)[0])
    offset[end:end + 150, 1] = 3e-6  # X2 still 3 um off for 15 ms after the reference ends
    result = settling(_recording(offset), 1e-6)
    assert result["settled"] and result["settle_note"] is None
    assert result["settling_after_reference_s"] == pytest.approx(0.015, abs=1.5e-4)
    move = recording.reference.motion_end - recording.reference.motion_start
    assert result["settling_from_start_s"] == pytest.approx(move + 0.015, abs=1.5e-4)


def test_a_stage_stuck_outside_the_band_has_not_settled_and_says_why() -> None:
    n = _ticks()
    offset = np.zeros((n, 3))
    offset[-3000:, 0] = 2e-6  # X1 stuck 2 um short: static friction holds it
    velocity = np.zeros((n, 3))
    result = settling(_recording(offset, velocity), 1e-6)
    assert result["settled"] is False and result["settling_from_start_s"] is None
    assert "X1" in result["settle_note"] and "static friction" in result["settle_note"]


def test_entering_the_band_at_the_last_ticks_is_not_settling() -> None:
    n = _ticks()
    offset = np.zeros((n, 3))
    offset[: n - int(SETTLE_CONFIRM_S * 1e4 / 2), 2] = 5e-6
    result = settling(_recording(offset), 1e-6)
    assert result["settled"] is False and "only" in result["settle_note"]


def test_the_least_squares_circle_recovers_centre_and_radius() -> None:
    angle = np.linspace(0.0, 2.0 * math.pi, 4000, endpoint=False)
    radius = 0.1 + 2e-6 * np.cos(3 * angle)  # a trefoil of +-2 um
    points = np.column_stack([0.003 + radius * np.cos(angle), -0.001 + radius * np.sin(angle)])
    xc, yc, r = least_squares_circle(points)
    assert (xc, yc) == pytest.approx((0.003, -0.001), abs=1e-12)
    assert r == pytest.approx(0.1, abs=1e-12)


def test_iso_metrics_do_not_see_a_centre_offset_the_paper_s_do() -> None:
    """A perfect circle 5 um off the nominal centre: G = 0, the paper's max |r - R| = 5 um."""
    result = run_scenario(get_scenario("ballbar"), "decoupled")
    shifted = dataclasses.replace(result.recording,
                                  position=result.recording.position + np.array([5e-6, 5e-6, 0.0]))
    metrics = circle_metrics(shifted, (0.0, 0.0), 0.1, 0.725)
    assert metrics["max_radius_error_m"] > 4e-6
    assert metrics["iso_center_offset_m"] == pytest.approx(5e-6, rel=0.02)
    assert metrics["iso_circular_deviation_m"] < 0.5e-6
    assert result.metrics["iso_circular_deviation_m"] <= result.metrics["circular_deviation_m"]


def test_a_faulted_run_s_metrics_leave_the_tripping_tick_out() -> None:
    n = _ticks()
    offset = np.zeros((n, 3))
    offset[2000, 0] = 5.8e11  # what a diverged state reads
    recording = _recording(offset, fault=Fault("diverged", 0.2, "mujoco_warning"))
    cut = dataclasses.replace(recording, time=recording.time[:2001],
                              position=recording.position[:2001],
                              velocity=recording.velocity[:2001], force=recording.force[:2001],
                              yaw=recording.yaw[:2001])
    metrics = compute_metrics(cut, 1e-6)
    assert metrics["peak_tracking_error_m"] == 0.0
    assert metrics["duration_s"] == pytest.approx(0.1999)
