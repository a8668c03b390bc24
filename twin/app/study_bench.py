"""``gantry-twin bench --study``: what Dask adds to a study, and what its workers buy.

One study of two dozen runs (12 cases of ``p2p-sync`` with the payload mass the
controllers believe varied, independent against decoupled), timed in one run:
on a local cluster of one worker process and on one of N (best of a few), and
each case in-process and as a Dask task back to back (the overhead per case).
Workers are warmed first (one case each: imports, and the matched tuning each
process caches), so the figures are per case, not per start-up; cluster
start-up is reported on its own.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE, CANDIDATE
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin.study import Study, load_study
from gantry_twin.twin.study_run import run_case

__all__ = ["BENCH_STUDY", "run_study_bench"]

BENCH_STUDY = f"""name = "bench"
scenarios = ["p2p-sync"]
controllers = ["{BASELINE}", "{CANDIDATE}"]
[model]
m_h = [-0.3, -0.25, -0.2, -0.15, -0.1, -0.05, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
"""


def _warm(study: Study) -> None:
    """One case in this process (imports, twin build) and every case's controllers (the
    matched tuning each process caches per parameter set the controllers believe)."""
    from gantry_twin.controllers import make_controller

    run_case(study, study.cases[0])
    for case in study.cases:
        for name in study.controllers:
            make_controller(name, study.machine(case)[1], 1.0 / DEFAULT_CONTROL_RATE_HZ,
                            (math.inf,) * 3)


def _timed(study: Study, case: Any) -> float:
    """Seconds of one case run directly in this process."""
    begin = time.perf_counter()
    run_case(study, case)
    return time.perf_counter() - begin


def _on_cluster(study: Study, workers: int, repeats: int) -> tuple[float, float, list[float]]:
    """(start-up s, best study s, per-case Dask over in-process time ratios) on a local
    cluster of ``workers`` processes; the ratios only with one worker: each case run in
    the worker process directly (``client.run``, no task) and then as a Dask task, back
    to back, so the same process, caches and slow spells of the machine count for both."""
    from gantry_twin.twin.sweep import _client

    start = time.perf_counter()
    ratios: list[float] = []
    with _client(workers, None, False) as client:
        client.wait_for_workers(workers)
        client.run(_warm, study)
        ready = time.perf_counter()
        best = math.inf
        for _ in range(repeats):
            begin = time.perf_counter()
            client.gather([client.submit(run_case, study, c, pure=False) for c in study.cases])
            best = min(best, time.perf_counter() - begin)
        if workers == 1:
            for case in study.cases:
                local = client.run(_timed, study, case)  # in the worker, outside any task
                begin = time.perf_counter()
                client.submit(run_case, study, case, pure=False).result()
                ratios.append((time.perf_counter() - begin) / next(iter(local.values())))
    return ready - start, best, ratios


def run_study_bench(workers: int | None = None, repeats: int = 2) -> dict[str, Any]:
    """Cases per second with 1 and with ``workers`` Dask workers (best of ``repeats``), and
    the per-case cost of a Dask task against the same case in-process (median ratio)."""
    n = workers or os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "bench.toml")
        with open(path, "w") as file:
            file.write(BENCH_STUDY)
        study = load_study(path)
    startup_1, one, ratios = _on_cluster(study, 1, repeats)
    startup_n, many, _ = _on_cluster(study, n, repeats)
    cases = len(study.cases)
    return {
        "cases": cases, "runs": cases * len(study.controllers), "workers": n,
        "one_worker_cases_per_s": cases / one, "n_workers_cases_per_s": cases / many,
        "speedup_n_over_1": one / many,
        "dask_overhead_per_case": float(np.median(ratios)) - 1.0,
        "dask_overhead_per_case_range": [min(ratios) - 1.0, max(ratios) - 1.0],
        "cluster_startup_s": {"1": startup_1, str(n): startup_n},
        "repeats": repeats, "cpu_count": os.cpu_count(),
    }
