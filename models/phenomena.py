"""The built-in realism phenomena (section 2.4): each a frozen dataclass of its TOML keys,
validated when made. ``models.realism`` registers them and holds them in a ``Realism``."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

from .laws import (
    Value,
    detent_force,
    friction_ripple,
    lugre_advance,
    lugre_force,
    lugre_level,
    lugre_rate,
)
from .validation import NON_NEGATIVE, POSITIVE, check_number

__all__ = ["BaseMode", "Cogging", "Drive", "Encoder", "FrictionVariation", "LuGre",
           "Phenomenon", "Saturation"]


def _triple(key: str, value: Any, rule: str, context: str) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValueError(f"{context}'{key}' must be [X1, X2, Y], got {value!r}")
    return tuple(check_number(key, v, rule, context) for v in value)  # type: ignore[return-value]


def _checked(owner: Any, rules: Mapping[str, str], triples: Mapping[str, str] = {}) -> None:
    context = f"[{owner.section}] "
    for key, rule in rules.items():
        object.__setattr__(owner, key, check_number(key, getattr(owner, key), rule, context))
    for key, rule in triples.items():
        object.__setattr__(owner, key, _triple(key, getattr(owner, key), rule, context))


class Phenomenon:
    """What every realism section derives: a frozen dataclass of its TOML keys, validated
    in ``__post_init__``, registered by :func:`register_phenomenon`.

    The twin asks a phenomenon through these hooks (the built-in ones act through the
    twin's own machinery as well: base and saturation in ``twin.build``, detent, friction
    and LuGre in ``twin.plant.AxisForces`` and the friction laws, encoder and drive in the
    control loop of ``twin.runner``):

    - ``section``: its table's name in a realism file and its attribute on :class:`Realism`;
    - ``seeded``: fields a study with ``phases = "seeded"`` draws from each case's seed,
      uniform in [0, 2 pi) rad, as many as the field holds;
    - :meth:`edit_spec`: changes to the machine's MjSpec, after the built-in ones;
    - ``stage``: True when :meth:`stage_force` adds a force at every integrator stage;
    - :meth:`measure`: changes each tick's measurement, after the encoders'.
    """

    section: ClassVar[str]
    seeded: ClassVar[tuple[str, ...]] = ()
    stage: ClassVar[bool] = False

    def edit_spec(self, spec: Any) -> None:
        """Changes the machine's ``mujoco.MjSpec`` in place (nothing by default)."""

    def stage_force(self, axis: int, q: float, v: float, t: float) -> float:
        """Force on axis ``axis`` (0, 1, 2: X1, X2, Y) at joint position ``q`` (m),
        velocity ``v`` (m/s) and time ``t`` (s), N (used when ``stage`` is True)."""
        return 0.0

    def measure(self, k: int, values: list[float]) -> list[float]:
        """Tick ``k``'s measurement [x1, x2, y, vx1, vx2, vy] as the controller reads it."""
        return values

    @classmethod
    def measures(cls) -> bool:
        """True when the phenomenon changes the measurement (overrides :meth:`measure`)."""
        return cls.measure is not Phenomenon.measure


@dataclasses.dataclass(frozen=True)
class BaseMode(Phenomenon):
    """The base's first mode along X: a base body on a spring under the rails.

    Attributes:
      frequency_hz: natural frequency of the base on its spring, Hz (the
        carriages slide on it: only friction and the motors couple them).
      modal_mass: mass of the base that vibrates, kg.
      damping_ratio: modal damping ratio, 1.
    """

    frequency_hz: float = 37.7
    modal_mass: float = 300.0
    damping_ratio: float = 0.02
    section = "base"

    def __post_init__(self) -> None:
        _checked(self, {"frequency_hz": POSITIVE, "modal_mass": POSITIVE,
                        "damping_ratio": NON_NEGATIVE})

    @property
    def stiffness(self) -> float:
        """Spring of the base, N/m: modal_mass (2 pi f)^2."""
        return self.modal_mass * (2.0 * math.pi * self.frequency_hz) ** 2

    @property
    def damping(self) -> float:
        """Viscous damping of the base, N/(m/s): 2 zeta m omega."""
        return 2.0 * self.damping_ratio * self.modal_mass * 2.0 * math.pi * self.frequency_hz


