"""Native code: the zero timer, the compiled friction step, the one-line fallback without numba."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from gantry_twin.twin.machine import GantryTwin


def test_the_twin_runs_with_mujocos_timers_off() -> None:
    twin = GantryTwin()
    twin.reset(0.0, 0.0, 0.0)
    twin.step(10)
    assert mujoco.get_mjcb_time() is not None  # the native timer, installed at the first step
    step = int(mujoco.mjtTimer.mjTIMER_STEP)
    assert twin.data.timer[step].number > 0 and twin.data.timer[step].duration == 0.0


def test_without_numba_the_twin_says_so_in_one_line_and_runs() -> None:
    probe = ("import sys; sys.modules['numba'] = None\n"
             "from gantry_twin.twin.machine import GantryTwin\n"
             "twin = GantryTwin(); twin.reset(); twin.step(5); print(twin.data.time)")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) > 0.0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gantry-twin: numba unavailable")


def _open_loop(twin: GantryTwin, stepper: str) -> tuple[np.ndarray, int]:
    """Forces that reverse, stick and break away every axis; the state after each burst."""
    twin.reset(-0.1, -0.1, 0.05)
    forces = np.random.default_rng(3).uniform(-60.0, 60.0, (40, 3))
    states = []
    for k, force in enumerate(forces):
        twin.data.ctrl[:] = force if k % 3 else 0.0  # every third burst at rest: they stick
        if stepper == "python":
            for _ in range(250):
                twin.friction.step()
        else:
            twin.step(250)
        states.append(np.concatenate([twin.data.qpos, twin.data.qvel, [twin.data.time]]))
    return np.array(states), twin.friction.events


def test_the_compiled_friction_step_is_the_python_one_to_the_last_bit() -> None:
    compiled, python = GantryTwin(), GantryTwin()
    assert compiled.friction.compiled
    states, events = _open_loop(compiled, "compiled")
    expected, expected_events = _open_loop(python, "python")
    assert events == expected_events > 20  # reversals and breakaways, resolved in Python
    assert np.array_equal(states, expected)


def test_under_a_python_hook_the_friction_law_steps_in_python() -> None:
    """A raw mj_step cannot carry a Python exception (MuJoCo would end the process)."""
    twin = GantryTwin()
    twin.reset(0.0, 0.0, 0.0)

    def hook(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        raise RuntimeError("tripped")

    mujoco.set_mjcb_control(hook)
    try:
        with pytest.raises(Exception, match="tripped"):
            twin.step(3)
    finally:
        mujoco.set_mjcb_control(None)
    twin.step(3)  # and the twin steps on
