"""A controller FMU (FMI 2.0 co-simulation), stepped once per control tick: ``FILE.fmu``.

The twin is the master. At tick k (t_k = k dt) it sets the FMU's inputs to the tick's
set-point and encoder readings, calls ``doStep(t_k, dt)`` and reads the forces the FMU
holds over [t_k, t_k+1), as it calls any controller's ``update(ref, meas)``: a
controller FMU sees what a Python controller sees, when it sees it.

The convention (:data:`INPUTS`, :data:`OUTPUTS`): inputs named after
:class:`~gantry_twin.controllers.kit.Ref` with ``_ref`` (``x1_ref`` ... ``ay_ref``: m,
m/s, m/s^2) and after :class:`~gantry_twin.controllers.kit.Meas` (``x1`` ... ``vy``),
outputs ``F1``, ``F2``, ``Fy`` (N), all Real. An FMU whose variables have other names
takes a map, ``FILE.fmu:MAP.toml``, whose keys are the convention's names and values the
FMU's (``x1 = "Pos_Axis1"``); a name the map leaves out keeps its own.

An FMU that is not one, lacks a variable, gives one the wrong causality or fails to
instantiate is a :class:`~gantry_twin.controllers.user.ControllerSpecError` naming it
(the command line's exit 2). An FMU that returns an error status during the run raises
:class:`~gantry_twin.controllers.user.ControllerError`: the run stops with the fault
``controller_error``, like a Python controller that raises. FMPy (``fmpy``) loads and
steps the FMU.
"""

from __future__ import annotations

import contextlib
import math
import os
import pathlib
import shutil
import tomllib
import weakref
from collections.abc import Sequence
from typing import Any

from .kit import Meas, Ref
from .user import ControllerError, ControllerOutputError, ControllerSpecError

__all__ = ["INPUTS", "OUTPUTS", "FmuController", "error_line", "is_fmu_spec", "load_map",
           "split_fmu_spec"]

INPUTS = (*(f"{name}_ref" for name in Ref._fields), *Meas._fields)
"""The controller FMU's inputs, in the order ``update(ref, meas)`` gives them."""
OUTPUTS = ("F1", "F2", "Fy")
"""Its outputs, N."""


def is_fmu_spec(spec: str) -> bool:
    """True for ``FILE.fmu`` and ``FILE.fmu:MAP.toml``."""
    return spec.endswith(".fmu") or (spec.endswith(".toml") and ".fmu:" in spec)


def split_fmu_spec(spec: str) -> tuple[str, str | None]:
    """(``FILE.fmu``, ``MAP.toml`` or None) of a controller FMU's spec (split at the last
    ``.fmu:``: a folder's name may hold one)."""
    if spec.endswith(".fmu"):
        return spec, None
    path, _, mapping = spec.rpartition(".fmu:")
    return path + ".fmu", mapping


def load_map(path: pathlib.Path, spec: str) -> dict[str, str]:
    """The convention's names to the FMU's, from a TOML map (keys :data:`INPUTS` and
    :data:`OUTPUTS`, values strings)."""
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ControllerSpecError(f"--controller {spec}: cannot read the map {path}: "
                                  f"{error_line(error)}") from None
    for key, value in table.items():
        if key not in INPUTS + OUTPUTS:
            raise ControllerSpecError(f"--controller {spec}: {path}: unknown key {key!r} "
                                      f"(the keys are {', '.join(INPUTS + OUTPUTS)})")
        if not isinstance(value, str) or not value:
            raise ControllerSpecError(f"--controller {spec}: {path}: {key} must name a "
                                      f"variable of the FMU, got {value!r}")
    return dict(table)


def _description(path: pathlib.Path, spec: str) -> Any:
    from fmpy import read_model_description

    if not path.is_file():
        raise ControllerSpecError(f"--controller {spec}: no file {path}")
    try:
        description = read_model_description(str(path))
    except Exception as error:  # FMPy raises what the zip or the XML parser raise
        raise ControllerSpecError(f"--controller {spec}: {path} is not an FMU: "
                                  f"{error_line(error)}") from None
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise ControllerSpecError(f"--controller {spec}: {path} is not an FMI 2.0 "
                                  "co-simulation FMU")
    return description


def _references(description: Any, names: dict[str, str], spec: str) -> tuple[list[int], ...]:
    variables = {v.name: v for v in description.modelVariables}
    refs: dict[str, list[int]] = {"input": [], "output": []}
    for own in INPUTS + OUTPUTS:
        causality = "input" if own in INPUTS else "output"
        name = names.get(own, own)
        variable = variables.get(name)
        if variable is None:
            raise ControllerSpecError(f"--controller {spec}: the FMU has no {causality} "
                                      f"{name!r}" + (f" (for {own})" if name != own else ""))
        if variable.causality != causality or variable.type != "Real":
            raise ControllerSpecError(f"--controller {spec}: the FMU's {name!r} is a "
                                      f"{variable.type} {variable.causality}, not a Real "
                                      f"{causality}")
        refs[causality].append(variable.valueReference)
    every = refs["input"] + refs["output"]
    if len(set(every)) != len(every):
        raise ControllerSpecError(f"--controller {spec}: two of the convention's names map to "
                                  "one variable of the FMU")
    return refs["input"], refs["output"]


