"""The twin as an FMU (``gantry-twin fmu``): FMPy's validation finds nothing; driven by a
run's forces it gives that run's encoders; under FMPy as master with a PID written here it
closes the loop as the twin's own independent-pid does; its parameters change the machine;
a bad step, a fault and bad options are named."""

from __future__ import annotations

import json
import pathlib
import xml.etree.ElementTree as ET
import zipfile
from typing import Any

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from gantry_twin.cli import main
from gantry_twin.controllers import make_controller
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import EXACT, parse_realism
from gantry_twin.twin.fmu_export import export_fmu
from gantry_twin.twin.fmu_plant import FAULT_CODES
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

DT = 1e-4
ENCODERS = ("x1", "x2", "y", "vx1", "vx2", "vy")
START = (-0.2, 0.2)  # p2p-sync's


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pathlib.Path]:
    folder = tmp_path_factory.mktemp("twin_fmus")
    return {"exact": export_fmu(folder / "exact.fmu", start=START),
            "paper": export_fmu(folder / "paper.fmu", realism="paper", seed=1, start=START)}


def _machine(name: str) -> tuple[Any, int | None]:
    return (EXACT, None) if name == "exact" else (parse_realism("paper"), 1)


def _encoders(recording: Any) -> np.ndarray:
    return np.column_stack([recording.position, recording.velocity])


def test_fmpy_validates_the_fmu_and_it_states_units_and_faults(
        fmus: dict[str, pathlib.Path]) -> None:
    assert validate_fmu(str(fmus["paper"])) == []
    with zipfile.ZipFile(fmus["paper"]) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    variables = root.find("ModelVariables")
    names = [v.get("name") for v in variables]
    initial = root.find("ModelStructure/InitialUnknowns")
    outputs = root.find("ModelStructure/Outputs")
    assert [u.get("index") for u in initial] == [u.get("index") for u in outputs]
    assert [names[int(u.get("index")) - 1] for u in outputs] == [*ENCODERS, "yaw", "fault"]
    units = {v.get("name"): v.find("Real").get("unit") for v in variables
             if v.find("Real") is not None}
    assert units["m_h"] == "kg" and units["F1"] == "N" and units["vx1"] == "m/s"
    fault = variables[names.index("fault")].get("description")
    assert "0 none" in fault and f"{FAULT_CODES.index('desync_limit')} desync_limit" in fault
    assert "gantry-twin" in root.get("description") and "Python" in root.get("description")


def _forces_input(forces: np.ndarray) -> np.ndarray:
    """The forces at the master's communication points k * DT (FMPy's own time grid)."""
    signals = np.zeros(len(forces), dtype=[("time", float), ("F1", float), ("F2", float),
                                           ("Fy", float)])
    signals["time"] = np.arange(len(forces)) * DT
    signals["F1"], signals["F2"], signals["Fy"] = forces.T
    return signals


@pytest.mark.parametrize("machine", ["exact", "paper"])
def test_driven_by_a_runs_forces_the_fmu_gives_its_encoders(
        fmus: dict[str, pathlib.Path], machine: str) -> None:
    realism, seed = _machine(machine)
    run = run_scenario(get_scenario("p2p-sync"), "independent", realism=realism, seed=seed)
    recording = run.recording
    n = len(recording.time)
    result = simulate_fmu(str(fmus[machine]), start_time=0.0, stop_time=(n - 1) * DT,
                          step_size=DT, output_interval=DT, input=_forces_input(recording.force),
                          output=[*ENCODERS, "fault"])
    assert len(result) == n and not result["fault"].any()
    got = np.column_stack([result[name] for name in ENCODERS])
    np.testing.assert_allclose(got, _encoders(recording), rtol=0, atol=1e-9)


def _slave(path: pathlib.Path, stop: float, start_values: dict[str, float] | None = None
           ) -> tuple[FMU2Slave, dict[str, int]]:
    description = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=description.coSimulation.modelIdentifier,
                    instanceName="gantry")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=stop)
    fmu.enterInitializationMode()
    for name, value in (start_values or {}).items():
        fmu.setReal([refs[name]], [value])
    fmu.exitInitializationMode()
    return fmu, refs


