"""The ``gantry-twin`` command line.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback),
3 a run that faulted (it still writes what it recorded).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import pathlib
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from gantry_twin.controllers import CONTROLLERS
from gantry_twin.models import TABLE_I, GantryParameters, load_parameters

from .runner import DEFAULT_CONTROL_RATE_HZ
from .scenarios import SCENARIOS, get_scenario

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_FAULT = 3


class InputError(ValueError):
    """Bad user input: reported as one line with exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see '{self.prog} --help')")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _params(path: str | None) -> GantryParameters:
    return TABLE_I if path is None else load_parameters(path)


def _write_json(path: str, payload: dict[str, Any]) -> None:
    try:
        pathlib.Path(path).write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot write {path}: {error.strerror}") from None


def _print_table(rows: Sequence[tuple[str, str]]) -> None:
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def _format(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return {True: "yes", False: "no", None: "never (did not settle)"}[value]
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    for name, scenario in SCENARIOS.items():
        print(f"{name:<14} {scenario.description}")
    return 0


def _report_run(result: Any, json_path: str | None) -> int:
    print(f"scenario {result.scenario.name}, controller {result.controller.name}")
    for axis, gains in zip(("X1", "X2", "Y"), result.controller.gains, strict=True):
        print(f"  {axis} gains: kp {gains.kp:.4g} N/m, ki {gains.ki:.4g} N/(m s), "
              f"kd {gains.kd:.4g} N/(m/s)")
    _print_table([(key, _format(value)) for key, value in result.metrics.items()])
    if json_path is not None:
        _write_json(json_path, result.as_json())
    fault = result.recording.fault
    if fault is not None:
        print(f"gantry-twin: fault at t = {fault.time:.4f} s: {fault.reason}", file=sys.stderr)
        return EXIT_FAULT
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .session import run_scenario

    scenario = get_scenario(args.scenario)
    result = run_scenario(scenario, args.controller, params=_params(args.params),
                          control_rate_hz=args.control_rate)
    return _report_run(result, args.json)


def _cmd_demo(args: argparse.Namespace) -> int:
    from .session import run_scenario

    print("gantry-twin demo: the paper's Fig. 5 move on the Table I twin")
    return _report_run(run_scenario(get_scenario("p2p-sync")), None)


def _cmd_model(args: argparse.Namespace) -> int:
    from .build import write_xml

    try:
        write_xml(_params(args.params), args.xml)
    except OSError as error:
        raise InputError(f"cannot write {args.xml}: {error.strerror}") from None
    print(f"wrote {args.xml}; view it with: python -m mujoco.viewer --mjcf {args.xml}")
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from .fidelity import fidelity_report

    report = fidelity_report(_params(args.params))
    print("twin against the analytic model (friction off for M and ω2; Y held for ω2)")
    rows = [("mass matrix, max |ΔM_ij|/sqrt(M_ii M_jj)",
             f"{report['mass_matrix_max_rel_error']:.2e} (bound 1e-3)")]
    for entry in report["yaw_frequency"]:
        error = entry["twin_rad_s"] / entry["eq28_rad_s"] - 1.0
        rows.append((f"ω2 at Y = {entry['y_m']:+.1f} m",
                     f"{entry['twin_rad_s']:.4f} rad/s, eq. (28) {entry['eq28_rad_s']:.4f}, "
                     f"{error:+.2e}"))
    for entry in report["friction"]:
        twin = ", ".join(f"{f:.3f}" for f in entry["twin_N"])
        law = ", ".join(f"{f:.3f}" for f in entry["law_N"])
        rows.append((f"F1, F2, Fy at {entry['velocity_m_s']:+.1f} m/s", f"{twin} N (law {law})"))
    rows.append(("loop closure gap, 20 m/s^2 move", f"{report['loop_closure_gap_m']:.2e} m"))
    rows.append(("loop closure angle", f"{report['loop_closure_angle_rad']:.2e} rad"))
    _print_table(rows)
    if args.json is not None:
        _write_json(args.json, report)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    result = run_bench(repeats=args.repeats, control_rate_hz=args.control_rate)
    _print_table([
        ("bare mj_step", f"{result['bare_step_us']:.2f} us/step"),
        ("closed loop + recording", f"{result['closed_loop_step_us']:.2f} us/step"),
        ("ratio", f"{result['ratio']:.2f}x"),
        ("real-time factor", f"{result['realtime_factor']:.1f}x"),
        ("steps per measurement", str(result["steps"])),
        ("integrator, timestep", f"{result['integrator']}, {result['timestep_s']:g} s"),
    ])
    if args.json is not None:
        _write_json(args.json, result)
    return 0


def _parser() -> _Parser:
    parser = _Parser(prog="gantry-twin", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version",
                        version=f"gantry-twin {importlib.metadata.version('gantry-twin')}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(
        func=_cmd_scenarios)

    run = sub.add_parser("run", help="run a scenario headless and print its metrics")
    run.add_argument("scenario", help="a built-in scenario (see 'gantry-twin scenarios')")
    run.add_argument("--controller", default="independent-pid", choices=sorted(CONTROLLERS))
    run.add_argument("--params", metavar="FILE.toml", help="machine parameters (Table I)")
    run.add_argument("--json", metavar="OUT.json", help="write the metrics as JSON")
    run.add_argument("--control-rate", type=_positive_float, default=DEFAULT_CONTROL_RATE_HZ,
                     metavar="HZ", help="control rate (default 10000)")
    run.set_defaults(func=_cmd_run)

    model = sub.add_parser("model", help="write the twin as a standalone MJCF file")
    model.add_argument("--params", metavar="FILE.toml", help="machine parameters (Table I)")
    model.add_argument("--xml", metavar="OUT.xml", required=True, help="file to write")
    model.set_defaults(func=_cmd_model)

    sub.add_parser("demo", help="the main job on the built-in twin").set_defaults(
        func=_cmd_demo)

    verify = sub.add_parser("verify", help="measure the twin against the analytic model")
    verify.add_argument("--params", metavar="FILE.toml", help="machine parameters (Table I)")
    verify.add_argument("--json", metavar="OUT.json", help="write the measurements as JSON")
    verify.set_defaults(func=_cmd_verify)

    bench = sub.add_parser("bench", help="closed-loop cost against bare mj_step")
    bench.add_argument("--json", metavar="OUT.json", help="write the figures as JSON")
    bench.add_argument("--repeats", type=int, default=5, help="best of N (default 5)")
    bench.add_argument("--control-rate", type=_positive_float, default=DEFAULT_CONTROL_RATE_HZ,
                       metavar="HZ", help="control rate (default 10000)")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``gantry-twin``; returns the exit code."""
    try:
        args = _parser().parse_args(argv)
        return int(args.func(args))
    except ValueError as error:  # InputError, ParameterFileError, validation errors
        print(f"gantry-twin: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
