"""The suite's tasks: which scenario each episode runs.

``p2p-sync``, ``p2p-diagonal`` and ``ballbar`` are the paper's experiments (the
built-in scenarios), the same every episode; a scenario ``.toml`` file is a task
too. ``random-moves`` draws a new point-to-point move across the stroke every
episode from the task's random state (:func:`random_move`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gantry_twin.twin.kinds.point_to_point import PointToPoint
from gantry_twin.twin.scenarios import Scenario, get_scenario

from .names import RANDOM_MOVES, TASKS

__all__ = ["random_move", "scenario_source"]
_REACH_M = 0.15
"""Half the square the moves' ends are drawn in, m (the stroke is +-0.19 m)."""
_V_MAX_M_S = (0.5, 2.0)
_A_MAX_M_S2 = (5.0, 20.0)
_JERK_TIME_S = (0.0, 0.02)


def random_move(random: np.random.RandomState) -> Scenario:
    """A point-to-point move: start and end uniform in +-0.15 m on X and Y, speed 0.5-2
    m/s, acceleration 5-20 m/s^2, jerk time 0-20 ms, 50 ms at rest after it."""
    start, end = random.uniform(-_REACH_M, _REACH_M, size=(2, 2))
    return PointToPoint(
        name=RANDOM_MOVES, description="a point-to-point move drawn for the episode",
        start=(float(start[0]), float(start[1])), end=(float(end[0]), float(end[1])),
        v_max=float(random.uniform(*_V_MAX_M_S)), a_max=float(random.uniform(*_A_MAX_M_S2)),
        jerk_time=float(random.uniform(*_JERK_TIME_S)), settle_window=1e-6, dwell=0.05)


def scenario_source(task: str) -> Callable[[np.random.RandomState], Scenario]:
    """What gives each episode of ``task`` its scenario (``ValueError`` naming an unknown
    task)."""
    if task == RANDOM_MOVES:
        return random_move
    try:
        scenario = get_scenario(task)
    except ValueError as error:
        raise ValueError(f"task {task!r}: not one of {', '.join(TASKS)} nor a scenario "
                         f"file ({error})") from None
    return lambda random: scenario
