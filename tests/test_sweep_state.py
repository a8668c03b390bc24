"""A study's folder as a hostile user leaves it: damaged or foreign case files, a missing
``study.json``, an output that cannot be written, a disk that fills up."""

from __future__ import annotations

import json
import os
import pathlib
import re
import resource
import shutil
import subprocess
import sys

import pytest

from gantry_twin.cli import main
from gantry_twin.twin import sweep
from gantry_twin.twin.study import load_study
from gantry_twin.twin.sweep import run_sweep
from gantry_twin.twin.sweep_files import read_rows

SIX = '''name = "six"
scenarios = ["p2p-sync"]
controllers = ["independent"]
[model]
m_h = [-0.3, -0.2, -0.1, 0.1, 0.2, 0.3]
'''


def _without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def six(tmp_path_factory: pytest.TempPathFactory) -> tuple[pathlib.Path, pathlib.Path, list]:
    """(the study file, its finished folder, its rows), on a local cluster of one worker."""
    folder = tmp_path_factory.mktemp("six")
    path = folder / "six.toml"
    path.write_text(SIX)
    result = run_sweep(load_study(path), folder / "out", workers=1)
    assert result.complete
    return path, folder / "out", result.rows


@pytest.fixture
def no_cluster(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any attempt to start or reach a cluster fails the test."""
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("work started")

    monkeypatch.setattr(sweep, "_client", refuse)


def test_bad_case_files_are_named_and_computed_again(six: tuple, tmp_path: pathlib.Path) -> None:
    path, finished, rows = six
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    cases = out / "cases"
    (cases / "0.json").write_text("[]")
    (cases / "1.json").write_text("{}")
    text = (cases / "2.json").read_text()
    (cases / "2.json").write_text(text[: len(text) // 2])  # a truncated file
    (cases / "3.json").rename(cases / "03.json")
    shutil.copy(cases / "5.json", cases / "4.json")  # another case's file
    other = json.loads((cases / "5.json").read_text())
    (cases / "5.json").write_text(json.dumps({**other, "study": "0" * 64}))
    said: list[str] = []
    result = run_sweep(load_study(path), out, workers=1, say=said.append)
    assert len(said) == 6, said
    for name, words in (("0.json", "is not a case file"), ("1.json", "is not a case file"),
                        ("2.json", "is unreadable"), ("03.json", "ignoring"),
                        ("4.json", "does not hold this study's case 4"),
                        ("5.json", "belongs to another study")):
        line = next(line for line in said if f"{cases / name} " in line
                    or f"{cases / name}:" in line)
        assert words in line, line
    assert _without_wall(result.rows) == _without_wall(rows) and result.complete
    assert _without_wall(read_rows(load_study(path), out)) == _without_wall(rows)


@pytest.mark.parametrize("state", ["missing", "truncated", "a list"])
def test_cases_without_a_readable_study_json_are_refused(
        six: tuple, tmp_path: pathlib.Path, state: str, capsys: pytest.CaptureFixture[str],
        no_cluster: None) -> None:
    path, finished, _ = six
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    if state == "missing":
        (out / "study.json").unlink()
    else:
        (out / "study.json").write_text("{" if state == "truncated" else "[]")
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"gantry-twin: error: {out}: study.json is ")
    assert "holds 6 case files" in err


def _read_only(tmp_path: pathlib.Path) -> pathlib.Path:
    """A folder this process cannot write to (chmod binds no root: then sysfs)."""
    if os.geteuid() == 0:
        return pathlib.Path("/sys")
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    return folder


@pytest.mark.parametrize("kind", ["empty", "a file", "read-only", "under a file"])
def test_out_is_checked_before_any_work(kind: str, six: tuple, tmp_path: pathlib.Path,
                                        capsys: pytest.CaptureFixture[str],
                                        monkeypatch: pytest.MonkeyPatch, no_cluster: None
                                        ) -> None:
    path, _, _ = six
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    out = {"empty": "", "a file": str(a_file), "read-only": str(_read_only(tmp_path)),
           "under a file": str(a_file / "out")}[kind]
    assert main(["sweep", str(path), "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "--out" in err, err
    expected = {"empty": "--out is empty", "a file": f"--out '{a_file}' is not a folder",
                "read-only": f"--out '{out}': cannot write there",
                "under a file": f"--out '{out}': cannot write there"}[kind]
    assert expected in err
    assert list(here.iterdir()) == [] and a_file.read_text() == "mine"


def test_a_file_size_limit_keeps_the_cases_and_leaves_no_half_file(six: tuple,
                                                                    tmp_path: pathlib.Path
                                                                    ) -> None:
    path, finished, _ = six
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    (out / "results.parquet").write_bytes(b"the previous table")
    cases = {p.name: p.read_bytes() for p in (out / "cases").iterdir()}

    def limit() -> None:  # as `ulimit -f 4`: the tables do not fit, a case file would
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    done = subprocess.run([sys.executable, "-m", "gantry_twin.cli", "sweep", str(path),
                           "--out", str(out)], capture_output=True, text=True, timeout=300,
                          preexec_fn=limit, env={**os.environ, "MUJOCO_GL": "disable"})
    assert done.returncode == 4, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0] == (f"gantry-twin: every case is computed (in {out / 'cases'}) but cannot "
                        f"write {out / 'results.parquet'} (File too large); rerun the same "
                        "command to write the tables")
    assert (out / "results.parquet").read_bytes() == b"the previous table"
    assert {p.name: p.read_bytes() for p in (out / "cases").iterdir()} == cases
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


def test_a_full_disk_while_computing_keeps_what_is_written(six: tuple, tmp_path: pathlib.Path
                                                          ) -> None:
    path, _, _ = six
    out = tmp_path / "out"

    def limit() -> None:  # a case file (about 850 bytes) does not fit; Dask's own files do
        resource.setrlimit(resource.RLIMIT_FSIZE, (512, 512))

    done = subprocess.run([sys.executable, "-m", "gantry_twin.cli", "sweep", str(path),
                           "--out", str(out), "--workers", "1"], capture_output=True, text=True,
                          timeout=300, preexec_fn=limit, env={**os.environ, "MUJOCO_GL": "disable"})
    assert done.returncode == 4, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert re.fullmatch(rf"gantry-twin: 6 of 6 cases not computed: cannot write "
                        rf"{re.escape(str(out / 'cases'))}/\d\.json \(File too large\); rerun the "
                        "same command to finish", lines[0]), lines[0]
    assert not list((out / "cases").iterdir())  # no half case file
    assert json.loads((out / "summary.json").read_text())["complete"] is False