def _master_pid(fmu: FMU2Slave, refs: dict[str, int], scenario: str) -> np.ndarray:
    """FMPy as master: a PID per motor written here, on the gains independent-pid uses,
    reading the encoders at t_k and setting forces for [t_k, t_k+1)."""
    reference = get_scenario(scenario).reference(1.0 / DT)
    gains = [g for _, g in make_controller("independent-pid", TABLE_I, DT, (1, 1, 1)).loops]
    limits = GantryTwin().force_limits
    outputs, inputs = [refs[n] for n in ENCODERS], [refs[n] for n in ("F1", "F2", "Fy")]
    integral, seen = [0.0, 0.0, 0.0], []
    for k in range(len(reference.time)):
        meas = fmu.getReal(outputs)
        seen.append(meas)
        forces = []
        for i, g in enumerate(gains):
            error = reference.position[k, i] - meas[i]
            pending = integral[i] + error * DT
            force = g.kp * error + g.ki * pending + g.kd * (reference.velocity[k, i] - meas[3 + i])
            if abs(force) > limits[i]:  # clamped; the integral holds if it pushes on
                force = float(np.clip(force, -limits[i], limits[i]))
                pending = integral[i] if error * force > 0 else pending
            integral[i] = pending
            forces.append(force)
        fmu.setReal(inputs, forces)
        fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
    return np.array(seen)


@pytest.mark.parametrize("machine", ["exact", "paper"])
def test_fmpy_as_master_closes_the_loop_as_the_twin_does(
        fmus: dict[str, pathlib.Path], machine: str) -> None:
    """No extra delay: the FMU's outputs at t_k are what the twin's tick reads at t_k, so
    the master's forces for [t_k, t_k+1) are the twin's own controller's."""
    realism, seed = _machine(machine)
    run = run_scenario(get_scenario("p2p-sync"), "independent-pid", realism=realism,
                       seed=seed)
    n = len(run.recording.time)
    fmu, refs = _slave(fmus[machine], n * DT)
    try:
        seen = _master_pid(fmu, refs, "p2p-sync")
    finally:
        fmu.terminate()
        fmu.freeInstance()
    np.testing.assert_allclose(seen, _encoders(run.recording), rtol=0, atol=1e-9)


def test_the_fmus_parameters_change_the_machine(fmus: dict[str, pathlib.Path]) -> None:
    heavier = TABLE_I.replace(m_h=1.5 * TABLE_I.m_h)
    run = run_scenario(get_scenario("p2p-sync"), "independent", params=heavier)
    n = len(run.recording.time)
    result = simulate_fmu(str(fmus["exact"]), start_time=0.0, stop_time=(n - 1) * DT,
                          step_size=DT, output_interval=DT,
                          input=_forces_input(run.recording.force), output=list(ENCODERS),
                          start_values={"m_h": heavier.m_h})
    got = np.column_stack([result[name] for name in ENCODERS])
    np.testing.assert_allclose(got, _encoders(run.recording), rtol=0, atol=1e-9)
    table_i = simulate_fmu(str(fmus["exact"]), start_time=0.0, stop_time=(n - 1) * DT,
                           step_size=DT, output_interval=DT,
                           input=_forces_input(run.recording.force), output=["y"])
    assert np.abs(table_i["y"] - result["y"]).max() > 1e-6  # the payload's mass acted


def test_a_step_of_no_whole_tick_is_refused_with_its_reason(
        fmus: dict[str, pathlib.Path]) -> None:
    """PythonFMU's slaves return OK or fmi2Discard (an exception is fmi2Fatal): the step is
    discarded, the twin stays at its time, the reason is logged at fmi2Error."""
    messages: list[tuple[int, str]] = []
    result = simulate_fmu(str(fmus["exact"]), stop_time=0.01, step_size=1.5e-4,
                          output_interval=1.5e-4, output=["x1"], debug_logging=True,
                          logger=lambda env, name, status, category, message:
                          messages.append((status, message.decode())))
    assert (result["time"] == 0.0).all()
    assert (3, "communication step 0.00015 s is not a whole number of the twin's 0.1 ms "
               "ticks") in messages
    fmu, _ = _slave(fmus["exact"], 0.1)
    try:
        with pytest.raises(FMICallException, match="discard"):
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5e-4)
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=2 * DT)  # still at 0
        with pytest.raises(FMICallException, match="discard"):
            fmu.doStep(currentCommunicationPoint=5 * DT, communicationStepSize=DT)
    finally:
        fmu.freeInstance()


