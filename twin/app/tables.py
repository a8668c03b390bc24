"""Text tables for the command line."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

from gantry_twin.controllers import BASELINE, CANDIDATE, Controller
from gantry_twin.twin.units import MM, MS, NM, UM, US, metric_unit

__all__ = [
    "format_metric",
    "format_value",
    "identification_markdown",
    "metric_label",
    "metric_unit",
    "print_bench",
    "print_claim_reductions",
    "print_claims",
    "print_comparison",
    "print_fidelity",
    "print_gains",
    "print_identification",
    "print_metrics",
    "print_sysid",
    "print_table",
    "print_validation",
]


def print_table(rows: Sequence[Sequence[str]], header: Sequence[str] | None = None) -> None:
    """Left-aligned columns, two spaces apart, indented by two."""
    table = [list(header)] if header else []
    table += [list(row) for row in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    for number, row in enumerate(table):
        print("  " + "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
        if header and number == 0:
            print("  " + "  ".join("-" * w for w in widths))


def format_value(value: Any) -> str:
    """A metric for humans: 6 significant digits, units left to the key."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def format_metric(key: str, value: Any, digits: int = 4) -> str:
    """A metric's value in its engineering unit (``digits`` significant), without the unit."""
    if isinstance(value, float) and not isinstance(value, bool):
        return f"{metric_unit(key)[1](value):.{digits}g}"
    return format_value(value)


def metric_label(key: str) -> str:
    """``peak sync error (µm)``."""
    name, unit = metric_unit(key)
    return f"{name} ({unit.label})" if unit.label else name


def print_metrics(metrics: dict[str, Any]) -> None:
    """One run's metrics, in engineering units."""
    print_table([(metric_label(key), format_metric(key, value))
                 for key, value in metrics.items() if value is not None or key != "settle_note"])


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100.0 * value:+.1f} %"


_ROTATIONS = ("eta2", "yaw")
"""Loops on the yaw angle: their gains are torques per radian."""


def print_gains(controller: Controller) -> None:
    """The controller's loops and their gains, then the design rule."""
    for axis, gains in controller.loops:
        units = ("N m/rad, N m/(rad s), N m s/rad" if axis in _ROTATIONS
                 else "N/m, N/(m s), N s/m")
        print(f"  {controller.name} {axis} loop: kp {gains.kp:.4g}, ki {gains.ki:.4g}, "
              f"kd {gains.kd:.4g} ({units})")
    print(textwrap.fill(f"rule: {controller.design}", width=98, initial_indent="  ",
                        subsequent_indent="        "))


def print_comparison(comparison: Any) -> None:
    """Each metric for every controller, and each one's reduction 1 - it/baseline."""
    names = list(comparison.runs)
    base = comparison.baseline_name
    keys = [key for key in comparison.baseline.metrics if key in comparison.reductions[names[-1]]]
    # Three controllers a table at most keeps the lines within 100 columns.
    for first in range(1, max(len(names), 2), 2):
        group = names[first:first + 2]
        rows = [(metric_label(key), format_metric(key, comparison.baseline.metrics[key]),
                 *(f"{format_metric(key, comparison.runs[n].metrics.get(key))} "
                   f"({_percent(comparison.reductions[n][key])})" for n in group))
                for key in keys]
        print_table(rows, header=("metric", base, *group))


def print_claims(rows: Sequence[dict[str, Any]]) -> None:
    """The paper's claims against the twin's figures."""
    table = []
    for row in rows:
        values, key = row["values"], row["metric"]
        holds = {True: "yes", False: "no", None: "n/a"}[row["holds"]]
        unit = metric_unit(key)[1].label
        table.append((row["claim"], _short_claim(row["paper"]),
                      format_metric(key, values[BASELINE], 3) + f" {unit}",
                      format_metric(key, values[CANDIDATE], 3) + f" {unit}",
                      _percent(row["reduction_vs_independent"]), holds))
    print_table(table, header=("claim", "paper", BASELINE, CANDIDATE, "reduction", "holds"))


