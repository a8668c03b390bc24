"""Failures reported as one line: work that faulted with nothing to keep (exit 3), a
matched design that fails for the parameter file it was given (exit 2)."""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Iterator

from gantry_twin.models import TABLE_I, load_parameters

__all__ = ["FaultError", "design_failure", "identification_faults"]


class FaultError(RuntimeError):
    """Work that faulted with nothing to keep (an identification run that diverged):
    reported as one line with exit code 3."""


@contextlib.contextmanager
def identification_faults() -> Iterator[None]:
    """A faulted or saturated identification run as a :class:`FaultError`."""
    from gantry_twin.twin.supervision import RunFaultError, SaturationError

    try:
        yield
    except (RunFaultError, SaturationError) as error:
        raise FaultError(f"identification stopped: {error}") from None


def design_failure(args: argparse.Namespace, error: Exception) -> str:
    """The line for a matched design that fails: the parameter file, and its key
    farthest from Table I (the likeliest cause)."""
    option = "--model-params" if getattr(args, "model_params", None) else "--params"
    path = getattr(args, option[2:].replace("-", "_"), None)
    if path is None:
        return str(error)
    params = load_parameters(path)
    ratios = {key: abs(math.log(abs(getattr(params, key)) / abs(value)))
              for key, value in TABLE_I.as_dict().items()
              if value and getattr(params, key)}
    key = max(ratios, key=ratios.__getitem__)
    return (f"{option} {path}: {error} (its key farthest from Table I: {key} = "
            f"{getattr(params, key):g}, Table I {getattr(TABLE_I, key):g})")
