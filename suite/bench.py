"""``gantry-twin bench --env``: the residual environment's speed against bare ``mj_step``.

Measured in one process, interleaved and best of ``repeats`` like ``bench``: one
p2p-sync episode of the ``residual`` environment (the agent's zero residual at every
step), the same through Gymnasium (Shimmy's adapter), the same run by ``simulate``
(what ``gantry-twin run`` steps), and bare ``mj_step`` of the same physics time.
Agent steps per second are given on the wall clock and on the process's CPU clock;
the ratios are CPU time over bare stepping's.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE
from gantry_twin.twin.app.bench import bare_run_time, timed_run
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin.supervision import DEFAULT_LIMITS

from .environment import DEFAULT_CONTROL_PERIOD_S, load
from .gym import GantryEnv

__all__ = ["BENCH_TASK", "run_env_bench"]

BENCH_TASK = "p2p-sync"


def _episode(env: Any, gym: bool) -> tuple[float, float, int]:
    """Wall and CPU seconds of one zero-residual episode's steps, and the steps."""
    env.reset()
    zero, steps, done = np.zeros(3), 0, False
    wall, cpu = time.perf_counter(), time.process_time()
    while not done:
        if gym:
            _, _, terminated, truncated, _ = env.step(zero)
            done = terminated or truncated
        else:
            done = env.step(zero).last()
        steps += 1
    return time.perf_counter() - wall, time.process_time() - cpu, steps


def run_env_bench(repeats: int = 5, controller: str = BASELINE,
                  control_period_s: float = DEFAULT_CONTROL_PERIOD_S) -> dict[str, Any]:
    """Best-of-``repeats`` times of the residual environment, and their ratios."""
    if repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {repeats}")
    env = load(BENCH_TASK, base_controller=controller, control_period_s=control_period_s)
    gym = GantryEnv(BENCH_TASK, base_controller=controller, control_period_s=control_period_s)
    best = {"wall": np.inf, "cpu": np.inf, "gym_wall": np.inf, "gym_cpu": np.inf,
            "run": np.inf, "bare": np.inf}
    steps = 0
    for _ in range(repeats):
        wall, cpu, steps = _episode(env, gym=False)
        best["wall"], best["cpu"] = min(best["wall"], wall), min(best["cpu"], cpu)
        wall, cpu, _ = _episode(gym, gym=True)
        best["gym_wall"], best["gym_cpu"] = min(best["gym_wall"], wall), min(best["gym_cpu"], cpu)
        # supervised, as the environment's episodes are
        best["run"] = min(best["run"], timed_run(controller, scenario=BENCH_TASK,
                                                 limits=DEFAULT_LIMITS)[0])
        best["bare"] = min(best["bare"], bare_run_time(env.task.episode.ticks_done))
    simulated = env.task.episode.ticks_done / DEFAULT_CONTROL_RATE_HZ
    return {
        "task": BENCH_TASK, "controller": controller, "control_period_s": control_period_s,
        "agent_steps": steps, "simulated_s": simulated, "repeats": repeats,
        "agent_steps_per_s_wall": steps / best["wall"],
        "agent_steps_per_s_cpu": steps / best["cpu"],
        "gym_steps_per_s_wall": steps / best["gym_wall"],
        "ratio": best["cpu"] / best["bare"], "gym_ratio": best["gym_cpu"] / best["bare"],
        "run_ratio": best["run"] / best["bare"], "env_over_run": best["cpu"] / best["run"],
        "realtime_factor": simulated / best["cpu"],
        "bare_s": best["bare"], "env_cpu_s": best["cpu"], "run_cpu_s": best["run"]}
