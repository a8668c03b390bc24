"""A user's own controller, named ``FILE.py:NAME`` or ``package.module:NAME``.

NAME is called as ``NAME(params, dt, force_limits, bandwidth)`` (params: the
parameter set the controller believes, Table I attribute names; dt: control
period, s; force_limits: F1, F2, Fy ratings, N; bandwidth: the shared
:class:`~gantry_twin.controllers.kit.Bandwidth`) and must return an object with
``update(ref, meas) -> (F1, F2, Fy)`` and ``reset()``; ``name``, ``loops`` and
``design`` are optional. Loading problems raise :class:`ControllerSpecError`
(bad input); an output that is not three finite floats raises
:class:`ControllerOutputError` during the run, which the runner reports as the
fault ``bad_controller_output``. Anything the user's code raises in NAME's
call, ``reset`` or ``update`` (``SystemExit`` and ``KeyboardInterrupt`` too)
is a :class:`ControllerError` naming the controller and its file: the fault
``controller_error`` of that run, not the end of the process. NAME's call is
made when the controller is built; if it raises, ``reset`` raises its error,
so the run it was built for is the one that faults.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import pathlib
import sys
from collections.abc import Callable, Sequence
from typing import Any

from gantry_twin.models import GantryParameters

from .kit import Bandwidth

__all__ = ["ControllerError", "ControllerOutputError", "ControllerSpecError", "UserController",
           "load_factory"]

_RAISED = (Exception, SystemExit, KeyboardInterrupt)
"""What a user's code may raise and the run contains (not the runner's own stops, which
are other BaseExceptions: the signal deadline, the tick watchdog)."""


class ControllerSpecError(ValueError):
    """A controller spec that cannot be loaded; the message names it."""


class ControllerOutputError(RuntimeError):
    """A controller returned something other than three finite floats."""


class ControllerError(RuntimeError):
    """A user's controller raised; the message names it, its file and the exception."""


def _module(target: str, spec: str) -> Any:
    try:
        if target.endswith(".py"):
            path = pathlib.Path(target)
            if not path.is_file():
                raise ControllerSpecError(f"--controller {spec}: no file {target}")
            name = f"gantry_twin_user_{path.stem}"
            module_spec = importlib.util.spec_from_file_location(name, path)
            if module_spec is None or module_spec.loader is None:
                raise ControllerSpecError(f"--controller {spec}: cannot load {target}")
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[name] = module  # dataclasses and pickling look modules up by name
            module_spec.loader.exec_module(module)
            return module
        return importlib.import_module(target)
    except ControllerSpecError:
        raise
    except _RAISED as error:  # a user's module may raise anything, SystemExit too
        raise ControllerSpecError(f"--controller {spec}: importing {target} failed: "
                                  f"{type(error).__name__}: {error}".rstrip(": ")) from None


def load_factory(spec: str) -> Callable[..., Any]:
    """The callable NAME of ``FILE.py:NAME`` or ``package.module:NAME``."""
    target, _, name = spec.rpartition(":")
    if not target or not name.isidentifier():
        raise ControllerSpecError(f"--controller {spec!r}: not a registered controller nor "
                                  "FILE.py:NAME or package.module:NAME")
    factory = getattr(_module(target, spec), name, None)
    if not callable(factory):
        raise ControllerSpecError(f"--controller {spec}: {target} has no callable {name!r}")
    return factory


class UserController:
    """A user's controller, its output checked every tick.

    Args:
      spec: ``FILE.py:NAME`` or ``package.module:NAME``.
      params, dt, force_limits, bandwidth: what NAME is called with.
    """

    def __init__(self, spec: str, params: GantryParameters, dt: float,
                 force_limits: Sequence[float], bandwidth: Bandwidth) -> None:
        factory = load_factory(spec)
        self.spec = spec
        target = spec.rpartition(":")[0]
        self.source = spec + (f" ({pathlib.Path(target).resolve()})" if target.endswith(".py")
                              else "")
        """The spec and the file it names, for messages."""
        self.name: str = spec.rpartition(":")[2]
        self.loops: tuple[Any, ...] = ()
        self.design = f"user controller {spec}"
        self.failure: ControllerError | None = None
        try:
            inner = factory(params, dt, tuple(force_limits), bandwidth)
        except _RAISED as error:
            self.failure = self._error(f"calling {self.name}(params, dt, force_limits, "
                                       "bandwidth)", error)
            self._update = self._failed
            return
        for method in ("update", "reset"):
            if not callable(getattr(inner, method, None)):
                raise ControllerSpecError(f"--controller {spec}: the object has no {method}()")
        self.inner = inner
        self.name = str(getattr(inner, "name", self.name))
        self.loops = tuple(getattr(inner, "loops", ()))
        self.design = str(getattr(inner, "design", self.design))
        self._update = inner.update
        if callable(getattr(inner, "feedforward", None)):
            self.feedforward = inner.feedforward  # the compensation's lead advances it

    def _error(self, what: str, error: BaseException) -> ControllerError:
        detail = f": {error}" if str(error) else ""
        return ControllerError(f"controller {self.source}: {what} raised "
                               f"{type(error).__name__}{detail}")

    def _failed(self, ref: Sequence[float], meas: Sequence[float]) -> Any:
        assert self.failure is not None
        raise self.failure

    def reset(self) -> None:
        """The user's reset; :class:`ControllerError` if it, or building it, raised."""
        if self.failure is not None:
            raise self.failure
        try:
            self.inner.reset()
        except _RAISED as error:
            raise self._error("reset()", error) from None

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """The user's forces, checked: three finite floats (F1, F2, Fy), N."""
        try:
            out = self._update(ref, meas)
        except ControllerError:
            raise
        except _RAISED as error:
            raise self._error("update()", error) from None
        try:
            f1, f2, fy = (float(value) for value in out)
        except (TypeError, ValueError):
            raise ControllerOutputError(f"controller {self.source} returned {out!r}, not "
                                        "three numbers (F1, F2, Fy)") from None
        if not (math.isfinite(f1) and math.isfinite(f2) and math.isfinite(fy)):
            raise ControllerOutputError(f"controller {self.source} returned {out!r}: "
                                        "forces must be finite")
        return f1, f2, fy
