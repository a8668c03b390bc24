"""Shared fixtures: Table I and a second, different, physically plausible machine."""

from __future__ import annotations

import pytest

from gantry_twin.models import TABLE_I, GantryParameters


def other_machine() -> GantryParameters:
    """A plausible gantry unlike Table I in every value, with unequal flexures and d < 0."""
    m_b, m_h, L_b, L_h = 15.0, 6.0, 0.9, 0.2
    return GantryParameters(
        m_b=m_b, m_h=m_h, m_1=8.0, m_2=12.5, J_b=m_b * L_b**2 / 12, J_h=m_h * L_h**2 / 12,
        c_g1=25.0, c_g2=9.0, c_y=6.5, c_b1=4.0, c_b2=12.0, c_c1=9.5, c_c2=22.0, c_cy=7.0,
        k_b1=3000.0, k_b2=1400.0, L_b=L_b, L_h=L_h, d=-0.06,
    )


@pytest.fixture(params=["table1", "other"])
def params(request: pytest.FixtureRequest) -> GantryParameters:
    return TABLE_I if request.param == "table1" else other_machine()
