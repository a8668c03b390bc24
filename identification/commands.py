"""The ``gantry-twin`` sub-commands that need the identification: identify, validate,
report and demo. The twin's command line (``twin.app.cli``) declares their options;
the entry point (``gantry_twin.cli``) hands it these, so ``twin/`` imports nothing
from ``identification/``."""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Callable
from typing import Any

from gantry_twin.controllers import BASELINE, CANDIDATE, DEFAULT_CONTROL_RATE_HZ
from gantry_twin.controllers.compensation import Compensation, save_compensation
from gantry_twin.models import TABLE_I, GantryParameters, save_parameters
from gantry_twin.models.realism import EXACT, Realism
from gantry_twin.twin import interrupt
from gantry_twin.twin.app import tables
from gantry_twin.twin.app.cli_support import (
    InputError,
    believed_params,
    check_outputs,
    deliver_recording,
    machine_params,
    realism_options,
    report_faults,
    write_json,
    write_output,
    write_partial_campaign,
    write_rrd,
)
from gantry_twin.twin.app.failures import identification_faults
from gantry_twin.twin.app.progress import experiments_with_progress, with_progress

from . import owned_commands as own
from .bench import Bench
from .campaign import EXPERIMENTS, Campaign, run_campaign
from .comparison import comparison
from .maps import MAP_SPEED_M_S, significance_lines
from .session import Runs, campaign_bench, identify_machine_maps

__all__ = ["COMMANDS", "cmd_demo", "cmd_identify", "cmd_report", "cmd_validate",
           "identify_with_progress"]


def identify_with_progress(params: GantryParameters, realism: Realism = EXACT,
                           seed: int | None = None, compensation: Compensation | None = None
                           ) -> Campaign:
    """Runs the campaign with a progress bar on stderr; ``compensation``: detent and
    friction maps identified first, which the estimators then take into account."""
    return _campaign_with_progress(campaign_bench(params, realism, seed, compensation))


def _campaign_with_progress(bench: Bench) -> Campaign:
    with identification_faults():
        return with_progress(len(EXPERIMENTS), "identification", "experiment",
                             lambda done: run_campaign(bench, progress=done))


def cmd_demo(args: argparse.Namespace) -> int:
    from gantry_twin.twin.app.paper import claims_table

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
    check_outputs(args)
    if args.map is not None and args.from_logs is None:
        raise InputError("--map maps the columns of --from-logs: give --from-logs DIR")
    if args.export_program is not None:
        return own.cmd_export(args)
    if args.from_logs is not None:
        return own.cmd_from_logs(args)
    params = machine_params(args.params)
    machine = realism_options(args)
    runs: Runs | None = {} if args.save_logs is not None else None
    maps = None
    if args.save_compensation is not None or machine["realism"].active:
        with identification_faults():
            maps, document = _identify_maps(args, params, machine, runs)
    bench = campaign_bench(params, **machine, compensation=maps, captured=runs)
    try:
        campaign = _campaign_with_progress(bench)
    except interrupt.Interrupted as stop:
        return write_partial_campaign(args, stop)
    if runs is not None:
        own.write_logs(args.save_logs, runs, bench)
    result = comparison(campaign, params)
    tables.print_identification(result)
    if maps is not None:
        result["compensation"] = document
    if args.sysid:
        result["sysid"] = _sysid_rows(params, campaign)
        tables.print_sysid(result["sysid"])
    if args.json is not None:
        write_json(args.json, result)
    write_rrd(args, [], campaign=campaign, identified=result)
    if args.save_params is not None:
        write_output(args.save_params,
                     lambda path: save_parameters(campaign.identified, path))
        print(f"wrote {args.save_params}")
    return 0


_TRAVERSE = f"{MAP_SPEED_M_S * 1e3:g} mm/s"


def _identify_maps(args: argparse.Namespace, params: GantryParameters,
                   machine: dict[str, Any], runs: Runs | None = None
                   ) -> tuple[Compensation, dict[str, Any]]:
    """The detent and friction traverses (loops tuned from the nameplate values), first:
    the campaign's estimators then take the maps into account."""
    return report_maps(args, lambda: identify_machine_maps(params, **machine, captured=runs))


def report_maps(args: argparse.Namespace,
                identify: Callable[[], tuple[Compensation, dict[str, Any]]]
                ) -> tuple[Compensation, dict[str, Any]]:
    """The maps ``identify`` finds, printed, and written to ``--save-compensation``."""
    print(f"detent and friction maps (traverses at {_TRAVERSE} forth and back), friction "
          "dynamics (moves at 0.25-16 mm/s):", flush=True)
    compensation, document = identify()
    tables.print_maps(document)
    if args.save_compensation is not None:
        write_output(args.save_compensation, lambda path: save_compensation(
            compensation, path, f"identified by gantry-twin identify: traverses at {_TRAVERSE}, "
            "moves at 0.25-16 mm/s, the drives' settings\n" + significance_lines(document)))
        print(f"wrote {args.save_compensation}")
    print()
    return compensation, document


def _sysid_rows(params: GantryParameters, campaign: Campaign) -> dict[str, Any]:
    """mujoco.sysid fit beside the paper procedure's values."""
    try:
        import mujoco.sysid  # noqa: F401
        from mujoco.sysid import optimize  # noqa: F401
    except ImportError:
        raise InputError("--sysid needs MuJoCo's sysid extra: pip install "
                         "'gantry-twin[sysid]'") from None
    from gantry_twin.twin.machine import GantryTwin

    from .bench import Bench
    from .sysid_check import paper_values, sysid_cross_check, sysid_table

    print("mujoco.sysid cross-check (starts 30 % off; about six minutes) ...",
          file=sys.stderr)
    bench = Bench(GantryTwin(params), params.L_b, params.L_h)
    result = sysid_cross_check(bench, params, params)
    return {"rows": sysid_table(result, params, paper_values(campaign)),
            "iterations": result.iterations, "wall_time_s": result.wall_time_s}


def cmd_validate(args: argparse.Namespace) -> int:
    from .validation import validate_model

    check_outputs(args)
    if args.from_logs is not None:
        return own.cmd_validate_logs(args)
    if args.map is not None:
        raise InputError("--map maps the columns of --from-logs: give --from-logs DIR")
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
    from gantry_twin.twin.app.frequency import bode_figure
    from gantry_twin.twin.app.paper import claims_table
    from gantry_twin.twin.app.report import write_report
    from gantry_twin.twin.outputs import moved_into

    from .validation import validate_model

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


def _bode_for_report(params: GantryParameters) -> tuple[list[Any], Any]:
    """fig_frf_loops.png's data: plant and loops of the baseline and both decoupled tunings."""
    from gantry_twin.twin.loops import analytic_plant
    from gantry_twin.twin.session import measure_loops

    results = [measure_loops(name, params=params)
               for name in (BASELINE, CANDIDATE, "decoupled-unmatched")]
    analytic = analytic_plant(params, 0.0, results[0].data.frequency_hz,
                              1.0 / DEFAULT_CONTROL_RATE_HZ)
    return results, analytic


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "identify": cmd_identify, "validate": cmd_validate, "report": cmd_report, "demo": cmd_demo}
"""The sub-commands this package adds to ``gantry-twin``, by name."""
