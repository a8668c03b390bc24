"""Studies on Dask: study files, their size, cases, rows, resuming, signals."""

from __future__ import annotations

import itertools
import json
import math
import pathlib
import pickle
import shutil
import subprocess
import sys
import tracemalloc

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import wait_for

from gantry_twin.cli import main
from gantry_twin.models import TABLE_I
from gantry_twin.twin import sweep
from gantry_twin.twin.compare import compare
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.study import MAX_CASES, StudyFileError, load_study
from gantry_twin.twin.study_run import run_case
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
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[pathlib.Path, list[dict]]:
    """The small study on a local cluster of two worker processes, and its rows."""
    folder = tmp_path_factory.mktemp("study")
    (folder / "broken.py").write_text(BROKEN)
    path = _study(folder, SMALL)
    result = run_sweep(load_study(path), folder / "out", workers=2)
    assert result.complete and result.stopped is None
    return path, result.rows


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


def test_cases_are_built_from_their_index_in_the_order_of_the_grid(tmp_path: pathlib.Path
                                                                   ) -> None:
    study = load_study(_study(tmp_path, '''name = "order"
scenarios = ["p2p-sync", "ballbar"]
controllers = ["independent"]
seeds = [4, 5]
[model]
m_h = [-0.1, 0.1]
c_c1 = [0.0, 0.2, 0.3]
[true]
d = [0.05]
[sample]
n = 3
seed = 11
model = { m_b = [-0.2, 0.2] }
true = { m_h = [0.0, 0.5] }
'''))
    rng = np.random.default_rng(11)  # drawn one by one, as every earlier version did
    sampled = [((("m_b", float(rng.uniform(-0.2, 0.2))),), (("m_h", float(rng.uniform(0.0, 0.5))),))
               for _ in range(3)]
    grid = [((("m_h", m), ("c_c1", c)), (("d", 0.05),))
            for m, c in itertools.product([-0.1, 0.1], [0.0, 0.2, 0.3])]
    expected = [(scenario, seed, point) for scenario, seed, point in itertools.product(
        ["p2p-sync", "ballbar"], [4, 5], grid + sampled)]
    assert len(study.cases) == len(expected) == 2 * 2 * 9
    assert [(c.scenario, c.seed, (c.model, c.true)) for c in study.cases] == expected
    assert [c.index for c in study.cases] == list(range(len(expected)))
    assert study.cases[-1] == list(study.cases)[-1] and study.cases[-36] == study.cases[0]
    with pytest.raises(IndexError):
        study.cases[36]
    assert study.model_symbols == ("c_c1", "m_b", "m_h") and study.true_symbols == ("d", "m_h")


@pytest.mark.parametrize(("symbols", "count"), [(8, "100000000"), (6, "1000000")])
def test_a_study_over_the_maximum_is_refused_from_its_lists(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], symbols: int,
        count: str) -> None:
    values = "[" + ", ".join(f"{0.01 * i:.2f}" for i in range(10)) + "]"
    names = ["m_b", "m_h", "m_1", "m_2", "c_c1", "c_c2", "c_cy", "c_y"][:symbols]
    path = _study(tmp_path, 'name = "huge"\nscenarios = ["p2p-sync"]\n'
                  'controllers = ["independent"]\n[model]\n'
                  + "".join(f"{name} = {values}\n" for name in names))
    tracemalloc.start()
    try:
        with pytest.raises(StudyFileError, match=f"{count} cases .* more than the {MAX_CASES}"):
            load_study(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2_000_000  # the count comes from the lists' lengths: nothing enumerated
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{count} cases" in err and str(MAX_CASES) in err


def _largest(folder: pathlib.Path, model: str) -> pathlib.Path:
    """The largest allowed study: MAX_CASES sampled cases of p2p-sync, errors ``model``."""
    return _study(folder, f'''name = "largest"
scenarios = ["p2p-sync"]
controllers = ["independent"]
[sample]
n = {MAX_CASES}
seed = 3
model = {{ {model} }}
''')


def test_the_largest_study_is_read_at_once_in_little_memory(tmp_path: pathlib.Path) -> None:
    path = _largest(tmp_path, "m_h = [-0.3, 0.3], m_b = [-0.1, 0.1]")
    tracemalloc.start()
    try:
        study = load_study(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(study.cases) == MAX_CASES
    assert peak < 20_000_000  # the drawn errors (1.6 MB), not a hundred thousand cases
    assert len(pickle.dumps(study.lean())) < 20_000  # what each task carries to its worker
    rng = np.random.default_rng(3)
    first = [(float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.1, 0.1))) for _ in range(2)]
    assert [tuple(v for _, v in study.cases[i].model) for i in range(2)] == first


