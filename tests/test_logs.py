"""A twin of your own machine: the campaign's logs written, read back as a drive would
give them (decimated, renamed, in µm, offset, with rows lost), and bad logs refused."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import re

import numpy as np
import pytest
from conftest import UNTUNED_REALISM, other_machine

from gantry_twin.cli import main
from gantry_twin.identification.bench import Captured
from gantry_twin.identification.campaign import Campaign, run_campaign
from gantry_twin.identification.logs import LogError, Logs, read_column_map, read_machine
from gantry_twin.identification.owned import logged_bench, stated_machine
from gantry_twin.identification.programs import PROGRAM_COLUMNS, save_logs
from gantry_twin.identification.session import campaign_bench, identify_machine_maps
from gantry_twin.models import TABLE_I, GantryParameters, load_parameters, save_parameters
from gantry_twin.models.realism import parse_realism
from gantry_twin.twin import get_scenario

_SYMBOLS = [k for k in GantryParameters.symbols() if k not in ("L_b", "L_h")]


@pytest.fixture(scope="module")
def direct(tmp_path_factory: pytest.TempPathFactory) -> tuple[Campaign, pathlib.Path]:
    """The first pass on a gantry the campaign was never tuned for, its runs as logs."""
    runs: dict[str, Captured] = {}
    bench = campaign_bench(other_machine(), captured=runs)
    campaign = run_campaign(bench, bias=False)
    folder = tmp_path_factory.mktemp("logs")
    save_logs(runs, stated_machine(bench), folder)
    return campaign, folder




def test_under_a_realism_never_tuned_for_the_logs_give_maps_and_values_exactly(
        tmp_path: pathlib.Path) -> None:
    """The maps' runs and the first pass on a gantry and a realism none of the defaults was
    tuned for, as logs, then from them: the maps, the LuGre constants and every value to
    the last digit."""
    (tmp_path / "realism.toml").write_text(UNTUNED_REALISM)
    realism = parse_realism(str(tmp_path / "realism.toml"))
    runs: dict[str, Captured] = {}
    compensation, _ = identify_machine_maps(other_machine(), realism, 4, captured=runs)
    bench = campaign_bench(other_machine(), realism, 4, compensation, captured=runs)
    direct = run_campaign(bench, bias=False)
    save_logs(runs, stated_machine(bench), tmp_path / "logs")
    assert len(runs) == 13 and {"traverse_x", "standstill_y", "presliding_x"} <= set(runs)
    logs = Logs(tmp_path / "logs")
    logged, document = logged_bench(logs, read_machine(logs.folder), TABLE_I)
    assert document is not None and logged.compensation == compensation
    again = run_campaign(logged, bias=False)
    for key in _SYMBOLS:
        assert again.estimates[key].value == pytest.approx(direct.estimates[key].value,
                                                           rel=1e-9, abs=1e-12), key


def _from(folder: pathlib.Path, column_map: pathlib.Path | None = None) -> Campaign:
    logs = Logs(folder, None if column_map is None else read_column_map(column_map))
    bench, _ = logged_bench(logs, read_machine(folder), TABLE_I)
    return run_campaign(bench, bias=False)


def test_the_logs_give_the_direct_identification(direct: tuple[Campaign, pathlib.Path]) -> None:
    campaign, folder = direct
    again = _from(folder)
    for key in _SYMBOLS:
        assert again.estimates[key].value == pytest.approx(campaign.estimates[key].value,
                                                           rel=1e-9, abs=1e-12), key


_RENAMED = {"time_s": "t", "x1_m": "Pos1", "x2_m": "Pos2", "y_m": "PosY", "F1_N": "I1",
            "F2_N": "I2", "Fy_N": "IY", "x1_ref_m": "Ref1", "x2_ref_m": "Ref2", "y_ref_m": "RefY"}
_MICROMETRES = {"x1_m", "x2_m", "y_m", "x1_ref_m", "x2_ref_m", "y_ref_m"}


def _as_a_drive_logs(source: pathlib.Path, target: pathlib.Path) -> pathlib.Path:
    """Every third row (3.3 kHz), 1 % of them lost, the clock 12.345 s on, µm, the drive's
    names (no velocities); the map file that reads them."""
    rng = np.random.default_rng(5)
    target.mkdir()
    for path in source.glob("*.csv"):
        names = path.open().readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1)[::3]
        table = table[rng.random(len(table)) >= 0.01]
        out = {}
        for i, name in enumerate(names):
            if name in _RENAMED:
                scale = 1e6 if name in _MICROMETRES else 1.0
                out[_RENAMED[name]] = table[:, i] * scale + (12.345 if name == "time_s" else 0)
        np.savetxt(target / path.name, np.column_stack(list(out.values())), delimiter=",",
                   fmt="%.12g", header=",".join(out), comments="")
    (target / "machine.toml").write_text((source / "machine.toml").read_text())
    column_map = target.parent / "map.toml"
    column_map.write_text("".join(
        f'{key} = {{column = "{column}"{", scale = 1e-6" if key in _MICROMETRES else ""}}}\n'
        for key, column in _RENAMED.items()))
    return column_map


def test_a_drives_decimated_renamed_offset_logs_give_it_within_a_percent(
        direct: tuple[Campaign, pathlib.Path], tmp_path: pathlib.Path) -> None:
    campaign, folder = direct
    column_map = _as_a_drive_logs(folder, tmp_path / "drive")
    again = _from(tmp_path / "drive", column_map)
    for key in _SYMBOLS:
        assert again.estimates[key].value == pytest.approx(campaign.estimates[key].value,
                                                           rel=0.01), key


def _one_log(folder: pathlib.Path, edit: str) -> tuple[Logs, object]:
    reference = get_scenario("p2p-sync").reference(1e4)
    n = len(reference.time)
    columns = {"time_s": reference.time.copy(), "x1_m": reference.position[:, 0].copy(),
               "x2_m": reference.position[:, 1].copy(), "y_m": reference.position[:, 2].copy(),
               "F1_N": np.zeros(n), "F2_N": np.zeros(n), "Fy_N": np.zeros(n),
               "x1_ref_m": reference.position[:, 0].copy(),
               "x2_ref_m": reference.position[:, 1].copy(),
               "y_ref_m": reference.position[:, 2].copy()}
    if edit == "missing":
        del columns["F2_N"]
    elif edit == "nan":
        columns["x2_m"][40] = np.nan
    elif edit == "backwards":
        columns["time_s"][10] = columns["time_s"][9]
    elif edit == "slow":
        columns = {k: v[::20] for k, v in columns.items()}
    elif edit == "short":
        columns = {k: v[: n // 2] for k, v in columns.items()}
    elif edit == "millimetres":
        columns["y_m"] = columns["y_m"] * 1e3
    elif edit == "other run":
        columns["x1_ref_m"] = columns["x1_ref_m"] + 0.01
    np.savetxt(folder / "p2p.csv", np.column_stack(list(columns.values())), delimiter=",",
               fmt="%.17g", header=",".join(columns), comments="")
    return Logs(folder), reference


@pytest.mark.parametrize(("edit", "message"), [
    ("missing", "no column 'F2_N'"), ("nan", "column 'x2_m' is not a finite number in row 41"),
    ("backwards", "column 'time_s' is not increasing at row 11"),
    ("slow", "logged at 500 Hz, below 1000 Hz"), ("short", "before its program"),
    ("millimetres", "column 'y_m' reaches"), ("other run", "column 'x1_ref_m' departs"),
    ("none", "")])
def test_a_bad_log_is_named_with_its_column(tmp_path: pathlib.Path, edit: str, message: str
                                             ) -> None:
    logs, reference = _one_log(tmp_path, edit)
    if not message:
        recording = logs.recording("p2p", reference)  # type: ignore[arg-type]
        assert recording.ticks == len(reference.time)  # type: ignore[attr-defined]
        return
    with pytest.raises(LogError, match=message) as error:
        logs.recording("p2p", reference)  # type: ignore[arg-type]
    assert "p2p.csv" in str(error.value)
    with pytest.raises(LogError, match="no log of the run 'exp9'"):
        logs.recording("exp9", reference)  # type: ignore[arg-type]


def test_identify_from_bad_logs_exits_2_with_one_line(tmp_path: pathlib.Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    (tmp_path / "exp1_y_constant_velocity.csv").write_text("time_s,x1_m\n0,0\n1e-4,0\n")
    assert main(["identify", "--from-logs", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exp1_y_constant_velocity.csv: no column 'x2_m'" in err[0]
    (tmp_path / "map.toml").write_text('x9_m = {column = "a"}\n')
    assert main(["identify", "--from-logs", str(tmp_path), "--map",
                 str(tmp_path / "map.toml")]) == 2
    assert "'x9_m' is not a log column" in capsys.readouterr().err
    assert main(["identify", "--map", str(tmp_path / "map.toml")]) == 2
    assert main(["identify", "--from-logs", str(tmp_path), "--realism", "paper"]) == 2


def test_exported_programs_stay_within_the_stated_limits(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "programs"
    assert main(["identify", "--export-program", str(out)]) == 0
    readme = (out / "README.txt").read_text()
    files = sorted(out.glob("*.csv"))
    names = {path.stem for path in files}
    assert {"traverse_x", "traverse_y", "standstill_x", "presliding_y",
            "exp1_y_constant_velocity", "exp7_yaw_constant_acceleration"} <= names
    assert len(files) == 13 and all(f"{name}.csv" in readme for name in names)
    for path in files:
        header = path.open().readline().strip().split(",")
        assert tuple(header[:len(PROGRAM_COLUMNS)]) == PROGRAM_COLUMNS
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        assert np.all(np.diff(table[:, 0]) > 0) and table[1, 0] == pytest.approx(1e-4)
        assert np.max(np.abs(table[:, 1:4])) <= 0.19 + 1e-12, path.name
        assert np.max(np.abs(table[:, 4:7])) <= 2.0 + 1e-9, path.name
        assert np.max(np.abs(table[:, 7:10])) <= 20.0 + 1e-9, path.name
        assert np.max(np.abs(table[:, 1] - table[:, 2])) <= 0.08 * 0.725, path.name
        if "F1_excitation_N" in header:
            assert np.max(np.abs(table[:, 10:])) <= 2.0 + 1e-9
    peaks = [float(v) for v in re.findall(r"F[12y] ([0-9.e+-]+) N", readme)]
    assert len(peaks) == 3 * 13 and max(peaks) < 800.0  # within the drives' ratings
    assert "force: F1, F2 within +-1500 N, Fy within +-800 N" in readme


def test_validate_from_logs_shows_a_wrong_payload(direct: tuple[Campaign, pathlib.Path],
                                                  tmp_path: pathlib.Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The identified twin (the first pass's: the method's bias left in) replays the logged
    forces to some µm; with its payload 20 % heavier, the experiments that move or
    accelerate it are centimetres off."""
    from gantry_twin.identification.replay import replay_errors

    campaign, folder = direct
    save_parameters(campaign.identified, tmp_path / "twin.toml")
    out = tmp_path / "replay.json"
    assert main(["validate", "--from-logs", str(folder), "--params", str(tmp_path / "twin.toml"),
                 "--json", str(out)]) == 0
    assert "2: Y constant acceleration" in capsys.readouterr().out
    right = json.loads(out.read_text())
    assert len(right) == 7
    assert all(row["fault"] is None and row["rms_um"] < 20.0 for row in right.values())
    excited = ("2: Y constant acceleration", "1: Y constant velocity",
               "4: X1, X2 constant acceleration")
    heavy = dataclasses.replace(campaign.identified, m_h=1.2 * campaign.identified.m_h)
    wrong = replay_errors(heavy, Logs(folder), read_machine(folder), excited)
    assert set(wrong) == set(excited)
    for name in excited:
        assert wrong[name]["rms_um"] > 100.0 * max(right[name]["rms_um"], 0.01), name


