"""``gantry-twin identify`` for a machine someone owns: ``--export-program``,
``--from-logs`` (``--map``) and the logs ``--save-logs`` writes (:mod:`owned`)."""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import sys
from collections.abc import Callable, Iterator

from gantry_twin.models import save_parameters
from gantry_twin.twin.app import tables
from gantry_twin.twin.app.cli_support import InputError, machine_params, write_json, write_output
from gantry_twin.twin.app.failures import identification_faults
from gantry_twin.twin.app.progress import with_progress

from .bench import Bench
from .campaign import EXPERIMENTS, run_campaign
from .logs import LogError, Logs, Machine, read_column_map, read_machine
from .owned import exported_runs, logged_bench, logged_result, poor_fits, stated_machine
from .presliding import identify_compensation
from .programs import export_programs, save_logs
from .session import Runs

__all__ = ["cmd_export", "cmd_from_logs", "cmd_validate_logs", "write_logs"]

_MACHINE_OPTIONS = ("realism", "seed", "compensation")
"""``identify`` options that describe the simulated machine: a log is the real one."""


def _refuse_machine_options(args: argparse.Namespace, mode: str) -> None:
    for option in _MACHINE_OPTIONS:
        if getattr(args, option, None) is not None:
            raise InputError(f"--{option} describes the twin; {mode} leaves it out")


def cmd_export(args: argparse.Namespace) -> int:
    _refuse_machine_options(args, "--export-program")
    prior = machine_params(args.params)
    runs: Runs = {}
    print("the identification's runs on the twin of the nameplate values (maps, friction "
          "dynamics, the seven experiments) ...", flush=True)
    with identification_faults():
        bench = exported_runs(prior, runs)
    paths = _into(args.export_program, lambda: export_programs(runs, bench, args.export_program))
    print(f"wrote {len(paths) - 1} programs and README.txt into {args.export_program}")
    return 0


def write_logs(folder: str, runs: Runs, bench: Bench) -> None:
    """``--save-logs``: every run of ``runs`` as its log, and ``bench``'s stated machine."""
    paths = _into(folder, lambda: save_logs(runs, stated_machine(bench), folder))
    print(f"wrote {len(paths) - 1} logs and machine.toml into {folder}")


def _into(folder: str, write: Callable[[], list[pathlib.Path]]) -> list[pathlib.Path]:
    try:
        return write()
    except OSError as error:
        raise InputError(f"cannot write {folder}: {error.strerror or error}") from None


def cmd_from_logs(args: argparse.Namespace) -> int:
    from .commands import report_maps

    _refuse_machine_options(args, "--from-logs")
    if args.save_logs is not None:
        raise InputError("--save-logs writes the twin's runs; --from-logs reads a machine's")
    logs, machine = _logs(args)
    prior = machine_params(args.params)
    with identification_faults(), _bad_logs():
        bench, document = logged_bench(logs, machine, prior, lambda b: report_maps(
            args, lambda: identify_compensation(b)))
        campaign = with_progress(len(EXPERIMENTS), "identification", "experiment",
                                 lambda done: run_campaign(bench, progress=done))
    result = logged_result(campaign, logs)
    if document is not None:
        result["compensation"] = document
    tables.print_logged_identification(result)
    for line in poor_fits(result):
        print(f"gantry-twin: {line}", file=sys.stderr)
    if args.json is not None:
        write_json(args.json, result)
    if args.save_params is not None:
        write_output(args.save_params, lambda path: save_parameters(campaign.identified, path))
        print(f"wrote {args.save_params}")
    return 0


def cmd_validate_logs(args: argparse.Namespace) -> int:
    """``validate --from-logs``: the twin of ``--params`` replaying each logged experiment."""
    from .replay import replay_errors

    logs, machine = _logs(args)
    with identification_faults(), _bad_logs():
        result = replay_errors(machine_params(args.params), logs, machine)
    print(f"the twin of {args.params or 'Table I'} driven by each logged experiment's "
          "commanded forces, from rest, against the logged encoders:")
    tables.print_table([(name, f"{row['rms_um']:.4g}", f"{row['peak_um']:.4g}", row["axis"],
                         "" if row["fault"] is None else row["fault"]["reason"])
                        for name, row in result.items()],
                       header=("experiment", "RMS (µm)", "peak (µm)", "peak on", "fault"))
    if args.json is not None:
        write_json(args.json, result)
    return 0


def _logs(args: argparse.Namespace) -> tuple[Logs, Machine]:
    try:
        column_map = None if args.map is None else read_column_map(args.map)
        logs = Logs(args.from_logs, column_map)
        return logs, read_machine(logs.folder)
    except ValueError as error:
        raise InputError(str(error)) from None


@contextlib.contextmanager
def _bad_logs() -> Iterator[None]:
    """A log's error (it names the file and the column) as the command line's bad input."""
    try:
        yield
    except LogError as error:
        raise InputError(str(error)) from None
