"""The gantry twin: compiled model and state, held by a dm_control Physics."""

from __future__ import annotations

import math
import os
import secrets

# dm_control picks an OpenGL backend on import; the twin never renders with
# it, and a headless machine has no display for GLFW.
if "DISPLAY" not in os.environ:
    os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

from .build import ACTUATORS, build_model
from .friction import FRICTION_MODES, IdealCoulomb
from .lugre import LuGreFriction
from .native import install_zero_timer

__all__ = ["ACTUATORS", "ENCODERS", "FRICTION_MODES", "GantryTwin", "resolve_seed"]

ENCODERS = ("x1_pos", "x2_pos", "y_pos", "x1_vel", "x2_vel", "y_vel")
"""Encoder sensors, in the order of the measurement vector."""


def resolve_seed(realism: Realism, seed: int | None) -> int | None:
    """``seed``, or a fresh one when realism is on and none was given."""
    if seed is None and realism.active:
        return secrets.randbits(32)
    return seed


class GantryTwin:
    """The machine built from a parameter set.

    Args:
      params: physical parameters; Table I by default.
      model: an already compiled model to wrap instead (for example one read
        back from a file written by ``gantry-twin model``).
      realism: un-modelled phenomena switched on (none by default).
      seed: seeds the encoder noise of every run on this twin, in order;
        with realism on and no seed, one is drawn and kept in ``seed``.
      friction: ``ideal``, the paper's Coulomb law with exact stick-slip
        (:class:`~gantry_twin.twin.friction.IdealCoulomb`), or ``soft``,
        MuJoCo's frictionloss constraint as the MJCF states it (the twin
        before ideal friction; kept for comparison).
      physics_class: the dm_control Physics to hold (an environment's steps the loop).
    """

    def __init__(self, params: GantryParameters = TABLE_I,
                 model: mujoco.MjModel | None = None, *, realism: Realism = EXACT,
                 seed: int | None = None, friction: str = "ideal",
                 physics_class: type[dm_mujoco.Physics] = dm_mujoco.Physics) -> None:
        if friction not in FRICTION_MODES:
            raise ValueError(f"friction must be one of {', '.join(FRICTION_MODES)}, "
                             f"got {friction!r}")
        self.params = params
        self.realism = realism
        self.seed = resolve_seed(realism, seed)
        """The noise seed, or None for the exact twin without one."""
        self.rng = np.random.default_rng(seed)
        """Draws the encoder noise of each run."""
        self.physics = physics_class.from_model(
            wrapper.MjModel(model if model is not None else build_model(params, realism=realism)))
        named = self.physics.named.model
        spacing = named.body_pos["carriage2", "y"] - named.body_pos["carriage1", "y"]
        self.rail_spacing = float(spacing)
        """Distance between the rails, m (L_b)."""
        ranges = named.actuator_ctrlrange
        self.force_limits = tuple(float(ranges[name, 1]) for name in ACTUATORS)
        """Motor force limits F1, F2, Fy, N."""
        self.encoder_slice = self._sensor_slice(ENCODERS)
        """Slice of sensordata holding the encoders, in ENCODERS order."""
        joints = [int(self.model.sensor(name).objid[0]) for name in ENCODERS]
        self._encoder_qpos = [int(self.model.jnt_qposadr[j]) for j in joints[:3]]
        self._encoder_qvel = [int(self.model.jnt_dofadr[j]) for j in joints[3:]]
        self.yaw_index = int(self.model.joint("flex1").qposadr[0])
        """qpos index of the cross-arm's yaw Θ (flexure 1)."""
        base = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "base_x")
        self.base_index = None if base < 0 else int(self.model.jnt_qposadr[base])
        """qpos index of the base's displacement (realism's base mode), or None."""
        self.friction: IdealCoulomb | LuGreFriction | None = None
        """The friction law and its step, or None with MuJoCo's soft friction."""
        factor = realism.friction.factor if realism.friction is not None else None
        if realism.lugre is not None:  # the machine's friction, whatever ``friction`` says
            self.friction = LuGreFriction(self.model, self.data, realism.lugre, realism.friction)
        elif friction == "ideal":
            self.friction = IdealCoulomb(self.model, self.data, factor)

    @property
    def friction_mode(self) -> str:
        """``ideal``, ``soft`` (see the class) or ``lugre`` (realism)."""
        if isinstance(self.friction, LuGreFriction):
            return "lugre"
        return "soft" if self.friction is None else "ideal"

    def disable_coulomb(self) -> None:
        """Coulomb friction off on X1, X2 and Y from the next reset on (rigid-body probes)."""
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
        if self.friction is not None:
            self.friction.set_coulomb([0.0, 0.0, 0.0])

    def step(self, nstep: int = 1) -> None:
        """Advances ``nstep`` physics steps with the forces in ``data.ctrl``, friction included."""
        # MuJoCo's profiler timers cost and tell the twin nothing; installed at the first
        # step, so a command refused before it runs never pays for importing numba.
        install_zero_timer()
        if self.friction is None:
            mujoco.mj_step(self.model, self.data, nstep=nstep)
            return
        self.friction.steps(nstep)

    @property
    def model(self) -> mujoco.MjModel:
        """The raw compiled model."""
        return self.physics.model.ptr

    @property
    def data(self) -> mujoco.MjData:
        """The raw simulation state."""
        return self.physics.data.ptr

    def _sensor_slice(self, names: tuple[str, ...]) -> slice:
        model = self.model
        adr = [int(model.sensor(name).adr[0]) for name in names]
        if adr != list(range(adr[0], adr[0] + len(adr))):
            raise ValueError(f"sensors {names} are not contiguous in models/gantry.xml")
        return slice(adr[0], adr[0] + len(adr))

    def reset(self, x1: float = 0.0, x2: float = 0.0, y: float = 0.0) -> None:
        """Puts the stage at rest at encoder positions (x1, x2, y), loop closed.

        Args:
          x1, x2: carriage positions, m; their difference sets the yaw
            Θ = asin((x1 - x2) / L_b) (eq. 1, corrected).
          y: payload position along the cross-arm, m.
        """
        ratio = (x1 - x2) / self.rail_spacing
        if abs(ratio) >= 1.0:
            raise ValueError(f"x1 - x2 = {x1 - x2!r} m exceeds the rail spacing")
        theta = math.asin(ratio)
        physics = self.physics
        with physics.reset_context():
            qpos = physics.named.data.qpos
            qpos["x1"], qpos["x2"], qpos["y"] = x1, x2, y
            qpos["flex1"] = qpos["flex2"] = theta
            # Cross-arm hinged at carriage 1: its far end sits L_b (1 - cos Θ) short.
            qpos["transverse2"] = -self.rail_spacing * (1.0 - math.cos(theta))
        if self.friction is not None:
            self.friction.stick_all()  # at rest: every axis held by static friction

    def true_encoders(self) -> list[float]:
        """The encoders' true values now (x1, x2, y, m, then m/s), from qpos and qvel: what
        the jointpos and jointvel sensors read at the next step (sensordata is the last
        step's start)."""
        return [float(self.data.qpos[i]) for i in self._encoder_qpos] + [
            float(self.data.qvel[i]) for i in self._encoder_qvel]

    def yaw(self) -> float:
        """Cross-arm yaw Θ, rad (the flexure-1 angle)."""
        return float(self.data.qpos[self.yaw_index])
