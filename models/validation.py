"""Checks of numeric inputs that name the offending key and value."""

from __future__ import annotations

import math
import pathlib
import stat
import tomllib
from collections.abc import Iterable
from typing import Any

__all__ = ["FINITE", "MAX_INPUT_BYTES", "NON_NEGATIVE", "POSITIVE", "check_fields",
           "check_keys", "check_number", "read_toml"]

POSITIVE = "positive"
NON_NEGATIVE = "non-negative"
FINITE = "finite"


def check_number(key: str, value: Any, rule: str = FINITE, context: str = "") -> float:
    """Returns ``value`` as a float, or raises ``ValueError`` naming ``key`` and the value.

    Args:
      key: name of the input, quoted in the message.
      value: what was given; bools and non-numbers are refused.
      rule: ``FINITE``, ``NON_NEGATIVE`` or ``POSITIVE``.
      context: prefix of the message, for example "scenario 'x': ".
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{context}'{key}' must be a number, got {_short(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(f"{context}'{key}' must be finite, got an integer of "
                         f"{len(str(abs(value)))} digits") from None
    if not math.isfinite(number):
        raise ValueError(f"{context}'{key}' must be finite, got {value!r}")
    if rule == POSITIVE and number <= 0.0:
        raise ValueError(f"{context}'{key}' must be > 0, got {value!r}")
    if rule == NON_NEGATIVE and number < 0.0:
        raise ValueError(f"{context}'{key}' must be >= 0, got {value!r}")
    return number


def _short(value: Any) -> str:
    """``repr(value)``, cut to 60 characters (a 50 000-deep array must not fill the terminal)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_fields(owner: object, *, positive: Iterable[str] = (),
                 non_negative: Iterable[str] = (), context: str = "") -> None:
    """Checks attributes of ``owner`` (a dataclass in ``__post_init__``) by rule."""
    for rule, keys in ((POSITIVE, positive), (NON_NEGATIVE, non_negative)):
        for key in keys:
            check_number(key, getattr(owner, key), rule, context)


MAX_INPUT_BYTES = 1_000_000
"""Largest input file read, bytes: parameter, realism and scenario files are a few hundred."""


def read_toml(path: pathlib.Path, error: type[ValueError] = ValueError) -> dict[str, Any]:
    """Parses a TOML file; anything else raises ``error`` naming the file and the problem.

    Only regular files under :data:`MAX_INPUT_BYTES` are opened: a FIFO, a device
    (``/dev/zero``) or a directory is refused before it can block or fill memory.
    """
    try:
        status = path.stat()
    except OSError as failure:
        raise error(f"{path}: cannot read ({failure.strerror})") from None
    if stat.S_ISDIR(status.st_mode):
        raise error(f"{path}: is a directory, expected a TOML file")
    if not stat.S_ISREG(status.st_mode):
        raise error(f"{path}: not a regular file (a pipe, socket or device), expected a TOML file")
    if status.st_size > MAX_INPUT_BYTES:
        raise error(f"{path}: {status.st_size} bytes, larger than the {MAX_INPUT_BYTES} bytes "
                    "an input file may have")
    try:
        with path.open("rb") as file:
            data = file.read(MAX_INPUT_BYTES + 1)  # it may have grown since the stat
    except OSError as failure:
        raise error(f"{path}: cannot read ({failure.strerror})") from None
    if len(data) > MAX_INPUT_BYTES:
        raise error(f"{path}: larger than the {MAX_INPUT_BYTES} bytes an input file may have")
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise error(f"{path}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as failure:
        raise error(f"{path}: invalid TOML ({failure})") from None
    except RecursionError:
        raise error(f"{path}: arrays or tables nested too deeply") from None
    except ValueError as failure:  # an integer of more digits than Python converts
        raise error(f"{path}: invalid TOML ({failure})") from None


def check_keys(values: Iterable[str], keys: Iterable[str], what: str = "key",
               context: str = "") -> None:
    """Refuses an unknown key first, then a missing one; the message names it."""
    given, known = set(values), list(keys)
    unknown = sorted(given - set(known))
    if unknown:
        raise ValueError(f"{context}unknown {what} '{unknown[0]}' (known: {', '.join(known)})")
    missing = [key for key in known if key not in given]
    if missing:
        raise ValueError(f"{context}missing {what} '{missing[0]}'")
