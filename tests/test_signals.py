"""SIGINT and SIGTERM end a run like a fault named ``interrupted``: outputs written, one line.

Every signal is sent on an event (a file the controller touches, a progress line read
from the pipe), never after a fixed delay, so a loaded machine changes nothing.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

RERUN = shutil.which("rerun", path=str(pathlib.Path(sys.executable).parent))
_CODE = "import sys; from gantry_twin.cli import main; sys.exit(main(sys.argv[1:]))"
_HANG_S = 120.0
"""Bound on a wait for an event or an exit: a hang fails the test instead of blocking it."""

_CONTROLLERS = """
import os, pathlib, time

from gantry_twin.controllers import make_controller


class Marked:
    '''independent, touching $MARK at tick 1000 (the run is under way).'''

    def __init__(self, params, dt, force_limits, bandwidth):
        self.inner = make_controller("independent", params, dt, force_limits, bandwidth)
        self.name, self.loops, self.design = "marked", self.inner.loops, self.inner.design
        self.ticks = 0

    def reset(self):
        self.inner.reset()

    def update(self, ref, meas):
        self.ticks += 1
        if self.ticks == 1000:
            pathlib.Path(os.environ["MARK"]).touch()
        return self.inner.update(ref, meas)


class Sleeper(Marked):
    '''Sleeps an hour at tick 1000, right after touching $MARK.'''

    def update(self, ref, meas):
        forces = super().update(ref, meas)
        if self.ticks == 1000:
            time.sleep(3600)
        return forces


class Spinner(Marked):
    '''Loops for ever at tick 1000, swallowing every Exception.'''

    def update(self, ref, meas):
        forces = super().update(ref, meas)
        while self.ticks == 1000:
            try:
                sum(range(1000))
            except Exception:
                pass
        return forces
"""


def _long_scenario(tmp: pathlib.Path) -> pathlib.Path:
    path = tmp / "long.toml"
    path.write_text('name = "long"\nkind = "point_to_point"\nstart = [-0.2, 0.0]\n'
                    "end = [0.2, 0.0]\nv_max = 0.05\na_max = 1.0\njerk_time = 0.0\n"
                    "settle_window = 1e-6\ndwell = 30.0\n")
    return path


def _controllers(tmp: pathlib.Path) -> pathlib.Path:
    path = tmp / "mine.py"
    path.write_text(textwrap.dedent(_CONTROLLERS))
    return path


def _start(args: list[str], cwd: pathlib.Path) -> subprocess.Popen[str]:
    env = {**os.environ, "MUJOCO_GL": "disable", "MARK": str(cwd / "mark")}
    return subprocess.Popen([sys.executable, "-c", _CODE, *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(process: subprocess.Popen[str], signum: int, stderr: str = ""
            ) -> subprocess.CompletedProcess[str]:
    process.send_signal(signum)
    out, err = process.communicate(timeout=_HANG_S)
    return subprocess.CompletedProcess(process.args, process.returncode, out, stderr + err)


def _when_file(process: subprocess.Popen[str], path: pathlib.Path) -> None:
    """Returns once ``path`` exists (the process made it); fails if the process ends first."""
    deadline = time.monotonic() + _HANG_S
    while not path.exists():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the event never came"
        time.sleep(0.05)  # polling for the event, not a delay the test depends on


def _when_line(process: subprocess.Popen[str], needle: str) -> str:
    """Reads stderr until a line holding ``needle``; returns what was read."""
    assert process.stderr is not None
    seen = ""
    for line in process.stderr:
        seen += line
        if needle in line:
            return seen
    raise AssertionError(f"the process ended before {needle!r}: {seen}")


def _one_line(done: subprocess.CompletedProcess[str], code: int, signum: int) -> None:
    assert done.returncode == code, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert signal.Signals(signum).name in done.stderr


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_and_keeps_its_data(tmp_path: pathlib.Path, signum: int,
                                                   code: int) -> None:
    json_path, rrd = tmp_path / "run.json", tmp_path / "run.rrd"
    process = _start(["run", str(_long_scenario(tmp_path)), "--controller",
                      f"{_controllers(tmp_path)}:Marked", "--json", str(json_path),
                      "--rrd", str(rrd), "--series", str(tmp_path / "run.csv")], tmp_path)
    _when_file(process, tmp_path / "mark")
    done = _finish(process, signum)
    _one_line(done, code, signum)
    payload = json.loads(json_path.read_text())
    assert payload["fault"]["name"] == "interrupted"
    assert 0.0 < payload["fault"]["time"] < 30.0  # stopped mid-run, with the data before
    assert payload["metrics"]["duration_s"] > 0.0
    assert (tmp_path / "run.csv").stat().st_size > 1000
    if RERUN is not None:
        verify = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True,
                                text=True, env={**os.environ, "CI": "true"})
        assert verify.returncode == 0, verify.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "long.toml", "mark", "mine.py", "run.csv", "run.json", "run.rrd"]  # no temporaries


@pytest.mark.parametrize(("name", "signum", "code"), [("Sleeper", signal.SIGTERM, 143),
                                                      ("Spinner", signal.SIGINT, 130)])
def test_a_signal_stops_a_controller_that_never_returns(tmp_path: pathlib.Path, name: str,
                                                        signum: int, code: int) -> None:
    """The deadline after the signal raises into the tick: the run's data is kept."""
    json_path = tmp_path / "run.json"
    process = _start(["run", str(_long_scenario(tmp_path)), "--controller",
                      f"{_controllers(tmp_path)}:{name}", "--tick-timeout", "3600",
                      "--json", str(json_path)], tmp_path)
    _when_file(process, tmp_path / "mark")
    done = _finish(process, signum)
    _one_line(done, code, signum)
    payload = json.loads(json_path.read_text())
    assert payload["fault"]["name"] == "interrupted"
    assert payload["fault"]["time"] == pytest.approx(0.0999, abs=2e-4)  # tick 1000


