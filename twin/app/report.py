"""``gantry-twin report``: the paper's figures (3, 5, 6, 7) as PNG files and an index page.

Matplotlib with the Agg backend: no display needed.
"""

from __future__ import annotations

import html
import pathlib
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from gantry_twin.controllers import BASELINE, CANDIDATE
from gantry_twin.twin.metrics import radius_error, sync_error
from gantry_twin.twin.session import RunResult
from gantry_twin.twin.units import MM, NEWTON, UM
from gantry_twin.twin.viewing import BALLBAR_GAIN
from gantry_twin.twin.viewing.palette import controller_color

__all__ = ["model_vs_twin_figure", "write_report"]



def _errors_figure(path: pathlib.Path, title: str,
                   series: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]],
                   symlog: bool = False) -> None:
    """Four panels: X1, X2, Y errors and the synchronisation error, µm; forces if given.

    ``symlog``: errors on a symmetric log axis (linear within +-0.001 µm), so
    controllers a thousand times apart stay readable on one panel.
    """
    keys = ["X1", "X2", "Y", "sync", *(["F1", "F2"] if "F1" in next(iter(series.values()))[1]
                                      else [])]
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 1.9 * len(keys)), sharex=True)
    for ax, key in zip(axes, keys, strict=True):
        for label, (time, signals) in series.items():
            ax.plot(time, signals[key], lw=0.9, label=label, color=controller_color(label))
        force = key.startswith("F")
        if symlog and not force:
            ax.set_yscale("symlog", linthresh=1e-3)
        name = {"sync": "X1 - X2 error"}.get(key, f"{key} {'force' if force else 'error'}")
        ax.set_ylabel(f"{name} ({(NEWTON if force else UM).label})")
        ax.grid(alpha=0.3)
    # Above the first panel, outside the data.
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), fontsize=8, frameon=False,
                   ncol=min(len(series), 4))
    fig.suptitle(title)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


_FIG3_PANELS = (("a", "X1, X2 set-points", MM), ("b", "synchronisation error X1 - X2", UM),
                ("c", "X1 error", UM), ("d", "X2 error", UM), ("e", "Y set-point", MM),
                ("f", "Y error", UM))
_FIG3_SIGNAL = {"b": "sync", "c": "X1", "d": "X2", "f": "Y"}


def model_vs_twin_figure(validation: dict[str, Any]) -> Any:
    """Fig. 3's panels (a)-(f) per controller: set-points, and twin against the simplified model.

    ``validation`` is ``identification.validation.validate_model``'s result (errors in m);
    the panels plot errors in µm and set-points in mm.
    """
    names = list(validation)
    fig, axes = plt.subplots(len(_FIG3_PANELS), len(names), figsize=(6 * len(names), 13),
                             sharex=True, squeeze=False)
    for column, name in enumerate(names):
        series = validation[name]["series"]
        time, reference = series["time"], series["reference"]
        for row, (letter, label, unit) in enumerate(_FIG3_PANELS):
            ax = axes[row, column]
            if letter == "a":
                ax.plot(time, unit(reference[:, 0]), color="k", lw=0.9, label="X1 = X2")
            elif letter == "e":
                ax.plot(time, unit(reference[:, 2]), color="k", lw=0.9, label="Y")
            else:
                key = _FIG3_SIGNAL[letter]
                for source in ("twin", "model"):
                    ax.plot(time, unit(series[source][key]), lw=0.9, label=source,
                            color=controller_color(source))
            ax.set_ylabel(f"({letter}) {label} ({unit.label})", fontsize=8)
            ax.grid(alpha=0.3)
        axes[0, column].set_title(f"{name}: twin against the simplified model (eqs. 11-17)",
                                  fontsize=9)
        axes[1, column].legend(loc="upper right", fontsize=8)
        axes[-1, column].set_xlabel("time (s)")
    fig.suptitle("Fig. 3: p2p-diagonal, -0.2 to 0.2 m on X1, X2 and Y, 2 m/s, 20 m/s²")
    fig.tight_layout()
    return fig


def _run_series(run: RunResult) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rec = run.recording
    error = UM(rec.tracking_error)
    return rec.time, {"X1": error[:, 0], "X2": error[:, 1], "Y": error[:, 2],
                      "sync": UM(sync_error(rec)), "F1": rec.force[:, 0], "F2": rec.force[:, 1]}


