"""The ``gantry-twin`` command line.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback),
3 a run that faulted (it still writes what it recorded).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import logging
import math
import os
import pathlib
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from gantry_twin.controllers import CONTROLLERS
from gantry_twin.models import TABLE_I
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin.scenarios import SCENARIOS, get_scenario
from gantry_twin.twin.series import SERIES_FORMATS

from . import tables
from .cli_support import (
    EXIT_BAD_INPUT,
    InputError,
    add_realism_options,
    add_supervision_options,
    believed_params,
    controller_list,
    controller_name,
    deliver_recording,
    experiments_with_progress,
    identify_with_progress,
    machine_params,
    positive_float,
    realism_options,
    report_faults,
    series_path,
    supervision_options,
    sysid_rows,
    write_json,
    write_rrd,
    write_series_files,
)

__all__ = ["main"]


_CONTROLLER_HELP = ("a registered controller (" + ", ".join(CONTROLLERS) + ") or your own, "
                    "FILE.py:NAME or package.module:NAME")


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see '{self.prog} --help')")


def _cmd_scenarios(args: argparse.Namespace) -> int:
    for name, scenario in SCENARIOS.items():
        print(f"{name:<14} {scenario.description}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from gantry_twin.twin.session import run_scenario

    scenario = get_scenario(args.scenario)
    result = run_scenario(scenario, args.controller, params=machine_params(args.params),
                          model_params=believed_params(args), control_rate_hz=args.control_rate,
                          **realism_options(args), **supervision_options(args))
    print(f"scenario {result.scenario.name}, controller {result.controller.name}")
    tables.print_gains(result.controller)
    tables.print_table([(key, tables.format_value(value))
                        for key, value in result.metrics.items()])
    if args.json is not None:
        write_json(args.json, result.as_json())
    if args.series is not None:
        write_series_files([(args.series, result)])
    write_rrd(args, [result])
    return report_faults([result])


def _cmd_compare(args: argparse.Namespace) -> int:
    from gantry_twin.twin.compare import compare

    scenario = get_scenario(args.scenario)
    comparison = compare(scenario, args.controllers, params=machine_params(args.params),
                         model_params=believed_params(args), baseline=args.baseline,
                         control_rate_hz=args.control_rate, **realism_options(args),
                         **supervision_options(args))
    print(f"scenario {comparison.scenario.name}: {comparison.scenario.description}")
    runs = list(comparison.runs.values())
    for run in runs:
        tables.print_gains(run.controller)
    tables.print_comparison(comparison)
    if args.json is not None:
        write_json(args.json, comparison.as_json())
    if args.series is not None:
        folder = pathlib.Path(args.series)
        write_series_files([(folder / f"{_file_name(name)}{args.series_format}", run)
                            for name, run in comparison.runs.items()])
    write_rrd(args, runs)
    return report_faults(runs)


def _file_name(controller: str) -> str:
    """A controller's name as a file name (a user's FILE.py:NAME has path characters)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", controller).strip("._") or "controller"


def _cmd_paper(args: argparse.Namespace) -> int:
    from .paper import claims_table

    params, model = machine_params(args.params), believed_params(args)
    machine = realism_options(args)
    runs = experiments_with_progress(params, model)
    rows = claims_table(runs)
    tables.print_claims(rows)
    payload: dict[str, Any] = {"claims": rows}
    print("\nevery registered controller against independent (reduction):")
    tables.print_claim_reductions(rows)
    faulted = [run for by_controller in runs.values() for run in by_controller.values()]
    if machine["realism"].active:
        real = experiments_with_progress(params, model, **machine)
        payload["claims_realism"] = claims_table(real)
        payload["realism"], payload["seed"] = machine["realism"].as_dict(), machine["seed"]
        print(f"\nunder realism ({', '.join(machine['realism'].active)}):")
        tables.print_claims(payload["claims_realism"])
        print("\nthe paper, the exact twin and the twin with realism (reduction, decoupled "
              "against independent):")
        tables.print_claim_columns(rows, payload["claims_realism"])
        faulted += [run for by_controller in real.values() for run in by_controller.values()]
    if args.json is not None:
        write_json(args.json, payload)
    return report_faults(faulted)