def test_a_signal_stops_a_controller_that_hangs_at_import(tmp_path: pathlib.Path) -> None:
    slow = tmp_path / "slow.py"
    slow.write_text("import os, pathlib, time\npathlib.Path(os.environ['MARK']).touch()\n"
                    "time.sleep(3600)\n")
    process = _start(["run", "p2p-sync", "--controller", f"{slow}:Nothing"], tmp_path)
    _when_file(process, tmp_path / "mark")
    _one_line(_finish(process, signal.SIGINT), 130, signal.SIGINT)


def test_identify_keeps_the_experiments_finished_before_the_signal(
        tmp_path: pathlib.Path) -> None:
    json_path = tmp_path / "id.json"
    process = _start(["identify", "--json", str(json_path)], tmp_path)
    before = _when_line(process, "identification: 2/7 experiments done")
    done = _finish(process, signal.SIGINT, before)
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    payload = json.loads(json_path.read_text())
    assert payload["interrupted"] is True and payload["fault"]["name"] == "interrupted"
    assert 2 <= len(payload["experiments"]) < 7
    assert payload["estimates"]  # what the finished experiments found


def test_paper_keeps_the_runs_finished_before_the_signal(tmp_path: pathlib.Path) -> None:
    json_path = tmp_path / "paper.json"
    process = _start(["paper", "--no-frf", "--json", str(json_path)], tmp_path)
    before = _when_line(process, "experiments: 6/24 runs done")
    done = _finish(process, signal.SIGTERM, before)
    assert done.returncode == 143, done.stderr
    assert "Traceback" not in done.stderr
    payload = json.loads(json_path.read_text())
    assert payload["interrupted"] is True
    finished = payload["runs"]["p2p-sync"]
    assert len(finished) >= 6 and finished["independent"]["peak_tracking_error_m"] < 1e-3
