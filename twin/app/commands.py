"""What the twin's ``gantry-twin`` sub-commands do; ``cli`` parses the options and calls them
(identify, validate, report and demo need the identification: ``identification.commands``)."""

from __future__ import annotations

import argparse
import math
import pathlib
import re
import textwrap
from typing import Any

from gantry_twin.controllers import CONTROLLERS, DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin import interrupt
from gantry_twin.twin.scenarios import SCENARIOS, get_scenario

from . import tables
from .cli_support import (
    InputError,
    believed_params,
    check_outputs,
    compensation_option,
    machine_params,
    realism_options,
    report_faults,
    supervision_options,
    write_json,
    write_output,
    write_rrd,
    write_series_files,
)
from .frequency import measured_crossovers, print_crossovers
from .learn import feedforward_option  # issue 22: --feedforward FILE
from .progress import experiments_with_progress

__all__ = [
    "cmd_bench",
    "cmd_compare",
    "cmd_gains",
    "cmd_model",
    "cmd_paper",
    "cmd_run",
    "cmd_scenarios",
    "cmd_verify",
]


def cmd_scenarios(args: argparse.Namespace) -> int:
    for name, scenario in SCENARIOS.items():
        print(textwrap.fill(scenario.description, width=98, initial_indent=f"{name:<14} ",
                            subsequent_indent=" " * 15))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from gantry_twin.twin.session import run_scenario

    check_outputs(args)
    scenario = get_scenario(args.scenario)
    result = run_scenario(scenario, args.controller, params=machine_params(args.params),
                          model_params=believed_params(args), control_rate_hz=args.control_rate,
                          max_duration=args.max_duration, **realism_options(args),
                          **supervision_options(args), **compensation_option(args),
                          **feedforward_option(args))
    print(f"scenario {result.scenario.name}, controller {result.controller.name}")
    tables.print_gains(result.controller)
    tables.print_metrics(result.metrics)
    if args.json is not None:
        write_json(args.json, result.as_json())
    if args.series is not None:
        write_series_files([(args.series, result)])
    write_rrd(args, [result])
    return report_faults([result])


def cmd_compare(args: argparse.Namespace) -> int:
    from gantry_twin.twin.compare import compare

    check_outputs(args)
    scenario = get_scenario(args.scenario)
    comparison = compare(scenario, args.controllers, params=machine_params(args.params),
                         model_params=believed_params(args), baseline=args.baseline,
                         control_rate_hz=args.control_rate, max_duration=args.max_duration,
                         **realism_options(args), **supervision_options(args),
                         **compensation_option(args), **feedforward_option(args))
    print(textwrap.fill(f"scenario {comparison.scenario.name}: "
                        f"{comparison.scenario.description}", width=98,
                        subsequent_indent="  "))
    runs = list(comparison.runs.values())
    for run in runs:
        tables.print_gains(run.controller)
    tables.print_comparison(comparison)
    document = comparison.as_json()
    if args.frf:
        document["crossovers"] = measured_crossovers(
            list(comparison.runs), machine_params(args.params), believed_params(args),
            realism_options(args, quiet=True), args.control_rate)
        print_crossovers(document["crossovers"])
    if args.json is not None:
        write_json(args.json, document)
    if args.series is not None:
        folder = pathlib.Path(args.series)
        write_series_files([(folder / f"{_file_name(name)}{args.series_format}", run)
                            for name, run in comparison.runs.items()])
    write_rrd(args, runs)
    return report_faults(runs)


