"""The twin is the paper's model (3)-(8) made physical: analytic checks.

Each tolerance is tight enough that a sign or factor error in a coupling
term (M12, M23, the M12²/M11 correction of eq. 28, a friction term) fails it.
Every check runs on the twin built in memory and on the MJCF file that
``gantry-twin model`` writes, for Table I and for a different machine.
"""

from __future__ import annotations

import math
import pathlib

import mujoco
import numpy as np
import pytest

from gantry_twin.models import (
    TABLE_I,
    GantryParameters,
    bearing_m23,
    coulomb_viscous_force,
    mass_matrix,
    yaw_natural_frequency,
)
from gantry_twin.twin.build import build_spec, write_xml
from gantry_twin.twin.fidelity import (
    PAYLOAD_POSITIONS,
    loop_closure_error,
    measured_mass_matrix,
    steady_friction_forces,
    twin_with_y_held,
    yaw_frequency,
)
from gantry_twin.twin.machine import GantryTwin


def _spec_from(source: str, params: GantryParameters, tmp_path: pathlib.Path) -> mujoco.MjSpec:
    """The twin's spec built in memory, or read back from ``gantry-twin model --xml``."""
    if source == "built":
        return build_spec(params)
    path = tmp_path / "twin.xml"
    write_xml(params, path)
    return mujoco.MjSpec.from_file(str(path))


@pytest.mark.parametrize("source", ["built", "xml"])
@pytest.mark.parametrize("y", PAYLOAD_POSITIONS)
def test_mass_matrix_matches_eq_12(params: GantryParameters, source: str, y: float,
                                   tmp_path: pathlib.Path) -> None:
    twin = GantryTwin(params, model=_spec_from(source, params, tmp_path).compile())
    measured = measured_mass_matrix(twin, y)
    expected = mass_matrix(params, y)
    scale = np.sqrt(np.outer(np.diag(expected), np.diag(expected)))
    # 0.1 % of the diagonal scale: M12 at Y = 0.2 m is 14 % of that scale and
    # M23 = -m_h d is 4 %, so a wrong sign or a factor 2 on either fails.
    np.testing.assert_array_less(np.abs(measured - expected), 1e-3 * scale)


@pytest.mark.parametrize("source", ["built", "xml"])
@pytest.mark.parametrize("y", PAYLOAD_POSITIONS)
def test_yaw_natural_frequency_matches_eq_28(params: GantryParameters, source: str, y: float,
                                             tmp_path: pathlib.Path) -> None:
    twin = twin_with_y_held(_spec_from(source, params, tmp_path), params, y)
    measured = yaw_frequency(twin, y)
    # Issue bound 1 %; the twin does better, and dropping the M12²/M11 term of
    # eq. (28) moves ω2 by about 1 % at Y = +-0.2 m, so test at 0.2 %.
    assert measured == pytest.approx(yaw_natural_frequency(params, y), rel=2e-3)


@pytest.mark.parametrize("source", ["built", "xml"])
@pytest.mark.parametrize("velocity", [0.1, -0.4, 1.2])
def test_constant_velocity_force_is_coulomb_plus_viscous(params: GantryParameters,
                                                         velocity: float, source: str,
                                                         tmp_path: pathlib.Path) -> None:
    model = _spec_from(source, params, tmp_path).compile()
    forces, velocities = steady_friction_forces(params, velocity, model=model)
    expected = [
        coulomb_viscous_force(params.c_c1, params.c_g1, velocity),
        coulomb_viscous_force(params.c_c2, params.c_g2, velocity),
        coulomb_viscous_force(params.c_cy, params.c_y, velocity),
    ]
    np.testing.assert_allclose(forces, expected, rtol=5e-3)
    np.testing.assert_allclose(velocities, velocity, rtol=1e-4)


@pytest.mark.parametrize("source", ["built", "xml"])
def test_loop_stays_closed_during_a_20_m_s2_move(params: GantryParameters, source: str,
                                                 tmp_path: pathlib.Path) -> None:
    model = _spec_from(source, params, tmp_path).compile()
    gap, angle = loop_closure_error(params, a_max=20.0, model=model)
    assert gap < 1e-7  # 0.1 um
    # The weld's rotation: 1e-8 rad is 4 nm at the end of a 0.9 m cross-arm.
    assert angle < 1e-8


def test_standstill_friction_holds_below_the_coulomb_force(params: GantryParameters) -> None:
    """MuJoCo's frictionloss is soft: it creeps, but far below the 1 um precision."""
    twin = GantryTwin(params)
    twin.reset(0.0, 0.0, 0.0)
    twin.data.ctrl[:] = [0.8 * params.c_c1, 0.8 * params.c_c2, 0.8 * params.c_cy]
    mujoco.mj_step(twin.model, twin.data, nstep=10_000)  # 1 s
    named = twin.physics.named.data
    assert np.max(np.abs(named.qvel[["x1", "x2", "y"]])) < 1e-7
    assert np.max(np.abs(named.qpos[["x1", "x2", "y"]])) < 1e-7


@pytest.mark.parametrize("source", ["built", "xml"])
def test_random_forces_raise_no_warning_and_autoreset_is_off(params: GantryParameters,
                                                             source: str,
                                                             tmp_path: pathlib.Path) -> None:
    twin = GantryTwin(params, model=_spec_from(source, params, tmp_path).compile())
    model, data = twin.model, twin.data
    assert model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    twin.reset(0.0, 0.0, 0.0)
    rng = np.random.default_rng(7)
    forces = rng.normal(0.0, [150.0, 150.0, 60.0], size=(10_000, 3))
    for force in forces:  # 1 s at the 10 kHz control rate
        data.ctrl[:] = force
        mujoco.mj_step(model, data)
    assert data.time == pytest.approx(1.0)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_probes_see_a_wrong_model() -> None:
    """The probes are not blind: a twin built with d of the other sign fails eq. (12)."""
    flipped = TABLE_I.replace(d=-TABLE_I.d)
    measured = measured_mass_matrix(GantryTwin(flipped), 0.2)
    expected = mass_matrix(TABLE_I, 0.2)
    assert abs(measured[1, 2] - expected[1, 2]) > 100 * 1e-3 * np.sqrt(expected[1, 1] * 10.1)


@pytest.mark.parametrize("theta", [-0.01, 0.01, 0.03])
def test_the_bearing_kinematics_add_a_first_order_m23(params: GantryParameters,
                                                      theta: float) -> None:
    """Pivot at carriage 1, floating at carriage 2: M23 = -m_h d - m_h (L_b/4) sin 2Θ.

    Eq. (3)'s symmetric arm has M23 = -m_h d at every yaw; the twin's differs by
    3.6 % of M23 at 10 mrad on Table I, thirty times the probe's resolution.
    """
    measured = measured_mass_matrix(GantryTwin(params), 0.1, theta)[1, 2]
    difference = params.m_h * params.L_b / 4.0 * math.sin(2.0 * theta)
    assert measured == pytest.approx(bearing_m23(params, theta), abs=0.05 * abs(difference))
    assert abs(measured - (-params.m_h * params.d)) > 0.9 * abs(difference)
