"""Studies run on Dask distributed: one task per case, resumable, rows on disk.

``run_sweep`` sends every case of a study not done yet to a Dask cluster (a
local one of worker processes with one thread each by default: MuJoCo's control
callback is one per process; or an existing cluster's scheduler address) and
writes each finished case to ``DIR/cases/INDEX.json`` as it comes back, so a
crash, a Ctrl-C or a killed worker loses at most the cases in flight. A second
run into the same folder computes only what is missing; a folder holding
another study is refused. ``DIR/results.parquet`` and ``DIR/results.csv`` (one
row per case and controller, in case order) and ``DIR/summary.json`` are
written from the case files at the end.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import pathlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from . import interrupt
from .compare import LOWER_IS_BETTER
from .study import Case, Study, StudyFileError, run_case

__all__ = ["read_rows", "run_sweep", "summarise", "write_tables"]

_STATE = "study.json"


def _prepare(study: Study, out: pathlib.Path) -> set[int]:
    """Creates ``out`` for ``study`` or checks it holds the same study; the done cases."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "cases").mkdir(exist_ok=True)
    state = out / _STATE
    if state.exists():
        held = json.loads(state.read_text())
        if held.get("digest") != study.digest:
            raise StudyFileError(f"{out} holds study '{held.get('name')}' with other content "
                                 "(another study or a changed file): use another --out")
    else:
        state.write_text(json.dumps({"name": study.name, "digest": study.digest,
                                     "cases": len(study.cases)}, indent=1))
    done = set()
    for path in (out / "cases").glob("*.json"):
        if path.stem.isdigit():
            done.add(int(path.stem))
    return done


def _write_case(out: pathlib.Path, case: Case, rows: list[dict[str, Any]]) -> None:
    """Atomically: a reader never sees half a case."""
    target = out / "cases" / f"{case.index}.json"
    scratch = target.with_suffix(".tmp")
    scratch.write_text(json.dumps(rows, default=_plain))
    os.replace(scratch, target)


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None, dashboard: bool) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    _quiet()
    if scheduler is not None:
        with Client(scheduler, timeout="10s") as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=":8787" if dashboard else None,
                           silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _quiet() -> None:
    """Quiet, lean workers: distributed configures its loggers at INFO on import (here, and
    in the worker processes, which read the environment when they start)."""
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")
    # The workers' statistical profiler samples every thread's stack every 10 ms: on a
    # task that is pure Python in MuJoCo's callback that costs a fifth of its time.
    os.environ.setdefault("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", "False")
    # The event loop's 20 ms tick and 0.5 s system monitor take the GIL from the task
    # thread; a case lasts seconds, so coarser housekeeping loses nothing.
    os.environ.setdefault("DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL", "1s")
    os.environ.setdefault("DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL", "2s")
    for name in list(logging.root.manager.loggerDict):
        if name == "distributed" or name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.WARNING)


