"""Studies on a real ``dask scheduler`` and ``dask worker`` started here, on loopback: a
scheduler lost mid-study, every worker lost, a case that kills its worker, addresses
where no scheduler answers."""

from __future__ import annotations

import contextlib
import http.server
import itertools
import json
import os
import pathlib
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator

import psutil
import pyarrow.parquet as pq
import pytest
from conftest import wait_for

from gantry_twin.cli import main
from gantry_twin.twin import sweep
from gantry_twin.twin.study import load_study
from gantry_twin.twin.study_run import run_case
from gantry_twin.twin.sweep import run_sweep

DASK = shutil.which("dask", path=str(pathlib.Path(sys.executable).parent))
DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs" / "studies.md"
READY_S = 180.0
"""Longest a test waits for a process it started to be ready (a failure, not a delay)."""

# The flags docs/studies.md gives for a cluster started by hand (loopback only); the
# scheduler's port and the file it writes its address to are the tests' own.
SCHEDULER_FLAGS = ["--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"]
WORKER_FLAGS = ["--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0", "--nthreads", "1"]

EXITER = '''
import os

from gantry_twin.controllers import make_controller


class Exiter:
    """independent, but believing a payload over 12.5 kg it ends its process on the first
    tick, as a controller calling os._exit would."""

    def __init__(self, params, dt, force_limits, bandwidth):
        self.inner = make_controller("independent", params, dt, force_limits, bandwidth)
        self.exits = params.m_h > 12.5
        self.name = "exiter"

    def reset(self):
        self.inner.reset()

    def update(self, ref, meas):
        if self.exits:
            os._exit(1)
        return self.inner.update(ref, meas)
'''

GATED = '''
import os
import pathlib
import signal

from gantry_twin.controllers import make_controller

GATE = pathlib.Path({gate!r})


class Gated:
    """independent; believing a payload over 12.5 kg while the file GATE does not exist, it
    says so in GATE's folder and freezes its process (SIGSTOP): a case in flight that
    cannot finish, whatever the load of the machine."""

    def __init__(self, params, dt, force_limits, bandwidth):
        self.inner = make_controller("independent", params, dt, force_limits, bandwidth)
        self.name = "gated"
        if params.m_h > 12.5 and not GATE.exists():
            (GATE.parent / "frozen").write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGSTOP)

    def reset(self):
        self.inner.reset()

    def update(self, ref, meas):
        return self.inner.update(ref, meas)
'''

GATED_STUDY = '''name = "gated"
scenarios = ["p2p-sync"]
controllers = ["independent", "gated.py:Gated"]
[model]
m_h = [-0.2, 0.1, 0.3, 0.2]
'''


def _wait_for(ready: Callable[[], bool], what: str) -> None:
    """Polls ``ready()`` until it is true (READY_S at most: then the test fails)."""
    wait_for(ready, what, READY_S)


class Pair:
    """A ``dask scheduler`` and its ``dask worker`` processes, each in its own session."""

    def __init__(self, folder: pathlib.Path, workers: int = 1, **config: str) -> None:
        assert DASK is not None
        folder.mkdir(parents=True, exist_ok=True)
        self.folder, self.processes = folder, []
        self.env = {**os.environ, "DASK_LOGGING__DISTRIBUTED": "error",
                    "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": config.get("failures", "3")}
        file = folder / "scheduler.json"
        self.scheduler = self._start([DASK, "scheduler", "--port", "0", *SCHEDULER_FLAGS,
                                      "--scheduler-file", str(file)])
        _wait_for(lambda: self._alive() and file.exists() and file.stat().st_size > 0,
                  "the scheduler's file")
        self.address = json.loads(file.read_text())["address"]
        self.workers = None
        if workers:
            self.start_workers(workers)

    def _alive(self) -> bool:
        for process in self.processes:
            assert process.poll() is None, f"{process.args[:2]} ended: {process.returncode}"
        return True

    def _start(self, command: list[str]) -> subprocess.Popen[bytes]:
        process = subprocess.Popen(command, env=self.env, start_new_session=True,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.processes.append(process)
        return process

    def start_workers(self, n: int) -> None:
        """Starts ``n`` worker processes and waits until the scheduler has them."""
        from distributed import Client

        self.workers = self._start([DASK, "worker", self.address, "--nworkers", str(n),
                                    *WORKER_FLAGS])
        with Client(self.address, timeout=READY_S, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=READY_S)

    def kill(self, process: subprocess.Popen[bytes] | None) -> None:
        """SIGKILL to the session of ``process``: a worker's nanny and its worker too."""
        if process is not None and process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=60)

    def close(self) -> None:
        for process in self.processes:
            self.kill(process)