def ballbar_figure(path: pathlib.Path, runs: list[RunResult], gain: float = BALLBAR_GAIN,
                   titles: list[str] | None = None, columns: int = 4) -> None:
    """Fig. 7: the radius error, amplified, around the reference circle, per run (titled by
    its controller, or by ``titles``), every panel on the same radial scale."""
    columns = min(len(runs), columns)
    rows = -(-len(runs) // columns)
    fig, axes = plt.subplots(rows, columns, subplot_kw={"projection": "polar"},
                             figsize=(5 * columns, 5 * rows), squeeze=False)
    for ax in axes.flat[len(runs):]:
        ax.set_visible(False)
    worst = max(run.metrics["max_radius_error_m"] for run in runs)
    for k, (ax, run) in enumerate(zip(axes.flat, runs, strict=False)):
        scenario, rec = run.scenario, run.recording
        title = run.controller.name if titles is None else titles[k]
        trace = radius_error(rec, scenario.center, scenario.radius, run.params.L_b)
        angle = np.arctan2(trace.offset[:, 1], trace.offset[:, 0])
        ax.plot(np.linspace(0, 2 * np.pi, 361), np.full(361, MM(scenario.radius)), "k-.",
                lw=0.8, label="reference")
        ax.plot(angle, MM(trace.amplified(gain)), lw=0.8,
                color=controller_color(run.controller.name), label=run.controller.name)
        ax.set_title(f"{title}: max |r - R| = "
                     f"{UM(run.metrics['max_radius_error_m']):.2f} {UM.label}", fontsize=10)
        # Radial scale in µm of radius error: the circle is 0, each ring a micrometre.
        ticks = [e for e in (-1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
                 if scenario.radius + gain * e * 1e-6 > 0.0 and e <= max(UM(worst), 0.5)
                 and (e == 0.0 or abs(e) >= 0.2 * UM(worst))]  # rings apart on a shared scale
        ax.set_rticks([MM(scenario.radius + gain * e * 1e-6) for e in ticks])
        ax.set_yticklabels([f"{e:+g} {UM.label}" if e else "0" for e in ticks], fontsize=7)
        ax.set_rlim(0.0, MM(scenario.radius + 1.05 * gain * worst))
    fig.suptitle(f"Fig. 7 ballbar, radius error x{gain:g} (mm scale)")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _table_html(rows: list[list[str]], header: list[str]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                   for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def write_report(out: pathlib.Path, runs: dict[str, dict[str, RunResult]],
                 claims: list[dict[str, Any]], validation: dict[str, Any],
                 identified: dict[str, Any]) -> list[pathlib.Path]:
    """Writes fig3/fig5/fig6/fig7 PNGs and index.html into ``out``; returns the files."""
    out.mkdir(parents=True, exist_ok=True)
    figure = model_vs_twin_figure(validation)
    figure.savefig(out / "fig3_model_vs_twin.png", dpi=110)
    plt.close(figure)
    for number, scenario in (("5", "p2p-sync"), ("6", "p2p-diagonal")):
        pair = runs[scenario]
        _errors_figure(out / f"fig{number}_{scenario}.png",
                       f"Fig. {number}: {scenario}, {BASELINE} against {CANDIDATE}",
                       {name: _run_series(pair[name]) for name in (BASELINE, CANDIDATE)})
        _errors_figure(out / f"fig{number}_{scenario}_all_controllers.png",
                       f"Fig. {number}: {scenario}, every registered controller",
                       {name: _run_series(run) for name, run in pair.items()}, symlog=True)
    ballbar_figure(out / "fig7_ballbar.png",
                    [runs["ballbar"][name] for name in (BASELINE, CANDIDATE)])
    ballbar_figure(out / "fig7_ballbar_all_controllers.png", list(runs["ballbar"].values()))
    names = list(runs["ballbar"])
    claim_rows = [[c["claim"], c["paper"], *(f"{c['values'][n]:.4g}" if c["values"][n] is not None
                                             else "n/a" for n in names),
                   *("n/a" if c["reductions"][n] is None else f"{100 * c['reductions'][n]:+.1f} %"
                     for n in names if n != BASELINE)] for c in claims]
    id_rows = [[k, f"{r['true']:.6g}", f"{r['identified']:.6g}",
                "n/a" if r["rel_error"] is None else f"{100 * r['rel_error']:+.3f} %",
                r["source"]] for k, r in identified["parameters"].items()]
    images = "".join(f'<h2>{html.escape(p.stem)}</h2><img src="{p.name}" width="800">'
                     for p in sorted(out.glob("fig*.png")))
    page = ("<!doctype html><meta charset='utf-8'><title>gantry-twin report</title>"
            "<style>body{font-family:sans-serif;max-width:900px;margin:auto}"
            "td,th{border:1px solid #ccc;padding:2px 6px}table{border-collapse:collapse}</style>"
            "<h1>gantry-twin report</h1><p>Produced by <code>gantry-twin report</code> on the "
            "Table I twin.</p><h2>The paper's claims</h2>"
            + _table_html(claim_rows, ["claim", "paper", *names,
                                       *(f"{n} vs {BASELINE}" for n in names
                                         if n != BASELINE)])
            + "<h2>Identified against true</h2>"
            + _table_html(id_rows, ["parameter", "true", "identified", "error", "from"])
            + images)
    (out / "index.html").write_text(page, encoding="utf-8")
    return [*sorted(out.glob("fig*.png")), out / "index.html"]
