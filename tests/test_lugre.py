"""LuGre friction (realism ``lugre``): the model's closed-form properties on the twin.

Each test drives the payload alone (d = 0, carriages off) through the normal
runner, so the stage hook evaluates the friction at every RK4 stage.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from gantry_twin.controllers import IndependentAxis, point_to_point
from gantry_twin.controllers.setpoint import Reference
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import PAPER_REALISM_TOML, LuGre, Realism, load_realism
from gantry_twin.twin import GantryTwin, simulate
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

LUGRE = LuGre()
PAYLOAD_ONLY = TABLE_I.replace(d=0.0)
REALISM = Realism(lugre=LUGRE)


class _Program:
    """Open loop: the forces of row k at tick k."""

    name, loops, design = "program", (), "open loop"

    def __init__(self, forces: np.ndarray) -> None:
        self._forces, self._k = forces, 0

    def reset(self) -> None:
        self._k = 0

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        force = self._forces[self._k]
        self._k += 1
        return float(force[0]), float(force[1]), float(force[2])


def _payload_force(profile: np.ndarray) -> np.ndarray:
    """Encoder Y (m) at each tick under Fy = profile (N), from rest."""
    n = len(profile)
    forces = np.zeros((n, 3))
    forces[:, 2] = profile
    hold = Reference(time=np.arange(n) * 1e-4, position=np.zeros((n, 3)),
                     velocity=np.zeros((n, 3)), acceleration=np.zeros((n, 3)),
                     motion_start=0.0, motion_end=0.0)
    twin = GantryTwin(PAYLOAD_ONLY, realism=REALISM)
    recording = simulate(twin, _Program(forces), hold)
    assert twin.friction_mode == "lugre"
    return recording.position[:, 2]


def _stribeck(v: float) -> float:
    """g(v) + c_y v for the payload, N."""
    c = PAYLOAD_ONLY.c_cy
    g = c * (1.0 + (LUGRE.static_ratio - 1.0) * math.exp(-(v / LUGRE.stribeck_velocity) ** 2))
    return g + PAYLOAD_ONLY.c_y * v


@pytest.mark.parametrize("velocity", [0.002, 0.005, 0.02, 0.1])
def test_steady_sliding_force_is_the_stribeck_curve(velocity: float) -> None:
    """At constant speed dz/dt = 0: the force is g(v) + c_y v (11.66 N at 5 mm/s, 12.9 at 2)."""
    twin = GantryTwin(PAYLOAD_ONLY, realism=REALISM)
    distance = min(0.1, 0.6 * velocity)
    reference = point_to_point((0.0, 0.0), (0.0, distance), v_max=velocity, a_max=2.0,
                               jerk_time=0.0, dwell=0.0, rate_hz=1e4)
    recording = simulate(twin, IndependentAxis(PAYLOAD_ONLY, 1e-4, twin.force_limits,
                                               feedforward=False), reference)
    cruise = np.flatnonzero(np.abs(reference.velocity[:, 2] - velocity) < 1e-12)
    window = cruise[len(cruise) // 2:]  # the PID's integrator has settled
    assert recording.force[window, 2].mean() == pytest.approx(_stribeck(velocity), rel=1e-3)


def test_pre_sliding_is_the_quasi_static_lugre_curve() -> None:
    """A slow ramp to F < F_s: dz/dy = 1 - sigma0 z / F_s gives y = -(F_s/sigma0) ln(1 - F/F_s).

    0.73 um at 0.5 c_cy, where an ideal Coulomb contact would not move at all.
    """
    force = 0.5 * PAYLOAD_ONLY.c_cy
    y = _payload_force(force * np.minimum(np.arange(20_000) / 10_000, 1.0))
    static = LUGRE.static_ratio * PAYLOAD_ONLY.c_cy
    expected = -(static / LUGRE.bristle_stiffness) * math.log(1.0 - force / static)
    assert y[-1] == pytest.approx(expected, rel=1e-2)
    assert abs(y[-1] - y[-2000]) < 1e-10  # at rest: no creep once the bristles settle


def test_breakaway_comes_at_the_static_force() -> None:
    """A ramp of 2 c_cy/s: sliding (1 mm/s) starts within a few per cent of F_s = 1.3 c_cy."""
    n = 10_000
    profile = 2.0 * PAYLOAD_ONLY.c_cy * np.arange(n) / n
    speed = np.diff(_payload_force(profile)) / 1e-4
    breakaway = profile[int(np.argmax(speed > 1e-3))] / PAYLOAD_ONLY.c_cy
    assert breakaway == pytest.approx(LUGRE.static_ratio, rel=0.05)


def test_lugre_makes_the_ballbar_glitch_the_ideal_law_does_not() -> None:
    exact = run_scenario(get_scenario("ballbar"), "decoupled")
    real = run_scenario(get_scenario("ballbar"), "decoupled", realism=REALISM)
    assert real.metrics["max_radius_error_m"] > 10 * exact.metrics["max_radius_error_m"]


def test_the_paper_preset_has_lugre_friction_with_sources() -> None:
    assert load_realism(PAPER_REALISM_TOML).lugre == LUGRE
    text = PAPER_REALISM_TOML.read_text()
    assert "Canudas de Wit" in text and "Armstrong-Helouvry" in text


@pytest.mark.parametrize(("key", "value"), [("static_ratio", 0.9), ("bristle_stiffness", 0.0),
                                            ("stribeck_velocity", -1.0)])
def test_bad_lugre_values_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ValueError, match=key):
        LuGre(**{key: value})
