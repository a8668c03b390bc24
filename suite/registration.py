"""The suite's Gymnasium ids, registered by ``import gantry_twin`` when Gymnasium is there.

``GantryTwin/<task>-v0`` for every task of ``suite.TASKS``, and ``GantryTwin/scenario-v0``
for a scenario file (``task="FILE.toml"``); the keyword arguments of
``gymnasium.make`` are ``suite.load``'s. The entry point is a string: Shimmy and the
twin load when an environment is made, not when the ids are registered.
"""

from __future__ import annotations

import gymnasium

from .names import TASKS

__all__ = ["NAMESPACE", "env_ids", "register"]

NAMESPACE = "GantryTwin"
_VERSION = "v0"
_ENTRY_POINT = "gantry_twin.suite.gym:GantryEnv"


def env_ids() -> dict[str, str]:
    """Gymnasium id by task (``scenario`` for a scenario file)."""
    return {task: f"{NAMESPACE}/{task}-{_VERSION}" for task in (*TASKS, "scenario")}


def register() -> None:
    """Registers every id of :func:`env_ids` with Gymnasium (again: nothing happens)."""
    for task, env_id in env_ids().items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=_ENTRY_POINT,
                               kwargs={} if task == "scenario" else {"task": task})