def test_the_largest_study_starts_at_once_and_stops_on_sigterm(tmp_path: pathlib.Path) -> None:
    import os
    import signal

    path = _largest(tmp_path, "m_h = [-0.3, 0.3]")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "gantry_twin.cli", "sweep", str(path), "--out",
               str(out), "--workers", "1"]
    process = subprocess.Popen(command, env={**os.environ, "MUJOCO_GL": "disable"},
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cases = out / "cases"
    wait_for(lambda: (cases.exists() and any(cases.glob("*.json")))
             or process.poll() is not None, "a case coming back", 300.0)
    assert process.poll() is None, "the sweep ended before any case came back"
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 143, err
    summary = json.loads((out / "summary.json").read_text())
    kept = len(list(cases.glob("*.json")))
    assert summary["complete"] is False and summary["computed"] == kept
    assert summary["missing"][-1][1] == MAX_CASES - 1
    assert f"{kept} of {MAX_CASES} cases" in (out / "summary.md").read_text()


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
    _, rows = small
    assert len(rows) == 2 * 3
    status = {(r["case"], r["controller"].rsplit(":", 1)[-1]): r["status"] for r in rows}
    assert status[(0, "Broken")] == "ok"  # believes a lighter payload: healthy
    assert status[(1, "Broken")] == "fault:controller_error"
    assert all(status[(c, n)] == "ok" for c in (0, 1) for n in ("independent", "decoupled"))


def test_results_files_and_summary(small: tuple) -> None:
    path, rows = small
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


def test_rows_are_the_same_in_process_and_a_rerun_computes_nothing(
        small: tuple, monkeypatch: pytest.MonkeyPatch) -> None:
    path, rows = small
    study = load_study(path)
    serial = [row for case in study.cases for row in run_case(study, case)]
    assert _without_wall(serial) == _without_wall(rows)
    cases = path.parent / "out" / "cases"
    stamps = {p.name: p.stat().st_mtime_ns for p in cases.iterdir()}

    def no_cluster(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished study started a cluster")

    monkeypatch.setattr(sweep, "_client", no_cluster)
    again = run_sweep(study, path.parent / "out", workers=2)
    assert {p.name: p.stat().st_mtime_ns for p in cases.iterdir()} == stamps
    assert _without_wall(again.rows) == _without_wall(rows) and again.complete


def test_resume_computes_only_the_missing_case(small: tuple, tmp_path: pathlib.Path) -> None:
    path, rows = small
    copy = tmp_path / "out"
    shutil.copytree(path.parent / "out", copy)
    (copy / "cases" / "1.json").unlink()  # as if the run stopped before case 1 came back
    kept = (copy / "cases" / "0.json").stat().st_mtime_ns
    resumed = run_sweep(load_study(path), copy, workers=1)
    assert _without_wall(resumed.rows) == _without_wall(rows)
    assert (copy / "cases" / "0.json").stat().st_mtime_ns == kept


def test_a_changed_study_into_an_old_folder_is_refused(small: tuple,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    path, _ = small
    changed = _study(path.parent, SMALL.replace("0.3]", "0.4]"), "changed.toml")
    assert main(["sweep", str(changed), "--out", str(path.parent / "out")]) == 2
    assert "other content" in capsys.readouterr().err


def test_sweep_cli_writes_summary_and_figures(small: tuple, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    path, _ = small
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
    command = [sys.executable, "-m", "gantry_twin.cli", "sweep", str(path), "--out",
               str(out), "--workers", "1"]
    env = {**os.environ, "MUJOCO_GL": "disable"}
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    cases = out / "cases"
    wait_for(lambda: cases.exists() and any(cases.glob("*.json")), "a case coming back", 300.0)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    kept = len(list(cases.glob("*.json")))
    assert 1 <= kept < 8
    rows = json.loads((cases / next(cases.glob("*.json")).name).read_text())["rows"]
    assert all(r["status"] == "ok" for r in rows)  # no case recorded as failed by the Ctrl-C
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["computed"] == kept
    assert sum(b - a + 1 for a, b in summary["missing"]) == 8 - kept
    assert f"{kept} of 8 cases" in (out / "summary.md").read_text()
    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert len(list(cases.glob("*.json"))) == 8