def _file_name(controller: str) -> str:
    """A controller's name as a file name (a user's FILE.py:NAME has path characters)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", controller).strip("._") or "controller"


def cmd_paper(args: argparse.Namespace) -> int:
    from .paper import built_ins, claims_table

    check_outputs(args)
    params, model = machine_params(args.params), believed_params(args)
    machine = realism_options(args)
    runs = experiments_with_progress(params, model)
    if interrupt.received() is not None:
        return _paper_interrupted(args, runs)
    rows = claims_table(runs)
    tables.print_claims(rows)
    payload: dict[str, Any] = {"claims": rows}
    print("\nevery registered controller against independent (reduction):")
    tables.print_claim_reductions(rows)
    faulted = [run for by_controller in runs.values() for run in by_controller.values()]
    if compensation_option(args) and not machine["realism"].active:
        raise InputError("--compensation needs --realism: the exact twin has no detent or "
                         "friction ripple to compensate")
    if machine["realism"].active:
        real = experiments_with_progress(params, model, **machine)
        if interrupt.received() is not None:
            return _paper_interrupted(args, runs)
        payload["claims_realism"] = claims_table(real)
        payload["realism"], payload["seed"] = machine["realism"].as_dict(), machine["seed"]
        print(f"\nunder realism ({', '.join(machine['realism'].active)}):")
        tables.print_claims(payload["claims_realism"])
        print("\nthe paper, the exact twin and the twin with realism (reduction, decoupled "
              "against independent; --compensation: the maps fed forward under realism):")
        compensated = None
        maps = compensation_option(args)
        if maps:
            runs_c = experiments_with_progress(params, model, **machine, **maps)
            compensated = payload["claims_compensated"] = claims_table(runs_c)
            faulted += [run for by_controller in runs_c.values() for run in by_controller.values()]
        tables.print_claim_columns(rows, payload["claims_realism"], compensated)
        faulted += [run for by_controller in real.values() for run in by_controller.values()]
    if args.frf:
        payload["crossovers"] = measured_crossovers(built_ins(), params, model, {},
                                                    DEFAULT_CONTROL_RATE_HZ)
        print_crossovers(payload["crossovers"])
    if args.json is not None:
        write_json(args.json, payload)
    return report_faults(faulted)


def _paper_interrupted(args: argparse.Namespace, runs: Any) -> int:
    """paper stopped by a signal: --json gets the runs of the exact twin finished before it
    (the claims need them all)."""
    from .paper import finished_runs

    if args.json is not None:
        write_json(args.json, finished_runs(runs))
    return 0


def cmd_gains(args: argparse.Namespace) -> int:
    from gantry_twin.controllers import make_controller

    params = machine_params(args.params)
    dt = 1.0 / args.control_rate
    for name in CONTROLLERS:
        print(textwrap.fill(f"{name}: {CONTROLLERS[name][1]}", width=98,
                            subsequent_indent="  "))
        tables.print_gains(make_controller(name, params, dt, (math.inf,) * 3))
    return 0


def cmd_model(args: argparse.Namespace) -> int:
    from gantry_twin.twin.build import write_xml

    check_outputs(args)
    params = machine_params(args.params)
    write_output(args.xml, lambda path: write_xml(params, path))
    print(f"wrote {args.xml}; view it with: python -m mujoco.viewer --mjcf {args.xml}")
    return 0


def cmd_fmu(args: argparse.Namespace) -> int:
    from gantry_twin.twin.fmu_export import export_fmu
    from gantry_twin.twin.fmu_slave import NEEDS

    if pathlib.Path(args.fmu_file).suffix != ".fmu":
        raise InputError(f"OUT.fmu {args.fmu_file!r}: the FMU's file name must end in .fmu")
    check_outputs(args)
    params = machine_params(args.params)
    seed = realism_options(args)["seed"]
    try:
        write_output(args.fmu_file, lambda path: export_fmu(
            path, params, args.realism or "exact", seed, tuple(args.start), args.control_rate))
    except ValueError as error:
        raise InputError(str(error)) from None
    print(f"wrote {args.fmu_file}: FMI 2.0 co-simulation, inputs F1 F2 Fy (N), outputs x1 x2 y "
          f"vx1 vx2 vy yaw fault. {NEEDS}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from gantry_twin.twin.fidelity import fidelity_report

    check_outputs(args)
    result = fidelity_report(machine_params(args.params))
    tables.print_fidelity(result)
    if args.json is not None:
        write_json(args.json, result)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    check_outputs(args)
    if args.study:
        from .study_bench import run_study_bench

        result = run_study_bench(args.workers)
        tables.print_study_bench(result)
        if args.json is not None:
            write_json(args.json, result)
        return 0
    if args.env:
        from gantry_twin.suite.bench import run_env_bench  # the suite builds on the twin

        result = run_env_bench(repeats=args.repeats, controller=args.controller)
        tables.print_env_bench(result)
        if args.json is not None:
            write_json(args.json, result)
        return 0
    if args.fmu:
        from .fmu_bench import run_fmu_bench

        result = run_fmu_bench(repeats=args.repeats)
        tables.print_fmu_bench(result)
        if args.json is not None:
            write_json(args.json, result)
        return 0
    result = run_bench(repeats=args.repeats, control_rate_hz=args.control_rate,
                       controller=args.controller)
    tables.print_bench(result)
    if args.json is not None:
        write_json(args.json, result)
    return 0
