"""``gantry-twin sweep``: studies on Dask, their summary tables and figures."""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import CANDIDATE
from gantry_twin.twin.metrics import relative_reduction
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.study import Study
from gantry_twin.twin.units import Unit, metric_unit

from .cli_support import InputError

__all__ = ["EXIT_NOT_FINISHED", "claims_markdown", "cmd_sweep", "summary_markdown",
           "write_figures"]

EXIT_NOT_FINISHED = 4
"""Exit code of a sweep stopped by its cluster or a full disk: the cases done are kept,
the same command finishes the rest."""


def _unit(metric: str) -> Unit:
    return metric_unit(metric)[1]


def _key_metrics(study: Study) -> dict[str, dict[str, str]]:
    """{metric: what the summaries call it} per scenario name, from each scenario's kind;
    their units are the metric keys' own."""
    kinds = {scenario.name: scenario for scenario in map(get_scenario, study.scenarios)}
    return {name: dict(scenario.key_metrics) for name, scenario in kinds.items()}


def summary_markdown(study: Study, summary: dict[str, Any]) -> str:
    """Median [5 %, 95 %] per scenario, key metric and controller; reductions against the
    baseline with the fraction of cases won."""
    cases = (f"{len(study.cases)} cases" if summary["complete"] else
             f"{summary['computed']} of {len(study.cases)} cases")
    what = (study.kind.describe if study.kind is not None else
            f"{len(study.controllers)} controllers (baseline `{summary['baseline']}`)")
    lines = [f"### Study `{study.name}`: {cases}, {what}\n"]
    if not summary["complete"]:
        lines.append(f"**Incomplete**: cases {_ranges(summary['missing'])} are not computed "
                     "(rerun the same command to finish); the tables are over the "
                     f"{summary['computed']} computed.\n")
    if study.kind is not None:
        failed = summary["not_ok"]
        lines += [f"{failed} cases not ok (see `status` in the results).\n"] if failed else []
        if summary["values"]:
            lines.append(study.kind.markdown(summary["values"]))
        return "\n".join(lines) + "\n"
    key_metrics = _key_metrics(study)
    for scenario, entry in summary["scenarios"].items():
        names = key_metrics[scenario]
        metrics = [m for m in names if m in entry["metrics"]]
        header = " | ".join(f"{names[m]} ({_unit(m).label})" for m in metrics)
        lines += [f"`{scenario}`, median [5 %, 95 %] over the cases; against the baseline: "
                  "median reduction, and the share of cases it wins:\n",
                  f"| controller | {header} |", "| --- |" + " --- |" * len(metrics)]
        for name in study.controllers:
            cells = [_cell(entry["metrics"][m].get(name, {}), m) for m in metrics]
            failed = entry["not_ok"].get(name, 0)
            label = f"`{name}`" + (f" ({failed} not ok)" if failed else "")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines) + "\n"


def claims_markdown(study: Study, rows: Sequence[dict[str, Any]],
                    candidate: str = CANDIDATE) -> str:
    """The paper's claims over the study's cases: ``candidate``'s reduction against the
    baseline, median [5 %, 95 %], and the share of cases in which it meets the claim."""
    from .paper import CLAIMS

    if candidate not in study.controllers:
        return ""
    baseline = study.controllers[0]
    value = {(r["case"], r["controller"]): r for r in rows if r.get("status") == "ok"}
    scenarios = {r["scenario"] for r in rows}
    lines = [f"The paper's claims over the cases of `{study.name}` ({candidate} against "
             f"{baseline}):\n", "| claim | paper | reduction, median [5 %, 95 %] | "
             "cases meeting it |", "| --- | --- | --- | --- |"]
    for claim in CLAIMS:
        if claim.scenario not in scenarios:
            continue
        reductions = []
        for case in {r["case"] for r in rows if r["scenario"] == claim.scenario}:
            ours, base = value.get((case, candidate)), value.get((case, baseline))
            if ours is None or base is None:
                continue
            gain = relative_reduction(base.get(claim.metric), ours.get(claim.metric))
            if gain is not None:
                reductions.append(gain)
        if not reductions:
            lines.append(f"| {claim.label} | {claim.paper} | n/a | n/a |")
            continue
        r = np.array(reductions)
        met = np.mean(claim.met_by(r))
        lines.append(f"| {claim.label} | {claim.paper} | {np.median(r):+.1%} "
                     f"[{np.quantile(r, 0.05):+.1%}, {np.quantile(r, 0.95):+.1%}] | "
                     f"{met:.0%} of {len(r)} |")
    return "\n".join(lines) + "\n"


