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
import pathlib
import shutil
import tomllib
from collections.abc import Sequence
from typing import Any

from .kit import Meas, Ref
from .user import ControllerError, ControllerOutputError, ControllerSpecError

__all__ = ["INPUTS", "OUTPUTS", "FmuController", "is_fmu_spec", "load_map"]

INPUTS = (*(f"{name}_ref" for name in Ref._fields), *Meas._fields)
"""The controller FMU's inputs, in the order ``update(ref, meas)`` gives them."""
OUTPUTS = ("F1", "F2", "Fy")
"""Its outputs, N."""


def is_fmu_spec(spec: str) -> bool:
    """True for ``FILE.fmu`` and ``FILE.fmu:MAP.toml``."""
    return spec.endswith(".fmu") or ".fmu:" in spec


def _split(spec: str) -> tuple[pathlib.Path, pathlib.Path | None]:
    path, _, mapping = spec.partition(".fmu:")
    if mapping:
        return pathlib.Path(path + ".fmu"), pathlib.Path(mapping)
    return pathlib.Path(spec), None


def load_map(path: pathlib.Path, spec: str) -> dict[str, str]:
    """The convention's names to the FMU's, from a TOML map (keys :data:`INPUTS` and
    :data:`OUTPUTS`, values strings)."""
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ControllerSpecError(f"--controller {spec}: cannot read the map {path}: "
                                  f"{error}") from None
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
                                  f"{type(error).__name__}: {error}") from None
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
    return refs["input"], refs["output"]


class FmuController:
    """A co-simulation FMU as a controller: ``update(ref, meas)`` is one ``doStep``.

    Args:
      spec: ``FILE.fmu`` or ``FILE.fmu:MAP.toml``.
      dt: the control period, s: the communication step.
    """

    def __init__(self, spec: str, dt: float) -> None:
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        path, map_path = _split(spec)
        description = _description(path, spec)
        names = load_map(map_path, spec) if map_path is not None else {}
        self._inputs, self._outputs = _references(description, names, spec)
        self.spec, self.dt = spec, dt
        self.name = path.stem
        self.loops: tuple[Any, ...] = ()
        self.design = f"FMU {path.name} ({description.modelName}), one doStep per tick"
        self._unzipped = extract(str(path))
        self._tick, self._initialised, self._instantiated = 0, False, False
        self._new_slave = lambda: FMU2Slave(
            guid=description.guid, unzipDirectory=self._unzipped,
            modelIdentifier=description.coSimulation.modelIdentifier, instanceName=self.name)
        try:
            self._instantiate()
        except Exception as error:
            self._remove()
            raise ControllerSpecError(f"--controller {spec}: the FMU failed to instantiate: "
                                      f"{type(error).__name__}: {error}") from None

    def _instantiate(self) -> None:
        self._slave = self._new_slave()  # freeInstance unloads the library: a new one
        self._slave.instantiate()
        self._instantiated = True

    def _remove(self) -> None:
        shutil.rmtree(self._unzipped, ignore_errors=True)

    def _error(self, what: str, error: BaseException) -> ControllerError:
        return ControllerError(f"controller {self.spec}: {what} failed at t = "
                               f"{self._tick * self.dt:.4f} s: {type(error).__name__}: {error}")

    def reset(self) -> None:
        """The FMU initialised at t = 0; after a first run, a new instance of it (not every
        FMU implements ``fmi2Reset``)."""
        try:
            if self._initialised:
                self._close()
                self._instantiate()
            self._slave.setupExperiment(startTime=0.0)
            self._slave.enterInitializationMode()
            self._slave.exitInitializationMode()
        except Exception as error:
            raise self._error("initialisation", error) from None
        self._tick, self._initialised = 0, True

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """The FMU's forces (F1, F2, Fy), N, after one ``doStep`` of ``dt`` from t_k."""
        try:
            self._slave.setReal(self._inputs, [*ref, *meas])
            self._slave.doStep(currentCommunicationPoint=self._tick * self.dt,
                               communicationStepSize=self.dt)
            f1, f2, fy = self._slave.getReal(self._outputs)
        except Exception as error:
            raise self._error("doStep", error) from None
        self._tick += 1
        if not (math.isfinite(f1) and math.isfinite(f2) and math.isfinite(fy)):
            raise ControllerOutputError(f"controller {self.spec} returned ({f1}, {f2}, {fy}): "
                                        "forces must be finite")
        return f1, f2, fy

    def _close(self) -> None:
        if self._initialised:
            self._initialised = False
            self._slave.terminate()
        if self._instantiated:
            self._instantiated = False
            self._slave.freeInstance()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # a finished run's FMU that fails to close
            self._close()
        if hasattr(self, "_unzipped"):
            self._remove()
