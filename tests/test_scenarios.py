"""Scenarios: built-ins, TOML files in place of a name, one-line errors."""

from __future__ import annotations

import json
import pathlib

import pytest

from gantry_twin.cli import main
from gantry_twin.twin.scenarios import SCENARIOS, Ballbar, PointToPoint, load_scenario

P2P = """name = "my-move"
kind = "point_to_point"
start = [-0.1, 0.2]
end = [0.1, 0.15]
v_max = 1.0
a_max = 10.0
jerk_time = 0.01
settle_window = 1e-6
dwell = 0.05
"""

BALLBAR = """name = "small-circle"
kind = "ballbar"
center = [0.05, 0.0]
radius = 0.05
v_max = 0.5
a_max = 20.0
laps = 2
settle_window = 1e-6
dwell = 0.05
"""


def _file(tmp_path: pathlib.Path, text: str, name: str = "scenario.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _edit(text: str, key: str, line: str | None) -> str:
    lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
    return "\n".join(lines + ([line] if line else [])) + "\n"


def test_built_in_scenarios_are_the_papers() -> None:
    assert list(SCENARIOS) == ["p2p-sync", "p2p-diagonal", "ballbar"]
    sync, diagonal, circle = SCENARIOS.values()
    assert (sync.start, sync.end, sync.jerk_time) == ((-0.2, 0.2), (0.2, 0.2), 0.0265)
    assert (diagonal.start, diagonal.end, diagonal.jerk_time) == ((-0.2, -0.2), (0.2, 0.2), 0.0)
    assert (circle.radius, circle.v_max, circle.laps) == (0.1, 1.3, 3)


def test_scenario_files_load(tmp_path: pathlib.Path) -> None:
    move = load_scenario(_file(tmp_path, P2P))
    assert isinstance(move, PointToPoint) and move.end == (0.1, 0.15)
    circle = load_scenario(_file(tmp_path, BALLBAR, "b.toml"))
    assert isinstance(circle, Ballbar) and circle.laps == 2


@pytest.mark.parametrize("text", [P2P, BALLBAR], ids=["point_to_point", "ballbar"])
def test_a_scenario_file_works_in_place_of_a_name(tmp_path: pathlib.Path, text: str) -> None:
    path = _file(tmp_path, text)
    assert main(["run", path, "--json", str(tmp_path / "run.json")]) == 0
    assert json.loads((tmp_path / "run.json").read_text())["scenario"] in ("my-move",
                                                                            "small-circle")
    assert main(["compare", path, "--json", str(tmp_path / "cmp.json")]) == 0
    assert set(json.loads((tmp_path / "cmp.json").read_text())["controllers"]) == {
        "independent", "decoupled"}


@pytest.mark.parametrize(
    ("base", "key", "line", "needles"),
    [
        (P2P, "kind", 'kind = "spiral"', ["'kind'", "spiral"]),
        (P2P, "extra", "extra = 1", ["unknown key 'extra'"]),
        (P2P, "dwell", None, ["missing key 'dwell'"]),
        (P2P, "v_max", "v_max = 0.0", ["'v_max' must be > 0"]),
        (P2P, "a_max", "a_max = -5.0", ["'a_max' must be > 0"]),
        (P2P, "jerk_time", "jerk_time = -0.1", ["'jerk_time' must be >= 0"]),
        (P2P, "settle_window", 'settle_window = "tight"', ["'settle_window' must be a number"]),
        (P2P, "end", "end = [0.3, 0.0]", ["'end'", "0.3", "stroke"]),
        (P2P, "start", "start = [0.1]", ["'start' must be [X, Y]"]),
        (P2P, "name", "name = 3", ["'name' must be a non-empty string"]),
        (BALLBAR, "center", "center = [0.2, 0.0]", ["'center'", "radius", "stroke"]),
        (BALLBAR, "laps", "laps = 2.5", ["'laps' must be a whole number"]),
        (BALLBAR, "jerk_time", "jerk_time = 0.01", ["unknown key 'jerk_time'"]),
        (BALLBAR, "a_max", "a_max = 1.0", ["more than 'a_max'"]),
    ],
)
def test_invalid_scenario_files_exit_2_naming_the_key(
        tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], base: str, key: str,
        line: str | None, needles: list[str]) -> None:
    path = _file(tmp_path, _edit(base, key, line))
    for command in ("run", "compare"):
        assert main([command, path]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        for needle in (path, *needles):
            assert needle in err


@pytest.mark.parametrize(("content", "needle"), [
    (b"name = = 1", "invalid TOML"), (b"\xff\xfe", "not UTF-8")])
def test_unreadable_scenario_files_exit_2(tmp_path: pathlib.Path,
                                          capsys: pytest.CaptureFixture[str], content: bytes,
                                          needle: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert main(["run", str(path)]) == 2
    assert needle in capsys.readouterr().err


def test_missing_scenario_file_and_directory_exit_2(tmp_path: pathlib.Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(tmp_path / "none.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["run", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