def _ranges(ranges: Sequence[Sequence[int]], shown: int = 20) -> str:
    """Inclusive index ranges as text: "0-2, 5", the first ``shown`` of them."""
    text = [f"{a}" if a == b else f"{a}-{b}" for a, b in ranges[:shown]]
    more = f" and {len(ranges) - shown} more ranges" if len(ranges) > shown else ""
    return ", ".join(text) + more


def _cell(stats: dict[str, Any], metric: str) -> str:
    if not stats.get("n"):
        return "n/a"
    unit = _unit(metric)
    text = (f"{_num(unit(stats['median']))} [{_num(unit(stats['q05']))}, "
            f"{_num(unit(stats['q95']))}]")
    if "reduction" in stats:
        text += (f"; {stats['reduction']['median']:+.0%}, wins "
                 f"{stats['beats_baseline']:.0%}")
    return text


def _num(value: float) -> str:
    return f"{value:.3g}"


def write_figures(study: Study, rows: Sequence[dict[str, Any]], folder: pathlib.Path
                  ) -> list[pathlib.Path]:
    """Box plots per controller and reduction against each varied symbol, PNG."""
    if study.kind is not None:  # its table says it all: no controller to box
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gantry_twin.twin.viewing.palette import controller_color

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    ok = [r for r in rows if r.get("status") == "ok"]
    key_metrics = _key_metrics(study)
    for scenario in dict.fromkeys(r["scenario"] for r in ok):
        for metric, title in key_metrics[scenario].items():
            unit = _unit(metric)
            data = [[unit(r[metric]) for r in ok if r["scenario"] == scenario
                     and r["controller"] == c and r.get(metric) is not None]
                    for c in study.controllers]
            if not any(data):
                continue
            fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(data), 4))
            parts = ax.boxplot([d or [math.nan] for d in data], showfliers=True)
            for box, name in zip(parts["boxes"], study.controllers, strict=True):
                box.set_color(controller_color(name))
            ax.set_xticks(range(1, len(data) + 1), study.controllers, rotation=30, ha="right")
            ax.set_yscale("log")
            plain = matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}")
            ax.yaxis.set_major_formatter(plain)
            ax.yaxis.set_minor_formatter(plain if _decades(data) < 1.5 else
                                         matplotlib.ticker.NullFormatter())
            ax.set_ylabel(f"{title} ({unit.label})")
            ax.set_title(f"{study.name}: {scenario}", fontsize=10)
            ax.grid(alpha=0.3, which="both")
            written.append(_save(fig, folder / f"{scenario}_{metric}_box.png", plt))
            written += _reduction_figures(study, ok, scenario, (metric, title), folder, plt)
    return written


def _decades(data: Sequence[Sequence[float]]) -> float:
    """Decades the values span (positive ones): minor tick labels only on short spans."""
    values = [v for d in data for v in d if v > 0.0]
    return math.log10(max(values) / min(values)) if values else 0.0


