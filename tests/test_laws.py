"""The physical laws of models/laws.py and models.realism.LuGre: each against its closed
form, floats and arrays alike, and each written once in the source tree."""

from __future__ import annotations

import io
import math
import pathlib
import re
import tokenize

import numpy as np
import pytest

from gantry_twin.controllers.compensation import DetentMap, FrictionMap, load_compensation
from gantry_twin.models import TABLE_I, ModalModel, mass_matrix
from gantry_twin.models.laws import (
    coulomb_friction,
    coulomb_sign,
    detent_force,
    friction_ripple,
    m12,
    m22,
)
from gantry_twin.models.realism import Cogging, FrictionVariation, LuGre, load_realism

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = ("api", "models", "twin", "controllers", "identification")


def test_m12_and_m22_are_eq_12_with_table_i() -> None:
    """Table I: m_1 = 10.2, m_2 = 10.7, m_h = 10.1 kg, L_b = 0.725 m, d = 0.1 m,
    J_b = 1.0, J_h = 0.05 kg m²."""
    y = 0.2
    assert m12(TABLE_I, y) == pytest.approx((10.2 - 10.7) * 0.725 / 2 - 10.1 * 0.2, rel=1e-14)
    assert m12(TABLE_I, y) == pytest.approx(-2.20125, rel=1e-14)
    assert m22(TABLE_I, y) == pytest.approx(
        1.0 + 0.05 + (10.2 + 10.7) * 0.725**2 / 4 + 10.1 * (0.1**2 + 0.2**2), rel=1e-14)
    # eq. (20)'s J_Θ: 1.05 + 20.9 x 0.525625 / 4 + 10.1 x 0.01
    assert m22(TABLE_I, 0.0) == pytest.approx(3.897390625, rel=1e-14)
    matrix = mass_matrix(TABLE_I, y)
    assert matrix[0, 1] == matrix[1, 0] == m12(TABLE_I, y)
    assert matrix[1, 1] == m22(TABLE_I, y)


def test_the_modal_model_uses_m12_and_m22_at_every_payload_position() -> None:
    modal = ModalModel.of(TABLE_I)
    assert modal.unbalance == m12(TABLE_I, 0.0)
    assert modal.inertia_fixed == m22(TABLE_I, 0.0)
    for y in (-0.3, 0.0, 0.17, 0.3):
        assert modal.phi12(y) == -m12(TABLE_I, y) / TABLE_I.total_mass
        assert modal.inertia(y) == pytest.approx(
            m22(TABLE_I, y) - m12(TABLE_I, y) ** 2 / TABLE_I.total_mass, rel=1e-13)


def test_the_mass_matrix_terms_take_arrays() -> None:
    y = np.linspace(-0.3, 0.3, 7)
    assert np.array_equal(m12(TABLE_I, y), [m12(TABLE_I, float(v)) for v in y])
    assert np.array_equal(m22(TABLE_I, y), [m22(TABLE_I, float(v)) for v in y])


def test_coulomb_sign_convention_and_its_bands() -> None:
    assert [coulomb_friction(16.8, v) for v in (0.3, -0.3, 0.0, -0.0, math.nan)] == [
        16.8, -16.8, 0.0, 0.0, 0.0]
    assert coulomb_friction(16.8, 1e-300) == 16.8  # the bare sign: any motion slides
    assert coulomb_friction(16.8, 4e-3, dead_band=5e-3) == 0.0
    assert coulomb_friction(16.8, -5e-3, dead_band=5e-3) == -16.8
    assert coulomb_friction(16.8, 1e-3, smooth_band=1e-3) == pytest.approx(16.8 * 0.76159416)
    assert coulomb_friction(16.8, -0.1, smooth_band=1e-3) == pytest.approx(-16.8)
    v = np.array([0.3, -0.3, 0.0, 4e-3, -6e-3])
    assert np.array_equal(coulomb_sign(v), [1.0, -1.0, 0.0, 1.0, -1.0])
    assert np.array_equal(coulomb_friction(2.0, v, dead_band=5e-3), [2.0, -2.0, 0.0, 0.0, -2.0])
    assert np.allclose(coulomb_sign(v, smooth_band=1e-3), np.tanh(v / 1e-3), rtol=0, atol=0)