def _short_claim(words: str) -> str:
    """The paper's words in a narrow column: 'more than 50 % lower' -> '>50 % less'."""
    short = words.replace("more than ", ">").replace("about ", "~")
    if short in ("lower", "improved"):
        return short
    return short.replace(" lower", " less").replace(" shorter", " less")


def print_claim_reductions(rows: Sequence[dict[str, Any]]) -> None:
    """Every built-in's reduction against the baseline on each claim's metric.

    Three controllers a table, so the lines stay within 100 columns.
    """
    names = list(rows[0]["reductions"])
    for first in range(0, len(names), 3):
        group = names[first:first + 3]
        print_table([(row["claim"], *(_percent(row["reductions"][n]) for n in group))
                     for row in rows], header=(f"reduction against {BASELINE}", *group))


def print_claim_columns(exact: Sequence[dict[str, Any]], real: Sequence[dict[str, Any]],
                        compensated: Sequence[dict[str, Any]] | None = None) -> None:
    """One row per claim: the paper, the exact twin, the twin with realism (and with the
    identified compensation)."""
    columns = [exact, real] + ([compensated] if compensated is not None else [])
    table = [(rows[0]["claim"], rows[0]["paper"],
              *(_percent(r["reduction_vs_independent"]) for r in rows))
             for rows in zip(*columns, strict=True)]
    header = ("claim", "paper", "twin exact", "twin with realism",
              *(("with compensation",) if compensated is not None else ()))
    print_table(table, header=header)


def _significance(document: dict[str, Any], kind: str, axis: str) -> str:
    test = document.get("significance", {}).get(kind, {}).get(axis)
    return "" if test is None else f", p = {test['p_value']:.2g}"


def print_maps(document: dict[str, Any]) -> None:
    """Identified detent and friction maps per axis, with the truth when known; each map's
    significance (p-value of its spectral peak), and the axes the data show none on."""
    rows = []
    for axis, entry in document["cogging"].items():
        true = entry.get("true", {})
        rows.append((f"{axis} detent", f"pitch {MM(entry['pitch_m']):.3f} mm, "
                     f"{entry['amplitude_N']:.3f} N, phase {entry['phase_rad']:+.3f} rad"
                     + _significance(document, "cogging", axis)
                     + (f" (true {MM(true['pitch_m']):.3f} mm, {true['amplitude_N']:.3f} N,"
                        f" {true['phase_rad']:+.3f})" if true else "")))
    for axis, entry in document["friction"].items():
        true = entry.get("true", {})
        rows.append((f"{axis} friction", f"mean {entry['mean_N']:.2f} N, ripple "
                     f"{100 * entry['amplitude']:.2f} % over {MM(entry['wavelength_m']):.1f} mm"
                     + _significance(document, "friction", axis)
                     + (f" (true {100 * true['amplitude']:.2f} % over "
                        f"{MM(true['wavelength_m']):.1f} mm)" if true else "")))
    for kind, label in (("cogging", "detent"), ("friction", "friction ripple")):
        for axis, test in document.get("significance", {}).get(kind, {}).items():
            if not test["kept"]:
                rows.append((f"{axis} {label}", f"none: the strongest peak has p = "
                             f"{test['p_value']:.2g} (kept below {test['level']:g})"))
    for axis, entry in document.get("lugre", {}).items():
        rows.append((f"{axis} LuGre", _lugre_text(entry)
                     + (f" (true {_lugre_text(entry['true'])})" if "true" in entry else "")))
    if document.get("drive", {}).get("lead_s"):
        rows.append(("feedforward lead", f"{US(document['drive']['lead_s']):.0f} us"))
    print_table(rows)


def _lugre_text(entry: dict[str, Any]) -> str:
    return (f"static x{entry['static_ratio']:.3f}, Stribeck "
            f"{MM(entry['stribeck_m_s']):.2f} mm/s, sigma0 {entry['stiffness_N_m']:.3g} N/m, "
            f"sigma1 {entry['damping_N_s_m']:.3g} N s/m")


