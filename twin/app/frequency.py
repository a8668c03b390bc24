"""``gantry-twin frf``: plant and loops measured on the twin, tables, Bode plots."""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import CONTROLLERS
from gantry_twin.twin.frf import CHANNELS
from gantry_twin.twin.session import FrfResult

__all__ = ["bode_figure", "cmd_frf", "compact_markdown", "crossover_table", "margins_markdown",
           "phase_deg", "print_frf", "stroke_position"]

_UNITS = {"X": "m/N", "yaw": "rad/(N m)", "Y": "m/N"}


def stroke_position(text: str) -> float:
    """--y: a payload position within the stroke, m."""
    from gantry_twin.twin.scenarios import STROKE_M

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and abs(value) <= STROKE_M):
        raise argparse.ArgumentTypeError(f"must be within +-{STROKE_M} m, got {text!r}")
    return value


def _cell(value: float | None, digits: int = 1) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def crossover_table(results: Sequence[FrfResult]) -> list[str]:
    """One line per controller and channel: measured and design crossover, margins."""
    lines = [f"{'controller':<20} {'channel':<7} {'crossover Hz':>12} {'design Hz':>9} "
             f"{'PM deg':>7} {'GM dB':>6} {'|S|max dB':>9}"]
    for result in results:
        analysis = result.analysis
        for channel in CHANNELS:
            m = analysis.loops[channel]
            lines.append(f"{analysis.controller:<20} {channel:<7} {_cell(m.crossover_hz):>12} "
                         f"{_cell(analysis.design_crossover_hz[channel]):>9} "
                         f"{_cell(m.phase_margin_deg):>7} {_cell(m.gain_margin_db):>6} "
                         f"{_cell(m.sensitivity_peak_db):>9}")
    return lines


def print_frf(results: Sequence[FrfResult]) -> None:
    """Modes, loops and disk margins of every measured controller, within 100 columns."""
    from gantry_twin.twin.loops import FIT_DOUBTFUL

    first = results[0].analysis
    print(f"plant at Y = {first.y:g} m (measured with {first.controller}):")
    for mode in first.modes:
        analytic = "" if mode.analytic_hz is None else f", model {mode.analytic_hz:.3f} Hz"
        doubt = ""
        if mode.fit_residual is not None and mode.fit_residual > FIT_DOUBTFUL:
            doubt = (f" (doubtful: the rigid-body fit misses {mode.fit_residual:.0%} below "
                     "20 Hz, e.g. detent forces and friction along the stroke)")
        print(f"  {mode.name} mode {mode.measured_hz:.3f} Hz{analytic}, damping ratio "
              f"{mode.damping_ratio:.3f}{doubt}")
    print("\nloops (one broken at the plant input, the others closed; design: predicted on "
          "the linear model):")
    for line in crossover_table(results):
        print("  " + line)
    print("\nMIMO disk margin at the plant input (every channel at once):")
    for result in results:
        disk = result.analysis.disk
        print(f"  {result.analysis.controller:<20} alpha {disk.alpha:.2f}: +-{disk.gain_db:.1f} "
              f"dB, +-{disk.phase_deg:.1f} deg (worst at {disk.frequency_hz:.0f} Hz); "
              f"coherence >= {result.analysis.coherence_min:.3f}")
    checks = first.checks
    print(f"\nlinearity: X speed never below {checks['x_speed_min_over_bias']:.0%} of its bias; "
          f"forces up to {checks['force_max_over_rating']:.1%} of the ratings")