@contextlib.contextmanager
def pair(folder: pathlib.Path, workers: int = 1, **config: str) -> Iterator[Pair]:
    started = Pair(folder, workers, **config)
    try:
        yield started
    finally:
        started.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Pair]:
    """One scheduler and one worker for the module; a dead task fails after two deaths."""
    with pair(tmp_path_factory.mktemp("cluster"), workers=1, failures="1") as started:
        yield started


def _without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def _sweep_command(study: pathlib.Path, out: pathlib.Path, address: str) -> list[str]:
    return [sys.executable, "-m", "gantry_twin.cli", "sweep", str(study), "--out",
            str(out), "--scheduler", address]


def _gated(folder: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path]:
    """The gated study in ``folder``: (its file, its gate)."""
    gate = folder / "gate" / "open"
    gate.parent.mkdir()
    (folder / "gated.py").write_text(GATED.format(gate=str(gate)))
    path = folder / "gated.toml"
    path.write_text(GATED_STUDY)
    return path, gate


def test_a_case_that_kills_its_worker_fails_alone(cluster: Pair, tmp_path: pathlib.Path) -> None:
    (tmp_path / "exiter.py").write_text(EXITER)
    path = tmp_path / "exits.toml"
    path.write_text('name = "exits"\nscenarios = ["p2p-sync"]\n'
                    'controllers = ["independent", "exiter.py:Exiter"]\n'
                    "[model]\nm_h = [-0.2, 0.3, 0.1]\n")
    result = run_sweep(load_study(path), tmp_path / "out", scheduler=cluster.address)
    assert result.complete and result.stopped is None
    status = {(r["case"], r["controller"].rsplit(":", 1)[-1]): r["status"] for r in result.rows}
    assert len(status) == 6
    for name in ("independent", "Exiter"):
        assert status[(0, name)] == status[(2, name)] == "ok"
        assert status[(1, name)].startswith("error:killed its worker"), status[(1, name)]
        assert "os._exit" in status[(1, name)]


def test_a_cluster_started_by_hand_gives_the_rows_of_the_cases_run_here(
        cluster: Pair, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\nscenarios = ["p2p-sync"]\n'
                    'controllers = ["independent", "decoupled"]\n'
                    "[model]\nm_h = [-0.2, 0.3]\n[true]\nd = [-0.1]\n")
    study = load_study(path)
    here = [row for case in study.cases for row in run_case(study, case)]
    remote = run_sweep(study, tmp_path / "out", scheduler=cluster.address)
    assert remote.complete and _without_wall(remote.rows) == _without_wall(here)


def test_a_scheduler_killed_mid_study_then_a_rerun_on_a_new_cluster(tmp_path: pathlib.Path
                                                                     ) -> None:
    path, gate = _gated(tmp_path)
    out = tmp_path / "out"
    with pair(tmp_path / "first") as first:
        sweep_process = subprocess.Popen(_sweep_command(path, out, first.address),
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         text=True)
        _wait_for((gate.parent / "frozen").exists, "the gated case")
        first.kill(first.scheduler)
        _, err = sweep_process.communicate(timeout=120)
    assert sweep_process.returncode == 4, err
    lines = [line for line in err.splitlines() if "not computed" in line]
    assert len(lines) == 1 and "Traceback" not in err, err
    match = re.fullmatch(rf"gantry-twin: (\d) of 4 cases not computed: lost the scheduler at "
                         rf"{re.escape(first.address)}; rerun the same command to finish",
                         lines[0])
    assert match is not None, lines[0]
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    assert "2.json" not in kept and len(kept) == 4 - int(match[1])  # nothing written as failed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["computed"] == len(kept)
    assert f"{len(kept)} of 4 cases" in (out / "summary.md").read_text()

    gate.write_text("")
    study = load_study(path)
    uninterrupted = [row for case in study.cases for row in run_case(study, case)]
    with pair(tmp_path / "second") as second:
        again = subprocess.run(_sweep_command(path, out, second.address), capture_output=True,
                               text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")
            if p.name in kept} == kept  # only the missing cases were computed
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert _without_wall(table) == _without_wall(uninterrupted)
    assert json.loads((out / "summary.json").read_text())["complete"] is True