def print_fidelity(report: dict[str, Any]) -> None:
    """``gantry-twin verify``: twin against the analytic model."""
    print("twin against the analytic model (friction off for M and w2; Y held for w2)")
    rows = [("mass matrix, max |dM_ij|/sqrt(M_ii M_jj)",
             f"{report['mass_matrix_max_rel_error']:.2e} (bound 1e-3)")]
    for entry in report["yaw_frequency"]:
        error = entry["twin_rad_s"] / entry["eq28_rad_s"] - 1.0
        rows.append((f"w2 at Y = {entry['y_m']:+.1f} m",
                     f"{entry['twin_rad_s']:.4f} rad/s, eq. (28) {entry['eq28_rad_s']:.4f}, "
                     f"{error:+.2e}"))
    for entry in report["friction"]:
        twin = ", ".join(f"{f:.3f}" for f in entry["twin_N"])
        law = ", ".join(f"{f:.3f}" for f in entry["law_N"])
        rows.append((f"F1, F2, Fy at {entry['velocity_m_s']:+.1f} m/s", f"{twin} N"))
        rows.append(("  c_c sign(v) + c_g v", f"{law} N"))
    rows.append(("loop closure gap, 20 m/s^2 move", f"{report['loop_closure_gap_m']:.2e} m"))
    rows.append(("loop closure angle", f"{report['loop_closure_angle_rad']:.2e} rad"))
    for entry in report["stick_slip_error"]:
        rows.append((f"{entry['axis']} sine through reversals, max |q - exact|",
                     f"{UM(entry['ideal_m']):.4f} um (MuJoCo soft frictionloss: "
                     f"{UM(entry['soft_m']):.2f} um)"))
    for entry in report["creep"]:
        rows.append((f"{entry['axis']} creep at {entry['fraction']} c_c in 1.5 s",
                     f"{NM(entry['ideal_m']):.3f} nm (MuJoCo soft frictionloss: "
                     f"{NM(entry['soft_m']):.1f} nm)"))
    print_table(rows)


def print_bench(result: dict[str, Any]) -> None:
    """``gantry-twin bench``."""
    rows = [
        ("bare mj_step of the twin's model", f"{result['bare_step_us']:.2f} us/step"),
        ("exact friction law's step, no controller",
         f"{result['friction_law_step_us']:.2f} us/step ({result['friction_law_ratio']:.2f}x)"),
    ]
    for name, loop in result["loops"].items():
        rows.append((f"closed loop + recording, {name} ({loop['loop']})",
                     f"{loop['step_us']:.2f} us/step, {loop['ratio']:.2f}x, "
                     f"{loop['realtime_factor']:.1f}x real time"))
    rows += [
        (f"{result['controller']}, MuJoCo's soft frictionloss (the previous twin)",
         f"{result['soft_friction_closed_loop_step_us']:.2f} us/step"),
        ("ideal friction against soft", f"{result['ideal_friction_cost']:.2f}x"),
        ("native loop compiled, cold / cached",
         f"{result['compile_cold_s']:.2f} s / {result['compile_cached_s']:.2f} s"),
        ("steps per measurement", f"{result['steps']}, best of {result['repeats']}"),
        ("headless p2p-sync run", f"{MS(result['headless_run_s']):.1f} ms"),
        ("+ writing its Rerun recording", f"{MS(result['recording_s']):.1f} ms "
                                          f"({100 * result['recording_overhead']:.0f} %)"),
        ("integrator, timestep", f"{result['integrator']}, {result['timestep_s']:g} s"),
    ]
    print_table(rows)


def print_env_bench(result: dict[str, Any]) -> None:
    """``gantry-twin bench --env``."""
    print_table([
        ("environment", f"suite.load({result['task']!r}, action='residual', base_controller="
                        f"{result['controller']!r}), {1e3 * result['control_period_s']:g} ms "
                        "agent steps"),
        ("agent steps per second, wall / CPU",
         f"{result['agent_steps_per_s_wall']:.0f} / {result['agent_steps_per_s_cpu']:.0f}"),
        ("through Gymnasium (Shimmy), wall", f"{result['gym_steps_per_s_wall']:.0f} steps/s"),
        ("environment against bare mj_step",
         f"{result['ratio']:.2f}x ({result['realtime_factor']:.1f} s simulated per CPU second)"),
        ("Gymnasium against bare mj_step", f"{result['gym_ratio']:.2f}x"),
        ("gantry-twin run against bare mj_step", f"{result['run_ratio']:.2f}x"),
        ("episode", f"{result['agent_steps']} agent steps, {result['simulated_s']:.4g} s "
                    f"simulated, best of {result['repeats']}"),
    ])


