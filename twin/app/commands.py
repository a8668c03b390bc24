"""What each ``gantry-twin`` sub-command does; ``cli`` parses the options and calls them."""

from __future__ import annotations

import argparse
import math
import pathlib
import re
import textwrap
from typing import Any

from gantry_twin.controllers import BASELINE, CANDIDATE, CONTROLLERS
from gantry_twin.models import TABLE_I
from gantry_twin.twin import interrupt
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin.scenarios import SCENARIOS, get_scenario

from . import tables
from .cli_support import (
    InputError,
    believed_params,
    check_outputs,
    compensation_option,
    deliver_recording,
    machine_params,
    realism_options,
    report_faults,
    supervision_options,
    sysid_rows,
    write_json,
    write_output,
    write_partial_campaign,
    write_rrd,
    write_series_files,
)
from .failures import identification_faults
from .frequency import measured_crossovers, print_crossovers
from .learn import feedforward_option  # issue 22: --feedforward FILE
from .progress import experiments_with_progress, identify_with_progress

__all__ = [
    "cmd_bench",
    "cmd_compare",
    "cmd_demo",
    "cmd_gains",
    "cmd_identify",
    "cmd_model",
    "cmd_paper",
    "cmd_report",
    "cmd_run",
    "cmd_scenarios",
    "cmd_validate",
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


def cmd_demo(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison

    from .paper import claims_table

    check_outputs(args)
    print("gantry-twin demo: the paper's three experiments on the Table I twin,\n"
          "every registered controller against independent-axis control")
    runs = experiments_with_progress(TABLE_I)
    tables.print_claims(claims_table(runs))
    print("\nthe paper's identification campaign on the same twin:")
    campaign = identify_with_progress(TABLE_I)
    identified = comparison(campaign, TABLE_I)
    tables.print_identification(identified)
    write_rrd(args, [run for by_controller in runs.values() for run in by_controller.values()],
              by_scenario=True, campaign=campaign, identified=identified)
    return report_faults([run for by_controller in runs.values() for run in by_controller.values()])


def cmd_identify(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison
    from gantry_twin.models import save_parameters

    check_outputs(args)
    params = machine_params(args.params)
    machine = realism_options(args)
    maps = None
    if args.save_compensation is not None or machine["realism"].active:
        with identification_faults():
            maps, document = _identify_maps(args, params, machine)
    try:
        campaign = identify_with_progress(params, **machine,
                                          compensation=maps)
    except interrupt.Interrupted as stop:
        return write_partial_campaign(args, stop)
    result = comparison(campaign, params)
    tables.print_identification(result)
    if maps is not None:
        result["compensation"] = document
    if args.sysid:
        result["sysid"] = sysid_rows(params, campaign)
        tables.print_sysid(result["sysid"])
    if args.json is not None:
        write_json(args.json, result)
    write_rrd(args, [], campaign=campaign, identified=result)
    if args.save_params is not None:
        write_output(args.save_params,
                     lambda path: save_parameters(campaign.identified, path))
        print(f"wrote {args.save_params}")
    return 0


def _identify_maps(args: argparse.Namespace, params: Any, machine: dict[str, Any]
                   ) -> tuple[Any, dict[str, Any]]:
    """The detent and friction traverses (loops tuned from the nameplate values), first:
    the campaign's estimators then take the maps into account."""
    from gantry_twin.controllers.compensation import save_compensation
    from gantry_twin.identification.experiments import Bench
    from gantry_twin.identification.maps import significance_lines
    from gantry_twin.identification.presliding import identify_compensation
    from gantry_twin.twin.machine import GantryTwin

    twin = GantryTwin(params, **machine)
    print("detent and friction maps (traverses at 40 mm/s forth and back), friction dynamics "
          "(moves at 0.25-16 mm/s):", flush=True)
    compensation, document = identify_compensation(
        Bench(twin, params.L_b, params.L_h, drive=machine["realism"].drive))
    tables.print_maps(document)
    if args.save_compensation is not None:
        write_output(args.save_compensation, lambda path: save_compensation(
            compensation, path, "identified by gantry-twin identify: traverses at 40 mm/s, "
            "moves at 0.25-16 mm/s, the drives' settings\n" + significance_lines(document)))
        print(f"wrote {args.save_compensation}")
    print()
    return compensation, document


def cmd_validate(args: argparse.Namespace) -> int:
    from gantry_twin.identification.validation import validate_model

    check_outputs(args)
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


def cmd_report(args: argparse.Namespace) -> int:
    from gantry_twin.identification import comparison
    from gantry_twin.identification.validation import validate_model
    from gantry_twin.twin.outputs import moved_into

    from .frequency import bode_figure
    from .paper import claims_table
    from .report import write_report

    check_outputs(args)
    params = machine_params(args.params)
    runs = experiments_with_progress(params)
    campaign = identify_with_progress(params)
    identified = comparison(campaign, params)
    validation = validate_model(params, campaign.identified)
    bode = _bode_for_report(params)
    out = pathlib.Path(args.out)
    try:
        with moved_into(out) as staging:  # each file whole, or the old one kept
            bode_figure(staging / "fig_frf_loops.png", *bode)
            files = write_report(staging, runs, claims_table(runs), validation, identified)
    except OSError as error:
        raise InputError(f"cannot write {args.out}: {error.strerror or error}") from None
    for path in files:
        print(f"wrote {out / path.name}")
    return 0


def _bode_for_report(params: Any) -> tuple[list[Any], Any]:
    """fig_frf_loops.png's data: plant and loops of the baseline and both decoupled tunings."""
    from gantry_twin.twin.loops import analytic_plant
    from gantry_twin.twin.session import measure_loops

    results = [measure_loops(name, params=params)
               for name in (BASELINE, CANDIDATE, "decoupled-unmatched")]
    analytic = analytic_plant(params, 0.0, results[0].data.frequency_hz,
                              1.0 / DEFAULT_CONTROL_RATE_HZ)
    return results, analytic


def cmd_model(args: argparse.Namespace) -> int:
    from gantry_twin.twin.build import write_xml

    check_outputs(args)
    params = machine_params(args.params)
    write_output(args.xml, lambda path: write_xml(params, path))
    print(f"wrote {args.xml}; view it with: python -m mujoco.viewer --mjcf {args.xml}")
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
    result = run_bench(repeats=args.repeats, control_rate_hz=args.control_rate,
                       controller=args.controller)
    tables.print_bench(result)
    if args.json is not None:
        write_json(args.json, result)
    return 0