def _cmd_gains(args: argparse.Namespace) -> int:
    from gantry_twin.controllers import make_controller

    params = machine_params(args.params)
    dt = 1.0 / args.control_rate
    for name in CONTROLLERS:
        print(f"{name}: {CONTROLLERS[name][1]}")
        tables.print_gains(make_controller(name, params, dt, (math.inf,) * 3))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison

    from .paper import claims_table

    print("gantry-twin demo: the paper's three experiments on the Table I twin, "
          "decoupling against independent-axis control")
    runs = experiments_with_progress(TABLE_I)
    tables.print_claims(claims_table(runs))
    print("\nthe paper's identification campaign on the same twin:")
    campaign = identify_with_progress(TABLE_I)
    identified = comparison(campaign, TABLE_I)
    tables.print_identification(identified)
    write_rrd(args, [run for by_controller in runs.values() for run in by_controller.values()],
              by_scenario=True, campaign=campaign, identified=identified)
    return report_faults([run for by_controller in runs.values() for run in by_controller.values()])


def _cmd_identify(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison
    from gantry_twin.models import save_parameters

    params = machine_params(args.params)
    campaign = identify_with_progress(params, **realism_options(args))
    result = comparison(campaign, params)
    tables.print_identification(result)
    if args.sysid:
        result["sysid"] = sysid_rows(params, campaign)
        tables.print_sysid(result["sysid"])
    if args.json is not None:
        write_json(args.json, result)
    write_rrd(args, [], campaign=campaign, identified=result)
    if args.save_params is not None:
        try:
            save_parameters(campaign.identified, args.save_params)
        except OSError as error:
            raise InputError(f"cannot write {args.save_params}: {error.strerror}") from None
        print(f"wrote {args.save_params}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from gantry_twin.identification.validation import validate_model

    machine = machine_params(args.params)
    model = believed_params(args) or identify_with_progress(machine).identified
    result = validate_model(machine, model)
    print("simplified model (eqs. 11-17, identified parameters) against the twin, "
          "p2p-diagonal (Fig. 3)")
    tables.print_validation(result)
    if args.json is not None:
        write_json(args.json, {name: {k: v for k, v in entry.items() if k != "series"}
                                for name, entry in result.items()})
    from gantry_twin.twin.viewing import write_validation

    deliver_recording(args, lambda path: write_validation(path, result))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison
    from gantry_twin.identification.validation import validate_model

    from .paper import claims_table
    from .report import write_report

    params = machine_params(args.params)
    runs = experiments_with_progress(params)
    campaign = identify_with_progress(params)
    identified = comparison(campaign, params)
    validation = validate_model(params, campaign.identified, controllers=("independent",))
    try:
        files = write_report(pathlib.Path(args.out), runs, claims_table(runs), validation,
                             identified)
    except OSError as error:
        raise InputError(f"cannot write {args.out}: {error.strerror}") from None
    for path in files:
        print(f"wrote {path}")
    return 0


def _cmd_model(args: argparse.Namespace) -> int:
    from gantry_twin.twin.build import write_xml

    try:
        write_xml(machine_params(args.params), args.xml)
    except OSError as error:
        raise InputError(f"cannot write {args.xml}: {error.strerror}") from None
    print(f"wrote {args.xml}; view it with: python -m mujoco.viewer --mjcf {args.xml}")
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from gantry_twin.twin.fidelity import fidelity_report

    result = fidelity_report(machine_params(args.params))
    tables.print_fidelity(result)
    if args.json is not None:
        write_json(args.json, result)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    result = run_bench(repeats=args.repeats, control_rate_hz=args.control_rate,
                       controller=args.controller)
    tables.print_bench(result)
    if args.json is not None:
        write_json(args.json, result)
    return 0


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


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="a built-in scenario (see 'gantry-twin scenarios') "
                                         "or a scenario .toml file")
    _add_machine_options(parser, model=True)
    parser.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    _add_viewer(parser)
    parser.add_argument("--yaw-gain", type=positive_float, default=None, metavar="K",
                        help="exaggerate the yaw K times in the 3D scene (default 1000)")
    _add_rate(parser)
    add_realism_options(parser)
    add_supervision_options(parser)


def _add_rate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--control-rate", type=positive_float, default=DEFAULT_CONTROL_RATE_HZ,
                        metavar="HZ", help="control rate (default 10000)")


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


