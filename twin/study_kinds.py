"""Study kinds: a key of a study file that makes each case something other than
controllers on scenarios, and the summary its rows get.

``identify = true`` is one: each case is the identification campaign on its
machine. The twin knows no identification (the identification package builds on
the twin), so that kind is registered by ``gantry_twin.identification``, which
the command line always loads; a kind travels to the workers with its study (by
reference, like any class), so they import it as they run a case.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from gantry_twin.models import GantryParameters
from gantry_twin.models.realism import Realism
from gantry_twin.models.registry import Registry

__all__ = ["STUDY_KINDS", "StudyKind", "register_study_kind"]


class StudyKind:
    """What a study key (``key = true`` in the file) makes of a study.

    Attributes:
      key: the study file's key that turns it on.
      excludes: the study keys it has no use for (an error names them).
      scenario, controller: what its rows carry in those columns (one row a case).
    """

    key = ""
    excludes: tuple[str, ...] = ("scenarios", "controllers", "model", "compensation")
    scenario = ""
    controller = ""
    describe = ""
    """What each case is, for messages ("the identification campaign on each machine")."""

    @staticmethod
    def run(params: GantryParameters, realism: Realism, seed: int | None) -> dict[str, Any]:
        """One case on the machine ``params``: a flat row (its ``status`` is added)."""
        raise NotImplementedError

    @staticmethod
    def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """The summary of the ``ok`` rows."""
        raise NotImplementedError

    @staticmethod
    def markdown(summary: dict[str, Any]) -> str:
        """That summary as Markdown."""
        raise NotImplementedError


STUDY_KINDS: Registry[type[StudyKind]] = Registry(
    "key", "a study kind needs a 'key' of its own", (), "{name} is built in")
"""Study kinds by key; the identification package registers ``identify``."""


def register_study_kind(kind: type[StudyKind]) -> type[StudyKind]:
    """Adds a study kind (a :class:`StudyKind` subclass); returns it."""
    return STUDY_KINDS.register(kind)