def run_sweep(study: Study, out: str | pathlib.Path, *, workers: int | None = None,
              scheduler: str | None = None, dashboard: bool = False,
              progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Runs the missing cases of ``study`` into ``out``; returns every row, in case order.

    Args:
      study: the study. out: its folder (created; resumed when it holds this study).
      workers: local worker processes (one thread each), default the CPU count.
      scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``)
        instead of a local cluster.
      dashboard: serve the Dask dashboard of the local cluster on :8787.
      progress: called with a case's name as each one finishes.
    """
    out = pathlib.Path(out)
    done = _prepare(study, out)
    todo = [case for case in study.cases if case.index not in done]
    if todo:
        _compute(study, todo, out, workers, scheduler, dashboard, progress)
    rows = read_rows(study, out)
    write_tables(rows, out)
    (out / "summary.json").write_text(json.dumps(summarise(study, rows), indent=1))
    return rows


def _compute(study: Study, todo: Sequence[Case], out: pathlib.Path, workers: int | None,
             scheduler: str | None, dashboard: bool,
             progress: Callable[[str], None] | None) -> None:
    from distributed import as_completed

    with _client(workers, scheduler, dashboard) as client:
        shared = client.scatter(study, broadcast=True)
        futures = {client.submit(run_case, shared, case, pure=False,
                                 key=f"{study.name}-{study.digest[:12]}-case-{case.index}"): case
                   for case in todo}
        try:
            for future in as_completed(futures):
                case = futures[future]
                try:
                    rows = future.result()
                except Exception as error:  # the worker died for good, or the task could not run
                    if interrupt.received() is not None:
                        break  # Ctrl-C reaches the workers too: a lost case, not a failed one
                    rows = _failed(study, case, error)
                _write_case(out, case, rows)
                if progress is not None:
                    progress(f"case {case.index}")
                if interrupt.received() is not None:
                    break
        finally:
            client.cancel(list(futures))


def _failed(study: Study, case: Case, error: BaseException) -> list[dict[str, Any]]:
    message = f"error:{type(error).__name__}: {error}"[:200]
    from .scenarios import get_scenario

    name = get_scenario(case.scenario).name
    return [{"case": case.index, "scenario": name, "controller": c, "seed": case.seed,
             "status": message, "wall_s": math.nan} for c in study.controllers]


def read_rows(study: Study, out: pathlib.Path) -> list[dict[str, Any]]:
    """Every finished case's rows, in case order."""
    rows = []
    for case in study.cases:
        path = out / "cases" / f"{case.index}.json"
        if path.exists():
            rows.extend(json.loads(path.read_text()))
    return rows


def write_tables(rows: list[dict[str, Any]], out: pathlib.Path) -> None:
    """``results.parquet`` and ``results.csv``: one column per key any row has."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows])
    pq.write_table(table, out / "results.parquet")
    pa_csv.write_csv(table, out / "results.csv")


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(values)), "q05": float(np.quantile(values, 0.05)),
            "q95": float(np.quantile(values, 0.95))}


def summarise(study: Study, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per scenario, metric and controller: median, 5 % and 95 % quantiles, the worst
    case, and against the baseline (the first controller) the per-case reduction's
    quantiles and the fraction of cases it beats the baseline in."""
    baseline = study.controllers[0]
    out: dict[str, Any] = {"study": study.name, "baseline": baseline, "cases": len(study.cases),
                           "scenarios": {}}
    by_case: dict[tuple[str, int], dict[str, dict[str, Any]]] = {}
    for row in rows:
        by_case.setdefault((row["scenario"], row["case"]), {})[row["controller"]] = row
    for scenario in dict.fromkeys(row["scenario"] for row in rows):
        cases = [c for (s, _), c in by_case.items() if s == scenario]
        metrics = [m for m in LOWER_IS_BETTER if any(m in r for c in cases for r in c.values())]
        table: dict[str, Any] = {}
        for metric in metrics:
            table[metric] = {name: _controller_stats(cases, name, baseline, metric)
                             for name in study.controllers}
        failed = {name: sum(1 for c in cases if c.get(name, {}).get("status") != "ok")
                  for name in study.controllers}
        out["scenarios"][scenario] = {"metrics": table, "not_ok": failed}
    return out


def _value(row: dict[str, Any] | None, metric: str) -> float | None:
    if row is None or row.get("status") != "ok":
        return None
    value = row.get(metric)
    return None if value is None or not math.isfinite(value) else float(value)


def _controller_stats(cases: Sequence[dict[str, dict[str, Any]]], name: str, baseline: str,
                      metric: str) -> dict[str, Any]:
    values = [v for c in cases if (v := _value(c.get(name), metric)) is not None]
    if not values:
        return {"n": 0}
    stats: dict[str, Any] = {"n": len(values), **_stats(np.array(values)),
                             "worst": float(max(values))}
    if name != baseline:
        pairs = [(v, b) for c in cases if (v := _value(c.get(name), metric)) is not None
                 and (b := _value(c.get(baseline), metric)) is not None and b > 0.0]
        if pairs:
            reductions = np.array([1.0 - v / b for v, b in pairs])
            stats["reduction"] = _stats(reductions)
            stats["beats_baseline"] = float(np.mean([v < b for v, b in pairs]))
    return stats
