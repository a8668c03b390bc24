"""Outputs are checked before the work and written whole: never an input overwritten, never
a blocked open, never half a file or a temporary left behind."""

from __future__ import annotations

import json
import os
import pathlib
import resource
import subprocess
import sys

import pytest

from gantry_twin.cli import main
from gantry_twin.models import TABLE_I, save_parameters
from gantry_twin.models.realism import PAPER_REALISM_TOML
from gantry_twin.twin.outputs import atomic_output, atomic_text

_CODE = "import sys; from gantry_twin.cli import main; sys.exit(main(sys.argv[1:]))"
_SCENARIO = ('name = "mine"\nkind = "point_to_point"\nstart = [-0.1, 0.0]\nend = [0.1, 0.0]\n'
             "v_max = 1.0\na_max = 10.0\njerk_time = 0.01\nsettle_window = 1e-6\n"
             "dwell = 0.05\n")


def _refused(capsys: pytest.CaptureFixture[str], code: int, *words: str) -> None:
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, (word, err)


@pytest.fixture
def inputs(tmp_path: pathlib.Path) -> dict[str, pathlib.Path]:
    files = {"params": tmp_path / "machine.toml", "scenario": tmp_path / "scenario.toml",
             "realism": tmp_path / "realism.toml", "controller": tmp_path / "mine.py"}
    save_parameters(TABLE_I, files["params"])
    files["scenario"].write_text(_SCENARIO)
    files["realism"].write_text(PAPER_REALISM_TOML.read_text())
    files["controller"].write_text("class Zero:\n    def __init__(self, *args): pass\n"
                                   "    def reset(self): pass\n"
                                   "    def update(self, ref, meas): return 0.0, 0.0, 0.0\n")
    return files


@pytest.mark.parametrize(("option", "kind"), [
    ("--json", "params"), ("--series", "params"), ("--rrd", "model"),
    ("--json", "scenario"), ("--json", "realism"), ("--json", "controller"),
])
def test_an_output_that_is_an_input_is_refused(inputs: dict[str, pathlib.Path], kind: str,
                                               option: str, tmp_path: pathlib.Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    target = inputs["params" if kind == "model" else kind]
    if option == "--series":  # a series must end in .csv: name the parameters so
        target = target.rename(target.with_suffix(".csv"))
    before = target.read_bytes()
    scenario = str(inputs["scenario"]) if kind == "scenario" else "p2p-sync"
    args = ["run", scenario, "--params" if kind != "model" else "--model-params", str(target),
            option, str(target)]
    if kind in ("scenario", "realism", "controller"):
        args[2:4] = []
    if kind == "realism":
        args += ["--realism", str(target)]
    if kind == "controller":
        args += ["--controller", f"{target}:Zero"]
    code = main(args)
    _refused(capsys, code, option, "an input of this command")
    assert target.read_bytes() == before


@pytest.mark.parametrize("option", ["--json", "--rrd"])
def test_fifos_and_devices_are_refused_without_opening_them(
        option: str, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    fifo = tmp_path / "pipe.out"
    os.mkfifo(fifo)
    for target in (str(fifo), "/dev/null"):
        _refused(capsys, main(["run", "p2p-sync", option, target]), target,
                 "not a regular file")


@pytest.mark.parametrize(("args", "words"), [
    (["run", "p2p-sync", "--json", "{tmp}"], ("--json", "is a folder")),
    (["run", "p2p-sync", "--json", ""], ("--json ''", "give a file name")),
    (["run", "p2p-sync", "--json", "{tmp}/file/x.json"], ("--json", "is not a folder")),
    (["report", "--out", ""], ("--out ''", "give a folder name")),
    (["report", "--out", "{tmp}/file"], ("--out", "not a folder")),
    (["compare", "p2p-sync", "--series", "{tmp}/file"], ("--series", "not a folder")),
    (["identify", "--save-compensation", "{tmp}/file/maps.toml"], ("--save-compensation",)),
    (["frf", "--png", "{tmp}"], ("--png", "is a folder")),
    (["model", "--xml", "{tmp}"], ("--xml", "is a folder")),
])
def test_unwritable_outputs_are_refused_before_the_work(
        args: list[str], words: tuple[str, ...], tmp_path: pathlib.Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("keep")
    _refused(capsys, main([arg.format(tmp=tmp_path) for arg in args]), *words)
    assert (tmp_path / "file").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def _limit_file_size() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))  # ulimit -f


@pytest.mark.parametrize("option", ["--series", "--rrd"])
def test_a_file_size_limit_is_one_line_and_leaves_no_half_file(
        option: str, tmp_path: pathlib.Path) -> None:
    """p2p-sync's series (2 MB) and recording exceed the limit; the small JSON does not."""
    target = tmp_path / ("run.csv" if option == "--series" else "run.rrd")
    target.write_text("the old file")
    env = {**os.environ, "MUJOCO_GL": "disable"}
    done = subprocess.run([sys.executable, "-c", _CODE, "run", "p2p-sync", "--json",
                           str(tmp_path / "run.json"), option, str(target)], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300,
                          preexec_fn=_limit_file_size)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"cannot write {target}" in done.stderr
    assert json.loads((tmp_path / "run.json").read_text())["metrics"]  # what was computed
    assert target.read_text() == "the old file"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["run.json", target.name])


def test_an_atomic_write_replaces_whole_or_keeps_the_old_file(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "out.txt"
    atomic_text(path, "first")
    os.chmod(path, 0o640)
    atomic_text(path, "second")
    assert path.read_text() == "second" and path.stat().st_mode & 0o777 == 0o640
    with pytest.raises(RuntimeError), atomic_output(path) as temporary:
        temporary.write_text("half")
        raise RuntimeError("the writer failed")
    assert path.read_text() == "second"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]