def test_a_fit_that_explains_little_of_its_target_is_reported_poor() -> None:
    """A regressor the target does not follow (a log of noise, say) is flagged, with one
    line naming the experiment and the fit; a fit that explains its target is not."""
    from gantry_twin.identification.fit import least_squares
    from gantry_twin.identification.owned import _fit_row, poor_fits

    rng = np.random.default_rng(2)
    v = rng.uniform(-1.0, 1.0, 500)
    good = least_squares({"c_g": v}, 14.5 * v + rng.normal(0.0, 0.1, v.size))
    noise = least_squares({"c_g": v}, rng.normal(0.0, 1.0, v.size))
    result = {"experiments": {"1: Y constant velocity": {"fits": {
        "Fy": _fit_row(noise), "Fy again": _fit_row(good)}}}}
    lines = poor_fits(result)
    assert len(lines) == 1 and lines[0].startswith("1: Y constant velocity: the fit of Fy ")


def test_identify_from_logs_prints_and_writes_what_the_logs_give(
        direct: tuple[Campaign, pathlib.Path], tmp_path: pathlib.Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """The command line's --from-logs: the table without true values, the fits' residuals,
    the JSON and the parameter file (the campaign's first pass, for the suite's time)."""
    import functools

    from gantry_twin.identification import owned_commands

    campaign, folder = direct
    monkeypatch.setattr(owned_commands, "run_campaign",
                        functools.partial(run_campaign, bias=False))
    out, saved = tmp_path / "logged.json", tmp_path / "logged.toml"
    assert main(["identify", "--from-logs", str(folder), "--json", str(out),
                 "--save-params", str(saved)]) == 0
    text = capsys.readouterr().out
    assert "residual RMS" in text and "true" not in text.split("fits")[0]
    payload = json.loads(out.read_text())
    assert set(payload) == {"parameters", "measured", "experiments", "wall_time_s"}
    assert payload["parameters"]["m_h"]["identified"] == campaign.estimates["m_h"].value
    fits = payload["experiments"]["2: Y constant acceleration"]["fits"]
    assert fits and not any(entry["poor"] for entry in fits.values())
    assert load_parameters(saved).m_h == campaign.estimates["m_h"].value
