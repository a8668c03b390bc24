"""``run --series`` and ``compare --series``: the run's ticks as CSV or Parquet, read back."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from gantry_twin.cli import main
from gantry_twin.twin import get_scenario
from gantry_twin.twin.series import SERIES_COLUMNS, read_series
from gantry_twin.twin.session import run_scenario


def _recorded(scenario: str, controller: str) -> dict[str, np.ndarray]:
    """The same run in-process (runs are deterministic), as the columns it must give."""
    recording = run_scenario(get_scenario(scenario), controller).recording
    return {"time_s": recording.time, **dict(zip(SERIES_COLUMNS[1:4], recording.position.T,
                                                   strict=True)),
            **dict(zip(SERIES_COLUMNS[4:7], recording.velocity.T, strict=True)),
            **dict(zip(SERIES_COLUMNS[7:10], recording.force.T, strict=True)),
            "yaw_rad": recording.yaw,
            **dict(zip(SERIES_COLUMNS[11:], recording.reference.position[:recording.ticks].T,
                       strict=True))}


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_run_series_reads_back_bit_for_bit(tmp_path: pathlib.Path, suffix: str) -> None:
    path = tmp_path / f"run{suffix}"
    rrd = tmp_path / "run.rrd"
    assert main(["run", "ballbar", "--controller", "decoupled", "--series", str(path),
                 "--rrd", str(rrd)]) == 0
    series = read_series(path)
    assert tuple(series) == SERIES_COLUMNS
    expected = _recorded("ballbar", "decoupled")
    for name in SERIES_COLUMNS:
        np.testing.assert_array_equal(series[name], expected[name], err_msg=name)
    assert np.ptp(series["x1_m"]) > 0.19 and np.ptp(series["Fy_N"]) > 10.0  # it moved


def test_series_agrees_with_the_rerun_recording(tmp_path: pathlib.Path) -> None:
    import rerun.chunk as chunk

    csv, rrd = tmp_path / "run.csv", tmp_path / "run.rrd"
    assert main(["run", "p2p-sync", "--series", str(csv), "--rrd", str(rrd)]) == 0
    f1 = [row[0] for c in chunk.RrdReader(rrd).stream()
          if c.entity_path == "/independent/forces/F1" and not c.is_static
          for row in c.to_record_batch().column("Scalars:scalars").to_pylist()]
    np.testing.assert_allclose(read_series(csv)["F1_N"], f1, rtol=1e-6, atol=1e-9)


def test_compare_series_writes_one_file_per_controller(tmp_path: pathlib.Path) -> None:
    folder = tmp_path / "series"
    assert main(["compare", "p2p-sync", "--series", str(folder)]) == 0
    for controller in ("independent", "decoupled"):
        series = read_series(folder / f"{controller}.csv")
        np.testing.assert_array_equal(series["x1_m"], _recorded("p2p-sync", controller)["x1_m"])


@pytest.mark.parametrize("name", ["out.txt", "out"])
def test_a_series_file_of_another_type_exits_2(tmp_path: pathlib.Path, name: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "p2p-sync", "--series", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must end in .csv or .parquet" in err
    assert not (tmp_path / name).exists()