def _reduction_figures(study: Study, ok: Sequence[dict[str, Any]], scenario: str,
                       key: tuple[str, str], folder: pathlib.Path, plt: Any
                       ) -> list[pathlib.Path]:
    from gantry_twin.twin.viewing.palette import controller_color

    metric, title = key
    baseline = study.controllers[0]
    base = {r["case"]: r[metric] for r in ok if r["scenario"] == scenario
            and r["controller"] == baseline and r.get(metric)}
    written = []
    varied = [f"model.{s}" for s in study.model_symbols] + [f"true.{s}" for s in study.true_symbols]
    one_at_a_time = study.source.get("grid") == "one-at-a-time"
    for column in varied:
        kind, symbol = column.split(".")
        nominal = getattr(study.params, symbol)
        others = [c for c in varied if c != column]
        fig, ax = plt.subplots(figsize=(6, 3.6))
        for name in study.controllers[1:]:
            points = sorted((r[column] / nominal - 1.0, relative_reduction(base[r["case"]],
                                                                            r[metric]))
                            for r in ok if r["scenario"] == scenario and r["controller"] == name
                            and r.get(metric) is not None and r["case"] in base
                            and not (one_at_a_time and _varied(study, r, others)))
            if points:
                x, y = np.array(points).T
                ax.plot(100 * x, 100 * y, "o-" if one_at_a_time else "o", ms=3, lw=0.8,
                        color=controller_color(name), label=name)
        ax.axhline(0.0, color="grey", lw=0.7)
        ax.set_xlabel(f"{'model' if kind == 'model' else 'machine'} {symbol} error (%)")
        ax.set_ylabel(f"reduction vs {baseline} (%)")
        ax.set_title(f"{title}: {study.name}, {scenario}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        written.append(_save(fig, folder / f"{scenario}_{metric}_vs_{column}.png", plt))
    return written


def _save(fig: Any, path: pathlib.Path, plt: Any) -> pathlib.Path:
    """Lays ``fig`` out, writes it to ``path`` (PNG, 100 dpi) and closes it."""
    from gantry_twin.twin.sweep_files import atomic_write

    fig.tight_layout()
    try:
        atomic_write(path, lambda scratch: fig.savefig(scratch, dpi=100, format="png"))
    finally:
        plt.close(fig)
    return path


def _varied(study: Study, row: dict[str, Any], columns: Sequence[str]) -> bool:
    """True when ``row`` has any of ``columns`` away from its nominal value."""
    for column in columns:
        nominal = getattr(study.params, column.split(".")[1])
        if abs(row[column] / nominal - 1.0) > 1e-12:
            return True
    return False


def _folders(out: str, studies: Sequence[Study]) -> list[pathlib.Path]:
    """Each study's results folder, created and proved writable before any work."""
    from gantry_twin.twin.sweep_files import OutputError, check_folder

    if not out.strip():
        raise InputError("--out is empty: name the results folder")
    names = [s.name for s in studies]
    if len(set(names)) != len(names):
        raise InputError("two study files share a name: each gets the folder OUT/NAME")
    root = pathlib.Path(out)
    folders = [root] if len(studies) == 1 else [root / name for name in names]
    try:
        for folder in folders:
            check_folder(folder)
    except OutputError as error:
        raise InputError(f"--out {error}") from None
    return folders


def _say(line: str) -> None:
    print(f"gantry-twin: {line}", file=sys.stderr, flush=True)


def _one_study(args: argparse.Namespace, study: Study, folder: pathlib.Path) -> tuple[str, Any]:
    """Runs ``study`` into ``folder``, writes its markdown and figures: (markdown, result)."""
    from gantry_twin.twin import interrupt
    from gantry_twin.twin.sweep import ClusterError, cannot_write, run_sweep, summarise
    from gantry_twin.twin.sweep_files import write_text

    from .progress import with_progress

    what = "cases" if study.kind else f"cases x {len(study.controllers)} controllers"
    print(f"study {study.name}: {len(study.cases)} {what} into {folder}", flush=True)
    try:
        result = with_progress(len(study.cases), study.name, "case",
                               lambda done: run_sweep(study, folder, workers=args.workers,
                                                      scheduler=args.scheduler,
                                                      dashboard=args.dashboard, progress=done,
                                                      say=_say))
    except ClusterError as error:
        raise InputError(f"--scheduler: {error}") from None
    text = summary_markdown(study, summarise(study, result.rows, result.missing))
    text += "\n" + claims_markdown(study, result.rows)
    try:
        write_text(folder / "summary.md", text)
        if interrupt.received() is None:  # drawing takes seconds: a signal means stop now
            write_figures(study, result.rows, folder / "figures")
    except OSError as error:
        result = dataclasses.replace(result, stopped=result.stopped or cannot_write(error))
    bad = sum(1 for r in result.rows if r.get("status") != "ok")
    computed = len(study.cases) - len(result.missing)
    print(f"  {len(result.rows)} rows ({bad} not ok), {computed} of {len(study.cases)} cases: "
          f"{folder / 'results.parquet'}, {folder / 'summary.json'}, {folder / 'summary.md'}")
    return text, result


def cmd_sweep(args: argparse.Namespace) -> int:
    from gantry_twin.twin import interrupt
    from gantry_twin.twin.study import load_study
    from gantry_twin.twin.sweep_files import write_text

    studies = [load_study(path) for path in args.studies]
    folders = _folders(args.out, studies)
    markdown, code = [], 0
    for study, folder in zip(studies, folders, strict=True):
        text, result = _one_study(args, study, folder)
        markdown.append(text)
        if result.stopped is not None:
            _say(_stopped_line(study, result, folder))
            code = EXIT_NOT_FINISHED
        if result.stopped is not None or interrupt.received() is not None:
            break
    if len(studies) > 1:
        try:
            write_text(pathlib.Path(args.out) / "summary.md", "\n".join(markdown))
        except OSError as error:
            _say(f"cannot write {pathlib.Path(args.out) / 'summary.md'} ({error.strerror})")
            code = EXIT_NOT_FINISHED
    print("\n" + "\n".join(markdown))
    return code


def _stopped_line(study: Study, result: Any, folder: pathlib.Path) -> str:
    if result.missing:
        return (f"{len(result.missing)} of {len(study.cases)} cases not computed: "
                f"{result.stopped}; rerun the same command to finish")
    return (f"every case is computed (in {folder / 'cases'}) but {result.stopped}; rerun "
            "the same command to write the tables")
