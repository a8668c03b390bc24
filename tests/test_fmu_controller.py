"""A controller FMU in the twin (``--controller FILE.fmu``): the same run as the built-in
PID through FMI, and every bad FMU a named line (exit 2) or a named fault (exit 3)."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from gantry_twin.cli import main
from gantry_twin.twin.fmu_export import build_pid_fmu
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pathlib.Path]:
    folder = tmp_path_factory.mktemp("fmus")
    limits = GantryTwin().force_limits
    renamed = {"x1": "Pos_Axis1", "F2": "Force_Axis2"}
    (folder / "map.toml").write_text(
        "".join(f'{own} = "{name}"\n' for own, name in renamed.items()))
    (folder / "not.fmu").write_text("not a zip\n")
    return {
        "pid": build_pid_fmu(folder, "pid", limits=limits),
        "renamed": build_pid_fmu(folder, "renamed", limits=limits, renamed=renamed),
        "no_fy": build_pid_fmu(folder, "no_fy", limits=limits, outputs=("F1", "F2")),
        "causality": build_pid_fmu(folder, "causality", limits=limits,
                                   causality={"x2": "output"}),
        "fails": build_pid_fmu(folder, "fails", limits=limits, fail_at=0.05),
        "map": folder / "map.toml", "not": folder / "not.fmu"}


@pytest.mark.parametrize("scenario", ["p2p-sync", "ballbar"])
def test_a_pid_fmu_is_the_built_in_pid(fmus: dict[str, pathlib.Path], scenario: str) -> None:
    built_in = run_scenario(get_scenario(scenario), "independent-pid")
    through_fmi = run_scenario(get_scenario(scenario), str(fmus["pid"]))
    assert through_fmi.recording.fault is None
    for name in ("position", "velocity", "force", "yaw"):
        np.testing.assert_allclose(getattr(through_fmi.recording, name),
                                   getattr(built_in.recording, name), rtol=0, atol=1e-9)
    for key, value in built_in.metrics.items():
        if isinstance(value, float):
            assert through_fmi.metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_a_map_names_the_fmus_own_variables(fmus: dict[str, pathlib.Path]) -> None:
    built_in = run_scenario(get_scenario("p2p-sync"), "independent-pid")
    mapped = run_scenario(get_scenario("p2p-sync"), f"{fmus['renamed']}:{fmus['map']}")
    np.testing.assert_allclose(mapped.recording.position, built_in.recording.position, atol=1e-9)
    with pytest.raises(ValueError, match="no input 'x1'"):
        run_scenario(get_scenario("p2p-sync"), str(fmus["renamed"]))


@pytest.mark.parametrize(("fmu", "words"), [
    ("no_fy", "the FMU has no output 'Fy'"),
    ("causality", "the FMU's 'x2' is a Real output, not a Real input"),
    ("not", "is not an FMU"),
])
def test_a_bad_fmu_is_one_line_and_exit_2(fmus: dict[str, pathlib.Path], fmu: str, words: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "p2p-sync", "--controller", str(fmus[fmu])]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "Traceback" not in err
    assert len(err.splitlines()) == 1, err


def test_an_fmu_missing_on_disk_is_named(capsys: pytest.CaptureFixture[str],
                                         tmp_path: pathlib.Path) -> None:
    assert main(["run", "p2p-sync", "--controller", str(tmp_path / "absent.fmu")]) == 2
    assert "no file" in capsys.readouterr().err


def test_an_error_status_mid_run_is_a_named_fault(fmus: dict[str, pathlib.Path],
                                                  tmp_path: pathlib.Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.json"
    assert main(["run", "p2p-sync", "--controller", str(fmus["fails"]),
                 "--json", str(out)]) == 3
    fault = json.loads(out.read_text())["fault"]
    assert fault["name"] == "controller_error"
    assert "doStep failed at t = 0.0500 s" in fault["reason"]
    assert fault["time"] == pytest.approx(0.05, abs=2e-4)
    recorded = json.loads(out.read_text())
    assert "Traceback" not in capsys.readouterr().err
    assert recorded["fault"]["name"] == "controller_error"


def test_a_run_after_a_run_starts_the_fmu_afresh(fmus: dict[str, pathlib.Path]) -> None:
    from gantry_twin.controllers import make_controller

    twin = GantryTwin()
    law = make_controller(str(fmus["pid"]), twin.params, 1e-4, twin.force_limits)
    first = run_scenario(get_scenario("p2p-sync"), law).recording.force
    again = run_scenario(get_scenario("p2p-sync"), law).recording.force
    np.testing.assert_array_equal(first, again)


def test_fmu_map_on_the_command_line_names_the_fmus_variables(
        fmus: dict[str, pathlib.Path], tmp_path: pathlib.Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    built_in, mapped = tmp_path / "built_in.json", tmp_path / "mapped.json"
    assert main(["run", "p2p-sync", "--controller", "independent-pid",
                 "--json", str(built_in)]) == 0
    assert main(["run", "p2p-sync", "--controller", str(fmus["renamed"]),
                 "--fmu-map", str(fmus["map"]), "--json", str(mapped)]) == 0
    expected = json.loads(built_in.read_text())["metrics"]
    for key, value in json.loads(mapped.read_text())["metrics"].items():
        if isinstance(value, float):
            assert value == pytest.approx(expected[key], rel=1e-9, abs=1e-12), key
    capsys.readouterr()
    assert main(["run", "p2p-sync", "--controller", str(fmus["renamed"])]) == 2
    assert "no input 'x1'" in capsys.readouterr().err


def test_a_run_after_a_faulted_run_starts_a_new_instance(fmus: dict[str, pathlib.Path]) -> None:
    from gantry_twin.controllers import make_controller

    twin = GantryTwin()
    law = make_controller(str(fmus["fails"]), twin.params, 1e-4, twin.force_limits)
    for _ in range(2):
        fault = run_scenario(get_scenario("p2p-sync"), law).recording.fault
        assert fault is not None and fault.name == "controller_error"
        assert fault.time == pytest.approx(0.05, abs=2e-4)


def test_a_spec_is_split_at_its_last_fmu() -> None:
    from gantry_twin.controllers.fmu import is_fmu_spec, split_fmu_spec

    assert split_fmu_spec("runs.fmu:old/ctrl.fmu") == ("runs.fmu:old/ctrl.fmu", None)
    assert split_fmu_spec("a.fmu.d/c.fmu:m.toml") == ("a.fmu.d/c.fmu", "m.toml")
    assert not is_fmu_spec("mylab.fmu:make")  # a module's NAME, not an FMU's map
