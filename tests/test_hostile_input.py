"""Hostile input: every case ends with exit code 2 and one line, in bounded time and memory.

Each case runs the real command in a subprocess limited to 4 GiB of address space, as an
adversarial tester ran them; the 60 s timeout only turns a hang into a failure (a
refusal takes a few seconds, even on a loaded machine).
"""

from __future__ import annotations

import os
import pathlib
import resource
import subprocess
import sys

import pytest

from gantry_twin.models import TABLE_I, save_parameters

GIB = 1 << 30


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (4 * GIB, 4 * GIB))


def _run(*args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess[str]:
    code = "import sys; from gantry_twin.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "MUJOCO_GL": "disable"}
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=60, preexec_fn=_limit, cwd=cwd, env=env)


def _refused(done: subprocess.CompletedProcess[str], *words: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr[-2000:]
    for word in words:
        assert word in done.stderr, (word, done.stderr)


def _params(tmp: pathlib.Path, **changes: object) -> pathlib.Path:
    path = tmp / "machine.toml"
    save_parameters(TABLE_I, path)
    text = path.read_text()
    for key, value in changes.items():
        lines = [f"{key} = {value}" if line.split("=")[0].strip() == key else line
                 for line in text.splitlines()]
        text = "\n".join(lines) + "\n"
    path.write_text(text)
    return path


def _scenario(tmp: pathlib.Path, **changes: object) -> pathlib.Path:
    values = {"name": '"hostile"', "kind": '"point_to_point"', "start": "[-0.2, 0.0]",
              "end": "[0.2, 0.0]", "v_max": 2.0, "a_max": 20.0, "jerk_time": 0.0,
              "settle_window": 1e-6, "dwell": 0.1, **changes}
    path = tmp / "scenario.toml"
    path.write_text("".join(f"{key} = {value}\n" for key, value in values.items()))
    return path


@pytest.mark.parametrize("option", ["--params", "--model-params", "--realism"])
def test_devices_and_pipes_are_refused_before_they_are_opened(tmp_path: pathlib.Path,
                                                              option: str) -> None:
    _refused(_run("run", "p2p-sync", option, "/dev/zero", cwd=tmp_path), "/dev/zero",
             "not a regular file")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    _refused(_run("run", "p2p-sync", option, str(fifo), cwd=tmp_path), "pipe.toml",
             "not a regular file")


def test_a_fifo_scenario_does_not_hang(tmp_path: pathlib.Path) -> None:
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    _refused(_run("run", str(fifo), cwd=tmp_path), "not a regular file")


def test_a_50_mb_parameter_file_is_refused_by_its_size(tmp_path: pathlib.Path) -> None:
    big = tmp_path / "big.toml"
    with big.open("w") as file:
        file.write("# " + "x" * 100 + "\n")
        file.seek(50_000_000)
        file.write("\n")
    _refused(_run("run", "p2p-sync", "--params", str(big), cwd=tmp_path), "big.toml",
             "larger than")


@pytest.mark.parametrize("option", ["--params", "--realism"])
def test_a_50000_deep_array_is_refused(tmp_path: pathlib.Path, option: str) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("m_b = " + "[" * 50_000 + "]" * 50_000 + "\n")
    _refused(_run("run", "p2p-sync", option, str(deep), cwd=tmp_path), "deep.toml",
             "nested too deeply")


def test_a_400_digit_integer_is_refused_naming_the_key(tmp_path: pathlib.Path) -> None:
    path = _params(tmp_path, m_b="1" + "0" * 400)
    _refused(_run("run", "p2p-sync", "--params", str(path), cwd=tmp_path), "machine.toml",
             "'m_b'", "401 digits")


@pytest.mark.parametrize(("changes", "words"), [
    ({"L_b": 1e-6}, ("'L_b'", "0.05 .. 10")),
    ({"d": 10.0}, ("'d'", "off the cross-arm")),
    ({"J_h": 1e6}, ("'J_h'", "inertia")),
    ({"m_b": 5e-324}, ("'m_b'", "outside")),
])
def test_parameter_sets_that_are_no_machine_are_refused(tmp_path: pathlib.Path,
                                                        changes: dict[str, float],
                                                        words: tuple[str, ...]) -> None:
    path = _params(tmp_path, **changes)
    _refused(_run("run", "p2p-sync", "--params", str(path), cwd=tmp_path), "machine.toml",
             *words)


@pytest.mark.parametrize(("changes", "words"), [
    ({"dwell": 3600.0}, ("lasts up to", "--max-duration")),
    ({"v_max": 1e-9}, ("'v_max'", "below")),
    ({"v_max": 5e-324}, ("'v_max'", "below")),
    ({"a_max": 1e300, "override_limits": "true"}, ("'a_max'", "even with override_limits")),
])
def test_scenarios_that_would_not_fit_in_memory_are_refused_first(
        tmp_path: pathlib.Path, changes: dict[str, object], words: tuple[str, ...]) -> None:
    _refused(_run("run", str(_scenario(tmp_path, **changes)), cwd=tmp_path), *words)


def test_a_ballbar_radius_of_5e_324_is_refused(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "ballbar.toml"
    path.write_text('name = "tiny"\nkind = "ballbar"\ncenter = [0.0, 0.0]\nradius = 5e-324\n'
                    "v_max = 1.0\na_max = 10.0\nsettle_window = 1e-6\ndwell = 0.1\n")
    done = _run("run", str(path), cwd=tmp_path)
    _refused(done, "'radius'", "below 1 mm")
    assert "RuntimeWarning" not in done.stderr


@pytest.mark.parametrize(("args", "words"), [
    (("--control-rate", "1e9"), ("--control-rate", "whole number")),
    (("--control-rate", "1e-300"), ("--control-rate", "whole number")),
    (("--following-time", "1e308"), ("--following-time", "longer than")),
    (("--realism", ""), ("--realism",)),
    (("--inject", "nan-force@1e9"), ("--inject", "after the scenario's end")),
    (("--max-duration", "0.01"), ("lasts up to",)),
])
def test_options_are_checked_before_anything_runs(tmp_path: pathlib.Path,
                                                  args: tuple[str, ...],
                                                  words: tuple[str, ...]) -> None:
    _refused(_run("run", "p2p-sync", *args, cwd=tmp_path), *words)


def test_two_outputs_on_one_file_are_refused(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "x"
    _refused(_run("run", "p2p-sync", "--json", str(out), "--rrd", str(out), cwd=tmp_path),
             "--rrd", "same file as --json")
    assert not out.exists()


def test_an_output_named_like_an_option_never_reaches_the_viewer(tmp_path: pathlib.Path) -> None:
    _refused(_run("run", "p2p-sync", "--rrd=--serve-grpc", "--spawn", cwd=tmp_path),
             "--serve-grpc", "starting with '-'")
    assert not list(tmp_path.iterdir())