class _Instance:
    """One extracted FMU and its live instance. It holds no reference to its controller, so
    :func:`weakref.finalize` can close it when the controller goes."""

    def __init__(self, description: Any, unzipped: str, name: str) -> None:
        self.description, self.unzipped, self.name = description, unzipped, name
        self.slave: Any = None
        self.state = "none"
        """none, instantiated, initialised, or error / fatal (the status an FMI call gave:
        after an error only freeInstance is allowed, after a fatal nothing)."""

    def instantiate(self) -> None:
        from fmpy.fmi2 import FMU2Slave

        here = os.getcwd()  # FMPy changes into the binaries' folder to load them
        try:
            slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipped,
                              modelIdentifier=self.description.coSimulation.modelIdentifier,
                              instanceName=self.name)
        finally:
            os.chdir(here)
        try:
            slave.instantiate()
        except Exception:
            slave.freeLibrary()
            raise
        self.slave, self.state = slave, "instantiated"

    def close(self) -> None:
        """Terminates and frees the instance as far as its state allows."""
        slave, state = self.slave, self.state
        self.slave, self.state = None, "none"
        if slave is None:
            return
        with contextlib.suppress(Exception):
            if state == "initialised":
                slave.terminate()
        with contextlib.suppress(Exception):
            if state == "fatal":
                slave.freeLibrary()
            else:
                slave.freeInstance()  # and the library: a new instance loads it anew

    def dispose(self) -> None:
        self.close()
        shutil.rmtree(self.unzipped, ignore_errors=True)


class FmuController:
    """A co-simulation FMU as a controller: ``update(ref, meas)`` is one ``doStep``.

    Args:
      spec: ``FILE.fmu`` or ``FILE.fmu:MAP.toml``.
      dt: the control period, s: the communication step.
    """

    def __init__(self, spec: str, dt: float) -> None:
        from fmpy import extract

        fmu, map_file = split_fmu_spec(spec)
        path = pathlib.Path(fmu)
        description = _description(path, spec)
        names = load_map(pathlib.Path(map_file), spec) if map_file is not None else {}
        self._inputs, self._outputs = _references(description, names, spec)
        self.spec, self.dt = spec, dt
        self.name = path.stem
        self.loops: tuple[Any, ...] = ()
        self.design = f"FMU {path.name} ({description.modelName}), one doStep per tick"
        self._tick = 0
        try:
            unzipped = extract(str(path))
        except Exception as error:
            raise ControllerSpecError(f"--controller {spec}: cannot extract {path}: "
                                      f"{error_line(error)}") from None
        self._instance = _Instance(description, unzipped, self.name)
        weakref.finalize(self, self._instance.dispose)
        try:
            self._instance.instantiate()
        except Exception as error:
            self._instance.dispose()
            raise ControllerSpecError(f"--controller {spec}: the FMU failed to instantiate: "
                                      f"{error_line(error)}") from None

    def _error(self, what: str, error: BaseException) -> ControllerError:
        status = getattr(error, "status", None)
        if status in (3, 4):  # fmi2Error, fmi2Fatal
            self._instance.state = "error" if status == 3 else "fatal"
        return ControllerError(f"controller {self.spec}: {what} failed at t = "
                               f"{self._tick * self.dt:.4f} s: {error_line(error)}")

    def reset(self) -> None:
        """The FMU initialised at t = 0, in a new instance unless the present one was just
        made (not every FMU implements ``fmi2Reset``)."""
        instance = self._instance
        self._tick = 0
        try:
            if instance.state != "instantiated":
                instance.close()
                instance.instantiate()
            instance.state = "initialising"
            instance.slave.setupExperiment(startTime=0.0)
            instance.slave.enterInitializationMode()
            instance.slave.exitInitializationMode()
        except Exception as error:
            raise self._error("initialisation", error) from None
        instance.state = "initialised"

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """The FMU's forces (F1, F2, Fy), N, after one ``doStep`` of ``dt`` from t_k."""
        slave = self._instance.slave
        try:
            slave.setReal(self._inputs, [*ref, *meas])
            slave.doStep(currentCommunicationPoint=self._tick * self.dt,
                         communicationStepSize=self.dt)
            f1, f2, fy = slave.getReal(self._outputs)
        except Exception as error:
            raise self._error("doStep", error) from None
        self._tick += 1
        if not (math.isfinite(f1) and math.isfinite(f2) and math.isfinite(fy)):
            raise ControllerOutputError(f"controller {self.spec} returned ({f1}, {f2}, {fy}): "
                                        "forces must be finite")
        return f1, f2, fy


def error_line(error: BaseException) -> str:
    """An exception as one line: its type and its message's first line."""
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0]}" if text else type(error).__name__
