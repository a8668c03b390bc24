"""The identification campaign in the recording: each fit a scatter plot, and the table."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

__all__ = ["fit_views", "send_identification"]

_X_LABELS = {"c_y": "Y velocity (m/s)", "c_g1": "X1 velocity (m/s)",
             "c_g2": "X2 velocity (m/s)", "k_b": "yaw (rad)", "c_b": "yaw rate (rad/s)",
             "J_theta": "yaw acceleration (rad/s²)", "M": "X acceleration (m/s²)",
             "M12": "X acceleration (m/s²)", "m_h": "Y acceleration (m/s²)",
             "m_h d": "Y acceleration (m/s²)"}


def fit_views(campaign: Any) -> list[tuple[str, str]]:
    """(entity path, view title) of every identification fit."""
    views = []
    for experiment in campaign.experiments:
        number = experiment.name.split(":")[0]
        for fit_name, fit in experiment.fits.items():
            x_name = fit.names[fit.plot]
            unit = "N m" if fit_name == "torque" else "N"
            views.append((f"identification/{number}/{fit_name.replace('+', '_')}",
                          f"{experiment.name}: {fit_name} ({unit}) against "
                          f"{_X_LABELS.get(x_name, x_name)}"))
    return views


def _fit_image(fit: Any, title: str, x_label: str, unit: str) -> np.ndarray:
    """One fit as a scatter plot with labelled axes (measured points over the fitted line).

    Rerun 0.41 has no scatter view with a value axis, so the plot is drawn here
    and logged as an image: axes, ticks and units come with it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, model = fit.regressor, fit.target, fit.prediction
    step = max(1, len(x) // 4000)
    order = np.argsort(x)
    fig, ax = plt.subplots(figsize=(4.2, 3.0), dpi=100)
    ax.plot(x[order], model[order], color="#d95f02", lw=1.2, label="fit", zorder=1)
    ax.scatter(x[::step], y[::step], s=4, color="#1b9e77", label="measured", zorder=2)
    ax.set_xlabel(x_label, fontsize=8)
    ax.set_ylabel(f"force ({unit})", fontsize=8)
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.text(0.02, 0.02, f"{fit.samples} samples, residual RMS {fit.residual_rms:.3g} {unit}",
            transform=ax.transAxes, fontsize=6)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    plt.close(fig)
    return image


def send_identification(rec: rr.RecordingStream, campaign: Any, table: str) -> None:
    """Each fit as a scatter plot image with labelled axes, and the table of results."""
    paths = iter(fit_views(campaign))
    for experiment in campaign.experiments:
        for fit_name, fit in experiment.fits.items():
            path, title = next(paths)
            x_name = fit.names[fit.plot]
            unit = "N m" if fit_name == "torque" else "N"
            image = _fit_image(fit, title.split(" against ")[0],
                               _X_LABELS.get(x_name, x_name), unit)
            rec.log(f"{path}/plot", rr.Image(image), static=True)
    rec.log("identification/table", rr.TextDocument(table, media_type="text/markdown"),
            static=True)
