"""Shared pieces of the command line: input errors, files, recordings, progress bars."""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
from collections.abc import Sequence
from typing import Any

from gantry_twin.models import TABLE_I, GantryParameters, load_parameters
from gantry_twin.models.realism import EXACT, PHENOMENA, parse_realism
from gantry_twin.twin.build import physics_timestep
from gantry_twin.twin.units import MS

from . import tables

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAULT",
    "InputError",
    "add_compensation_option",
    "add_realism_options",
    "add_supervision_options",
    "believed_params",
    "check_outputs",
    "compensation_option",
    "control_rate",
    "controller_list",
    "controller_name",
    "deliver_recording",
    "machine_params",
    "positive_float",
    "positive_int",
    "realism_options",
    "report_faults",
    "resolve_fmu_controllers",
    "series_path",
    "supervision_options",
    "write_json",
    "write_output",
    "write_partial_campaign",
    "write_rrd",
    "write_series_files",
]

EXIT_BAD_INPUT = 2
EXIT_FAULT = 3


class InputError(ValueError):
    """Bad user input: reported as one line with exit code 2."""


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


PHYSICS_STEP_S = physics_timestep()
"""The twin's physics timestep, read from models/gantry.xml, s."""
SLOWEST_CONTROL_RATE_HZ = 100.0
"""``--control-rate`` below this is refused (a period of more than 10 ms)."""


def control_rates_text() -> str:
    """The control rates ``--control-rate`` takes, in words: "10 kHz divided by a whole
    number", from the physics timestep."""
    return f"{1.0 / MS(PHYSICS_STEP_S):g} kHz divided by a whole number"


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text!r}")
    return value


def control_rate(text: str) -> float:
    """argparse type of ``--control-rate``: the physics rate (1 / timestep) divided by a
    whole number, at least ``SLOWEST_CONTROL_RATE_HZ``."""
    rate = positive_float(text)
    slowest, fastest = SLOWEST_CONTROL_RATE_HZ, 1.0 / PHYSICS_STEP_S
    steps = round(1.0 / (rate * PHYSICS_STEP_S)) if rate >= slowest else 0
    if not (slowest <= rate <= fastest and abs(steps * PHYSICS_STEP_S * rate - 1.0) < 1e-9):
        raise argparse.ArgumentTypeError(
            f"control rate {text!r} Hz: its period must be a whole number of "
            f"{MS(PHYSICS_STEP_S):g} ms physics steps ({fastest:g}, {fastest / 2:g}, "
            f"{fastest / 3:.2f}..., {fastest / 4:g}, ... Hz, down to {slowest:g} Hz)")
    return rate


def seconds_up_to(limit: float) -> Any:
    """argparse type of a positive time of at most ``limit`` s."""
    def parse(text: str) -> float:
        value = positive_float(text)
        if value > limit:
            raise argparse.ArgumentTypeError(f"{text!r} s is longer than {limit:g} s")
        return value
    return parse


def seed_number(text: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be 0 .. 2**63 - 1, got {text!r}")
    return value


def add_realism_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--realism", metavar="SPEC", default=None,
                        help="un-modelled phenomena: 'paper' (all, section 2.4), a comma list "
                             f"of {', '.join(PHENOMENA)}, or a realism .toml file "
                             "(default: the exact model)")
    parser.add_argument("--seed", type=seed_number, default=None, metavar="N",
                        help="seed of the encoder noise (default: drawn, printed and recorded)")


def realism_options(args: argparse.Namespace, quiet: bool = False) -> dict[str, Any]:
    """``{"realism", "seed"}`` from --realism/--seed; prints the seed a realism run uses
    (unless ``quiet``)."""
    from gantry_twin.twin.machine import resolve_seed

    if args.realism is not None and not args.realism.strip():
        raise InputError("--realism '': give paper, exact, a list of phenomena or a .toml file")
    realism = EXACT if args.realism is None else parse_realism(args.realism)
    seed = resolve_seed(realism, args.seed)
    if realism.active and not quiet:
        print(f"realism: {', '.join(realism.active)}; seed {seed} "
              f"(repeat with --seed {seed})")
    return {"realism": realism, "seed": seed}


def add_compensation_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--compensation", metavar="FILE.toml",
                        help="detent and friction maps to feed forward (identify "
                             "--save-compensation writes one)")


def compensation_option(args: argparse.Namespace) -> dict[str, Any]:
    """``{"compensation": maps}`` from --compensation, or nothing."""
    if getattr(args, "compensation", None) is None:
        return {}
    from gantry_twin.controllers.compensation import load_compensation

    return {"compensation": load_compensation(args.compensation)}