def test_every_worker_lost_stops_the_sweep(tmp_path: pathlib.Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep, "NO_WORKERS_S", 1.0)
    path, gate = _gated(tmp_path)
    with pair(tmp_path / "cluster") as started:
        killer = threading.Thread(target=lambda: (
            _wait_for((gate.parent / "frozen").exists, "the gated case"),
            started.kill(started.workers)))
        killer.start()
        result = run_sweep(load_study(path), tmp_path / "out", scheduler=started.address)
        killer.join()
    assert result.stopped == f"no workers left at the scheduler {started.address} for 1 s"
    assert 2 in result.missing and not result.complete
    assert all(r["status"] == "ok" for r in result.rows)


def test_no_workers_at_the_scheduler(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT_S", 5.0)  # the bound, shortened for the test
    path = tmp_path / "one.toml"
    path.write_text('name = "one"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n')
    with pair(tmp_path, workers=0) as alone:
        code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                     alone.address])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert f"--scheduler: no workers at the Dask scheduler {alone.address} after waiting 5 s" in err


class _QuietHandler(http.server.BaseHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        """Not on the test's stderr, which the test reads."""


@contextlib.contextmanager
def _not_a_scheduler(kind: str) -> Iterator[str]:
    """An address where no Dask scheduler answers: closed, HTTP, or accepting in silence."""
    if kind == "closed":
        yield "tcp://127.0.0.1:1"
        return
    if kind == "http":
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _QuietHandler)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            yield f"tcp://127.0.0.1:{server.server_address[1]}"
        finally:
            server.shutdown()
            server.server_close()
        return
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)  # the kernel completes the connection; nobody ever answers
        yield f"tcp://127.0.0.1:{silent.getsockname()[1]}"


@pytest.mark.parametrize("kind", ["closed", "http", "silent"])
def test_no_scheduler_at_the_address(kind: str, tmp_path: pathlib.Path,
                                     capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    if kind != "closed":  # the bound, shortened for the test (the closed port: as shipped)
        monkeypatch.setattr(sweep, "CONNECT_TIMEOUT_S", 3.0)
    path = tmp_path / "one.toml"
    path.write_text('name = "one"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n')
    with _not_a_scheduler(kind) as address:
        code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                     address])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert f"--scheduler: no Dask scheduler at {address} (" in err


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:notaport", "tcp://127.0.0.1:70000",
                                     "http://127.0.0.1:8786", "127.0.0.1"])
def test_not_an_address(address: str, tmp_path: pathlib.Path,
                        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "one.toml"
    path.write_text('name = "one"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                 address]) == 2
    err = capsys.readouterr().err
    assert err == (f"gantry-twin: error: --scheduler: '{address}' is not a scheduler address: "
                   "tcp://HOST:PORT\n")


def _listening(pid: int) -> set[str]:
    """The addresses every process of ``pid``'s tree listens on."""
    root = psutil.Process(pid)
    addresses = set()
    for process in [root, *root.children(recursive=True)]:
        with contextlib.suppress(psutil.NoSuchProcess):
            addresses |= {c.laddr.ip for c in process.net_connections(kind="inet")
                          if c.status == psutil.CONN_LISTEN}
    return addresses


def _documented(command: str) -> list[str]:
    """The words of the line of docs/studies.md that starts with ``command``."""
    lines = [line.split() for line in DOCS.read_text().splitlines()
             if line.strip().startswith(command)]
    assert len(lines) == 1, command
    return lines[0]


def test_the_documented_cluster_listens_on_loopback_only(cluster: Pair) -> None:
    for command, flags in (("dask scheduler", SCHEDULER_FLAGS), ("dask worker", WORKER_FLAGS)):
        words = _documented(command)
        pairs = set(itertools.pairwise(words))
        assert set(zip(flags[::2], flags[1::2], strict=True)) <= pairs, (command, words)
    for process in (cluster.scheduler, cluster.workers):
        assert process is not None
        addresses = _listening(process.pid)
        assert addresses and addresses <= {"127.0.0.1"}, addresses


def test_the_dashboard_listens_on_loopback_and_says_where(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "one.toml"
    path.write_text('name = "one"\nscenarios = ["p2p-sync"]\ncontrollers = ["independent"]\n')
    said: list[str] = []
    seen: list[set[str]] = []
    run_sweep(load_study(path), tmp_path / "out", workers=1, dashboard=True, say=said.append,
              progress=lambda _: seen.append(_listening(os.getpid())))
    assert said and re.fullmatch(r"Dask dashboard: http://127\.0\.0\.1:\d+/status \(served to "
                                 r"this machine only(; its pages need bokeh)?\)", said[0]), said
    assert seen and seen[0] and seen[0] <= {"127.0.0.1"}, seen