def margins_markdown(results: Sequence[FrfResult]) -> str:
    """The crossover table as markdown (README, Rerun)."""
    rows = ["| controller | channel | crossover (Hz) | design (Hz) | phase margin (deg) | "
            "gain margin (dB) | max S (dB) | disk margin alpha |",
            "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for result in results:
        analysis = result.analysis
        for channel in CHANNELS:
            m = analysis.loops[channel]
            disk = _cell(analysis.disk.alpha, 2) if channel == "X" else ""
            rows.append(f"| {analysis.controller} | {channel} | {_cell(m.crossover_hz)} | "
                        f"{_cell(analysis.design_crossover_hz[channel])} | "
                        f"{_cell(m.phase_margin_deg)} | {_cell(m.gain_margin_db)} | "
                        f"{_cell(m.sensitivity_peak_db)} | {disk} |")
    return "\n".join(rows) + "\n"


def phase_deg(values: np.ndarray) -> np.ndarray:
    """Unwrapped phase, deg, shifted by whole turns so the first line lies in (-360, 0]."""
    phase = np.degrees(np.unwrap(np.angle(values)))
    return phase - 360.0 * np.ceil(phase[0] / 360.0)


def compact_markdown(results: Sequence[FrfResult]) -> str:
    """One row per controller: crossover and phase margin per channel, the disk margin."""
    rows = ["| controller | X: crossover (Hz), PM (°) | yaw | Y | disk margin α |",
            "| --- | --- | --- | --- | ---: |"]
    for result in results:
        a = result.analysis
        cells = [f"{_cell(a.loops[c].crossover_hz)}, {_cell(a.loops[c].phase_margin_deg)}"
                 for c in CHANNELS]
        rows.append(f"| `{a.controller}` | {' | '.join(cells)} | {_cell(a.disk.alpha, 2)} |")
    return "\n".join(rows) + "\n"


def bode_figure(path: str | pathlib.Path, results: Sequence[FrfResult], analytic: np.ndarray
                ) -> None:
    """Plant (measured against the linear model), coherence and loops per channel, PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gantry_twin.twin.viewing.palette import controller_color

    fig, axes = plt.subplots(5, 3, figsize=(13, 12), sharex=True)
    first = results[0].data
    f = first.frequency_hz
    for j, channel in enumerate(CHANNELS):
        column = axes[:, j]
        column[0].semilogx(f, 20 * np.log10(np.abs(analytic[:, j])), "k--", lw=1,
                           label="linear model")
        column[1].semilogx(f, phase_deg(analytic[:, j]), "k--", lw=1)
        for result in results:
            data, name = result.data, result.analysis.controller
            colour = controller_color(name)
            label = "measured (colour: controller)" if result is results[0] else None
            column[0].semilogx(f, 20 * np.log10(np.abs(data.plant[:, j])), color=colour, lw=0.9,
                               label=label)
            column[1].semilogx(f, phase_deg(data.plant[:, j]), color=colour, lw=0.9)
            column[2].semilogx(f, data.coherence[:, 1, j], color=colour, lw=0.9)
            loop = data.loops[:, j]
            column[3].semilogx(f, 20 * np.log10(np.abs(loop)), color=colour, lw=0.9, label=name)
            column[4].semilogx(f, phase_deg(loop), color=colour, lw=0.9)
            crossover = result.analysis.loops[channel].crossover_hz
            if crossover is not None:
                column[3].axvline(crossover, color=colour, lw=0.6, ls=":")
        column[0].set_title(f"{channel} channel")
        column[0].set_ylabel(f"|P| (dB re 1 {_UNITS[channel]})")
        column[1].set_ylabel("plant phase (deg)")
        column[2].set_ylabel("coherence")
        column[2].set_ylim(0.0, 1.05)
        column[3].axhline(0.0, color="grey", lw=0.6)
        column[3].set_ylabel("|L| (dB)")
        column[4].axhline(-180.0, color="grey", lw=0.6)
        column[4].set_ylabel("loop phase (deg)")
        column[4].set_xlabel("frequency (Hz)")
        for ax in column:
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[3, 2].legend(fontsize=7, loc="upper right", ncol=2)
    fig.suptitle(f"Plant and loops measured on the twin at Y = {first.y:g} m "
                 "(loops: one broken at the plant input, the others closed)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _controllers(args: argparse.Namespace) -> list[str]:
    if args.all:
        return list(CONTROLLERS)
    return args.controllers or [args.controller]


def cmd_frf(args: argparse.Namespace) -> int:
    from gantry_twin.twin.loops import analytic_plant

    from .cli_support import check_outputs, machine_params, write_json, write_output

    check_outputs(args)
    results, failed = _measure_all(args)
    if results:
        print()
        print_frf(results)
    documents = [r.analysis.as_json() for r in results]
    if args.json is not None:
        payload = documents[0] if len(documents) == 1 and not failed else {
            "results": documents, **({"failed": failed} if failed else {})}
        write_json(args.json, payload)
    if not results:
        return 3
    analytic = analytic_plant(machine_params(args.params), args.y,
                              results[0].data.frequency_hz, 1.0 / args.control_rate)
    if args.png is not None:
        write_output(args.png, lambda path: bode_figure(path, results, analytic))
    if args.markdown is not None:
        text = compact_markdown(results) + "\n" + margins_markdown(results)
        write_output(args.markdown, lambda path: path.write_text(text, encoding="utf-8"))
    if args.rrd is not None:
        from gantry_twin.twin.viewing.bode import write_frf_recording

        write_output(args.rrd, lambda path: write_frf_recording(path, results, analytic,
                                                                compact_markdown(results)))
    return 3 if failed else 0


def _measure_all(args: argparse.Namespace) -> tuple[list[FrfResult], dict[str, Any]]:
    """Every controller's measurement; a faulted one is a line and an entry of ``failed``."""
    import dataclasses

    from gantry_twin.twin import interrupt
    from gantry_twin.twin.session import FrfRunError, measure_loops

    from .cli_support import (
        believed_params,
        compensation_option,
        machine_params,
        realism_options,
    )

    params, model = machine_params(args.params), believed_params(args)
    machine = realism_options(args)
    results, failed = [], {}
    for name in _controllers(args):
        print(f"measuring {name} (X, yaw, Y: {3 * 4} s simulated)", flush=True)
        try:
            results.append(measure_loops(name, params=params, model_params=model, y=args.y,
                                         control_rate_hz=args.control_rate, **machine,
                                         **compensation_option(args)))
        except interrupt.Stopped:  # the signal's deadline in a design: keep what is done
            break
        except FrfRunError as fault:
            if interrupt.received() is not None:
                break  # the signal's stop, not the controller's fault: main says it
            print(f"gantry-twin: {name}: {fault}", file=sys.stderr)
            failed[name] = dataclasses.asdict(fault.fault)
        if interrupt.received() is not None:
            break
    return results, failed


def measured_crossovers(names: Sequence[str], params: Any, model: Any, machine: dict[str, Any],
                        rate_hz: float) -> dict[str, dict[str, Any]]:
    """Each controller's measured crossover per channel at Y = 0, Hz (the quick excitation);
    a controller whose measurement faulted has None and ``"fault"``, the reason."""
    from gantry_twin.twin import interrupt
    from gantry_twin.twin.frf import QUICK_EXCITATION
    from gantry_twin.twin.session import FrfRunError, measure_loops

    out: dict[str, dict[str, Any]] = {}
    for name in names:
        if interrupt.received() is not None:
            break  # keep what is measured; start no other
        try:
            result = measure_loops(name, params=params, model_params=model,
                                   control_rate_hz=rate_hz, excitation=QUICK_EXCITATION,
                                   **machine)
        except interrupt.Stopped:  # the signal's deadline in a design: keep what is done
            break
        except FrfRunError as fault:
            out[name] = {**dict.fromkeys(CHANNELS), "fault": str(fault)}
            continue
        out[name] = {c: m.crossover_hz for c, m in result.analysis.loops.items()}
    return out


def print_crossovers(crossovers: dict[str, dict[str, float | None]]) -> None:
    """The measured crossovers of compared controllers, one line each."""
    print("\nmeasured crossovers at Y = 0 (gantry-twin frf; the loops are matched when the "
          "channels agree):")
    for name, by_channel in crossovers.items():
        cells = ", ".join(f"{c} {_cell(by_channel[c])} Hz" for c in CHANNELS)
        fault = f" (not measured: {by_channel['fault']})" if "fault" in by_channel else ""
        print(f"  {name:<20} {cells}{fault}")
