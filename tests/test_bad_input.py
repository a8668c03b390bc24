"""Bad parameter, realism and scenario files and CLI options: exit 2, one line, no traceback."""

from __future__ import annotations

import json
import math
import pathlib
import tempfile
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gantry_twin.cli import main
from gantry_twin.models import TABLE_I, load_parameters
from gantry_twin.models.realism import PAPER_REALISM_TOML, load_realism, parse_realism
from gantry_twin.twin.scenarios import load_scenario

P2P = {"name": "mine", "kind": "point_to_point", "start": [-0.1, 0.0], "end": [0.1, 0.05],
       "v_max": 1.0, "a_max": 10.0, "jerk_time": 0.01, "settle_window": 1e-6, "dwell": 0.1}
BALLBAR = {"name": "circle", "kind": "ballbar", "center": [0.0, 0.0], "radius": 0.05,
           "v_max": 0.5, "a_max": 10.0, "settle_window": 1e-6, "dwell": 0.1}


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(value)


def _toml(values: dict[str, Any]) -> str:
    lines = [f"{key} = {_toml_value(value)}" for key, value in values.items()
             if not isinstance(value, dict)]
    for key, table in values.items():
        if isinstance(table, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _one_line(capsys: pytest.CaptureFixture[str], code: int, *needles: str) -> None:
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    for needle in needles:
        assert needle in lines[0], lines[0]


def _paper() -> dict[str, Any]:
    return parse_realism("paper").as_dict()


@pytest.mark.parametrize(
    ("change", "needles"),
    [
        (lambda r: r["base"].pop("modal_mass"), ["[base]", "missing key 'modal_mass'"]),
        (lambda r: r["base"].update(mass=3.0), ["[base]", "unknown key 'mass'"]),
        (lambda r: r.update(gravity={"g": 9.81}), ["unknown section 'gravity'"]),
        (lambda r: r["encoder"].update(noise=-1e-9), ["'noise'", ">= 0"]),
        (lambda r: r["drive"].update(bandwidth_hz=0.0), ["'bandwidth_hz'", "> 0"]),
        (lambda r: r["drive"].update(delay_ticks=1.5), ["'delay_ticks'"]),
        (lambda r: r["friction"].update(amplitude=1.0), ["'amplitude'", "< 1"]),
        (lambda r: r["cogging"].update(amplitude=[1.0, 2.0]), ["'amplitude'", "[X1, X2, Y]"]),
        (lambda r: r["base"].update(frequency_hz=math.nan), ["'frequency_hz'", "finite"]),
        (lambda r: r["saturation"].update(peak_force="1500"), ["'peak_force'"]),
    ],
)
def test_bad_realism_files(change: Any, needles: list[str], tmp_path: pathlib.Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    values = _paper()
    change(values)
    path = tmp_path / "realism.toml"
    path.write_text(_toml(values))
    _one_line(capsys, main(["run", "p2p-sync", "--realism", str(path)]), str(path), *needles)


def test_the_realism_writer_round_trips(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "paper.toml"
    path.write_text(_toml(_paper()))
    assert load_realism(path) == load_realism(PAPER_REALISM_TOML)


@pytest.mark.parametrize("option", ["--realism", "--params", "--model-params"])
def test_unreadable_files(option: str, tmp_path: pathlib.Path,
                          capsys: pytest.CaptureFixture[str]) -> None:
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00 = 1")
    _one_line(capsys, main(["run", "p2p-sync", option, str(binary)]), str(binary), "UTF-8")
    _one_line(capsys, main(["run", "p2p-sync", option, str(tmp_path)]), "is a directory")
    invalid = tmp_path / "invalid.toml"
    invalid.write_text("m_b = = 3\n")
    _one_line(capsys, main(["run", "p2p-sync", option, str(invalid)]), "invalid TOML")


@pytest.mark.parametrize(
    ("change", "needles"),
    [
        ({"v_max": 2.5}, ["'v_max' = 2.5", "override_limits"]),
        ({"a_max": 25.0}, ["'a_max' = 25.0", "override_limits"]),
        ({"override_limits": "yes"}, ["'override_limits'"]),
        ({"end": [0.1, 0.3]}, ["'end'", "stroke"]),
        ({"dwell": -1.0}, ["'dwell'", ">= 0"]),
        ({"jerk_time": math.inf}, ["'jerk_time'", "finite"]),
        ({"kind": "spiral"}, ["'kind'"]),
        ({"name": 3}, ["'name'"]),
        ({"description": 3}, ["'description'"]),
        ({"speed": 1.0}, ["unknown key 'speed'"]),
    ],
)
def test_bad_scenario_files(change: dict[str, Any], needles: list[str], tmp_path: pathlib.Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text(_toml({**P2P, **change}))
    _one_line(capsys, main(["run", str(path)]), str(path), *needles)


def test_limits_above_the_machines_need_the_override(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "fast.toml"
    path.write_text(_toml({**P2P, "v_max": 2.5, "a_max": 25.0, "override_limits": True}))
    assert load_scenario(path).v_max == 2.5


def test_circles_that_do_not_fit(tmp_path: pathlib.Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "circle.toml"
    path.write_text(_toml({**BALLBAR, "center": [0.15, 0.0], "radius": 0.1}))
    _one_line(capsys, main(["run", str(path)]), str(path), "'center'", "stroke")


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--realism", "sunshine"], ["--realism 'sunshine'"]),
        (["--realism", "base,sunshine"], ["--realism"]),
        (["--seed", "-3"], ["--seed"]),
        (["--seed", "x"], ["--seed"]),
        (["--inject", "meteor"], ["--inject", "unknown injection 'meteor'"]),
        (["--inject", "nan-force@soon"], ["--inject", "'soon'"]),
        (["--inject", "nan-force@-1"], ["--inject", "'time'"]),
        (["--following-error", "0"], ["--following-error"]),
        (["--saturation-time", "nan"], ["--saturation-time"]),
    ],
)
def test_bad_options(args: list[str], needles: list[str],
                     capsys: pytest.CaptureFixture[str]) -> None:
    _one_line(capsys, main(["run", "p2p-sync", *args]), *needles)


def test_identify_refuses_a_bad_realism(capsys: pytest.CaptureFixture[str]) -> None:
    _one_line(capsys, main(["identify", "--realism", "/no/such/realism.toml"]), "cannot read")


# Property: whatever a broken file holds, loading it returns or raises one ValueError
# line naming the file; never another exception.

_SCALARS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                     st.booleans(), st.text(max_size=5),
                     st.lists(st.floats(-1.0, 1.0), max_size=4))


def _mutated(data: st.DataObject, valid: dict[str, Any]) -> dict[str, Any]:
    """``valid`` with one key dropped, set to any value, or added (maybe in a table)."""
    values = json.loads(json.dumps(valid))
    table = values
    nested = [key for key, value in values.items() if isinstance(value, dict)]
    if nested and data.draw(st.booleans()):
        table = values[data.draw(st.sampled_from(nested))]
    key = data.draw(st.sampled_from(sorted(table)))
    action = data.draw(st.sampled_from(["drop", "set", "add"]))
    if action == "drop":
        del table[key]
    elif action == "set":
        table[key] = data.draw(_SCALARS)
    else:
        table[data.draw(st.text("abcxyz_", min_size=1, max_size=6))] = data.draw(_SCALARS)
    return values


_LOADERS = {"params": (load_parameters, TABLE_I.as_dict()),
            "realism": (load_realism, None), "scenario": (load_scenario, P2P)}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(sorted(_LOADERS)), data=st.data(),
       raw=st.one_of(st.none(), st.binary(max_size=40)))
def test_broken_files_never_raise_a_traceback(kind: str, data: st.DataObject,
                                              raw: bytes | None) -> None:
    loader, valid = _LOADERS[kind]
    valid = _paper() if valid is None else valid
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / f"{kind}.toml"
        if raw is not None:
            path.write_bytes(raw)
        else:
            path.write_text(_toml(_mutated(data, valid)))
        try:
            loader(path)
        except ValueError as error:
            message = str(error)
            assert "\n" not in message and str(path) in message
