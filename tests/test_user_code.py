"""A user's controller is contained: whatever it raises, returns or blocks on is the named
fault of its own run (exit 3), never the end of the command or of the others' results."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

from gantry_twin.cli import main
from gantry_twin.models import TABLE_I, save_parameters

_USER = """
import sys, time


class Zero:
    def __init__(self, params, dt, force_limits, bandwidth):
        self.ticks = 0

    def reset(self):
        pass

    def update(self, ref, meas):
        self.ticks += 1
        if self.ticks > 100:
            self.act()
        return 0.0, 0.0, 0.0

    def act(self):
        pass


class Exits(Zero):
    def act(self):
        sys.exit(0)


class Interrupts(Zero):
    def act(self):
        raise KeyboardInterrupt


class Divides(Zero):
    def act(self):
        1 / 0


class NaN(Zero):
    def update(self, ref, meas):
        return float("nan"), 0.0, 0.0


class BadReset(Zero):
    def reset(self):
        raise ValueError("bad reset")


class BadInit(Zero):
    def __init__(self, params, dt, force_limits, bandwidth):
        raise SystemExit(4)


class Sleeps(Zero):
    def act(self):
        time.sleep(3600)


class Spins(Zero):
    def act(self):
        while True:
            try:
                time.sleep(0.01)
            except Exception:
                pass
"""
_CODE = "import sys; from gantry_twin.cli import main; sys.exit(main(sys.argv[1:]))"


@pytest.fixture
def user_file(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "mine.py"
    path.write_text(textwrap.dedent(_USER))
    return path


def _fault_line(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.mark.parametrize(("name", "time_s", "what"), [
    ("Exits", 0.01, "update() raised SystemExit: 0"),
    ("Interrupts", 0.01, "update() raised KeyboardInterrupt"),
    ("Divides", 0.01, "update() raised ZeroDivisionError"),
    ("BadReset", 0.0, "reset() raised ValueError: bad reset"),
    ("BadInit", 0.0, "raised SystemExit: 4"),
])
def test_whatever_the_controller_raises_is_its_runs_fault(
        user_file: pathlib.Path, tmp_path: pathlib.Path, name: str, time_s: float, what: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.json"
    spec = f"{user_file}:{name}"
    assert main(["run", "p2p-sync", "--controller", spec, "--json", str(out)]) == 3
    fault = json.loads(out.read_text())["fault"]
    assert fault["name"] == "controller_error"
    assert fault["time"] == pytest.approx(time_s, abs=2e-4)
    assert spec in fault["reason"] and what in fault["reason"]
    _fault_line(capsys.readouterr().err, "controller_error", spec, str(user_file.resolve()))


def test_compare_keeps_the_healthy_controllers_and_their_crossovers(
        user_file: pathlib.Path, tmp_path: pathlib.Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """NaN forces fail the crossover prediction and the run; independent is measured."""
    out = tmp_path / "compare.json"
    spec = f"{user_file}:NaN"
    assert main(["compare", "p2p-sync", "--controllers", f"independent,{spec}",
                 "--json", str(out)]) == 3
    payload = json.loads(out.read_text())
    assert payload["faults"][spec]["name"] == "bad_controller_output"
    assert "independent" not in payload["faults"]
    assert payload["controllers"]["independent"]["peak_tracking_error_m"] < 1e-3
    crossovers = payload["crossovers"]
    assert crossovers["independent"]["X"] == pytest.approx(40.0, rel=0.05)
    assert crossovers[spec]["X"] is None and "bad_controller_output" in crossovers[spec]["fault"]
    _fault_line(capsys.readouterr().err, "bad_controller_output", "NaN")


def test_frf_writes_the_others_results(user_file: pathlib.Path, tmp_path: pathlib.Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "frf.json", tmp_path / "frf.png"
    spec = f"{user_file}:Divides"
    assert main(["frf", "--controllers", f"{spec},independent", "--json", str(out),
                 "--png", str(png)]) == 3
    payload = json.loads(out.read_text())
    assert [r["controller"] for r in payload["results"]] == ["independent"]
    assert payload["failed"][spec]["name"] == "controller_error"
    assert "ZeroDivisionError" in payload["failed"][spec]["reason"]
    assert png.stat().st_size > 10_000
    _fault_line(capsys.readouterr().err, spec, "ZeroDivisionError")


def _subprocess(*args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MUJOCO_GL": "disable"}
    return subprocess.run([sys.executable, "-c", _CODE, *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.mark.parametrize("name", ["Sleeps", "Spins"])
def test_a_tick_over_the_limit_is_the_fault_controller_timeout(
        user_file: pathlib.Path, tmp_path: pathlib.Path, name: str) -> None:
    """A subprocess: the watchdog needs the main thread, and a failure must not hang."""
    out = tmp_path / "run.json"
    done = _subprocess("run", "p2p-sync", "--controller", f"{user_file}:{name}",
                       "--tick-timeout", "0.5", "--json", str(out), cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    fault = json.loads(out.read_text())["fault"]
    assert fault["name"] == "controller_timeout"
    assert "took more than 0.5 s" in fault["reason"]
    assert fault["time"] == pytest.approx(0.01, abs=2e-4)
    _fault_line(done.stderr, "controller_timeout")


def test_a_controller_that_hangs_offline_times_out_in_compare_s_crossovers(
        user_file: pathlib.Path, tmp_path: pathlib.Path) -> None:
    """The run faults on the limit; the crossover prediction calls it again, offline."""
    out = tmp_path / "compare.json"
    spec = f"{user_file}:Sleeps"
    done = _subprocess("compare", "p2p-sync", "--controllers", f"independent,{spec}",
                       "--tick-timeout", "0.5", "--json", str(out), cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    payload = json.loads(out.read_text())
    assert payload["faults"][spec]["name"] == "controller_timeout"
    assert "controller_timeout" in payload["crossovers"][spec]["fault"]
    assert payload["crossovers"]["independent"]["X"] is not None


def test_the_tick_limit_is_an_option_checked_like_the_others(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "p2p-sync", "--tick-timeout", "0"]) == 2
    _fault_line(capsys.readouterr().err, "--tick-timeout")


def test_a_matched_design_that_fails_names_the_file_and_key(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "believed.toml"
    save_parameters(dataclasses.replace(TABLE_I, c_b1=9000.0), path)
    assert main(["run", "p2p-sync", "--controller", "decoupled", "--model-params",
                 str(path)]) == 2
    _fault_line(capsys.readouterr().err, "--model-params", str(path), "matched design",
                "c_b1")


def test_an_identification_run_that_faults_is_one_line_and_exit_3(
        tmp_path: pathlib.Path) -> None:
    """Guide damping 5000 times Table I's saturates the motors in the first experiment."""
    path = tmp_path / "machine.toml"
    save_parameters(dataclasses.replace(TABLE_I, c_g1=1e5, c_g2=1e5), path)
    done = _subprocess("identify", "--params", str(path), cwd=tmp_path)
    assert done.returncode == 3, done.stderr
    _fault_line(done.stderr, "identification stopped", "saturated")
