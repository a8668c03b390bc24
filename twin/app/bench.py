"""``gantry-twin bench``: closed-loop cost against bare ``mj_step``, like testspeed.

Every figure is measured in the same process on the same model and number of
steps: bare stepping of the MJCF as written (MuJoCo's soft frictionloss, no
callback), the closed loop on the twin (ideal Coulomb friction), and the same
closed loop on the soft-friction twin the project had before; the ratios say
what the control callback and recording add, and what exact friction costs.
"""

from __future__ import annotations

import math
import platform
import time
from typing import Any

import mujoco

from gantry_twin.controllers import make_controller
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ, simulate
from gantry_twin.twin.scenarios import get_scenario

__all__ = ["run_bench"]


def _bare_step_time(twin: GantryTwin, steps: int) -> float:
    """Seconds per mj_step, stepping in C with constant forces and no callback (soft twin)."""
    twin.reset(-0.2, -0.2, 0.2)
    # Sliding on all axes, as in a move: the friction rows stay active.
    twin.data.ctrl[:] = (30.0, 30.0, 15.0)
    start = time.perf_counter()
    mujoco.mj_step(twin.model, twin.data, nstep=steps)
    return (time.perf_counter() - start) / steps


def _closed_loop_step_time(twin: GantryTwin, rate_hz: float, controller_name: str
                           ) -> tuple[float, int]:
    """Seconds per mj_step of a p2p-sync run with controller and recording."""
    reference = get_scenario("p2p-sync").reference(rate_hz)
    controller = make_controller(controller_name, twin.params, 1.0 / rate_hz,
                                 twin.force_limits)
    start = time.perf_counter()
    recording = simulate(twin, controller, reference, control_rate_hz=rate_hz)
    elapsed = time.perf_counter() - start
    steps = recording.ticks * round(1.0 / rate_hz / twin.model.opt.timestep)
    return elapsed / steps, steps


def _recording_overhead(rate_hz: float, controller_name: str, repeats: int) -> dict[str, float]:
    """Best-of wall time of a headless p2p-sync run, and of writing its Rerun recording."""
    import tempfile

    from gantry_twin.twin.session import run_scenario
    from gantry_twin.twin.viewing import write_recording

    scenario = get_scenario("p2p-sync")
    run_times, write_times = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            start = time.perf_counter()
            result = run_scenario(scenario, controller_name, control_rate_hz=rate_hz)
            run_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            write_recording(f"{folder}/bench.rrd", [result])
            write_times.append(time.perf_counter() - start)
    run, write = min(run_times), min(write_times)
    return {"headless_run_s": run, "recording_s": write, "recording_overhead": write / run}


def run_bench(repeats: int = 5, control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
              controller: str = "independent") -> dict[str, Any]:
    """Best-of-``repeats`` per-step times, bare and closed loop, and their ratio."""
    if repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {repeats}")
    twin, soft = GantryTwin(), GantryTwin(friction="soft")
    closed, soft_closed, bare, steps = math.inf, math.inf, math.inf, 0
    for _ in range(repeats):  # interleaved, so a slow spell of the machine hits all three
        seconds, steps = _closed_loop_step_time(twin, control_rate_hz, controller)
        closed = min(closed, seconds)
        soft_closed = min(soft_closed, _closed_loop_step_time(soft, control_rate_hz,
                                                              controller)[0])
        bare = min(bare, _bare_step_time(soft, steps))
    timestep = float(twin.model.opt.timestep)
    return {
        **_recording_overhead(control_rate_hz, controller, repeats),
        "bare_step_us": bare * 1e6,
        "closed_loop_step_us": closed * 1e6,
        "ratio": closed / bare,
        "soft_friction_closed_loop_step_us": soft_closed * 1e6,
        "ideal_friction_cost": closed / soft_closed,
        "realtime_factor": timestep / closed,
        "controller": controller,
        "steps": steps,
        "repeats": repeats,
        "control_rate_hz": control_rate_hz,
        "timestep_s": timestep,
        "integrator": mujoco.mjtIntegrator(twin.model.opt.integrator).name,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
