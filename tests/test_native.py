"""Native callbacks: the zero timer, and the one-line fallback without numba."""

from __future__ import annotations

import subprocess
import sys

import mujoco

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