def add_supervision_options(parser: argparse.ArgumentParser) -> None:
    from gantry_twin.twin.injection import INJECTIONS
    from gantry_twin.twin.supervision import DEFAULT_LIMITS

    limits = DEFAULT_LIMITS

    group = parser.add_argument_group("supervision (a trip stops every axis, exit code 3)")
    group.add_argument("--desync-limit", type=positive_float, default=limits.desync,
                       metavar="M", help="software limit of |X1 - X2|, m, below the "
                                         f"mechanical 0.06 m (default {limits.desync})")
    group.add_argument("--following-error", type=positive_float, metavar="M",
                       default=limits.following_error[0],
                       help=f"following-error limit of every axis, m "
                            f"(default {limits.following_error[0]})")
    group.add_argument("--following-time", type=seconds_up_to(10.0), metavar="S",
                       default=limits.following_time,
                       help=f"filter time of the following-error limit, s "
                            f"(default {limits.following_time})")
    group.add_argument("--saturation-time", type=seconds_up_to(10.0), metavar="S",
                       default=limits.saturation_time,
                       help=f"longest time a motor may stay at its peak force, s "
                            f"(default {limits.saturation_time})")
    group.add_argument("--no-supervision", action="store_true", help="run without the limits")
    group.add_argument("--inject", metavar="FAULT[@T]", default=None,
                       help=f"inject a fault at T s (default 0.1): {', '.join(INJECTIONS)}")


def supervision_options(args: argparse.Namespace) -> dict[str, Any]:
    """``{"limits", "injection"}`` from the supervision options."""
    from gantry_twin.twin.injection import parse_injection
    from gantry_twin.twin.supervision import Limits

    limits = None
    if not args.no_supervision:
        try:
            limits = Limits(desync=args.desync_limit,
                            following_error=(args.following_error,) * 3,
                            following_time=args.following_time,
                            saturation_time=args.saturation_time)
        except ValueError as error:
            raise InputError(f"--desync-limit: {error}") from None
    try:
        injection = None if args.inject is None else parse_injection(args.inject)
    except ValueError as error:
        raise InputError(f"--inject: {error}") from None
    return {"limits": limits, "injection": injection}


def machine_params(path: str | None) -> GantryParameters:
    return TABLE_I if path is None else load_parameters(path)


def _strict(value: Any) -> Any:
    """JSON has no NaN or infinity: a faulted run's non-finite numbers become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {key: _strict(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(item) for item in value]
    return value


def write_json(path: str, payload: dict[str, Any]) -> None:
    """``payload`` as JSON (non-finite numbers as null), written atomically."""
    text = json.dumps(_strict(payload), indent=2, allow_nan=False) + "\n"
    write_output(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))


def controller_name(text: str) -> str:
    """argparse type of ``--controller``: registered, or a loadable user controller (a
    controller FMU is checked once ``--fmu-map`` is known: :func:`resolve_fmu_controllers`)."""
    from gantry_twin.controllers import check_controller, is_fmu_spec

    if is_fmu_spec(text):
        return text
    try:
        return check_controller(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def resolve_fmu_controllers(args: argparse.Namespace) -> None:
    """The controller FMUs of ``args`` (``--controller``, ``--controllers``, ``--baseline``)
    with ``--fmu-map`` joined (``FILE.fmu:MAP.toml``), each read and instantiated once:
    ``ValueError`` naming the first that cannot be."""
    from gantry_twin.controllers import check_controller, is_fmu_spec

    fmu_map = getattr(args, "fmu_map", None)

    def resolved(spec: str) -> str:
        if not is_fmu_spec(spec):
            return spec
        if fmu_map is not None and not spec.endswith(".fmu"):
            raise ValueError(f"--controller {spec}: give its map in the spec or by "
                             "--fmu-map, not both")
        return check_controller(f"{spec}:{fmu_map}" if fmu_map is not None else spec)

    for key in ("controller", "baseline"):
        if isinstance(getattr(args, key, None), str):
            setattr(args, key, resolved(getattr(args, key)))
    if isinstance(getattr(args, "controllers", None), list):
        args.controllers = [resolved(spec) for spec in args.controllers]


def controller_list(text: str) -> list[str]:
    """argparse type of ``--controllers A,B,C``."""
    names = [part.strip() for part in text.split(",")]
    if len(names) < 2 or not all(names):
        raise argparse.ArgumentTypeError(f"--controllers {text!r}: give two or more names, "
                                         "separated by commas")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"--controllers {text!r}: a name is listed twice")
    return [controller_name(name) for name in names]


def series_path(text: str) -> str:
    """argparse type of ``--series``: a .csv or .parquet file name."""
    from gantry_twin.twin.series import check_series_path

    try:
        return str(check_series_path(text))
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def write_series_files(targets: Sequence[tuple[str | pathlib.Path, Any]]) -> None:
    """Writes each (path, run)'s time series, creating folders; one-line errors."""
    from gantry_twin.twin.series import write_series

    for path, run in targets:
        try:
            write_series(path, run.recording)  # atomic, its folder created
        except OSError as error:
            raise InputError(f"cannot write {path}: {error.strerror or error}") from None
        print(f"wrote {path} ({run.recording.ticks} rows)")


