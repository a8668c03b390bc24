"""``gantry-twin bench --fmu``: a controller FMU's cost per tick against the same law in
Python.

Measured in one process, interleaved and best of ``repeats`` like ``bench``, on a
p2p-sync run: the PID controller FMU of ``twin.fmu_export.build_pid_fmu`` (PythonFMU,
the twin's ``independent-pid`` inside, stepped through FMPy once per tick), the same
``independent-pid`` called from the Python tick (``native=False``: the loop the FMU's
runs in), the compiled loop of ``independent-pid``, and bare ``mj_step`` of the same
physics. A controller's cost per tick is its run's CPU time less bare stepping's, over
the ticks.
"""

from __future__ import annotations

import pathlib
import tempfile
from typing import Any

from gantry_twin.twin.fmu_export import build_pid_fmu
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.units import US

from .bench import bare_run_time, timed_run

__all__ = ["FMU_BENCH_SCENARIO", "run_fmu_bench"]

FMU_BENCH_SCENARIO = "p2p-sync"
_LAW = "independent-pid"


def _run_time(controller: str, native: bool) -> tuple[float, int]:
    seconds, recording = timed_run(controller, scenario=FMU_BENCH_SCENARIO, native=native)
    if recording.fault is not None:
        raise RuntimeError(f"bench --fmu: {controller} faulted: {recording.fault.reason}")
    return seconds, len(recording.time)


def run_fmu_bench(repeats: int = 5) -> dict[str, Any]:
    """Best-of-``repeats`` CPU times of the FMU, Python and compiled loops, per tick."""
    if repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {repeats}")
    with tempfile.TemporaryDirectory(prefix="gantry_twin_bench_") as folder:
        fmu = build_pid_fmu(pathlib.Path(folder), "bench_pid",
                            limits=GantryTwin().force_limits)
        best = {"fmu": float("inf"), "python": float("inf"), "compiled": float("inf"),
                "bare": float("inf")}
        ticks = 0
        for _ in range(repeats):
            seconds, ticks = _run_time(str(fmu), native=True)
            best["fmu"] = min(best["fmu"], seconds)
            best["python"] = min(best["python"], _run_time(_LAW, native=False)[0])
            best["compiled"] = min(best["compiled"], _run_time(_LAW, native=True)[0])
            best["bare"] = min(best["bare"], bare_run_time(ticks))
    per_tick = {key: (value - best["bare"]) / ticks for key, value in best.items()
                if key != "bare"}
    return {"scenario": FMU_BENCH_SCENARIO, "controller": _LAW, "ticks": ticks,
            "repeats": repeats, "bare_s": best["bare"],
            "run_cpu_s": {key: best[key] for key in ("fmu", "python", "compiled")},
            "controller_us_per_tick": {key: US(value) for key, value in per_tick.items()},
            "fmu_over_python": per_tick["fmu"] / per_tick["python"],
            "fmu_run_over_python_run": best["fmu"] / best["python"]}
