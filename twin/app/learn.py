"""``gantry-twin learn``: iterative learning control on repeated runs of one scenario,
and the ``--feedforward FILE`` replay option of ``run`` and ``compare``."""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
from typing import Any

from gantry_twin.controllers import BASELINE
from gantry_twin.controllers.ilc import DEFAULT_GAIN, DEFAULT_Q_CUTOFF_HZ, STRUCTURES
from gantry_twin.twin.units import UM

from . import tables
from .cli_support import (
    InputError,
    believed_params,
    check_outputs,
    compensation_option,
    controller_name,
    machine_params,
    positive_float,
    positive_int,
    realism_options,
    report_faults,
    series_path,
    supervision_options,
    write_json,
    write_rrd,
    write_series_files,
)

__all__ = ["add_feedforward_option", "cmd_learn", "feedforward_option", "register"]

OVERLAID_TRIALS = (0, 1, 2, 5)
"""Trials the recording overlays, with the last one."""


def register(sub: Any, add_run_options: Any, controller_help: str) -> None:
    """Adds ``learn`` to the sub-commands (``add_run_options``: ``run``'s options)."""
    parser = sub.add_parser("learn", help="iterative learning control: repeat a scenario and "
                                          "learn a feedforward from trial to trial")
    add_run_options(parser)
    parser.add_argument("--controller", default=BASELINE, type=controller_name,
                        metavar="NAME", help=f"{controller_help} (default {BASELINE})")
    parser.add_argument("--ilc", required=True, choices=STRUCTURES,
                        help="learning structure: per motor, in the decoupled coordinates, or "
                             "on X1 - X2 only")
    parser.add_argument("--trials", type=positive_int, default=10, metavar="N",
                        help="learning trials after trial 0, the controller alone (default 10)")
    parser.add_argument("--gain", type=_gain, default=DEFAULT_GAIN, metavar="G",
                        help=f"learning gain, L = G / (P S) (default {DEFAULT_GAIN})")
    parser.add_argument("--q-cutoff", type=positive_float, default=DEFAULT_Q_CUTOFF_HZ,
                        metavar="HZ", help="cut-off of the zero-phase Q filter, Hz "
                                           f"(default {DEFAULT_Q_CUTOFF_HZ:g})")
    parser.add_argument("--series", type=series_path, metavar="OUT.csv|OUT.parquet",
                        help="write the last trial's time series")
    parser.add_argument("--save", metavar="FILE.npz",
                        help="write the last trial's feedforward (replay: run --feedforward)")
    parser.set_defaults(func=cmd_learn)


def _gain(text: str) -> float:
    value = positive_float(text)
    if not value < 2.0:
        raise argparse.ArgumentTypeError(f"must be below 2 (L P S = G), got {text!r}")
    return value


def add_feedforward_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--feedforward", metavar="FILE.npz",
                        help="add a feedforward 'learn --save' wrote to the controller's forces "
                             "(same scenario and duration only)")


def feedforward_option(args: argparse.Namespace) -> dict[str, Any]:
    """``{"feedforward": file}`` from --feedforward, or nothing."""
    if getattr(args, "feedforward", None) is None:
        return {}
    from gantry_twin.controllers.feedforward import load_feedforward

    return {"feedforward": load_feedforward(args.feedforward)}


def _check_save(args: argparse.Namespace) -> None:
    check_outputs(args)
    if args.save is None:
        return
    save = pathlib.Path(args.save).resolve()
    for key in ("json", "rrd", "series"):
        value = getattr(args, key, None)
        if value is not None and pathlib.Path(value).resolve() == save:
            raise InputError(f"--save {args.save}: the same file as --{key}")
    if not args.save.endswith(".npz"):
        raise InputError(f"--save {args.save!r}: the feedforward file is an .npz")


def _trial_line(trial: Any) -> str:
    metrics = trial.run.metrics
    parts = [f"trial {trial.trial:>2}: |e|2 {UM(trial.error_2norm_m):9.2f} µm",
             f"peak tracking {UM(metrics['peak_tracking_error_m']):8.3f} µm",
             f"peak sync {UM(metrics['peak_sync_error_m']):8.3f} µm"]
    if "max_radius_error_m" in metrics:
        parts.append(f"max radius error {UM(metrics['max_radius_error_m']):7.3f} µm")
    if trial.run.recording.fault is not None:
        parts.append(f"FAULT {trial.run.recording.fault.name}")
    return ", ".join(parts)


