"""Checks of numeric inputs that name the offending key and value."""

from __future__ import annotations

import math
import pathlib
import tomllib
from collections.abc import Iterable
from typing import Any

__all__ = ["FINITE", "NON_NEGATIVE", "POSITIVE", "check_fields", "check_keys", "check_number",
           "read_toml"]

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
        raise ValueError(f"{context}'{key}' must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{context}'{key}' must be finite, got {value!r}")
    if rule == POSITIVE and number <= 0.0:
        raise ValueError(f"{context}'{key}' must be > 0, got {value!r}")
    if rule == NON_NEGATIVE and number < 0.0:
        raise ValueError(f"{context}'{key}' must be >= 0, got {value!r}")
    return number


def check_fields(owner: object, *, positive: Iterable[str] = (),
                 non_negative: Iterable[str] = (), context: str = "") -> None:
    """Checks attributes of ``owner`` (a dataclass in ``__post_init__``) by rule."""
    for rule, keys in ((POSITIVE, positive), (NON_NEGATIVE, non_negative)):
        for key in keys:
            check_number(key, getattr(owner, key), rule, context)


def read_toml(path: pathlib.Path, error: type[ValueError] = ValueError) -> dict[str, Any]:
    """Parses a TOML file; unreadable, non-UTF-8 or invalid files raise ``error`` naming it."""
    try:
        text = path.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise error(f"{path}: is a directory, expected a TOML file") from None
    except OSError as failure:
        raise error(f"{path}: cannot read ({failure.strerror})") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not UTF-8 text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as failure:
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
