"""The twin as a dm_control suite: the gantry domain's tasks for learned controllers.

    from gantry_twin import suite
    env = suite.load("p2p-sync", action="residual", realism="paper", seed=1)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))
    env.task.metrics()          # what `gantry-twin run` prints, by the same code

``env.physics`` is the twin's dm_control Physics (``env.physics.named.data.qpos["x1"]``);
its ``step`` runs the closed loop (``twin.episode``). ``gymnasium.make("GantryTwin/<task>-v0")``
gives the same environment through Gymnasium (``suite.gym``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gantry_twin.suite.environment import DEFAULT_CONTROL_PERIOD_S as DEFAULT_CONTROL_PERIOD_S
    from gantry_twin.suite.environment import load as load
    from gantry_twin.suite.gantry import ACTIONS as ACTIONS
    from gantry_twin.suite.gantry import GantryTask as GantryTask
    from gantry_twin.suite.names import RANDOM_MOVES as RANDOM_MOVES
    from gantry_twin.suite.names import TASKS as TASKS
    from gantry_twin.suite.tasks import random_move as random_move

_HOME = {"ACTIONS": "gantry", "GantryTask": "gantry", "DEFAULT_CONTROL_PERIOD_S": "environment",
         "load": "environment", "RANDOM_MOVES": "names", "TASKS": "names", "random_move": "tasks"}
"""Where each name lives; imported on first use, so registering the Gymnasium ids
(``suite.registration``) loads no MuJoCo."""
__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'gantry_twin.suite' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"gantry_twin.suite.{_HOME[name]}"), name)
    globals()[name] = value
    return value
