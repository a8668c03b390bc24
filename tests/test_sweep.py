"""Studies on Dask: study files, cases, rows, resuming, a cluster started by hand."""

from __future__ import annotations

import json
import math
import pathlib
import shutil
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from gantry_twin.models import TABLE_I
from gantry_twin.twin.app.cli import main
from gantry_twin.twin.compare import compare
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.study import StudyFileError, load_study, run_case
from gantry_twin.twin.sweep import run_sweep

BROKEN = '''
from gantry_twin.controllers import make_controller


class Broken:
    """Believes a heavier payload than Table I's: then it raises on the first tick."""

    def __init__(self, params, dt, force_limits, bandwidth):
        self.inner = make_controller("independent", params, dt, force_limits, bandwidth)
        self.broken = params.m_h > 10.5
        self.name = "broken"

    def reset(self):
        self.inner.reset()

    def update(self, ref, meas):
        if self.broken:
            raise ZeroDivisionError("believes too heavy a payload")
        return self.inner.update(ref, meas)
'''


def _study(folder: pathlib.Path, text: str, name: str = "study.toml") -> pathlib.Path:
    path = folder / name
    path.write_text(text)
    return path


SMALL = '''name = "small"
scenarios = ["p2p-sync"]
controllers = ["independent", "decoupled", "broken.py:Broken"]
[model]
m_h = [-0.2, 0.3]
'''


def _without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[pathlib.Path, list[dict], float]:
    """The small study on a local cluster of two worker processes, and its wall time."""
    folder = tmp_path_factory.mktemp("study")
    (folder / "broken.py").write_text(BROKEN)
    path = _study(folder, SMALL)
    start = time.perf_counter()
    rows = run_sweep(load_study(path), folder / "out", workers=2)
    return path, rows, time.perf_counter() - start


def test_grids_and_samples(tmp_path: pathlib.Path) -> None:
    full = load_study(_study(tmp_path, '''name = "g"
scenarios = ["p2p-sync", "ballbar"]
controllers = ["independent"]
seeds = [1, 2]
[model]
m_h = [-0.1, 0.0, 0.1]
c_c1 = [0.0, 0.2]
[true]
m_h = [0.0, 0.5]
'''))
    assert len(full.cases) == 2 * 2 * 3 * 2 * 2
    one = load_study(_study(tmp_path, '''name = "o"
scenarios = ["p2p-sync"]
controllers = ["independent"]
grid = "one-at-a-time"
[model]
m_h = [-0.1, 0.0, 0.1]
c_c1 = [0.2]
''', "one.toml"))
    assert [c.model for c in one.cases] == [(), (("m_h", -0.1),), (("m_h", 0.1),),
                                           (("c_c1", 0.2),)]
    sampled = load_study(_study(tmp_path, '''name = "s"
scenarios = ["p2p-sync"]
controllers = ["independent"]
[sample]
n = 5
seed = 7
model = { m_h = [-0.3, 0.3] }
true = { d = [-0.1, 0.1] }
''', "sample.toml"))
    assert len(sampled.cases) == 5
    again = load_study(tmp_path / "sample.toml")
    assert sampled.cases == again.cases and sampled.digest == again.digest
    errors = [dict(c.model)["m_h"] for c in sampled.cases]
    assert all(-0.3 <= e <= 0.3 for e in errors) and len(set(errors)) == 5
    true, model = sampled.machine(sampled.cases[0])
    assert model.m_h == pytest.approx(TABLE_I.m_h * (1 + errors[0]))
    assert true.m_h == TABLE_I.m_h and model.d == TABLE_I.d  # the model believes the nominal d


def test_seeded_phases_are_drawn_per_seed(tmp_path: pathlib.Path) -> None:
    study = load_study(_study(tmp_path, '''name = "r"
scenarios = ["p2p-sync"]
controllers = ["independent"]
realism = "cogging,friction,encoder"
seeds = [1, 2]
phases = "seeded"
'''))
    first, second = (study.realism_of(c) for c in study.cases)
    assert first.cogging.phase != second.cogging.phase
    assert first.friction.phase != second.friction.phase
    assert study.realism_of(study.cases[0]) == first  # drawn from the seed: the same again
    assert first.cogging.amplitude == study.realism.cogging.amplitude


