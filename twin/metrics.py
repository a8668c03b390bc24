"""Performance figures of a run, in SI units."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from gantry_twin.controllers.base import AXES

from .runner import Recording

__all__ = ["SETTLE_CONFIRM_S", "RadiusError", "circle_metrics", "compute_metrics",
           "during_motion", "least_squares_circle", "radius_error", "relative_reduction",
           "settling", "sync_error", "tool_point"]


SETTLE_CONFIRM_S = 0.02
"""A stage counts as settled only if it then stays in the band this long (or longer)."""


def during_motion(recording: Recording) -> np.ndarray:
    """True at the ticks from the reference's motion start to its motion end, both
    included: what "during motion" means in every figure, shape (n,)."""
    ref = recording.reference
    return (recording.time >= ref.motion_start) & (recording.time <= ref.motion_end)


def sync_error(recording: Recording) -> np.ndarray:
    """Synchronisation error (X1 - X2) - (X1ref - X2ref) at each tick, m, shape (n,).

    Against the reference's difference, so a set-point that yaws on purpose is
    not an error; with X1ref = X2ref it is the encoders' X1 - X2.
    """
    ref = recording.reference.position[: recording.ticks]
    return recording.x1_minus_x2 - (ref[:, 0] - ref[:, 1])


def relative_reduction(baseline: float | None, value: float | None) -> float | None:
    """``1 - value / baseline``: what ``value`` gains over ``baseline`` (positive: lower,
    1: zero); None where either is missing or the baseline is 0."""
    if baseline is None or value is None or baseline == 0.0:
        return None
    return 1.0 - value / baseline


def settling(recording: Recording, window: float) -> dict[str, Any]:
    """When X1, X2 and Y enter ``window`` of the final set-point for the last time.

    Returns ``settling_from_start_s`` (from the start of the move: move and
    settle time), ``settling_after_reference_s`` (from the end of the
    reference), ``settled`` and ``settle_note``. Both times are None, with a
    note, when an axis is still outside the band at the end (stuck by static
    friction, or still moving) or the run ends less than ``SETTLE_CONFIRM_S``
    after the last entry (nothing confirms it stays).
    """
    ref = recording.reference
    n = recording.ticks
    if n == 0 or recording.time[-1] < ref.motion_end:
        return _unsettled("the run ended before the reference did")
    offset = np.abs(recording.position - ref.position[-1])
    outside = np.flatnonzero(np.any(offset > window, axis=1))
    entry = int(outside[-1]) + 1 if len(outside) else 0
    if entry >= n:
        axes = [name for name, off in zip(AXES, offset[-1], strict=True) if off > window]
        still = np.all(recording.velocity[-1, [AXES.index(a) for a in axes]] == 0.0)
        how = "held at rest by static friction" if still else "still moving"
        return _unsettled(f"{', '.join(axes)} outside +-{window:g} m at the end ({how})")
    if recording.time[-1] - recording.time[entry] < SETTLE_CONFIRM_S:
        return _unsettled(f"in the band only {recording.time[-1] - recording.time[entry]:.4f} s "
                          f"before the run ended (< {SETTLE_CONFIRM_S} s)")
    at = float(recording.time[entry])
    return {"settling_from_start_s": max(at - ref.motion_start, 0.0),
            "settling_after_reference_s": max(at - ref.motion_end, 0.0), "settled": True,
            "settle_note": None}


def _unsettled(note: str) -> dict[str, Any]:
    return {"settling_from_start_s": None, "settling_after_reference_s": None,
            "settled": False, "settle_note": note}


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


@dataclasses.dataclass(frozen=True)
class RadiusError:
    """The tool point during the motion about a circle's centre, as a ballbar sees it.

    Attributes:
      offset: tool point minus the circle's centre (dx, dy), m, shape (n, 2).
      distance: its distance from the centre r, m, shape (n,).
      nominal: the circle's radius R, m.
    """

    offset: np.ndarray
    distance: np.ndarray
    nominal: float

    @property
    def error(self) -> np.ndarray:
        """Radius error r - R, m (positive: outside the circle)."""
        return self.distance - self.nominal

    def amplified(self, gain: float) -> np.ndarray:
        """The radius a ballbar plot draws: R + gain (r - R), m."""
        return self.nominal + gain * self.error


def radius_error(recording: Recording, center: tuple[float, float], radius: float,
                 rail_spacing: float) -> RadiusError:
    """The tool point's radius error about ``center`` at the ticks of :func:`during_motion`
    (all recorded ones: metrics pass ``recording.before_fault()``)."""
    tool = tool_point(recording.position[during_motion(recording)], rail_spacing)
    offset = np.column_stack([tool[:, 0] - center[0], tool[:, 1] - center[1]])
    return RadiusError(offset, np.hypot(offset[:, 0], offset[:, 1]), radius)


def circle_metrics(recording: Recording, center: tuple[float, float], radius: float,
                   rail_spacing: float) -> dict[str, float]:
    """Radius errors of the tool point during the motion, as a ballbar measures them.

    Returns the paper's figures about the nominal centre, over the whole
    motion: ``max_radius_error_m`` (max |r - R|), ``mean_radius_error_m``
    (mean |r - R|), ``circular_deviation_m`` (max r - min r); and ISO 230-4's
    on the constant-speed lap, about the least-squares circle:
    ``iso_circular_deviation_m`` (G: max - min radial distance),
    ``iso_radius_deviation_m`` (least-squares radius - R) and
    ``iso_center_offset_m`` (least-squares centre from the nominal one).
    """
    recording = recording.before_fault()
    ref = recording.reference
    trace = radius_error(recording, center, radius, rail_spacing)
    r, error = trace.distance, np.abs(trace.error)
    out = {
        "max_radius_error_m": float(error.max()),
        "mean_radius_error_m": float(error.mean()),
        "circular_deviation_m": float(r.max() - r.min()),
    }
    velocity = ref.velocity[: recording.ticks]
    speed = np.hypot(0.5 * (velocity[:, 0] + velocity[:, 1]), velocity[:, 2])
    cruise = speed >= speed.max() * (1.0 - 1e-9)
    if cruise.sum() >= 3:
        xc, yc, rc = least_squares_circle(tool_point(recording.position[cruise], rail_spacing))
        points = tool_point(recording.position[cruise], rail_spacing)
        rr = np.hypot(points[:, 0] - xc, points[:, 1] - yc)
        out.update({"iso_circular_deviation_m": float(rr.max() - rr.min()),
                    "iso_radius_deviation_m": float(rc - radius),
                    "iso_center_offset_m": float(np.hypot(xc - center[0], yc - center[1]))})
    return out


def least_squares_circle(points: np.ndarray) -> tuple[float, float, float]:
    """Centre (x, y) and radius of the circle minimising the radial residuals, m.

    An algebraic fit (Kasa) starts two Gauss-Newton steps on the geometric
    residuals |p - c| - R, which ISO 230-4's least-squares circle minimises.
    """
    x, y = points[:, 0], points[:, 1]
    a = np.column_stack([2.0 * x, 2.0 * y, np.ones_like(x)])
    (xc, yc, c), *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    rc = float(np.sqrt(c + xc * xc + yc * yc))
    for _ in range(2):
        dx, dy = x - xc, y - yc
        d = np.hypot(dx, dy)
        jac = np.column_stack([-dx / d, -dy / d, -np.ones_like(d)])
        step, *_ = np.linalg.lstsq(jac, -(d - rc), rcond=None)
        xc, yc, rc = xc + step[0], yc + step[1], rc + step[2]
    return float(xc), float(yc), float(rc)


def compute_metrics(recording: Recording, settle_window: float) -> dict[str, Any]:
    """Peak and RMS errors, settling, forces and yaw of a run.

    Tracking errors are reference minus encoder position; "during motion"
    means from the reference's motion start to its motion end.

    Returns:
      ``peak_tracking_error_m`` (max over X1, X2, during motion),
      ``rms_tracking_error_m`` (X1 and X2, during motion),
      ``peak_y_error_m`` (during motion), ``peak_sync_error_m``
      (max |(X1 - X2) - (X1ref - X2ref)|, whole run), the settling times of
      :func:`settling` (None when it never settles, then ``settled`` is False),
      ``peak_force_N`` (max |F1|, |F2|), ``peak_force_y_N``, ``peak_yaw_rad``,
      ``duration_s``.
    """
    recording = recording.before_fault()
    xy_moving = recording.tracking_error[during_motion(recording)]

    def peak(values: np.ndarray) -> float:
        return float(np.max(np.abs(values))) if values.size else 0.0

    return {
        "peak_tracking_error_m": peak(xy_moving[:, :2]),
        "rms_tracking_error_m": float(np.sqrt(np.mean(xy_moving[:, :2] ** 2)))
        if len(xy_moving) else 0.0,
        "peak_y_error_m": peak(xy_moving[:, 2]),
        "peak_sync_error_m": peak(sync_error(recording)),
        **settling(recording, settle_window),
        "settle_window_m": settle_window,
        "peak_force_N": peak(recording.force[:, :2]),
        "peak_force_y_N": peak(recording.force[:, 2]),
        "peak_yaw_rad": peak(recording.yaw),
        "duration_s": float(recording.time[-1]) if recording.ticks else 0.0,
    }
