"""The suite through Gymnasium: ``gymnasium.make("GantryTwin/<task>-v0", **load_options)``.

Shimmy's ``DmControlCompatibilityV0`` (Farama's adapter) turns the dm_control
environment into a Gymnasium one: Dict observation and Box action spaces from the
dm_env specs, ``terminated`` at a fault (discount 0), ``truncated`` at the
scenario's end (discount 1). :class:`GantryEnv` adds what Gymnasium's seeding
asks: ``reset(seed=s)`` seeds the moves (Shimmy) and the encoder noise (here) as
``suite.load(seed=s)`` does. ``import gantry_twin`` registers the ids (``suite.registration``).
"""

from __future__ import annotations

from typing import Any

from shimmy.dm_control_compatibility import DmControlCompatibilityV0

from .environment import load

__all__ = ["GantryEnv"]


class GantryEnv(DmControlCompatibilityV0):
    """The environment ``suite.load(task, **options)`` through Shimmy's adapter."""

    def __init__(self, task: str, render_mode: str | None = None, **options: Any) -> None:
        super().__init__(load(task, **options), render_mode=render_mode)

    @property
    def task(self) -> Any:
        """The dm_control task (``GantryTask``): ``metrics()``, ``fault`` of the episode."""
        return self._env.task

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        if seed is not None:  # Shimmy seeds the task's draws; the encoder noise too
            self._env.task.reseed(seed)
        return super().reset(seed=seed, options=options)
