"""Supervised faults, injected: a named trip, exit code 3, data kept up to the trip."""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
import sys

import pytest

from gantry_twin.cli import main
from gantry_twin.twin.injection import INJECTIONS
from gantry_twin.twin.supervision import Limits

RERUN = shutil.which("rerun") or str(pathlib.Path(sys.executable).parent / "rerun")


@pytest.mark.parametrize("name", sorted(INJECTIONS))
def test_each_injected_fault_trips_by_name(name: str, tmp_path: pathlib.Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out, rrd = tmp_path / "run.json", tmp_path / "run.rrd"
    code = main(["run", "p2p-sync", "--inject", f"{name}@0.1", "--json", str(out),
                 "--rrd", str(rrd)])
    captured = capsys.readouterr()
    assert code == 3
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    expected = INJECTIONS[name].expected
    assert f"tripped {expected}" in lines[0]
    payload = json.loads(out.read_text())  # strict JSON: no NaN
    fault = payload["fault"]
    assert fault["name"] == expected
    assert 0.1 <= fault["time"] < 0.3
    assert fault["axis"] in ("X1", "X2", "Y", "X1-X2")
    # The metrics describe the data up to the trip.
    assert payload["metrics"]["duration_s"] == pytest.approx(fault["time"], abs=2e-4)
    subprocess.run([RERUN, "rrd", "verify", str(rrd)], check=True, capture_output=True)


def test_a_trip_stops_every_axis_together() -> None:
    from gantry_twin.controllers import IndependentAxis
    from gantry_twin.models import TABLE_I
    from gantry_twin.twin import GantryTwin, simulate
    from gantry_twin.twin.injection import Injection
    from gantry_twin.twin.scenarios import SCENARIOS

    twin = GantryTwin()
    controller = IndependentAxis(TABLE_I, 1e-4, twin.force_limits)
    recording = simulate(twin, controller, SCENARIOS["p2p-diagonal"].reference(1e4),
                         limits=Limits(), injection=Injection("x1-drive-loss", 0.05))
    assert recording.fault is not None and recording.fault.name == "following_error"
    assert recording.fault.axis == "X1"
    assert list(twin.data.ctrl) == [0.0, 0.0, 0.0]
    assert recording.time[-1] == pytest.approx(recording.fault.time)


def test_the_desync_limit_stays_below_the_mechanical_one(
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="mechanical"):
        Limits(desync=0.07)
    assert main(["run", "p2p-sync", "--desync-limit", "0.07"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--desync-limit" in err[0] and "mechanical" in err[0]


def test_a_tighter_soft_limit_trips_earlier() -> None:
    from gantry_twin.twin.injection import Injection
    from gantry_twin.twin.scenarios import SCENARIOS
    from gantry_twin.twin.session import run_scenario

    times = []
    for desync in (0.04, 0.01):
        result = run_scenario(SCENARIOS["p2p-sync"], limits=Limits(desync=desync),
                              injection=Injection("x2-decoupled", 0.1))
        assert result.recording.fault.name == "desync_limit"
        times.append(result.recording.fault.time)
    # The X2 set-point runs away at 0.5 m/s: 30 mm less takes 60 ms less.
    assert times[0] - times[1] == pytest.approx(0.06, abs=0.005)


def test_unsupervised_runs_do_not_trip(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "p2p-sync", "--inject", "x2-decoupled@0.1", "--no-supervision"]) == 0
