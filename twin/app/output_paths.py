"""Output options checked before any work: one line and exit 2 instead of a lost run.

An output must be a name (not empty, not option-like), a regular file or a
new one (not a folder, a FIFO or a device: opening those blocks or writes
nowhere), in a folder that exists or can be created and is writable, and
none of the command's inputs. Folder outputs (``report --out``, ``compare
--series``) must be folders or new ones. The files are then written through
:mod:`gantry_twin.twin.outputs` (whole, or not at all).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import stat
from collections.abc import Iterator

from .cli_support import InputError

__all__ = ["FILE_OUTPUTS", "check_outputs", "input_files"]

FILE_OUTPUTS = ("json", "rrd", "series", "png", "markdown", "save_params",
                "save_compensation", "xml", "fmu_file")
"""The options naming an output file (``compare --series`` names a folder)."""
_FOLDER_OUTPUTS = ("out",)
_INPUTS = ("params", "model_params", "compensation", "realism", "scenario")


def input_files(args: argparse.Namespace) -> dict[pathlib.Path, str]:
    """The files the command reads, resolved, with the option that names them."""
    found: dict[pathlib.Path, str] = {}
    for key in _INPUTS:
        value = getattr(args, key, None)
        if isinstance(value, str) and value and os.path.isfile(value):
            found[pathlib.Path(value).resolve()] = _option(key)
    specs = [getattr(args, "controller", None), getattr(args, "baseline", None),
             *(getattr(args, "controllers", None) or [])]
    for spec in specs:
        target = spec.rpartition(":")[0] if isinstance(spec, str) else ""
        if target.endswith(".py"):
            found[pathlib.Path(target).resolve()] = f"the controller {spec}"
    return found


_POSITIONAL = {"scenario": "the scenario", "fmu_file": "OUT.fmu"}
"""Arguments without an option's name, as a message names them."""


def _option(key: str) -> str:
    return _POSITIONAL.get(key, "--" + key.replace("_", "-"))


def _nearest_existing(path: pathlib.Path) -> pathlib.Path:
    for folder in path.parents:
        if os.path.lexists(folder):
            return folder
    return pathlib.Path(".")


def _check_folder_of(option: str, value: str, path: pathlib.Path) -> None:
    folder = _nearest_existing(path)
    if not folder.is_dir():
        raise InputError(f"{option} {value}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {value}: cannot write in {folder} (permission denied)")


def _check_file(option: str, value: str) -> None:
    path = pathlib.Path(value)
    if os.path.lexists(path):
        info = os.stat(path) if path.exists() else None
        if info is not None and stat.S_ISDIR(info.st_mode):
            raise InputError(f"{option} {value}: is a folder; give a file name")
        if info is not None and not stat.S_ISREG(info.st_mode):
            raise InputError(f"{option} {value}: not a regular file (a FIFO, a device or a "
                             "socket), refused: writing there could block or go nowhere")
        if info is not None and not os.access(path, os.W_OK):
            raise InputError(f"{option} {value}: the file is not writable")
    _check_folder_of(option, value, path.absolute())


def _check_folder(option: str, value: str) -> None:
    path = pathlib.Path(value)
    if os.path.lexists(path) and not path.is_dir():
        raise InputError(f"{option} {value}: not a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(f"{option} {value}: cannot write in it (permission denied)")
        return
    _check_folder_of(option, value, path.absolute())


def _outputs(args: argparse.Namespace) -> Iterator[tuple[str, str, bool]]:
    """(option, value, is a folder) of every output the command was given."""
    folder_series = getattr(args, "command", None) == "compare"
    for key in (*FILE_OUTPUTS, *_FOLDER_OUTPUTS):
        value = getattr(args, key, None)
        if value is not None:
            yield _option(key), value, key in _FOLDER_OUTPUTS or (key == "series"
                                                                  and folder_series)


def check_outputs(args: argparse.Namespace) -> None:
    """Refuses outputs that cannot be written, that are inputs, or two on one file."""
    inputs = input_files(args)
    seen: dict[pathlib.Path, str] = {}
    for option, value, folder in _outputs(args):
        if not value.strip():
            raise InputError(f"{option} {value!r}: give a {'folder' if folder else 'file'} "
                             "name")
        if pathlib.Path(value).name.startswith("-"):
            raise InputError(f"{option} {value!r}: a file name starting with '-' could be "
                             f"read as an option; write ./{value} if you mean it")
        (_check_folder if folder else _check_file)(option, value)
        path = pathlib.Path(value).resolve()
        if path in inputs:
            raise InputError(f"{option} {value}: that is {inputs[path]}, an input of this "
                             "command; it would be overwritten")
        if path in seen:
            raise InputError(f"{option} {value}: the same file as {seen[path]}")
        seen[path] = option
