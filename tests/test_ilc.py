"""Iterative learning control: the design against closed forms, and learning on the twin."""

from __future__ import annotations

import itertools
import json
import math
import pathlib
import tomllib

import numpy as np
import pytest
from conftest import UNTUNED_REALISM

from gantry_twin.cli import main
from gantry_twin.controllers.feedforward import FeedforwardFileError, load_feedforward
from gantry_twin.controllers.ilc import (
    DEFAULT_Q_CUTOFF_HZ,
    DEFAULT_Q_ORDER,
    channel_errors,
    design_ilc,
    motor_feedforward,
)
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import Realism
from gantry_twin.twin.learning import learn, trial_seed
from gantry_twin.twin.learning_study import learning_case, markdown, summarise
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.study import StudyFileError, load_study

RATE = 10_000.0
LINES = np.arange(2.0, 502.0, 2.0)

MOVE = """
name = "ilc-move"
kind = "point_to_point"
description = "a move no controller was tuned for"
start = [-0.1, -0.05]
end = [0.12, 0.08]
v_max = 1.2
a_max = 12.0
jerk_time = 0.01
settle_window = 1e-6
dwell = 0.05
"""



def _untuned_realism() -> Realism:
    return Realism.from_mapping(tomllib.loads(UNTUNED_REALISM))


def _mass_spring(mass: float, damping: float, stiffness: float) -> np.ndarray:
    s = 2j * np.pi * LINES
    return 1.0 / (mass * s * s + damping * s + stiffness)