def _print_design(design: Any) -> None:
    bands = ", ".join(f"{name} {lo:g}-{hi:g} Hz" for name, (lo, hi)
                      in zip(design.channels, design.band_hz, strict=True))
    figures = ", ".join(f"{name} {value:.3f}" for name, value in design.convergence.items())
    print(f"ILC {design.structure}: L = {design.gain:g} / (P S) measured over {bands}; "
          f"Q zero-phase Butterworth {design.q_cutoff_hz:g} Hz")
    print(f"  convergence max |Q (1 - L P S)| over the band: {figures}")
    for warning in design.warnings:
        print(f"gantry-twin: warning: {warning}", file=sys.stderr)


def cmd_learn(args: argparse.Namespace) -> int:
    from gantry_twin.twin.learning import learn
    from gantry_twin.twin.scenarios import get_scenario

    _check_save(args)
    scenario = get_scenario(args.scenario)
    supervision = supervision_options(args)
    if supervision["injection"] is not None:
        raise InputError("learn: --inject is not supported (a fault does not repeat)")
    params, model = machine_params(args.params), believed_params(args)
    print(f"scenario {scenario.name}, controller {args.controller}, ILC {args.ilc}, "
          f"{args.trials} trials; measuring the process sensitivity first", flush=True)
    session = learn(scenario, args.controller, args.ilc, args.trials, params=params,
                    model_params=model, control_rate_hz=args.control_rate,
                    max_duration=args.max_duration, limits=supervision["limits"],
                    gain=args.gain, q_cutoff_hz=args.q_cutoff, **realism_options(args),
                    **compensation_option(args), on_design=_print_design,
                    on_trial=lambda trial: print(_trial_line(trial), flush=True))
    last = session.last
    print(f"last trial ({last.trial}):")
    tables.print_metrics(last.run.metrics)
    if args.json is not None:
        write_json(args.json, session.as_json())
    if args.series is not None:
        write_series_files([(args.series, last.run)])
    if args.save is not None:
        _save(args, session)
    write_rrd(args, _overlaid(session))
    return report_faults([last.run])


def _overlaid(session: Any) -> list[Any]:
    """Trials 0, 1, 2, 5 and the last as runs named after their trial."""
    chosen = sorted({k for k in OVERLAID_TRIALS if k < len(session.trials)}
                    | {session.last.trial})
    return [dataclasses.replace(session.trials[k].run,
                                controller=_Named(session.trials[k].run.controller, f"trial-{k}"))
            for k in chosen]


class _Named:
    """A controller under another name (a trial's label in the recording)."""

    def __init__(self, controller: Any, name: str) -> None:
        self.name = name
        self.loops = controller.loops
        self.design = controller.design


def _save(args: argparse.Namespace, session: Any) -> None:
    from gantry_twin.controllers.feedforward import save_feedforward
    from gantry_twin.twin.session import scenario_table

    last = session.last
    design = session.design
    tables_ = {
        "scenario": scenario_table(session.scenario),
        "run": {"control_rate_hz": float(args.control_rate), "ticks": len(last.feedforward),
                "realism": args.realism or "exact", "seed": session.seed,
                "last_noise_seed": last.noise_seed},
        "controller": {"name": args.controller, "params": args.params or "Table I",
                       "model_params": args.model_params or "the machine's",
                       "compensation": args.compensation or "none"},
        "learning": {"structure": design.structure, "trials": last.trial, "gain": design.gain,
                     "q_cutoff_hz": design.q_cutoff_hz, "q_order": design.q_order,
                     "frf_y_m": session.frf_y,
                     **{f"convergence_{k}": v for k, v in design.convergence.items()}},
    }
    comments = {"scenario": "the scenario learned on: replay refuses any other",
                "run": "last_noise_seed: run --seed it to repeat the last trial exactly",
                "learning": "f_{k+1} = Q (f_k + L e_k); the samples are what the last "
                            "trial ran with"}
    try:
        save_feedforward(args.save, last.feedforward, tables_, comments)
    except OSError as error:
        raise InputError(f"cannot write {args.save}: {error.strerror}") from None
    seed = f" --seed {last.noise_seed}" if last.noise_seed is not None else ""
    print(f"wrote {args.save}; replay: gantry-twin run {args.scenario} --controller "
          f"{args.controller} --feedforward {args.save}"
          + (f" --realism {args.realism}" if args.realism else "") + seed)
