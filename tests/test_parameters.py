"""Parameter set: Table I defaults, TOML round trip, validation naming the key."""

from __future__ import annotations

import math
import pathlib

import pytest

from gantry_twin.models import (
    TABLE_I,
    TABLE_I_TOML,
    GantryParameters,
    ParameterFileError,
    load_parameters,
    save_parameters,
)

PAPER_TABLE_I = {
    "m_b": 22.8, "m_h": 10.1, "m_1": 10.2, "m_2": 10.7, "J_b": 1.0, "J_h": 0.05,
    "c_g1": 14.5, "c_g2": 20.3, "c_y": 10.0, "c_b1": 9.0, "c_b2": 9.0, "c_c1": 16.8,
    "c_c2": 18.35, "c_cy": 11.6, "k_b1": 1987.5, "k_b2": 1987.5, "L_b": 0.725,
    "L_h": 0.25, "d": 0.1,
}


def _write(path: pathlib.Path, values: dict[str, object]) -> pathlib.Path:
    lines = [f"{key} = {value}" for key, value in values.items()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_defaults_are_table_i() -> None:
    assert TABLE_I.as_dict() == PAPER_TABLE_I
    assert list(GantryParameters.symbols()) == list(PAPER_TABLE_I)


def test_shipped_table_i_file_is_table_i() -> None:
    assert load_parameters(TABLE_I_TOML) == TABLE_I


def test_toml_round_trip_is_exact(tmp_path: pathlib.Path) -> None:
    odd = TABLE_I.replace(m_b=1 / 3, d=-2e-7, c_c1=0.0)
    save_parameters(odd, tmp_path / "p.toml")
    assert load_parameters(tmp_path / "p.toml") == odd


def test_parameter_set_is_immutable() -> None:
    with pytest.raises(AttributeError):
        TABLE_I.m_b = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("m_b", 0.0, "'m_b' must be > 0, got 0.0"),
        ("m_h", -1.0, "'m_h' must be > 0"),
        ("J_b", 0.0, "'J_b' must be > 0"),
        ("L_b", -0.5, "'L_b' must be > 0"),
        ("k_b2", 0.0, "'k_b2' must be > 0"),
        ("c_g1", -0.1, "'c_g1' must be >= 0, got -0.1"),
        ("c_cy", -1.0, "'c_cy' must be >= 0"),
        ("d", math.nan, "'d' must be finite"),
        ("m_1", math.inf, "'m_1' must be finite"),
        ("m_2", "heavy", "'m_2' must be a number, got 'heavy'"),
        ("c_b1", True, "'c_b1' must be a number, got True"),
    ],
)
def test_invalid_value_names_key_and_value(key: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        TABLE_I.replace(**{key: value})  # type: ignore[arg-type]


def test_zero_and_negative_d_are_valid() -> None:
    assert TABLE_I.replace(d=0.0).d == 0.0
    assert TABLE_I.replace(d=-0.1).d == -0.1


def test_integers_are_accepted_as_floats() -> None:
    assert TABLE_I.replace(m_b=23).m_b == 23.0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda v: v.pop("k_b1"), "missing parameter 'k_b1'"),
        (lambda v: v.update(m_z=1.0), "unknown parameter 'm_z'"),
        (lambda v: v.update(m_b='"22.8"'), "'m_b' must be a number, got '22.8'"),
        (lambda v: v.update(c_g2="nan"), "'c_g2' must be finite"),
        (lambda v: v.update(m_h="-inf"), "'m_h' must be finite"),
        (lambda v: v.update(J_h=-0.05), "'J_h' must be > 0"),
    ],
)
def test_invalid_file_names_file_and_key(tmp_path: pathlib.Path, edit, message: str) -> None:
    values: dict[str, object] = dict(PAPER_TABLE_I)
    edit(values)
    path = _write(tmp_path / "bad.toml", values)
    with pytest.raises(ParameterFileError) as raised:
        load_parameters(path)
    assert str(path) in str(raised.value)
    assert message in str(raised.value)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d / "missing.toml", "cannot read"),
        (lambda d: d, "is a directory"),
        (lambda d: (d / "x.toml", (d / "x.toml").write_bytes(b"m_b = \xff\xfe")) [0],
         "not UTF-8"),
        (lambda d: (d / "y.toml", (d / "y.toml").write_text("m_b = = 1")) [0], "invalid TOML"),
    ],
)
def test_unreadable_files_give_one_clear_error(tmp_path: pathlib.Path, make, message: str) -> None:
    path = make(tmp_path)
    with pytest.raises(ParameterFileError, match=message) as raised:
        load_parameters(path)
    assert "\n" not in str(raised.value)