def _frf(x: np.ndarray, yaw: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A diagonal T_yd in the FRF's channels (X, yaw, Y) with perfect coherence."""
    t_yd = np.zeros((len(LINES), 3, 3), dtype=complex)
    t_yd[:, 0, 0], t_yd[:, 1, 1], t_yd[:, 2, 2] = x, yaw, y
    return t_yd, np.ones((len(LINES), 3))


def _q(frequency: np.ndarray) -> np.ndarray:
    """|Q| of a Butterworth run forwards and backwards: 1 / (1 + (f/fc)^2n)."""
    return 1.0 / (1.0 + (frequency / DEFAULT_Q_CUTOFF_HZ) ** (2 * DEFAULT_Q_ORDER))


def test_convergence_figure_of_a_known_siso_plant_is_the_closed_form() -> None:
    # L inverts P S exactly on the lines: Q (1 - L P S) = Q (1 - gain), largest at 2 Hz.
    plant = _mass_spring(10.0, 200.0, 4e5)
    t_yd, coherence = _frf(plant, plant, plant)
    for gain in (0.3, 0.5, 1.2):
        design = design_ilc("per-axis", TABLE_I, LINES, t_yd, coherence, 0.0, RATE, gain=gain)
        closed = abs(1.0 - gain) * _q(LINES).max()
        assert design.convergence["Y"] == pytest.approx(closed, abs=0.02)


def test_coupled_channels_report_the_mimo_figure_and_a_too_large_gain_fails() -> None:
    # Per motor, L = gain / P S_11 with P S_11 = p (1 + r) while the modes of the
    # motors' 2 x 2 P S are 2 p and 2 p r: 1 - L P S has eigenvalues 1 - 2 gain/(1 + r)
    # and 1 - 2 gain r/(1 + r) (a symmetric matrix: they are its singular values).
    p, r = _mass_spring(30.0, 300.0, 6e5), 3.0
    t_yd, coherence = _frf(p, 4.0 * r * p / TABLE_I.L_b**2, p)
    for gain, convergent in ((0.5, True), (1.8, False)):
        design = design_ilc("per-axis", TABLE_I, LINES, t_yd, coherence, 0.0, RATE, gain=gain)
        worst = max(abs(1.0 - 2.0 * gain / (1 + r)), abs(1.0 - 2.0 * gain * r / (1 + r)))
        assert design.convergence["X1"] == pytest.approx(abs(1.0 - gain), abs=0.02)
        assert design.convergence["mimo"] == pytest.approx(worst, abs=0.02)
        assert design.convergent is convergent
        assert bool(design.warnings) is not convergent
    assert "mimo" in design.warnings[0] and ">= 1" in design.warnings[0]


def test_incoherent_lines_are_left_out_of_the_band() -> None:
    plant = _mass_spring(10.0, 200.0, 4e5)
    t_yd, coherence = _frf(plant, plant, plant)
    coherence[LINES < 10.0, 2] = 0.3
    coherence[LINES > 300.0, 2] = 0.5
    design = design_ilc("per-axis", TABLE_I, LINES, t_yd, coherence, 0.0, RATE)
    assert design.band_hz[2] == (10.0, 300.0)
    assert design.band_hz[0] == (2.0, 500.0)


def test_channel_maps_of_each_structure() -> None:
    n = 4
    y = np.linspace(-0.2, 0.2, n)
    errors = np.column_stack([np.full(n, 3e-6), np.full(n, 1e-6), np.full(n, 2e-6)])
    sync = channel_errors("cross-coupled", TABLE_I, errors, y)
    assert np.allclose(sync[:, 0], 2e-6)
    forces = motor_feedforward("cross-coupled", TABLE_I, np.full((n, 1), 4.0), y)
    assert np.allclose(forces, [[2.0, -2.0, 0.0]] * n)  # opposite signs, no common force
    modal = channel_errors("modal", TABLE_I, errors, y)
    assert np.allclose(modal[:, 1], 2e-6 / TABLE_I.L_b)  # eta2 is the yaw
    assert np.allclose(modal[:, 2], 2e-6)
    assert not np.allclose(modal[0, 0], modal[-1, 0])  # eta1 moves with phi12(Y)
    # A modal force on eta1 alone pushes the centre of mass: F1 + F2 = F_eta1.
    push = motor_feedforward("modal", TABLE_I, np.tile([10.0, 0.0, 0.0], (n, 1)), y)
    assert np.allclose(push[:, 0] + push[:, 1], 10.0)


def test_every_trial_draws_new_noise_from_the_machines_seed() -> None:
    seeds = [trial_seed(7, k) for k in range(12)]
    assert seeds[0] == 7 and len(set(seeds)) == 12
    assert seeds == [trial_seed(7, k) for k in range(12)]
    assert trial_seed(None, 3) is None
    assert all(0 <= s < 2**63 for s in seeds)


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Per-axis ILC on independent: a realism and a move it was never tuned for."""
    folder = tmp_path_factory.mktemp("ilc")
    (folder / "move.toml").write_text(MOVE)
    (folder / "realism.toml").write_text(UNTUNED_REALISM)
    out = folder / "learn.json"
    code = main(["learn", str(folder / "move.toml"), "--controller", "independent",
                 "--ilc", "per-axis", "--trials", "10", "--realism",
                 str(folder / "realism.toml"), "--seed", "7", "--json", str(out),
                 "--save", str(folder / "ff.npz")])
    assert code == 0
    return {"folder": folder, "document": json.loads(out.read_text())}


def test_per_axis_learning_removes_what_repeats(learned: dict[str, object]) -> None:
    document = learned["document"]
    assert isinstance(document, dict)
    trials = document["trials"]
    assert [t["trial"] for t in trials] == list(range(11))
    assert set(document["convergence"]) == {"X1", "X2", "Y", "mimo"}
    assert all(value < 1.0 for value in document["convergence"].values())
    first, last = trials[0]["metrics"], trials[-1]["metrics"]
    for key in ("peak_tracking_error_m", "peak_sync_error_m"):
        assert last[key] <= 0.10 * first[key], key
    norms = [t["error_2norm_m"] for t in trials]
    # From trial 3 on, each against the one before it.
    assert all(after <= 1.05 * before for before, after in itertools.pairwise(norms[2:]))
    assert len({t["noise_seed"] for t in trials}) == len(trials)



@pytest.mark.parametrize(("controller", "structure"), [("independent", "per-axis"),
                                                       ("decoupled", "modal")])
def test_the_ballbar_learns_under_a_realism_never_tuned_for(controller: str, structure: str
                                                            ) -> None:
    """Fig. 7's circles, every phenomenon on at values nothing was tuned for: after 10
    trials the maximum radius error is at most a quarter of trial 0's (it grew back to 60 %
    with Q at 300 Hz: the breakaway from rest, which the measured loop does not show)."""
    session = learn(get_scenario("ballbar"), controller, structure, 10,
                    realism=_untuned_realism(), seed=7)
    radius = [t.run.metrics["max_radius_error_m"] for t in session.trials]
    assert len(radius) == 11 and radius[0] > 5e-6, radius
    assert radius[-1] <= 0.25 * radius[0], radius


def test_saved_feedforward_replays_the_last_trial(learned: dict[str, object]) -> None:
    folder, document = learned["folder"], learned["document"]
    assert isinstance(document, dict)
    last = document["trials"][-1]
    out = folder / "replay.json"  # type: ignore[operator]
    code = main(["run", str(folder / "move.toml"), "--controller", "independent",  # type: ignore[operator]
                 "--feedforward", str(folder / "ff.npz"), "--realism",  # type: ignore[operator]
                 str(folder / "realism.toml"), "--seed", str(last["noise_seed"]),  # type: ignore[operator]
                 "--json", str(out)])
    assert code == 0
    replayed = json.loads(out.read_text())["metrics"]
    for key, value in last["metrics"].items():
        if isinstance(value, float) and math.isfinite(value) and value:
            assert replayed[key] == pytest.approx(value, rel=0.01), key
    header = load_feedforward(folder / "ff.npz").header  # type: ignore[operator]
    assert header["scenario"]["name"] == "ilc-move"
    assert header["learning"]["structure"] == "per-axis"


def test_replay_refuses_another_scenario_or_duration(learned: dict[str, object],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    folder = learned["folder"]
    saved = str(folder / "ff.npz")  # type: ignore[operator]
    longer = folder / "longer.toml"  # type: ignore[operator]
    longer.write_text(MOVE.replace("dwell = 0.05", "dwell = 0.08"))
    for argv in (["run", "p2p-sync", "--feedforward", saved],
                 ["run", str(longer), "--feedforward", saved],
                 ["run", str(folder / "move.toml"), "--feedforward", saved,  # type: ignore[operator]
                  "--control-rate", "5000"],
                 ["compare", "p2p-sync", "--no-frf", "--feedforward", saved]):
        capsys.readouterr()
        assert main(argv) == 2
        error = capsys.readouterr().err.strip()
        assert error.count("\n") == 0 and "--feedforward" in error, error


def test_a_file_that_is_not_a_feedforward_is_one_line(tmp_path: object) -> None:
    bad = tmp_path / "bad.npz"  # type: ignore[operator]
    bad.write_text("not a zip")
    with pytest.raises(FeedforwardFileError, match="not a feedforward file"):
        load_feedforward(bad)


@pytest.mark.parametrize(("extra", "needle"), [
    (["--gain", "2"], "--gain"),
    (["--save", "ff.toml"], "--save"),
    (["--save", "same.json", "--json", "same.json"], "the same file"),
    (["--inject", "x1-drive-loss@0.1"], "--inject"),
    (["--ilc", "diagonal"], "--ilc"),
])
def test_learn_refuses_bad_options_in_one_line(extra: list[str], needle: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["learn", "p2p-sync", "--ilc", "per-axis", *extra]
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert needle in error and error.count("\n") == 0, error


def test_a_learning_study_case_is_one_row_its_summary_a_table(tmp_path: pathlib.Path) -> None:
    """``learn = true``: a case's sessions under their prefixes, summarised per pairing."""
    row = learning_case(TABLE_I, Realism(), None, scenarios=("p2p-sync",),
                        controllers=("independent",), structures=("cross-coupled",), trials=1)
    prefix = "p2p-sync.independent.cross-coupled."
    assert row[prefix + "status"] == "ok" and row[prefix + "trials"] == 1
    assert row[prefix + "last.peak_sync_error_m"] < row[prefix + "trial0.peak_sync_error_m"]
    worse = {**row, prefix + "last.peak_tracking_error_m": 2 * row[
        prefix + "trial0.peak_tracking_error_m"]}
    summary = summarise([row, worse])
    pair = summary["p2p-sync"]["pairs"]["independent.cross-coupled"]
    assert pair["n"] == 2 and pair["trial0"] == row[prefix + "trial0.peak_tracking_error_m"]
    assert "| independent.cross-coupled | 2 |" in markdown(summary)
    study = tmp_path / "learn.toml"
    study.write_text('name = "l"\nlearn = true\nseeds = [1, 2]\nrealism = "paper"\n')
    assert len(load_study(study).cases) == 2
    study.write_text('name = "l"\nlearn = true\nscenarios = ["p2p-sync"]\n')
    with pytest.raises(StudyFileError, match="'scenarios' has no place"):
        load_study(study)
