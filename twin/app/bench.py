"""``gantry-twin bench``: closed-loop cost against bare ``mj_step``, like testspeed.

Every figure is measured in one process, interleaved (a slow spell of a shared
machine hits all of them alike), best of ``repeats``, per physics step of a
p2p-sync run:

- bare ``mj_step`` of the twin's own model (the exact friction law's
  frictionloss zeroed, every axis sliding, no callback), stepped in C;
- the same model stepped by the exact friction law (``twin.step``), no
  controller: what the stick-slip law costs by itself;
- the closed loop with its recording for every registered controller (the
  compiled tick), and for a controller written as a user writes one (plain
  Python, the README's PD: the Python tick over compiled physics), on the twin;
- the ``--controller`` loop on the soft-friction twin (MuJoCo's frictionloss,
  the twin before exact friction);
- the native loop's compile time (the laws, the callback, the friction step, the
  timer: ``first_native_runs``), cold (empty numba cache) and cached, each in a
  fresh interpreter.
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any

import mujoco

from gantry_twin.controllers import (
    BASELINE,
    CONTROLLERS,
    AxisFeedforward,
    Bandwidth,
    Controller,
    axis_masses,
    make_controller,
)
from gantry_twin.models import GantryParameters
from gantry_twin.twin.friction import STICK_EQUALITIES
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.native import install_zero_timer
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ, Recording, simulate
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.supervision import Limits
from gantry_twin.twin.ticks import substeps_per_tick
from gantry_twin.twin.units import US

__all__ = ["PYTHON_CONTROLLER", "UserPD", "bare_run_time", "bare_step_time", "run_bench",
           "timed_run"]

PYTHON_CONTROLLER = "python (README's PD)"
"""The name the bench gives the controller a user writes in plain Python."""


class UserPD:
    """The README's user controller: a 20 Hz PD per motor plus per-axis feedforward."""

    name = PYTHON_CONTROLLER

    def __init__(self, params: GantryParameters, dt: float) -> None:
        self.feedforward = AxisFeedforward(params, dt)
        self.gains = [Bandwidth(crossover_hz=20.0).gains(m) for m in axis_masses(params)]

    def reset(self) -> None:
        pass

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, ...]:
        ff = self.feedforward.forces(ref)
        return tuple(ff[i] + g.kp * (ref[i] - meas[i]) + g.kd * (ref[3 + i] - meas[3 + i])
                     for i, g in enumerate(self.gains))


def _sliding(twin: GantryTwin) -> None:
    """At rest at the start of the stroke, every stick equality off, forces that slide it."""
    twin.reset(-0.2, -0.2, 0.2)
    for name in STICK_EQUALITIES:
        twin.data.eq_active[twin.model.equality(name).id] = 0
    twin.data.ctrl[:] = (30.0, 30.0, 15.0)


def bare_step_time(twin: GantryTwin, steps: int) -> float:
    """Seconds per mj_step of the twin's model, in C, no callback, no friction law."""
    install_zero_timer()  # as every twin step has it
    _sliding(twin)
    start = time.process_time()
    mujoco.mj_step(twin.model, twin.data, nstep=steps)
    return (time.process_time() - start) / steps


def bare_run_time(ticks: int) -> float:
    """CPU seconds of bare ``mj_step`` over ``ticks`` control ticks at the default rate."""
    twin = GantryTwin()
    steps = ticks * substeps_per_tick(twin.model, DEFAULT_CONTROL_RATE_HZ)
    return bare_step_time(twin, steps) * steps


def timed_run(controller: str, *, scenario: str = "p2p-sync", native: bool = True,
              limits: Limits | None = None) -> tuple[float, Recording]:
    """CPU seconds of one run of ``scenario`` with ``controller`` (what ``--controller``
    takes) on the Table I twin at the default rate, and its recording."""
    twin = GantryTwin()
    law = make_controller(controller, twin.params, 1.0 / DEFAULT_CONTROL_RATE_HZ,
                          twin.force_limits)
    reference = get_scenario(scenario).reference(DEFAULT_CONTROL_RATE_HZ)
    start = time.process_time()
    recording = simulate(twin, law, reference, limits=limits, native=native)
    return time.process_time() - start, recording


def _friction_step_time(twin: GantryTwin, steps: int) -> float:
    """Seconds per physics step taken by the exact friction law, no controller."""
    twin.reset(-0.2, -0.2, 0.2)
    twin.data.ctrl[:] = (30.0, 30.0, 15.0)  # breaks away, then slides
    start = time.process_time()
    twin.step(steps)
    return (time.process_time() - start) / steps


def _closed_loop_step_time(twin: GantryTwin, rate_hz: float, controller: Controller
                           ) -> tuple[float, int, str]:
    """Seconds per mj_step of a p2p-sync run with controller and recording, the steps,
    and how the loop ran (``Recording.loop``)."""
    reference = get_scenario("p2p-sync").reference(rate_hz)
    start = time.process_time()
    recording = simulate(twin, controller, reference, control_rate_hz=rate_hz)
    elapsed = time.process_time() - start
    steps = recording.ticks * round(1.0 / rate_hz / twin.model.opt.timestep)
    return elapsed / steps, steps, recording.loop


