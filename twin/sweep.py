"""Studies distributed: one task per case, resumable, rows on disk, the cluster watched.

``run_sweep`` sends every case of a study not done yet to a Dask cluster (a
local one of worker processes with one thread each by default: MuJoCo's control
callback is one per process; or an existing cluster's scheduler address) and
writes each finished case to ``DIR/cases/INDEX.json`` as it comes back (see
``twin.sweep_files``), so a crash, a Ctrl-C or a killed worker loses at most
the cases in flight. A second run into the same folder computes only what is
missing. Cases go out a few per worker thread at a time, so a study of any
allowed size starts at once, in constant memory, and a signal is answered
within ``POLL_S``.

What the cluster does is not a case's result: a case lost with the scheduler,
or cancelled, is written nowhere and the sweep stops, saying why
(:class:`SweepResult`), so a rerun computes exactly those. A case whose workers
died every time Dask ran it is run again alone on the cluster: if its worker
dies again, the case itself kills its process (``os._exit`` in a controller, a
crash) and is recorded as failed, its rows saying so; the others were not
harmed and run on.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import importlib.util
import json
import logging
import math
import os
import pathlib
import queue
import re
import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

from . import interrupt
from .study import Case, Study
from .study_run import run_case
from .sweep_files import prepare, summarise, write_case, write_tables, write_text

__all__ = ["CONNECT_TIMEOUT_S", "NO_WORKERS_S", "ClusterError", "SweepResult", "run_sweep",
           "summarise"]

CONNECT_TIMEOUT_S = 10.0
"""Longest wait for an existing scheduler to answer, and then for its first worker, s."""
NO_WORKERS_S = 60.0
"""A cluster without a single worker this long is lost (a worker restarting after a crash
takes a few seconds), s."""
POLL_S = 0.5
"""Longest the sweep waits for the cluster without looking at signals, s."""
_ADDRESS = re.compile(r"(?:(tcp|tls)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})")


class ClusterError(ValueError):
    """No scheduler at the address, no workers on it, or not an address at all."""


class _StopError(Exception):
    """The sweep cannot go on; the message says why (see :class:`SweepResult`)."""


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep left in its folder.

    Attributes:
      rows: every computed case's rows, in case order.
      missing: indices of the cases with no rows (not computed yet).
      stopped: why the sweep stopped before the end (the scheduler lost, no workers, a
        file that could not be written), or None: done, or stopped by a signal.
    """

    rows: list[dict[str, Any]]
    missing: tuple[int, ...]
    stopped: str | None = None

    @property
    def complete(self) -> bool:
        """True when every case of the study has its rows."""
        return not self.missing


def run_sweep(study: Study, out: str | pathlib.Path, *, workers: int | None = None,
              scheduler: str | None = None, dashboard: bool = False,
              progress: Callable[[str], None] | None = None,
              say: Callable[[str], None] | None = None) -> SweepResult:
    """Runs the missing cases of ``study`` into ``out``; returns what the folder holds.

    Args:
      study: the study. out: its folder (created; resumed when it holds this study).
      workers: local worker processes (one thread each), default the CPU count.
      scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``)
        instead of a local cluster; :class:`ClusterError` when none answers in
        ``CONNECT_TIMEOUT_S`` or it has no worker.
      dashboard: serve the local cluster's Dask dashboard on 127.0.0.1:8787.
      progress: called with a case's name as each one finishes.
      say: called with each warning (a case file that cannot be used) and notice.
    """
    out = pathlib.Path(out)
    say = say or (lambda _: None)
    done = prepare(study, out, say)
    stopped = None
    if len(done) < len(study.cases):
        todo = (case for case in study.cases if case.index not in done)
        try:
            with _client(workers, scheduler, dashboard, say) as client:
                stopped = _Run(study, out, done, client, progress).all(todo)
        except interrupt.Interrupted:  # a signal while connecting: like one between cases
            pass
        except _StopError as error:
            stopped = str(error)
    rows = [row for index in sorted(done) for row in done[index]]
    missing = tuple(i for i in range(len(study.cases)) if i not in done)
    try:
        write_tables(rows, out)
        write_text(out / "summary.json", json.dumps(summarise(study, rows, missing), indent=1))
    except OSError as error:
        stopped = stopped or cannot_write(error)
    return SweepResult(rows, missing, stopped)


def cannot_write(error: OSError) -> str:
    """"cannot write FILE (reason)" for an ``OSError`` of a write."""
    return f"cannot write {error.filename or 'a file'} ({error.strerror or error})"