def deliver_recording(args: argparse.Namespace, write: Any) -> None:
    """Writes a recording with ``write(path)`` to --rrd, and opens it with --spawn."""
    from gantry_twin.twin import viewing

    spawn = getattr(args, "spawn", False)
    path = args.rrd or (str(viewing.scratch_recording()) if spawn else None)
    if path is None:
        return
    try:
        write_output(path, write)
    except RuntimeError as error:
        raise InputError(f"cannot write {path}: {error}") from None
    if spawn:
        viewer = viewing.spawn_viewer(path)
        try:
            code = viewer.wait(timeout=VIEWER_GRACE_S)
        except subprocess.TimeoutExpired:
            print(f"opened {path} in the Rerun viewer (its analytics off)")
        else:
            print(f"wrote {path}, but the Rerun viewer exited at once (code {code}): is there "
                  f"a display? Open it later with: rerun {path}", file=sys.stderr)
    else:
        print(f"wrote {path}; open it with: rerun {path}")


def write_rrd(args: argparse.Namespace, runs: Sequence[Any], by_scenario: bool = False,
               campaign: Any = None, identified: dict[str, Any] | None = None) -> None:
    """A Rerun recording of ``runs`` (and of an identification campaign)."""
    from gantry_twin.twin.viewing import YAW_GAIN, write_recording

    table = tables.identification_markdown(identified) if identified else ""
    gain = getattr(args, "yaw_gain", None) or YAW_GAIN
    deliver_recording(args, lambda path: write_recording(path, runs, yaw_gain=gain,
                                                by_scenario=by_scenario, campaign=campaign,
                                                table=table))


def check_outputs(args: argparse.Namespace) -> None:
    """Refuses, before the work, outputs that cannot be written, that are one of the
    command's inputs, or two on one file (:mod:`.output_paths`)."""
    from .output_paths import check_outputs as check

    check(args)


def write_output(path: str | pathlib.Path, write: Any) -> None:
    """Runs ``write(temporary_path)`` and renames the result onto ``path``
    (:func:`twin.outputs.atomic_output`); an OSError is one line naming the file."""
    from gantry_twin.twin.outputs import atomic_output

    try:
        with atomic_output(path) as temporary:
            write(temporary)
    except OSError as error:
        raise InputError(f"cannot write {path}: {error.strerror or error}") from None


def write_partial_campaign(args: argparse.Namespace, stop: Any) -> int:
    """identify stopped by a signal: --json gets the experiments finished before it."""
    results, known = stop.partial
    if args.json is not None:
        write_json(args.json, {
            "interrupted": True, "fault": {"name": "interrupted", "reason": str(stop)},
            "experiments": [result.name for result in results],
            "estimates": {key: {"value": e.value, "std_error": e.std_error, "source": e.source}
                          for key, e in known.items()}})
    print(f"kept the {len(results)} experiments finished before the signal")
    return 0


def report_faults(runs: Sequence[Any]) -> int:
    """Prints one line per faulted run; the exit code."""
    code = 0
    for run in runs:
        fault = run.recording.fault
        if fault is not None and fault.name == "interrupted":
            continue  # main() says it once, with the signal's exit code
        if fault is not None:
            axis = f" on {fault.axis}" if fault.axis else ""
            print(f"gantry-twin: {run.controller.name} tripped {fault.name}{axis} at "
                  f"t = {fault.time:.4f} s: {fault.reason}; every axis stopped, data kept "
                  "up to the trip", file=sys.stderr)
            code = EXIT_FAULT
    return code


def believed_params(args: argparse.Namespace) -> GantryParameters | None:
    return None if args.model_params is None else load_parameters(args.model_params)


VIEWER_GRACE_S = 2.0
"""How long the viewer must keep running after --spawn to count as started, s."""