@pytest.mark.parametrize(("text", "needle"), [
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\nspeed = 1\n',
     "unknown key 'speed'"),
    ('name = "x"\nscenarios = ["p2p-sync"]\n', "missing key 'controllers'"),
    ('name = "x"\nscenarios = ["nope"]\ncontrollers = ["independent"]\n', "nope"),
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["nobody"]\n', "nobody"),
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n[model]\nm_x = [0.1]\n',
     "unknown symbol 'm_x'"),
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n[model]\nm_h = [-1.5]\n',
     "m_h"),
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\nseeds = [-1]\n',
     "seeds"),
    ('name = "x"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n[true]\n'
     'L_h = [5.0]\n', "L_h"),
])
def test_bad_study_files_exit_2_with_one_line(tmp_path: pathlib.Path, text: str, needle: str,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    path = _study(tmp_path, text)
    with pytest.raises(StudyFileError, match=needle.replace("'", ".")):
        load_study(path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(path) in err


def test_a_row_equals_compare_by_hand(tmp_path: pathlib.Path) -> None:
    study = load_study(_study(tmp_path, '''name = "row"
scenarios = ["p2p-sync"]
controllers = ["independent", "decoupled"]
[model]
m_h = [0.3]
[true]
d = [-0.1]
'''))
    case = study.cases[0]
    rows = run_case(study, case)
    by_hand = compare(get_scenario("p2p-sync"), ["independent", "decoupled"],
                      params=TABLE_I.replace(d=TABLE_I.d * 0.9),
                      model_params=TABLE_I.replace(m_h=TABLE_I.m_h * 1.3))
    for row in rows:
        metrics = by_hand.runs[row["controller"]].metrics
        assert row["status"] == "ok"
        assert row["model.m_h"] == pytest.approx(TABLE_I.m_h * 1.3, rel=1e-15)
        assert row["true.d"] == pytest.approx(TABLE_I.d * 0.9, rel=1e-15)
        for key, value in metrics.items():
            if isinstance(value, float) and math.isfinite(value):
                assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-300), key
            else:
                assert row[key] == value, key


def test_broken_controller_fails_its_cases_only(small: tuple) -> None:
    _, rows, _ = small
    assert len(rows) == 2 * 3
    status = {(r["case"], r["controller"].rsplit(":", 1)[-1]): r["status"] for r in rows}
    assert status[(0, "Broken")] == "ok"  # believes a lighter payload: healthy
    assert status[(1, "Broken")] == "fault:controller_error"
    assert all(status[(c, n)] == "ok" for c in (0, 1) for n in ("independent", "decoupled"))


def test_results_files_and_summary(small: tuple) -> None:
    path, rows, _ = small
    out = path.parent / "out"
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert _without_wall(table) == _without_wall(rows)
    header = (out / "results.csv").read_text().splitlines()[0]
    for column in ("case", "scenario", "controller", "seed", "model.m_h", "status",
                   "peak_tracking_error_m", "wall_s"):
        assert f'"{column}"' in header
    summary = json.loads((out / "summary.json").read_text())
    entry = summary["scenarios"]["p2p-sync"]["metrics"]["peak_sync_error_m"]["decoupled"]
    assert entry["n"] == 2 and entry["q05"] <= entry["median"] <= entry["q95"] <= entry["worst"]
    assert 0.0 <= entry["beats_baseline"] <= 1.0


def test_rows_are_the_same_in_process_and_a_rerun_computes_nothing(small: tuple) -> None:
    path, rows, first_wall = small
    study = load_study(path)
    serial = [row for case in study.cases for row in run_case(study, case)]
    assert _without_wall(serial) == _without_wall(rows)
    cases = path.parent / "out" / "cases"
    stamps = {p.name: p.stat().st_mtime_ns for p in cases.iterdir()}
    start = time.perf_counter()
    again = run_sweep(study, path.parent / "out", workers=2)
    assert time.perf_counter() - start < 3.0 < first_wall
    assert {p.name: p.stat().st_mtime_ns for p in cases.iterdir()} == stamps
    assert _without_wall(again) == _without_wall(rows)


def test_resume_computes_only_the_missing_case(small: tuple, tmp_path: pathlib.Path) -> None:
    path, rows, _ = small
    copy = tmp_path / "out"
    shutil.copytree(path.parent / "out", copy)
    (copy / "cases" / "1.json").unlink()  # as if the run stopped before case 1 came back
    resumed = run_sweep(load_study(path), copy, workers=1)
    assert _without_wall(resumed) == _without_wall(rows)


def test_a_changed_study_into_an_old_folder_is_refused(small: tuple,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    path, _, _ = small
    changed = _study(path.parent, SMALL.replace("0.3]", "0.4]"), "changed.toml")
    assert main(["sweep", str(changed), "--out", str(path.parent / "out")]) == 2
    assert "other content" in capsys.readouterr().err


def test_a_cluster_started_by_hand_gives_the_same_rows(small: tuple, tmp_path: pathlib.Path
                                                       ) -> None:
    path, rows, _ = small
    dask = shutil.which("dask", path=str(pathlib.Path(sys.executable).parent))
    assert dask is not None
    address_file = tmp_path / "scheduler.json"
    env_quiet = {"DASK_LOGGING__DISTRIBUTED": "error"}
    import os

    env = {**os.environ, **env_quiet}
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(address_file)],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        for _ in range(200):
            if address_file.exists() and address_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        worker = subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                   "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        remote = run_sweep(load_study(path), tmp_path / "remote", scheduler=address)
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)
    assert _without_wall(remote) == _without_wall(rows)


def test_sweep_cli_writes_summary_and_figures(small: tuple, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    path, _, _ = small
    out = path.parent / "out"  # finished: the command only assembles and draws
    assert main(["sweep", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "peak synchronisation error" in text and "(1 not ok)" in text
    assert (out / "summary.md").exists()
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert "p2p-sync_peak_sync_error_m_box.png" in figures
    assert "p2p-sync_peak_sync_error_m_vs_model.m_h.png" in figures


def test_ctrl_c_keeps_the_finished_cases_and_a_rerun_finishes(tmp_path: pathlib.Path) -> None:
    import os
    import signal

    path = _study(tmp_path, '''name = "long"
scenarios = ["p2p-sync"]
controllers = ["independent"]
[model]
m_h = [-0.4, -0.3, -0.2, -0.1, 0.1, 0.2, 0.3, 0.4]
''')
    out = tmp_path / "out"
    command = [sys.executable, "-m", "gantry_twin.twin.app.cli", "sweep", str(path), "--out",
               str(out), "--workers", "1"]
    env = {**os.environ, "MUJOCO_GL": "disable"}
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    cases = out / "cases"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (cases.exists() and any(cases.glob("*.json"))):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    kept = len(list(cases.glob("*.json")))
    assert 1 <= kept < 8
    rows = json.loads((cases / next(cases.glob("*.json")).name).read_text())
    assert all(r["status"] == "ok" for r in rows)  # no case recorded as failed by the Ctrl-C
    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert len(list(cases.glob("*.json"))) == 8