@dataclasses.dataclass(frozen=True)
class Cogging(Phenomenon):
    """Detent force of iron-core PMLSMs: F_i = A_i sin(2 pi q_i / pitch + phase_i).

    Attributes:
      amplitude: A for X1, X2, Y, N.
      pitch: spatial period of the detent force (the magnet pole pitch), m.
      phase: phase of each magnet track at q = 0, rad.
    """

    amplitude: tuple[float, float, float] = (8.0, 8.0, 5.0)
    pitch: float = 0.024
    phase: tuple[float, float, float] = (0.0, 1.3, 0.4)
    section = "cogging"
    seeded = ("phase",)

    def __post_init__(self) -> None:
        _checked(self, {"pitch": POSITIVE}, {"amplitude": NON_NEGATIVE, "phase": "finite"})

    def force(self, axis: int, q: float) -> float:
        """Detent force on axis ``axis`` (0, 1, 2: X1, X2, Y) at its joint position ``q`` (m), N."""
        return detent_force(q, self.pitch, self.amplitude[axis], self.phase[axis])


@dataclasses.dataclass(frozen=True)
class FrictionVariation(Phenomenon):
    """Friction along the stroke: c(q) = c (1 + amplitude sin(2 pi q / wavelength + phase)).

    Scales both the Coulomb and the viscous coefficient of X1, X2 and Y.

    Attributes:
      amplitude: relative variation, 1 (below 1, so friction stays positive).
      wavelength: spatial period, m.
      phase: phase of each axis at q = 0, rad.
    """

    amplitude: float = 0.08
    wavelength: float = 0.1
    phase: tuple[float, float, float] = (0.0, 2.1, 4.2)
    section = "friction"
    seeded = ("phase",)

    def __post_init__(self) -> None:
        _checked(self, {"amplitude": NON_NEGATIVE, "wavelength": POSITIVE}, {"phase": "finite"})
        if self.amplitude >= 1.0:
            raise ValueError(f"[friction] 'amplitude' must be < 1, got {self.amplitude!r}")

    def factor(self, axis: int, q: float) -> float:
        """c(q) / c of axis ``axis`` (0, 1, 2: X1, X2, Y) at its joint position ``q`` (m)."""
        return friction_ripple(q, self.amplitude, self.wavelength, self.phase[axis])