class _Run:
    """One sweep's cases on one cluster: submitted a few per thread, each settled."""

    def __init__(self, study: Study, out: pathlib.Path, done: dict[int, list[dict[str, Any]]],
                 client: Any, progress: Callable[[str], None] | None) -> None:
        self.study, self.out, self.done, self.client = study, out, done, client
        self.progress = progress
        self.lean = study.lean()
        self.address = client.scheduler.address
        self.suspects: list[Case] = []
        self.threads, self.checked, self.seen = 1, -math.inf, time.monotonic()

    def all(self, todo: Iterator[Case]) -> str | None:
        """Every case of ``todo``, then alone each whose workers died: why it stopped."""
        stopped = self._pass(todo, alone=False)
        if stopped is None and self.suspects and interrupt.received() is None:
            stopped = self._pass(iter(self.suspects), alone=True)
        return stopped

    def _pass(self, cases: Iterator[Case], alone: bool) -> str | None:
        running: dict[str, tuple[Any, Case]] = {}
        ready: queue.Queue[Any] = queue.Queue()  # futures settled, put by Dask's callbacks
        try:
            while True:
                stopped = self._watch()
                if stopped is not None or interrupt.received() is not None:
                    return stopped
                while len(running) < (1 if alone else max(2, 2 * self.threads)):
                    case = next(cases, None)
                    if case is None:
                        break
                    future = self._submit(case, alone)
                    running[future.key] = (future, case)
                    future.add_done_callback(ready.put)
                if not running:
                    return None
                try:
                    finished = [ready.get(timeout=POLL_S)]
                except queue.Empty:
                    continue
                while not ready.empty():
                    finished.append(ready.get())
                for future in finished:
                    stopped = self._settle(future, running.pop(future.key)[1], alone)
                    if stopped is not None:
                        return stopped
        finally:
            with contextlib.suppress(Exception):
                self.client.cancel([future for future, _ in running.values()])

    def _submit(self, case: Case, alone: bool) -> Any:
        key = f"{self.study.name}-{self.study.digest[:12]}-case-{case.index}"
        return self.client.submit(run_case, self.lean, case, pure=False,
                                  key=key + ("-alone" if alone else ""))

    def _settle(self, future: Any, case: Case, alone: bool) -> str | None:
        """Keeps a finished case; a lost one stops the sweep (the reason returned)."""
        from distributed import KilledWorker

        if future.status == "finished":
            try:
                return self._keep(case, future.result())
            except Exception as error:  # the result was lost with its worker or scheduler
                return self._lost(error)
        if interrupt.received() is not None:
            return None  # Ctrl-C reaches local workers too: a lost case, not a failed one
        if future.status != "error":
            try:
                future.result()
            except Exception as error:
                return self._lost(error)
        error = future.exception()
        if isinstance(error, KilledWorker):
            if not alone:  # maybe it only shared a worker with the case that killed it
                self.suspects.append(case)
                return None
            return self._keep(case, _failed(self.study, case, (
                f"error:killed its worker: each of the {2 * (error.allowed_failures + 1)} "
                "worker processes that ran this case died, also with the case alone on the "
                "cluster (os._exit in a controller, a crash, or out of memory)")))
        if isinstance(error, ImportError):
            return f"a worker cannot run the study ({type(error).__name__}: {error})"
        return self._keep(case, _failed(self.study, case, f"error:{type(error).__name__}: "
                                                          f"{error}"))

    def _keep(self, case: Case, rows: list[dict[str, Any]]) -> str | None:
        try:
            write_case(self.out, self.study, case, rows)
        except OSError as error:
            return cannot_write(error)
        self.done[case.index] = rows
        if self.progress is not None:
            self.progress(f"case {case.index}")
        return None

    def _lost(self, error: BaseException) -> str:
        if self.client.status != "running":
            return f"lost the scheduler at {self.address}"
        reason = getattr(error, "reason", None) or f"{type(error).__name__}: {error}"
        return f"the cluster at {self.address} dropped a case ({reason})"

    def _watch(self) -> str | None:
        """Every 2 s: the worker threads, and a cluster left without workers."""
        now = time.monotonic()
        if self.client.status != "running":
            return f"lost the scheduler at {self.address}"
        if now - self.checked < 2.0:
            return None
        self.checked = now
        try:
            info = self.client.scheduler_info(n_workers=0)
        except Exception:  # the scheduler went away: the next look says so
            return None
        if info.get("n_workers", 0) > 0:
            self.threads, self.seen = max(1, int(info.get("total_threads", 1))), now
        elif now - self.seen > NO_WORKERS_S:
            return f"no workers left at the scheduler {self.address} for {NO_WORKERS_S:g} s"
        return None