def print_fmu_bench(result: dict[str, Any]) -> None:
    """``gantry-twin bench --fmu``."""
    cost, cpu = result["controller_us_per_tick"], result["run_cpu_s"]
    print_table([
        ("run", f"{result['scenario']}, {result['controller']}, {result['ticks']} ticks, "
                f"best of {result['repeats']}"),
        ("controller FMU (PythonFMU through FMPy)",
         f"{cost['fmu']:.1f} µs per tick (run {cpu['fmu']:.3f} s CPU)"),
        ("the same law from the Python tick",
         f"{cost['python']:.1f} µs per tick (run {cpu['python']:.3f} s CPU)"),
        ("the same law compiled", f"{cost['compiled']:.1f} µs per tick (run "
                                  f"{cpu['compiled']:.3f} s CPU)"),
        ("FMU over Python, per tick", f"{result['fmu_over_python']:.1f}x "
                                      f"(runs: {result['fmu_run_over_python_run']:.2f}x)"),
        ("bare mj_step of the run", f"{result['bare_s']:.3f} s CPU"),
    ])


def print_study_bench(result: dict[str, Any]) -> None:
    """``gantry-twin bench --study``."""
    n = result["workers"]
    print_table([
        ("study", f"{result['cases']} cases, {result['runs']} runs (p2p-sync)"),
        ("Dask, 1 worker", f"{result['one_worker_cases_per_s']:.2f} cases/s"),
        (f"Dask, {n} workers", f"{result['n_workers_cases_per_s']:.2f} cases/s"),
        (f"{n} workers over 1", f"{result['speedup_n_over_1']:.2f}x (target >= 1.5x on 2 cores)"),
        ("Dask task against in-process, per case",
         f"{100 * result['dask_overhead_per_case']:+.1f} % median (target < 10 %), "
         + " to ".join(f"{100 * r:+.1f} %" for r in result["dask_overhead_per_case_range"])),
        ("cluster start-up", ", ".join(f"{k} worker(s) {v:.1f} s"
                                       for k, v in result["cluster_startup_s"].items())),
    ])


def _relative(value: float | None) -> str:
    return "n/a" if value is None else f"{100.0 * value:+.3f} %"


def _uncertainty_cells(row: dict[str, Any]) -> tuple[str, ...]:
    lo, hi = row["interval_95"]
    inside = "" if "true" not in row else ("yes" if row["covered"] else "NO")
    return (f"{row['std_error']:.2g}", f"{row['bias_bound']:.2g}", f"[{lo:.6g}, {hi:.6g}]",
            inside)


_HEADER = ("true", "identified", "error", "std error", "bias bound", "95 % interval",
           "true inside", "from")


def print_identification(result: dict[str, Any]) -> None:
    """``gantry-twin identify``: every Table I symbol, true against identified, with the
    noise standard error, the bias bound and the 95 % interval of both."""
    def rows(entries: dict[str, Any]) -> list[tuple[str, ...]]:
        return [(key, f"{row['true']:.6g}", f"{row['identified']:.6g}",
                 _relative(row["rel_error"]), *_uncertainty_cells(row), row["source"])
                for key, row in entries.items()]

    print_table(rows(result["parameters"]), header=("parameter", *_HEADER))
    print("\nmeasured directly:")
    print_table(rows(result["measured"]), header=("quantity", *_HEADER))
    p = result["parameters"]
    notes = [
        "95 % interval = identified ± (bias bound + t std error), t Student's 95 % quantile at "
        "the std error's degrees of freedom (the JSON's dof: an experiment's windows less one, "
        "Welch-Satterthwaite's where carried from several). std error: noise, from a "
        "jackknife over each experiment's windows less an exact twin's (what the windows' spread "
        "owes to the method), carried through the later fits and eq. (21) with the covariances. "
        "identified: the method's bias, measured on an exact twin of the first pass's values, "
        "is taken off (the JSON's bias_correction). bias bound: what the method cannot resolve "
        "without noise, its parts in the JSON's bias_from (method: twice how much that bias "
        "changes from there to an exact twin of the corrected values; eq21: the bar inertias; "
        "split: see below).",
        "k_b1, k_b2 and c_b1, c_b2 act only as sums on F1, F2: each is half the identified "
        "sum, as Table I splits them, and its interval spans every split.",
        f"J_b and J_h follow from eq. (21), J = m L²/12; the true values here are "
        f"{100 * abs(p['J_b']['eq21_error']):.3f} % and {100 * abs(p['J_h']['eq21_error']):.2f} "
        f"% from what eq. (21) gives; with the cross-term the allowance is "
        f"{100 * p['J_b']['eq21_allowance']:.3f} % and {100 * p['J_h']['eq21_allowance']:.2f} %.",
        f"campaign wall time {result['wall_time_s']:.1f} s (every pass)"]
    print("\nnotes:")
    for note in notes:
        print(textwrap.fill(note, width=98, initial_indent="  ", subsequent_indent="    "))


