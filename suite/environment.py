"""``load``: a task of the gantry domain as a ``dm_control.rl.control.Environment``."""

from __future__ import annotations

import math

import numpy as np
from dm_control.rl import control

from gantry_twin.controllers import BASELINE, DEFAULT_BANDWIDTH, Bandwidth, check_controller
from gantry_twin.controllers.compensation import Compensation
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism, parse_realism
from gantry_twin.twin.episode import Machine
from gantry_twin.twin.machine import resolve_seed
from gantry_twin.twin.runner import DEFAULT_CONTROL_RATE_HZ
from gantry_twin.twin.supervision import DEFAULT_LIMITS, Limits

from .gantry import ACTIONS, GantryTask
from .tasks import scenario_source

__all__ = ["DEFAULT_CONTROL_PERIOD_S", "load"]

DEFAULT_CONTROL_PERIOD_S = 1e-3
"""The agent's step, s: ten control ticks at 10 kHz."""


def load(task: str, *, params: GantryParameters | None = None,
         model_params: GantryParameters | None = None, realism: Realism | str | None = None,
         seed: int | None = None, base_controller: str = BASELINE,
         action: str = "residual", control_period_s: float = DEFAULT_CONTROL_PERIOD_S,
         control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
         bandwidth: Bandwidth = DEFAULT_BANDWIDTH, compensation: Compensation | None = None,
         limits: Limits | None = DEFAULT_LIMITS) -> control.Environment:
    """The environment of ``task`` (``suite.TASKS`` or a scenario ``.toml`` file).

    Args:
      params: the machine (Table I). model_params: what the base controller believes.
      realism: un-modelled phenomena (a ``Realism``, or what ``--realism`` takes).
      seed: seeds the encoder noise (the first episode's is ``run --seed``'s) and the
        moves of ``random-moves``; the same seed gives the same episodes. None: drawn.
      base_controller: the registered controller the ``residual`` adds to.
      action: ``residual`` or ``forces`` (the motors' forces, no base controller).
      control_period_s: the agent's step, a whole number of control ticks, s.
      control_rate_hz, bandwidth, compensation, limits: as ``gantry-twin run``'s.
    """
    if action not in ACTIONS:
        raise ValueError(f"action must be one of {', '.join(ACTIONS)}, got {action!r}")
    ticks = control_period_s * control_rate_hz
    if not (ticks >= 1.0 and math.isclose(ticks, round(ticks), rel_tol=1e-9)):
        raise ValueError(f"control_period_s {control_period_s!r} must be a whole number of "
                         f"control ticks of {1.0 / control_rate_hz:g} s")
    real = parse_realism(realism) if isinstance(realism, str) else (realism or EXACT)
    if action == "residual":
        check_controller(base_controller)
    if seed is not None and not 0 <= seed < 2**32:
        raise ValueError(f"seed must be in [0, 2**32) for an environment (dm_control's "
                         f"random state, Gymnasium's reset(seed=...)), got {seed}")
    seed = resolve_seed(real, seed)
    machine = Machine(params or TABLE_I, model_params, real, seed,
                      base_controller if action == "residual" else None, control_rate_hz,
                      bandwidth, compensation, limits)
    random = np.random.RandomState(seed) if seed is not None else None
    gantry = GantryTask(scenario_source(task), machine, random)
    return control.Environment(gantry.physics, gantry, control_timestep=control_period_s)