@dataclasses.dataclass(frozen=True)
class LuGre(Phenomenon):
    """The LuGre friction model (Canudas de Wit, Olsson, Astrom, Lischinsky, 1995): its
    parameters and its law, for the twin's X1, X2, Y and for the controllers' feedforward.

    Replaces the ideal Coulomb law c_c sign(v): a bristle deflection z with
    dz/dt = v - sigma0 |v| z / g(v), g(v) = c_c (1 + (static_ratio - 1)
    exp(-(v / stribeck_velocity)^2)), and friction force sigma0 z + sigma1 dz/dt
    (the viscous c_g v stays in the joints' damping). Below breakaway the
    contact behaves as a spring of stiffness sigma0 (pre-sliding); the static
    force is static_ratio c_c; at constant speed the force follows the Stribeck
    curve g(v) + c_g v.

    The methods take floats or arrays (``models.laws``' LuGre laws).

    Attributes:
      bristle_stiffness: sigma0, N/m. bristle_damping: sigma1, N s/m.
      static_ratio: F_s / c_c, 1 (at least 1).
      stribeck_velocity: v_s, m/s.
    """

    bristle_stiffness: float = 1e7
    bristle_damping: float = 3000.0
    static_ratio: float = 1.3
    stribeck_velocity: float = 2e-3
    section = "lugre"

    def __post_init__(self) -> None:
        _checked(self, {"bristle_stiffness": POSITIVE, "bristle_damping": NON_NEGATIVE,
                        "static_ratio": POSITIVE, "stribeck_velocity": POSITIVE})
        if self.static_ratio < 1.0:
            raise ValueError(f"[lugre] 'static_ratio' must be >= 1, got {self.static_ratio!r}")

    def level(self, coulomb: Value, v: Value) -> Value:
        """The Stribeck curve g(v) for the Coulomb force ``coulomb`` (N) at velocity ``v``, N."""
        return lugre_level(coulomb, v, self.static_ratio, self.stribeck_velocity)

    def advance(self, z: Value, dq: Value, g: Value) -> Value:
        """The bristle deflection (m) after a displacement ``dq`` (m) from ``z`` at level
        ``g`` (N), exact for g held (``models.laws.lugre_advance``)."""
        return lugre_advance(z, dq, g, self.bristle_stiffness)

    def rate(self, z: Value, v: Value, g: Value) -> Value:
        """dz/dt = v - sigma0 |v| z / g at deflection ``z`` (m), velocity ``v``, level ``g``,
        m/s."""
        return lugre_rate(z, v, g, self.bristle_stiffness)

    def force(self, z: Value, rate: Value) -> Value:
        """Friction force sigma0 z + sigma1 dz/dt in the direction of motion, N."""
        return lugre_force(z, rate, self.bristle_stiffness, self.bristle_damping)

    def mean_force(self, z0: Value, z1: Value, dt: float) -> Value:
        """The friction force's mean over an interval ``dt`` (s) in which the deflection goes
        from ``z0`` to ``z1`` (m): sigma0 (z0 + z1)/2 (trapezoid) + sigma1 (z1 - z0)/dt, N."""
        return (self.bristle_stiffness * 0.5 * (z0 + z1)
                + self.bristle_damping * (z1 - z0) / dt)


@dataclasses.dataclass(frozen=True)
class Encoder(Phenomenon):
    """Linear encoders: reading = floor((q + noise) / resolution) resolution.

    Velocities are then the backward difference of the readings over one
    control period, as a drive computes them.

    Attributes:
      resolution: one count, m.
      noise: standard deviation of the white noise before quantisation, m.
    """

    resolution: float = 1e-7
    noise: float = 3e-8
    section = "encoder"

    def __post_init__(self) -> None:
        _checked(self, {"resolution": POSITIVE, "noise": NON_NEGATIVE})


@dataclasses.dataclass(frozen=True)
class Drive(Phenomenon):
    """The drives' force loop: F' = (F_cmd(t - delay) - F) 2 pi bandwidth.

    Attributes:
      bandwidth_hz: bandwidth of the first-order force (current) loop, Hz.
      delay_ticks: computation delay, control periods (whole periods).
    """

    bandwidth_hz: float = 1000.0
    delay_ticks: int = 1
    section = "drive"

    def __post_init__(self) -> None:
        _checked(self, {"bandwidth_hz": POSITIVE})
        ticks = self.delay_ticks
        if isinstance(ticks, bool) or not isinstance(ticks, int) or not 0 <= ticks <= 100:
            raise ValueError(f"[drive] 'delay_ticks' must be a whole number 0..100, got {ticks!r}")

    @property
    def time_constant(self) -> float:
        """1 / (2 pi bandwidth), s."""
        return 1.0 / (2.0 * math.pi * self.bandwidth_hz)

    def period_factors(self, dt: float) -> tuple[float, float]:
        """(e, m) of the force loop over one period ``dt`` (s) of held input u: the output
        moves from f to u + (f - u) e, and its mean over the period is u + (f - u) m."""
        decay = math.exp(-dt / self.time_constant)
        return decay, self.time_constant * (1.0 - decay) / dt


@dataclasses.dataclass(frozen=True)
class Saturation(Phenomenon):
    """Motor force saturation.

    Attributes:
      peak_force: peak force of the F1, F2, Fy drives, N; commands beyond are clamped.
    """

    peak_force: tuple[float, float, float] = (1500.0, 1500.0, 800.0)
    section = "saturation"

    def __post_init__(self) -> None:
        _checked(self, {}, {"peak_force": POSITIVE})