def print_validation(result: dict[str, dict[str, Any]]) -> None:
    """``gantry-twin validate``: simplified model against the twin, per controller."""
    rows = []
    for controller, entry in result.items():
        for signal in entry["nrms_difference"]:
            rows.append((controller, signal, f"{UM(entry['peak_twin_m'][signal]):.3f}",
                         f"{UM(entry['peak_model_m'][signal]):.3f}",
                         f"{100 * entry['nrms_difference'][signal]:.1f} %"))
    print_table(rows, header=("controller", "error", "twin peak um", "model peak um",
                              "NRMS difference"))


def print_sysid(result: dict[str, Any]) -> None:
    """The mujoco.sysid fit beside the paper procedure, per fitted quantity."""
    rows = [(key, f"{row['true']:.6g}", f"{row['start']:.6g}", f"{row['sysid']:.6g}",
             _relative(row["sysid_rel_error"]), f"{row['paper']:.6g}",
             _relative(row["paper_rel_error"])) for key, row in result["rows"].items()]
    print("\nmujoco.sysid against the paper's procedure (k_b, c_b: flexure sums):")
    print_table(rows, header=("quantity", "true", "sysid start", "sysid", "error",
                              "paper procedure", "error"))
    print(f"  {result['iterations']} iterations, {result['wall_time_s']:.0f} s")


def identification_markdown(result: dict[str, Any]) -> str:
    """The identify table as Markdown, for the recording's text view."""
    lines = ["| parameter | true | identified | error | std error | bias bound | "
             "95 % interval | true inside | from |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for key, row in {**result["parameters"], **result["measured"]}.items():
        cells = " | ".join(_uncertainty_cells(row))
        lines.append(f"| {key} | {row['true']:.6g} | {row['identified']:.6g} | "
                     f"{_relative(row['rel_error'])} | {cells} | {row['source']} |")
    return "\n".join(lines) + "\n"


def print_logged_identification(result: dict[str, Any]) -> None:
    """``gantry-twin identify --from-logs``: every value with its uncertainty (no true
    values: a logged machine has none), then each experiment's fits and their residuals."""
    def rows(entries: dict[str, Any]) -> list[tuple[str, ...]]:
        return [(key, f"{row['identified']:.6g}", *_uncertainty_cells(row)[:3], row["source"])
                for key, row in entries.items()]

    header = ("identified", "std error", "bias bound", "95 % interval", "from")
    print_table(rows(result["parameters"]), header=("parameter", *header))
    print("\nmeasured directly:")
    print_table(rows(result["measured"]), header=("quantity", *header))
    print("\nfits (residual RMS in the fitted quantity's unit, N or N m):")
    print_table([(name, fit, f"{entry['residual_rms']:.4g}",
                  f"{entry['relative_residual']:.3g}", str(entry["samples"]),
                  "POOR" if entry["poor"] else "")
                 for name, experiment in result["experiments"].items()
                 for fit, entry in experiment["fits"].items()],
                header=("experiment", "fit", "residual RMS", "of target", "samples", ""))