def _failed(study: Study, case: Case, status: str) -> list[dict[str, Any]]:
    from .study import scenario_name

    name = scenario_name(study, case.scenario)
    return [{"case": case.index, "scenario": name, "controller": c, "seed": case.seed,
             "status": status[:200], "wall_s": math.nan} for c in study.controllers]


def check_address(address: str) -> str:
    """``address`` when it reads ``[tcp://]HOST:PORT``, else :class:`ClusterError`."""
    match = _ADDRESS.fullmatch(address)
    if match is None or not 0 < int(match[3]) < 65536:
        raise ClusterError(f"'{address}' is not a scheduler address: tcp://HOST:PORT")
    return address


def _connect(address: str) -> Any:
    """A client of the scheduler at ``address`` with a worker, within about
    2 x CONNECT_TIMEOUT_S, or :class:`ClusterError` saying which is missing;
    :class:`interrupt.Interrupted` when a signal comes first."""
    from distributed import Client

    check_address(address)
    try:
        asyncio.run(_handshake(address))
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except interrupt.Interrupted:
        raise
    except Exception as error:  # refused, timed out, not Dask at the other end
        reason = str(error).splitlines()[0][:120] if str(error) else type(error).__name__
        raise ClusterError(f"no Dask scheduler at {address} ({reason})") from None
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while not client.scheduler_info(n_workers=0).get("n_workers"):
        if time.monotonic() > deadline or interrupt.received() is not None:
            _close(client)
            if interrupt.received() is not None:
                raise interrupt.Interrupted(interrupt.received() or 0)
            raise ClusterError(f"no workers at the Dask scheduler {address} after waiting "
                               f"{CONNECT_TIMEOUT_S:g} s: start some with 'dask worker "
                               f"{address}'")
        time.sleep(0.2)
    return client


async def _handshake(address: str) -> None:
    """Dask's handshake with ``address``, bounded: its own waits for the answer forever
    (an HTTP server, a port that accepts and stays silent)."""
    from distributed.comm import connect

    task = asyncio.ensure_future(connect(address, timeout=CONNECT_TIMEOUT_S))
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while not task.done():
        signum = interrupt.received()
        if signum is not None or time.monotonic() > deadline:
            task.cancel()
            with contextlib.suppress(BaseException):
                await task
            if signum is not None:
                raise interrupt.Interrupted(signum)
            raise TimeoutError(f"no answer in {CONNECT_TIMEOUT_S:g} s")
        await asyncio.wait([task], timeout=0.1)
    await task.result().close()


def _close(client: Any) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=2)


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None, dashboard: bool,
            say: Callable[[str], None] | None = None) -> Iterator[Any]:
    """A client of the scheduler at ``scheduler`` or of a new local cluster, closed after."""
    from distributed import Client, LocalCluster

    _quiet()
    if scheduler is not None:
        client = _connect(scheduler)
        try:
            yield client
        finally:
            _close(client)
        return
    n = workers or os.cpu_count() or 1
    try:
        with warnings.catch_warnings():
            # The scheduler's HTTP server (health and metrics routes, dashboard or not)
            # asks for port 8787 and takes a free one when another cluster holds it; its
            # four-line warning would be the sweep's stderr.
            warnings.filterwarnings("ignore", message="Port .* is already in use",
                                    category=UserWarning)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host="127.0.0.1",
                                   dashboard_address="127.0.0.1:8787" if dashboard else None,
                                   silence_logs=logging.ERROR)
    except Exception as error:  # no temporary folder, no processes left, no free port
        raise _StopError(f"the local cluster did not start ({str(error)[:160]})") from None
    try:
        if dashboard and say is not None:
            pages = "" if importlib.util.find_spec("bokeh") else "; its pages need bokeh"
            say(f"Dask dashboard: {cluster.dashboard_link} (served to this machine only{pages})")
        with Client(cluster, set_as_default=False) as client:
            yield client
    finally:
        cluster.close()


def _quiet() -> None:
    """Quiet, lean workers: distributed configures its loggers at INFO on import (here, and
    in the worker processes, which read the environment when they start). Here the sweep
    itself says what went wrong with the cluster, in one line: distributed's own messages
    (a traceback for the reconnection it gives up when the scheduler is gone) stay out."""
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    # The workers' statistical profiler samples every thread's stack every 10 ms: on a
    # task that is pure Python in MuJoCo's callback that costs a fifth of its time.
    os.environ.setdefault("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", "False")
    # The event loop's 20 ms tick and 0.5 s system monitor take the GIL from the task
    # thread; a case lasts seconds, so coarser housekeeping loses nothing.
    os.environ.setdefault("DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL", "1s")
    os.environ.setdefault("DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL", "2s")
    for name in list(logging.root.manager.loggerDict):
        if name == "distributed" or name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.CRITICAL)