def test_detent_at_quarter_and_eighth_pitch() -> None:
    pitch = 0.024
    assert detent_force(pitch / 4, pitch, 8.0, 0.0) == pytest.approx(8.0, rel=1e-15)
    assert detent_force(pitch / 2, pitch, 8.0, 0.0) == pytest.approx(0.0, abs=1e-14)
    assert detent_force(0.0, pitch, 8.0, math.pi / 2) == pytest.approx(8.0, rel=1e-15)
    # Second harmonic: at an eighth of the pitch the first is at 45°, the second at 90°.
    assert detent_force(pitch / 8, pitch, 8.0, 0.0, 3.0, 0.0) == pytest.approx(
        8.0 / math.sqrt(2.0) + 3.0, rel=1e-14)
    q = np.array([0.0, pitch / 8, pitch / 4])
    assert np.allclose(detent_force(q, pitch, 8.0, 0.0, 3.0, 0.0),
                       [detent_force(float(x), pitch, 8.0, 0.0, 3.0, 0.0) for x in q],
                       rtol=1e-15, atol=1e-14)


def test_friction_ripple_at_quarter_wavelength() -> None:
    assert friction_ripple(0.025, 0.08, 0.1, 0.0) == pytest.approx(1.08, rel=1e-15)
    assert friction_ripple(0.075, 0.08, 0.1, 0.0) == pytest.approx(0.92, rel=1e-15)
    assert friction_ripple(np.array([0.0, 0.025]), 0.08, 0.1, 0.0) == pytest.approx([1.0, 1.08])


def test_a_float_is_computed_with_math_an_array_with_numpy() -> None:
    """Scalar callers (the twin's stages, the controllers) keep math's last bit."""
    q = 0.0123456789
    angle = 2.0 * math.pi * q / 0.024
    assert detent_force(q, 0.024, 8.0, 0.4) == 8.0 * math.sin(angle + 0.4)
    assert detent_force(np.array([q]), 0.024, 8.0, 0.4)[0] == 8.0 * np.sin(angle + 0.4)
    assert isinstance(friction_ripple(q, 0.08, 0.1, 0.0), float)


LUGRE = LuGre(bristle_stiffness=1e7, bristle_damping=3000.0, static_ratio=1.3,
              stribeck_velocity=2e-3)


def test_lugre_stribeck_curve() -> None:
    assert LUGRE.level(11.6, 0.0) == pytest.approx(1.3 * 11.6, rel=1e-15)  # static force
    assert LUGRE.level(11.6, 2e-3) == pytest.approx(11.6 * (1.0 + 0.3 / math.e), rel=1e-15)
    assert LUGRE.level(11.6, -0.5) == pytest.approx(11.6, rel=1e-15)  # Coulomb when fast
    v = np.array([0.0, 2e-3, -0.5])
    assert np.allclose(LUGRE.level(11.6, v), [LUGRE.level(11.6, float(x)) for x in v],
                       rtol=1e-15, atol=0)


@pytest.mark.parametrize("v", [1e-3, -4e-3, 0.2])
def test_lugre_steady_state_is_the_stribeck_curve_times_sign_v(v: float) -> None:
    """Sliding far at constant v: z = g(v) sign(v)/σ0, dz/dt = 0, F = g(v) sign(v)."""
    g = LUGRE.level(11.6, v)
    z = LUGRE.advance(0.0, math.copysign(1e-3, v), g)  # 1 mm: a thousand relaxation lengths
    assert z == pytest.approx(math.copysign(g / 1e7, v), rel=1e-12)
    assert LUGRE.rate(z, v, g) == pytest.approx(0.0, abs=1e-12 * abs(v))
    assert LUGRE.force(z, LUGRE.rate(z, v, g)) == pytest.approx(coulomb_friction(g, v),
                                                                rel=1e-9)


def test_lugre_pre_sliding_and_interval_mean() -> None:
    """A small displacement from rest deflects the bristles by nearly as much (a spring of
    σ0); over an interval the mean force is σ0 (z0 + z1)/2 + σ1 (z1 - z0)/dt."""
    g = LUGRE.level(11.6, 0.0)
    z = LUGRE.advance(0.0, 1e-8, g)
    assert z == pytest.approx(g / 1e7 * (1.0 - math.exp(-1e7 * 1e-8 / g)), rel=1e-12)
    assert z == pytest.approx(1e-8, rel=0.01)
    assert LUGRE.advance(3e-7, 0.0, g) == 3e-7
    assert LUGRE.mean_force(0.0, z, 1e-4) == pytest.approx(1e7 * z / 2 + 3000.0 * z / 1e-4)
    dq = np.array([0.0, 1e-8, -1e-3])
    assert np.allclose(LUGRE.advance(0.0, dq, g), [LUGRE.advance(0.0, float(x), g) for x in dq],
                       rtol=1e-15, atol=0)