def _parser() -> _Parser:
    parser = _Parser(prog="gantry-twin", description=__doc__.splitlines()[0])
    version = importlib.metadata.version("gantry-twin")
    parser.add_argument("--version", action="version", version=f"gantry-twin {version}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _command(sub, "scenarios", "list the built-in scenarios", _cmd_scenarios, machine=False)

    run = sub.add_parser("run", help="run a scenario headless and print its metrics")
    _add_run_options(run)
    run.add_argument("--controller", default="independent", type=controller_name,
                     metavar="NAME", help=_CONTROLLER_HELP + " (default independent)")
    run.add_argument("--series", type=series_path, metavar="OUT.csv|OUT.parquet",
                     help="write one row per control tick: encoders, forces, yaw, set-points")
    run.set_defaults(func=_cmd_run)

    compare = sub.add_parser("compare", help="decoupled against a baseline on one scenario")
    _add_run_options(compare)
    compare.add_argument("--controllers", type=controller_list, metavar="A,B,...",
                         help="the controllers to compare, each as --controller takes "
                              "(default: the baseline and decoupled)")
    compare.add_argument("--baseline", type=controller_name, metavar="NAME", default=None,
                         help="the controller the others are measured against (default: "
                              "the first of --controllers, or independent)")
    compare.add_argument("--series", metavar="DIR",
                         help="write each controller's time series to DIR/NAME.csv")
    compare.add_argument("--series-format", choices=SERIES_FORMATS, default=".csv",
                         help="file type of --series (default .csv)")
    compare.set_defaults(func=_cmd_compare)

    add_realism_options(_command(sub, "paper", "the paper's claims measured on the twin",
                                 _cmd_paper, model=True,
                                 json_help="write the claims table as JSON"))
    _add_rate(_command(sub, "gains", "every controller's gains and their design rule",
                       _cmd_gains))

    identify = _command(sub, "identify", "the paper's identification campaign on the twin",
                        _cmd_identify, json_help="write true against identified")
    add_realism_options(identify)
    identify.add_argument("--save-params", metavar="OUT.toml",
                          help="write the identified parameter set")
    _add_viewer(identify)
    identify.add_argument("--sysid", action="store_true",
                          help="also fit the MJCF with mujoco.sysid and report it beside")

    validate = _command(sub, "validate", "the simplified model against the twin (Fig. 3)",
                        _cmd_validate, model=True, json_help="write the comparison as JSON")
    _add_viewer(validate)
    report_cmd = _command(sub, "report", "the paper's figures as PNG files and an index page",
                          _cmd_report)
    report_cmd.add_argument("--out", metavar="DIR", default="report",
                            help="folder to write (default: report)")
    model = _command(sub, "model", "write the twin as a standalone MJCF file", _cmd_model)
    model.add_argument("--xml", metavar="OUT.xml", required=True, help="file to write")
    _command(sub, "verify", "measure the twin against the analytic model", _cmd_verify,
             json_help="write the measurements as JSON")

    bench = _command(sub, "bench", "closed-loop cost against bare mj_step", _cmd_bench,
                     machine=False, json_help="write the figures as JSON")
    bench.add_argument("--repeats", type=int, default=5, help="best of N (default 5)")
    bench.add_argument("--controller", default="independent", type=controller_name,
                       metavar="NAME", help=_CONTROLLER_HELP + " (default independent)")
    _add_rate(bench)
    _add_viewer(_command(sub, "demo", "the main job on the built-in twin", _cmd_demo,
                         machine=False), default="demo.rrd")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``gantry-twin``; returns the exit code."""
    # MuJoCo's own warnings reach absl's log through dm_control; a run reports
    # them once, as its fault.
    logging.getLogger("absl").setLevel(logging.ERROR)
    try:
        args = _parser().parse_args(argv)
        return int(args.func(args))
    except ValueError as error:  # InputError, ParameterFileError, validation errors
        print(f"gantry-twin: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader (head, less) left early: not a failure of the run.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
