"""The ``gantry-twin`` command line: every sub-command's options; the twin's commands
run from :mod:`.commands`, the others (identify, validate, report, demo) are handed in
by the entry point, ``gantry_twin.cli`` (so the twin imports no identification).

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback),
3 a run that faulted (it still writes what it recorded), 4 a study not finished
(cases not computed: rerun the same command), 130/143 interrupted.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import logging
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NoReturn

from gantry_twin.controllers import BASELINE, CANDIDATE, CONTROLLERS, DEFAULT_CONTROL_RATE_HZ
from gantry_twin.controllers.matching import DesignError
from gantry_twin.twin import interrupt, learning_study  # noqa: F401 (registers learn = true)
from gantry_twin.twin.scenarios import MAX_DURATION_S
from gantry_twin.twin.series import SERIES_FORMATS
from gantry_twin.twin.units import YAW_GAIN

from . import commands, frequency, learn, studies
from .cli_support import (
    EXIT_BAD_INPUT,
    EXIT_FAULT,
    InputError,
    add_compensation_option,
    add_realism_options,
    add_supervision_options,
    control_rate,
    control_rates_text,
    controller_list,
    controller_name,
    positive_float,
    positive_int,
    resolve_fmu_controllers,
    series_path,
)
from .failures import FaultError, design_failure
from .frequency import stroke_position

__all__ = ["Command", "build_parser", "run_cli"]

Command = Callable[[argparse.Namespace], int]
"""What a sub-command does with its parsed options; returns the exit code."""


_CONTROLLER_HELP = ("a registered controller (" + ", ".join(CONTROLLERS) + ") or your own, "
                    "FILE.py:NAME or package.module:NAME, or an FMU, FILE.fmu[:MAP.toml]")


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see '{self.prog} --help')")


def _add_machine_options(parser: argparse.ArgumentParser, model: bool = False) -> None:
    parser.add_argument("--params", metavar="FILE.toml",
                        help="machine parameters (default: Table I)")
    if model:
        parser.add_argument("--model-params", metavar="FILE.toml",
                            help="parameters the controllers believe (default: the machine's)")


def _add_viewer(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    parser.add_argument("--rrd", metavar="OUT.rrd", default=default,
                        help="write a Rerun recording" + (f" (default {default})" if default
                                                          else ""))
    parser.add_argument("--spawn", action="store_true",
                        help="open the recording in the Rerun viewer (needs a display)")


def _add_fmu_map(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fmu-map", metavar="MAP.toml",
                        help="the controller FMUs' own variable names (docs/fmi.md)")


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="a built-in scenario (see 'gantry-twin scenarios') "
                                         "or a scenario .toml file")
    _add_machine_options(parser, model=True)
    parser.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    _add_viewer(parser)
    parser.add_argument("--yaw-gain", type=positive_float, default=None, metavar="K",
                        help=f"exaggerate the yaw K times in the 3D scene (default {YAW_GAIN:g})")
    _add_rate(parser)
    _add_fmu_map(parser)
    parser.add_argument("--max-duration", type=positive_float, default=MAX_DURATION_S,
                        metavar="S", help="longest scenario to run, simulated s "
                                          f"(default {MAX_DURATION_S:g})")
    add_realism_options(parser)
    add_compensation_option(parser)
    add_supervision_options(parser)
    _add_tick_timeout(parser)


def _add_tick_timeout(parser: argparse.ArgumentParser) -> None:
    limit = interrupt.DEFAULT_TICK_TIMEOUT_S
    parser.add_argument("--tick-timeout", type=positive_float, default=limit, metavar="S",
                        help="longest wall time one controller tick (or reset) may take; "
                             f"longer is the fault controller_timeout (default {limit:g} s)")


def _add_rate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--control-rate", type=control_rate, default=DEFAULT_CONTROL_RATE_HZ,
                        metavar="HZ", help=f"control rate, {control_rates_text()} "
                                           f"(default {DEFAULT_CONTROL_RATE_HZ:g})")


def add_controller_option(parser: Any, help_text: str = _CONTROLLER_HELP) -> None:
    """``--controller NAME``, the baseline by default."""
    parser.add_argument("--controller", default=BASELINE, type=controller_name, metavar="NAME",
                        help=f"{help_text} (default {BASELINE})")


def _command(sub: Any, name: str, help_text: str, func: Any, *, machine: bool = True,
             model: bool = False, json_help: str | None = None) -> argparse.ArgumentParser:
    """A sub-command with the usual --params [--model-params] [--json] options."""
    parser = sub.add_parser(name, help=help_text)
    if machine:
        _add_machine_options(parser, model=model)
    if json_help is not None:
        parser.add_argument("--json", metavar="OUT.json", help=json_help)
    parser.set_defaults(func=func)
    return parser


def _add_frf_switch(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-frf", dest="frf", action="store_false",
                        help="skip measuring each controller's crossovers (about 2 s each)")


def _add_sweep(sub: Any) -> None:
    sweep = _command(sub, "sweep", "run studies (TOML) on Dask: distributions, not single runs",
                     studies.cmd_sweep, machine=False)
    sweep.epilog = (f"exit code {studies.EXIT_NOT_FINISHED}: the study stopped before its end "
                    "(the scheduler or every worker lost, or an output could not be written); "
                    "the cases done are kept and the same command finishes the rest")
    sweep.add_argument("studies", nargs="+", metavar="STUDY.toml",
                       help="study files (several: each into OUT/NAME)")
    sweep.add_argument("--out", required=True, metavar="DIR",
                       help="results folder; rerun into it to finish what is missing")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="local worker processes, one thread each (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask scheduler, tcp://HOST:PORT (refused, exit 2, "
                            "when it does not answer or has no worker)")
    sweep.add_argument("--dashboard", action="store_true",
                       help="serve the local cluster's Dask dashboard on 127.0.0.1:8787 "
                            "(this machine only)")


def _add_logs(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--from-logs", metavar="DIR", help=what)
    parser.add_argument("--map", metavar="MAP.toml",
                        help="the drive's column names and units for --from-logs")


def _add_frf(sub: Any) -> None:
    frf = _command(sub, "frf", "plant and loops measured in the frequency domain",
                   frequency.cmd_frf, model=True, json_help="write modes, loops and margins")
    group = frf.add_mutually_exclusive_group()
    add_controller_option(group)
    group.add_argument("--controllers", type=controller_list, metavar="A,B,...",
                       help="several controllers, measured one after the other")
    group.add_argument("--all", action="store_true", help="every registered controller")
    frf.add_argument("--y", type=stroke_position, default=0.0, metavar="M",
                     help="payload position, m (default 0)")
    frf.add_argument("--png", metavar="OUT.png", help="write the Bode plots")
    frf.add_argument("--markdown", metavar="OUT.md", help="write the margins table as markdown")
    frf.add_argument("--rrd", metavar="OUT.rrd", help="write the Bode plots as a Rerun recording")
    add_realism_options(frf)
    add_compensation_option(frf)
    _add_rate(frf)
    _add_tick_timeout(frf)
    _add_fmu_map(frf)


def build_parser(handed: Mapping[str, Command]) -> _Parser:
    """Every sub-command; ``handed``: identify, validate, report and demo."""
    parser = _Parser(prog="gantry-twin",
                     description="gantry-twin: a digital twin of a dual-drive gantry stage "
                                 "(exit codes: 0 done, 2 bad input, 3 a run faulted, "
                                 f"{studies.EXIT_NOT_FINISHED} a study not finished, "
                                 "130/143 interrupted)")
    version = importlib.metadata.version("gantry-twin")
    parser.add_argument("--version", action="version", version=f"gantry-twin {version}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _command(sub, "scenarios", "list the built-in scenarios", commands.cmd_scenarios, machine=False)

    run = sub.add_parser("run", help="run a scenario headless and print its metrics")
    _add_run_options(run)
    add_controller_option(run)
    run.add_argument("--series", type=series_path, metavar="OUT.csv|OUT.parquet",
                     help="write one row per control tick: encoders, forces, yaw, set-points")
    run.set_defaults(func=commands.cmd_run)

    compare = sub.add_parser("compare", help=f"{CANDIDATE} against a baseline on one scenario")
    _add_run_options(compare)
    compare.add_argument("--controllers", type=controller_list, metavar="A,B,...",
                         help="the controllers to compare, each as --controller takes "
                              f"(default: the baseline and {CANDIDATE})")
    compare.add_argument("--baseline", type=controller_name, metavar="NAME", default=None,
                         help="the controller the others are measured against (default: "
                              f"the first of --controllers, or {BASELINE})")
    compare.add_argument("--series", metavar="DIR",
                         help="write each controller's time series to DIR/NAME.csv")
    compare.add_argument("--series-format", choices=SERIES_FORMATS, default=".csv",
                         help="file type of --series (default .csv)")
    _add_frf_switch(compare)
    compare.set_defaults(func=commands.cmd_compare)

    # issue 22: learning control (twin/app/learn.py) and the replay of what it learned
    learn.register(sub, _add_run_options, _CONTROLLER_HELP)
    learn.add_feedforward_option(run)
    learn.add_feedforward_option(compare)

    paper = _command(sub, "paper", "the paper's claims measured on the twin",
                     commands.cmd_paper, model=True, json_help="write the claims table as JSON")
    add_realism_options(paper)
    add_compensation_option(paper)
    _add_frf_switch(paper)
    _add_tick_timeout(paper)
    _add_frf(sub)
    _add_sweep(sub)
    _add_rate(_command(sub, "gains", "every controller's gains and their design rule",
                       commands.cmd_gains))

    identify = _command(sub, "identify", "the paper's identification campaign on the twin",
                        handed["identify"], json_help="write true against identified")
    add_realism_options(identify)
    _add_tick_timeout(identify)
    identify.add_argument("--save-params", metavar="OUT.toml",
                          help="write the identified parameter set")
    identify.add_argument("--save-compensation", metavar="OUT.toml",
                          help="identify the detent and friction maps too and write them")
    identify.add_argument("--export-program", metavar="DIR",
                          help="write every identification run's program for a real drive, "
                               "with a README.txt of what to run and log, and stop")
    _add_logs(identify, "identify the machine a drive's scope logged (one file per run, as "
                        "--export-program's README says)")
    identify.add_argument("--save-logs", metavar="DIR",
                          help="write each run as a drive's scope would have logged it")
    _add_viewer(identify)
    identify.add_argument("--sysid", action="store_true",
                          help="also fit the MJCF with mujoco.sysid and report it beside "
                               "(takes about six minutes on 2 cores)")

    validate = _command(sub, "validate", "the simplified model against the twin (Fig. 3)",
                        handed["validate"], model=True, json_help="write the comparison as JSON")
    _add_viewer(validate)
    _add_logs(validate, "replay a logged machine's experiments (identify --export-program's "
                        "runs) on the twin of --params: how far its encoders are")
    report_cmd = _command(sub, "report", "the paper's figures as PNG files and an index page",
                          handed["report"])
    report_cmd.add_argument("--out", metavar="DIR", default="report",
                            help="folder to write (default: report)")
    model = _command(sub, "model", "write the twin as a standalone MJCF file", commands.cmd_model)
    model.add_argument("--xml", metavar="OUT.xml", required=True, help="file to write")
    _command(sub, "verify", "measure the twin against the analytic model", commands.cmd_verify,
             json_help="write the measurements as JSON")

    fmu = _command(sub, "fmu", "write the twin as an FMI 2.0 co-simulation FMU",
                   commands.cmd_fmu)
    fmu.add_argument("fmu_file", metavar="OUT.fmu", help="the FMU to write")
    add_realism_options(fmu)
    fmu.add_argument("--start", nargs=2, type=float, default=(0.0, 0.0), metavar=("X", "Y"),
                     help="where the stage starts at rest, m (default 0 0; the FMU's "
                          "X_start and Y_start parameters)")
    _add_rate(fmu)

    bench = _command(sub, "bench", "closed-loop cost against bare mj_step", commands.cmd_bench,
                     machine=False, json_help="write the figures as JSON")
    bench.add_argument("--repeats", type=int, default=5, help="best of N (default 5)")
    add_controller_option(bench)
    _add_rate(bench)
    bench.add_argument("--study", action="store_true",
                       help="time a two-dozen-run study instead: in-process, 1 and N Dask "
                            "workers")
    bench.add_argument("--workers", type=positive_int, metavar="N",
                       help="workers of --study's local cluster (default: the cores)")
    bench.add_argument("--env", action="store_true",
                       help="time the suite's residual environment instead (1 ms agent "
                            "steps on p2p-sync) against bare mj_step and run")
    bench.add_argument("--fmu", action="store_true",
                       help="time a PID controller FMU (built here) per tick against the "
                            "same law in Python, on p2p-sync")
    _add_viewer(_command(sub, "demo", "the main job on the built-in twin", handed["demo"],
                         machine=False), default="demo.rrd")
    return parser


def run_cli(argv: Sequence[str] | None, handed: Mapping[str, Command]) -> int:
    """``gantry-twin`` with the arguments ``argv`` (None: the process's) and the
    sub-commands ``handed`` in (:func:`build_parser`); returns the exit code."""
    # MuJoCo's own warnings reach absl's log through dm_control; a run reports
    # them once, as its fault.
    logging.getLogger("absl").setLevel(logging.ERROR)
    interrupt.reset()
    with interrupt.installed():  # before parsing: it imports users' controllers
        code, stopped = _run_command(argv, handed)
        signum = interrupt.received()
    if signum is not None:
        how = (f"stopped {interrupt.GRACE_S:g} s later in code that checks no signal; "
               "what was written before is kept") if stopped else \
            "every axis stopped, the data so far written"
        print(f"gantry-twin: interrupted by {interrupt.signal_name(signum)}: {how}",
              file=sys.stderr)
        return interrupt.EXIT_CODES[signum]
    return code


def _run_command(argv: Sequence[str] | None, handed: Mapping[str, Command]
                 ) -> tuple[int, bool]:
    """(exit code, whether the signal deadline had to stop the command)."""
    args = None
    try:
        args = build_parser(handed).parse_args(argv)
        resolve_fmu_controllers(args)
        limit = getattr(args, "tick_timeout", interrupt.DEFAULT_TICK_TIMEOUT_S)
        with interrupt.tick_timeout(limit):
            return int(args.func(args)), False
    except interrupt.Stopped:
        return 0, True
    except FaultError as error:
        print(f"gantry-twin: {error}", file=sys.stderr)
        return EXIT_FAULT, False
    except ValueError as error:  # InputError, ParameterFileError, validation errors
        if interrupt.received() is None:  # after a signal, the signal is the news
            line = design_failure(args, error) if isinstance(error, DesignError) else error
            print(f"gantry-twin: error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT, False
    except BrokenPipeError:
        # The reader (head, less) left early: not a failure of the run.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0, False
