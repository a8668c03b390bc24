"""SIGINT and SIGTERM end a run like a fault named ``interrupted``: outputs written, one line."""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest

RERUN = shutil.which("rerun", path=str(pathlib.Path(sys.executable).parent))
_CODE = "import sys; from gantry_twin.twin.app.cli import main; sys.exit(main(sys.argv[1:]))"


def _long_scenario(tmp: pathlib.Path) -> pathlib.Path:
    path = tmp / "long.toml"
    path.write_text('name = "long"\nkind = "point_to_point"\nstart = [-0.2, 0.0]\n'
                    "end = [0.2, 0.0]\nv_max = 0.05\na_max = 1.0\njerk_time = 0.0\n"
                    "settle_window = 1e-6\ndwell = 30.0\n")
    return path


def _interrupt(args: list[str], signum: int, cwd: pathlib.Path, after: float
               ) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MUJOCO_GL": "disable"}
    process = subprocess.Popen([sys.executable, "-c", _CODE, *args], cwd=cwd, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    process.send_signal(signum)
    out, err = process.communicate(timeout=30)
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_and_keeps_its_data(tmp_path: pathlib.Path, signum: int,
                                                   code: int) -> None:
    json_path, rrd = tmp_path / "run.json", tmp_path / "run.rrd"
    done = _interrupt(["run", str(_long_scenario(tmp_path)), "--json", str(json_path),
                       "--rrd", str(rrd), "--series", str(tmp_path / "run.csv")], signum,
                      tmp_path, after=4.0)
    assert done.returncode == code, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert signal.Signals(signum).name in done.stderr
    payload = json.loads(json_path.read_text())
    assert payload["fault"]["name"] == "interrupted"
    assert 0.0 < payload["fault"]["time"] < 30.0  # stopped mid-run, with the data before
    assert payload["metrics"]["duration_s"] > 0.0
    assert (tmp_path / "run.csv").stat().st_size > 1000
    if RERUN is not None:
        verify = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True,
                                text=True, env={**os.environ, "CI": "true"})
        assert verify.returncode == 0, verify.stderr


def test_identify_keeps_the_experiments_finished_before_the_signal(
        tmp_path: pathlib.Path) -> None:
    json_path = tmp_path / "id.json"
    done = _interrupt(["identify", "--json", str(json_path)], signal.SIGINT, tmp_path,
                      after=6.0)
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr
    payload = json.loads(json_path.read_text())
    assert payload["interrupted"] is True and payload["fault"]["name"] == "interrupted"
    assert 1 <= len(payload["experiments"]) < 7
    assert payload["estimates"]  # what the finished experiments found