def _recording_overhead(rate_hz: float, controller_name: str, repeats: int) -> dict[str, float]:
    """Best-of wall time of a headless p2p-sync run, and of writing its Rerun recording."""
    from gantry_twin.twin.session import run_scenario
    from gantry_twin.twin.viewing import write_recording

    scenario = get_scenario("p2p-sync")
    run_times, write_times = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            start = time.process_time()
            result = run_scenario(scenario, controller_name, control_rate_hz=rate_hz)
            run_times.append(time.process_time() - start)
            start = time.process_time()
            write_recording(f"{folder}/bench.rrd", [result])
            write_times.append(time.process_time() - start)
    run, write = min(run_times), min(write_times)
    return {"headless_run_s": run, "recording_s": write, "recording_overhead": write / run}


_COMPILE_PROBE = ("from gantry_twin.twin.app.bench import first_native_runs; "
                  "print(first_native_runs())")


def first_native_runs() -> float:
    """Seconds a few ticks of the baseline, the candidate and the README's PD take in a
    fresh interpreter more than the same runs again: what numba's compiling (or reading
    its cache) costs before a first run (the laws compile lazily, at their first call);
    NaN unless all three ran natively."""
    from gantry_twin.controllers import CANDIDATE

    twin = GantryTwin()
    reference = get_scenario("p2p-sync").reference(DEFAULT_CONTROL_RATE_HZ)
    reference = dataclasses.replace(reference, time=reference.time[:20],
                                    position=reference.position[:20],
                                    velocity=reference.velocity[:20],
                                    acceleration=reference.acceleration[:20])
    dt = 1.0 / DEFAULT_CONTROL_RATE_HZ
    laws = [make_controller(name, twin.params, dt, twin.force_limits)
            for name in (BASELINE, CANDIDATE)] + [UserPD(twin.params, dt)]
    seconds = []
    for _ in range(2):
        start = time.process_time()
        loops = [simulate(twin, law, reference).loop for law in laws]
        seconds.append(time.process_time() - start)
    return seconds[0] - seconds[1] if "python" not in loops else math.nan


def _compile_times() -> dict[str, float]:
    """``first_native_runs`` in a fresh interpreter: empty numba cache, then cached."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "cached"):
            done = subprocess.run([sys.executable, "-c", _COMPILE_PROBE], env=env,
                                  capture_output=True, text=True, check=False)
            lines = done.stdout.split()
            out[f"compile_{label}_s"] = float(lines[-1]) if lines else math.nan
    return out


def _laws(twin: GantryTwin, dt: float) -> dict[str, Controller]:
    laws: dict[str, Controller] = {name: make_controller(name, twin.params, dt, twin.force_limits)
                                   for name in CONTROLLERS}
    laws[PYTHON_CONTROLLER] = UserPD(twin.params, dt)
    return laws


def run_bench(repeats: int = 5, control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
              controller: str = BASELINE) -> dict[str, Any]:
    """Best-of-``repeats`` per-step times, bare, friction law and closed loops, and ratios."""
    if repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {repeats}")
    twin, soft = GantryTwin(), GantryTwin(friction="soft")
    dt = 1.0 / control_rate_hz
    laws = _laws(twin, dt)
    if controller not in laws:
        laws[controller] = make_controller(controller, twin.params, dt, twin.force_limits)
    soft_law = make_controller(controller, soft.params, dt, soft.force_limits)
    loops = dict.fromkeys(laws, math.inf)
    paths = dict.fromkeys(laws, "")
    bare = friction = soft_closed = math.inf
    steps = 0
    for _ in range(repeats):  # interleaved, so a slow spell of the machine hits all
        for name, law in laws.items():
            seconds, steps, paths[name] = _closed_loop_step_time(twin, control_rate_hz, law)
            loops[name] = min(loops[name], seconds)
        soft_closed = min(soft_closed, _closed_loop_step_time(soft, control_rate_hz,
                                                              soft_law)[0])
        bare = min(bare, bare_step_time(twin, steps))
        friction = min(friction, _friction_step_time(twin, steps))
    timestep = float(twin.model.opt.timestep)
    closed = loops[controller]
    return {
        **_recording_overhead(control_rate_hz, controller, repeats),
        **_compile_times(),
        "bare_step_us": US(bare),
        "friction_law_step_us": US(friction),
        "friction_law_ratio": friction / bare,
        "closed_loop_step_us": US(closed),
        "ratio": closed / bare,
        "loops": {name: {"step_us": US(s), "ratio": s / bare, "realtime_factor": timestep / s,
                         "loop": paths[name]} for name, s in loops.items()},
        "soft_friction_closed_loop_step_us": US(soft_closed),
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