def test_a_fault_stops_the_fmu_names_itself_and_refuses_the_next_step(
        fmus: dict[str, pathlib.Path]) -> None:
    fmu, refs = _slave(fmus["exact"], 0.1)
    try:
        fmu.setReal([refs["F1"]], [float("nan")])
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=10 * DT)
        assert fmu.getInteger([refs["fault"]]) == [FAULT_CODES.index("nonfinite_force")]
        with pytest.raises(FMICallException):
            fmu.doStep(currentCommunicationPoint=10 * DT, communicationStepSize=DT)
    finally:
        fmu.freeInstance()


def test_gantry_twin_fmu_writes_it(tmp_path: pathlib.Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    realism = tmp_path / "mine.toml"
    realism.write_text((pathlib.Path(__file__).parent.parent / "models" /
                        "realism_paper.toml").read_text())
    out = tmp_path / "mine.fmu"
    assert main(["fmu", str(out), "--realism", str(realism), "--seed", "3",
                 "--start", "0.1", "-0.05"]) == 0
    assert "wrote" in capsys.readouterr().out and validate_fmu(str(out)) == []
    description = read_model_description(str(out))
    starts = {v.name: v.start for v in description.modelVariables}
    assert starts["seed"] == "3" and float(starts["X_start"]) == 0.1
    with zipfile.ZipFile(out) as archive:
        assert "resources/realism.toml" in archive.namelist()


@pytest.mark.parametrize(("argv", "words"), [
    (["fmu", "twin.txt"], "must end in .fmu"),
    (["fmu", ".fmu"], "must end in .fmu"),
    (["fmu", "twin.fmu", "--start", "0.5", "0"], "start X = 0.5 m leaves"),
    (["fmu", "twin.fmu", "--realism", "bogus"], "--realism 'bogus'"),
    (["fmu", "twin.fmu", "--params", "missing.toml"], "missing.toml")])
def test_bad_fmu_options_are_one_line_and_exit_2(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], monkeypatch: Any,
        argv: list[str], words: str) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("*.fmu"))


@pytest.mark.parametrize(("start_values", "stop", "words"), [
    ({"m_b": -1.0}, 0.01, "parameter 'm_b' must be > 0"),
    ({"X_start": 0.5}, 0.01, "start X = 0.5 m leaves"),
    ({}, 1e9, "stop time must be within 120 s"),
])
def test_a_bad_parameter_or_stop_time_is_refused_not_fatal(
        fmus: dict[str, pathlib.Path], start_values: dict[str, float], stop: float,
        words: str) -> None:
    """An exception out of a PythonFMU slave is fmi2Fatal and PythonFMU 0.7 then frees its
    objects twice (a crash at the next load): the slave refuses instead, three times over in
    one process."""
    messages: list[list[tuple[int, str]]] = []
    for _ in range(3):
        messages.append([])
        result = simulate_fmu(str(fmus["exact"]), stop_time=stop, step_size=DT,
                              output_interval=DT, output=["x1"], start_values=start_values,
                              debug_logging=True,
                              logger=lambda env, name, status, category, message:
                              messages[-1].append((status, message.decode())))
        assert (result["time"] == 0.0).all()
        assert any(status == 3 and words in text for status, text in messages[-1]), messages


def test_a_step_from_no_finite_time_is_refused(fmus: dict[str, pathlib.Path]) -> None:
    fmu, refs = _slave(fmus["exact"], 0.1)
    try:
        for time, step in ((float("nan"), DT), (0.0, float("inf")), (0.0, float("nan"))):
            with pytest.raises(FMICallException, match="discard"):
                fmu.doStep(currentCommunicationPoint=time, communicationStepSize=step)
        assert fmu.getReal([refs["x1"]]) == [START[0]]
    finally:
        fmu.freeInstance()


def test_bench_fmu_reports_a_controller_fmus_cost_per_tick(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--fmu", "--repeats", "1", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result["controller_us_per_tick"]) == {"fmu", "python", "compiled"}
    assert result["ticks"] == len(get_scenario("p2p-sync").reference(1.0 / DT).time)
    assert result["fmu_over_python"] > 0.0
