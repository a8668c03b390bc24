"""Performance figures of a run, in SI units."""

from __future__ import annotations

from typing import Any

import numpy as np

from .runner import Recording

__all__ = ["circle_metrics", "compute_metrics", "settling_time", "tool_point"]


def settling_time(recording: Recording, window: float) -> float | None:
    """Time from the end of the reference until X1, X2 and Y stay within ``window``.

    Returns:
      Seconds after ``motion_end``; 0.0 if never outside after it; None if an
      axis is still outside at the last recorded tick (it never settled).
    """
    after = recording.time >= recording.reference.motion_end
    outside = np.any(np.abs(recording.tracking_error) > window, axis=1) & after
    if not np.any(after):
        return None
    if not np.any(outside):
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last == recording.ticks - 1:
        return None
    return float(recording.time[last + 1] - recording.reference.motion_end)


def tool_point(position: np.ndarray, rail_spacing: float) -> np.ndarray:
    """Tool point (X, Y) in the world from encoders X1, X2, Y, m, shape (n, 2).

    The cross-arm centre is at X = (X1 + X2)/2 with yaw Θ = asin((X1 - X2)/L_b)
    (eq. 1); the payload sits Y along the yawed arm: (X - Y sin Θ, Y cos Θ).
    At Θ = 100 µrad and Y = 0.1 m the yaw alone moves the tool by 10 µm.
    """
    x = 0.5 * (position[:, 0] + position[:, 1])
    theta = np.arcsin((position[:, 0] - position[:, 1]) / rail_spacing)
    y = position[:, 2]
    return np.column_stack([x - y * np.sin(theta), y * np.cos(theta)])


def circle_metrics(recording: Recording, center: tuple[float, float], radius: float,
                   rail_spacing: float) -> dict[str, float]:
    """Radius errors of the tool point during the motion, as a ballbar measures them.

    Returns:
      ``max_radius_error_m`` (max |r - R|), ``mean_radius_error_m`` (mean |r - R|)
      and ``circular_deviation_m`` (max r - min r), r the distance to ``center``.
    """
    ref = recording.reference
    moving = (recording.time >= ref.motion_start) & (recording.time <= ref.motion_end)
    tool = tool_point(recording.position[moving], rail_spacing)
    r = np.hypot(tool[:, 0] - center[0], tool[:, 1] - center[1])
    error = np.abs(r - radius)
    return {
        "max_radius_error_m": float(error.max()),
        "mean_radius_error_m": float(error.mean()),
        "circular_deviation_m": float(r.max() - r.min()),
    }


def compute_metrics(recording: Recording, settle_window: float) -> dict[str, Any]:
    """Peak and RMS errors, settling, forces and yaw of a run.

    Tracking errors are reference minus encoder position; "during motion"
    means from the reference's motion start to its motion end.

    Returns:
      ``peak_tracking_error_m`` (max over X1, X2, during motion),
      ``rms_tracking_error_m`` (X1 and X2, during motion),
      ``peak_y_error_m`` (during motion), ``peak_sync_error_m``
      (max |(X1 - X2) - (X1ref - X2ref)|, whole run), ``settling_time_s``
      (None when it never settles, then ``settled`` is False),
      ``peak_force_N`` (max |F1|, |F2|), ``peak_force_y_N``, ``peak_yaw_rad``,
      ``duration_s``.
    """
    ref = recording.reference
    error = recording.tracking_error
    moving = (recording.time >= ref.motion_start) & (recording.time <= ref.motion_end)
    xy_moving = error[moving]
    sync_ref = ref.position[: recording.ticks, 0] - ref.position[: recording.ticks, 1]
    settle = settling_time(recording, settle_window)

    def peak(values: np.ndarray) -> float:
        return float(np.max(np.abs(values))) if values.size else 0.0

    return {
        "peak_tracking_error_m": peak(xy_moving[:, :2]),
        "rms_tracking_error_m": float(np.sqrt(np.mean(xy_moving[:, :2] ** 2)))
        if len(xy_moving) else 0.0,
        "peak_y_error_m": peak(xy_moving[:, 2]),
        "peak_sync_error_m": peak(recording.sync_error - sync_ref),
        "settling_time_s": settle,
        "settled": settle is not None,
        "settle_window_m": settle_window,
        "peak_force_N": peak(recording.force[:, :2]),
        "peak_force_y_N": peak(recording.force[:, 2]),
        "peak_yaw_rad": peak(recording.yaw),
        "duration_s": float(recording.time[-1]) if recording.ticks else 0.0,
    }
