"""A user's own controller, named ``FILE.py:NAME`` or ``package.module:NAME``.

NAME is called as ``NAME(params, dt, force_limits, bandwidth)`` (params: the
parameter set the controller believes, Table I attribute names; dt: control
period, s; force_limits: F1, F2, Fy ratings, N; bandwidth: the shared
:class:`~gantry_twin.controllers.kit.Bandwidth`) and must return an object with
``update(ref, meas) -> (F1, F2, Fy)`` and ``reset()``; ``name``, ``loops`` and
``design`` are optional. Loading problems raise :class:`ControllerSpecError`
(bad input); an output that is not three finite floats raises
:class:`ControllerOutputError` during the run, which the runner reports as the
fault ``bad_controller_output``.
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

__all__ = ["ControllerOutputError", "ControllerSpecError", "UserController", "load_factory"]


class ControllerSpecError(ValueError):
    """A controller spec that cannot be loaded; the message names it."""


class ControllerOutputError(RuntimeError):
    """A controller returned something other than three finite floats."""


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
    except BaseException as error:  # a user's module may raise anything, SystemExit too
        if isinstance(error, KeyboardInterrupt):
            raise
        raise ControllerSpecError(f"--controller {spec}: importing {target} failed: "
                                  f"{type(error).__name__}: {error}") from None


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
        try:
            inner = factory(params, dt, tuple(force_limits), bandwidth)
        except Exception as error:
            raise ControllerSpecError(f"--controller {spec}: calling it raised "
                                      f"{type(error).__name__}: {error}") from None
        for method in ("update", "reset"):
            if not callable(getattr(inner, method, None)):
                raise ControllerSpecError(f"--controller {spec}: the object has no {method}()")
        self.inner = inner
        self.name: str = str(getattr(inner, "name", spec.rpartition(":")[2]))
        self.loops = tuple(getattr(inner, "loops", ()))
        self.design: str = str(getattr(inner, "design", f"user controller {spec}"))
        self._update = inner.update
        if callable(getattr(inner, "feedforward", None)):
            self.feedforward = inner.feedforward  # the compensation's lead advances it

    def reset(self) -> None:
        """The user's reset."""
        self.inner.reset()

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        """The user's forces, checked: three finite floats (F1, F2, Fy), N."""
        out = self._update(ref, meas)
        try:
            f1, f2, fy = (float(value) for value in out)
        except (TypeError, ValueError):
            raise ControllerOutputError(f"controller {self.name} returned {out!r}, not three "
                                        "numbers (F1, F2, Fy)") from None
        if not (math.isfinite(f1) and math.isfinite(f2) and math.isfinite(fy)):
            raise ControllerOutputError(f"controller {self.name} returned {out!r}: "
                                        "forces must be finite")
        return f1, f2, fy
