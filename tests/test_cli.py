"""The gantry-twin command line: outputs, JSON schema, exit codes, one-line errors."""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
import sys

import mujoco
import pytest
from conftest import other_machine

from gantry_twin.cli import main
from gantry_twin.models import TABLE_I, save_parameters

REQUIRED_METRICS = ("peak_tracking_error_m", "peak_sync_error_m", "peak_y_error_m",
                    "peak_force_N")


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int, *needles: str) -> None:
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    for needle in needles:
        assert needle in lines[0]


def test_scenarios_lists_built_ins(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "p2p-sync" in out and "Fig. 5" in out


@pytest.mark.parametrize("machine", ["table1", "other"])
def test_run_writes_the_json_schema(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str],
                                    machine: str) -> None:
    params = TABLE_I if machine == "table1" else other_machine()
    save_parameters(params, tmp_path / "p.toml")
    out = tmp_path / "out.json"
    code = main(["run", "p2p-sync", "--params", str(tmp_path / "p.toml"), "--json", str(out)])
    assert code == 0
    payload = json.loads(out.read_text())
    assert set(payload) == {"scenario", "controller", "params", "realism", "seed", "metrics"}
    assert payload["realism"] == {} and payload["seed"] is None
    assert payload["metrics"]["saturated_s"] == 0.0
    assert payload["scenario"] == "p2p-sync"
    assert payload["controller"] == "independent"
    assert payload["params"] == params.as_dict()
    for key in REQUIRED_METRICS:
        assert payload["metrics"][key] > 0.0
    assert "peak tracking error (µm)" in capsys.readouterr().out  # engineering units


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "nope"], ["unknown scenario 'nope'"]),
        (["run", "p2p-sync", "--controller", "magic"], ["--controller", "magic"]),
        (["run", "p2p-sync", "--control-rate", "-5"], ["--control-rate"]),
        (["run", "p2p-sync", "--control-rate", "3000"], ["control rate"]),
        (["run", "p2p-sync", "--params", "/no/such.toml"], ["/no/such.toml", "cannot read"]),
        (["model"], ["--xml"]),
        (["bench", "--repeats", "zero"], ["--repeats"]),
        (["frobnicate"], ["frobnicate"]),
        ([], ["command"]),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], args: list[str],
                                         needles: list[str]) -> None:
    _one_line_error(capsys, main(args), *needles)


@pytest.mark.parametrize(
    ("content", "needles"),
    [
        ("m_b = 1.0\n", ["missing parameter"]),
        ("\n".join(f"{k} = {v}" for k, v in TABLE_I.as_dict().items()) + "\nm_x = 1\n",
         ["unknown parameter 'm_x'"]),
        ("\n".join(f"{k} = {v}" for k, v in TABLE_I.replace(c_g1=0).as_dict().items())
         .replace("c_g1 = 0.0", "c_g1 = -3.0"), ["'c_g1'", "-3.0"]),
        ("\n".join(f"{k} = {v}" for k, v in TABLE_I.as_dict().items())
         .replace("m_b = 22.8", "m_b = [1, 2]"), ["'m_b' must be a number"]),
        ("m_b = = 1\n", ["invalid TOML"]),
    ],
)
def test_invalid_params_file_exits_2(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str],
                                     content: str, needles: list[str]) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(content)
    for command in (["run", "p2p-sync", "--params", str(path)],
                    ["model", "--params", str(path), "--xml", str(tmp_path / "o.xml")]):
        _one_line_error(capsys, main(command), str(path), *needles)


def test_params_directory_exits_2(tmp_path: pathlib.Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    _one_line_error(capsys, main(["run", "p2p-sync", "--params", str(tmp_path)]),
                    "is a directory")


def test_model_writes_a_loadable_mjcf(tmp_path: pathlib.Path) -> None:
    save_parameters(other_machine(), tmp_path / "p.toml")
    out = tmp_path / "gantry.xml"
    assert main(["model", "--params", str(tmp_path / "p.toml"), "--xml", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.body("payload").mass[0] == other_machine().m_h


def test_model_to_unwritable_path_exits_2(tmp_path: pathlib.Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("")
    _one_line_error(capsys, main(["model", "--xml", str(tmp_path / "file" / "x.xml")]),
                    "not a folder")


def test_bench_reports_the_ratio(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--repeats", "1", "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert payload["ratio"] == pytest.approx(
        payload["closed_loop_step_us"] / payload["bare_step_us"])
    # A ratio of timings is the machine's load, not the code's: only its form is checked.
    assert payload["ratio"] > 0.0 and payload["steps"] > 5000
    assert payload["recording_overhead"] == pytest.approx(
        payload["recording_s"] / payload["headless_run_s"])
    assert payload["ideal_friction_cost"] == pytest.approx(
        payload["closed_loop_step_us"] / payload["soft_friction_closed_loop_step_us"])


def test_compare_prints_gains_and_writes_the_schema(tmp_path: pathlib.Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp.json"
    assert main(["compare", "p2p-sync", "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert set(payload) == {"scenario", "realism", "seed", "baseline", "controllers",
                            "reduction", "crossovers"}
    assert list(payload["controllers"]) == ["independent", "decoupled"]
    crossovers = payload["crossovers"]  # measured: the loops are matched channel by channel
    for channel in ("X", "yaw", "Y"):
        assert crossovers["decoupled"][channel] == pytest.approx(
            crossovers["independent"][channel], rel=0.1)
    assert payload["baseline"] == "independent" and list(payload["reduction"]) == ["decoupled"]
    ind, dec = payload["controllers"]["independent"], payload["controllers"]["decoupled"]
    assert payload["reduction"]["decoupled"]["peak_force_N"] == pytest.approx(
        1.0 - dec["peak_force_N"] / ind["peak_force_N"])
    text = capsys.readouterr().out
    assert "decoupled eta2 loop: kp" in text and "rule: crossover 40 Hz" in text


def test_compare_with_other_model_params_and_baseline(tmp_path: pathlib.Path) -> None:
    believed = TABLE_I.replace(m_h=TABLE_I.m_h * 1.1, d=0.09)
    save_parameters(believed, tmp_path / "model.toml")
    out = tmp_path / "cmp.json"
    assert main(["compare", "p2p-diagonal", "--model-params", str(tmp_path / "model.toml"),
                 "--baseline", "independent-pid", "--json", str(out)]) == 0
    assert set(json.loads(out.read_text())["controllers"]) == {"independent-pid", "decoupled"}


def test_gains_lists_every_controller(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["gains"]) == 0
    out = capsys.readouterr().out
    for name in ("independent:", "independent-pid:", "decoupled:", "X1 loop", "eta1 loop"):
        assert name in out


def test_console_script_is_installed() -> None:
    script = shutil.which("gantry-twin", path=str(pathlib.Path(sys.executable).parent))
    assert script is not None
    done = subprocess.run([script, "scenarios"], capture_output=True, text=True, check=False)
    assert done.returncode == 0 and "p2p-sync" in done.stdout
    bad = subprocess.run([script, "run", "nope"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