def test_the_machine_and_the_feedforward_share_each_law(tmp_path: pathlib.Path) -> None:
    """The twin's realism and the controllers' maps, given the same constants, compute the
    same forces to the last bit, and read LuGre into one type with one set of names."""
    cogging = Cogging(amplitude=(8.0, 8.0, 5.0), pitch=0.024, phase=(0.0, 1.3, 0.4))
    ripple = FrictionVariation(amplitude=0.08, wavelength=0.1, phase=(0.0, 2.1, 4.2))
    for q in (-0.31, 0.0123, 0.2):
        assert DetentMap(0.024, 5.0, 0.4).force(q) == cogging.force(2, q)
        assert FrictionMap(0.1, 0.08, 2.1).factor(q) == ripple.factor(1, q)
    (tmp_path / "maps.toml").write_text("[lugre.Y]\nstatic_ratio = 1.3\nstribeck_m_s = 0.002\n"
                                        "stiffness_N_m = 1e7\ndamping_N_s_m = 3000.0\n")
    (tmp_path / "realism.toml").write_text("[lugre]\nbristle_stiffness = 1e7\n"
                                           "bristle_damping = 3000.0\nstatic_ratio = 1.3\n"
                                           "stribeck_velocity = 2e-3\n")
    assert (load_compensation(tmp_path / "maps.toml").lugre[2]
            == load_realism(tmp_path / "realism.toml").lugre == LUGRE)


def _code(path: pathlib.Path) -> str:
    """The file's code without strings and comments (docstrings may quote a formula)."""
    kept = [token.string for token in tokenize.generate_tokens(io.StringIO(
        path.read_text()).readline) if token.type not in (tokenize.STRING, tokenize.COMMENT)]
    return " ".join(kept)


FORMULAS: dict[str, tuple[str, str | None]] = {
    "Stribeck curve exp(-(v/v_s)^2)": (r"exp \( - \( v /", "models/laws.py"),
    "bristle relaxation exp(-sigma0 |dq| / g)": (r"exp \( - \w+ \* abs \(", "models/laws.py"),
    "bristle rate v - sigma0 |v| z / g": (r"abs \( v \) \* z", "models/laws.py"),
    "detent's second harmonic sin(2 angle + phase2)": (r"sin \( 2(\.0)? \* angle",
                                                       "models/laws.py"),
    "sin(2 pi q / period + phase) of a position": (
        r"sin \( (_TWO_PI|2\.0 \* math \. pi) \* (q|middle|signals)\b", "models/laws.py"),
    "friction ripple 1 + a sin(...)": (r"1\.0 \+ [\w. \[\]]*amplitude \* (np \. |math \. |_)sin",
                                       "models/laws.py"),
    "M12 (m_1 - m_2) L_b/2": (r"m_1 - (p \. )?m_2 \) \* (p \. )?(L_b|half)", "models/laws.py"),
    "M22 (m_1 + m_2) L_b^2/4": (r"m_1 \+ (p \. )?m_2 \) \* (p \. )?(L_b|half)", "models/laws.py"),
    "Coulomb sign(v)": (r"np \. sign \( \w*velocity|np \. sign \( v\b|return - force",
                        "models/laws.py"),
    "smoothed sign tanh(v / band)": (r"tanh \(", "models/laws.py"),
    "Coulomb by copysign": (r"copysign \( (coulomb|force|c)\b", None),
    "dead band |v| < band": (r"abs \( velocity \) <", "models/laws.py"),
}


@pytest.mark.parametrize("law", sorted(FORMULAS))
def test_each_law_is_written_once(law: str) -> None:
    """A search of the package's source for each law's formula finds its one definition
    (None: the form is gone, its law is written another way once)."""
    pattern, home = FORMULAS[law]
    found = sorted(str(path.relative_to(ROOT)) for package in PACKAGES
                   for path in (ROOT / package).rglob("*.py")
                   if re.search(pattern, _code(path)))
    assert found == ([] if home is None else [home])
