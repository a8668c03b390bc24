"""The controller kit, every registered controller, and a user's own controller."""

from __future__ import annotations

import json
import math
import pathlib
import textwrap

import numpy as np
import pytest

import gantry_twin as gt
from gantry_twin.cli import main
from gantry_twin.controllers import CONTROLLERS, Ref
from gantry_twin.models import TABLE_I, ModalModel, mass_matrix
from gantry_twin.models.realism import parse_realism

SCENARIOS = ("p2p-sync", "p2p-diagonal", "ballbar")
PAPER = parse_realism("paper")


@pytest.mark.parametrize("y", [-0.2, 0.0, 0.13])
def test_the_modal_model_is_the_mass_matrix_eliminated(y: float) -> None:
    """φ12 = -M12/M11 and J = M22 - M12²/M11, from eq. (12)'s matrix (numpy, independently)."""
    m = mass_matrix(TABLE_I, y)
    modal = ModalModel.of(TABLE_I)
    assert modal.phi12(y) == pytest.approx(-m[0, 1] / m[0, 0], rel=1e-12)
    assert modal.inertia(y) == pytest.approx(m[1, 1] - m[0, 1] ** 2 / m[0, 0], rel=1e-12)


def test_the_coordinate_maps_are_inverse_and_conserve_power() -> None:
    x, theta = gt.common_yaw(0.013, -0.004, 1.0 / TABLE_I.L_b)
    assert (x, theta) == pytest.approx((0.0045, 0.017 / TABLE_I.L_b))
    f1, f2 = gt.motor_forces(30.0, 4.0, 1.0 / TABLE_I.L_b)
    # F1 v1 + F2 v2 = F_X Ẋ + F_Θ Θ̇ for any motion: the maps are each other's transpose.
    v1, v2 = 0.3, -0.2
    vx, omega = gt.common_yaw(v1, v2, 1.0 / TABLE_I.L_b)
    assert f1 * v1 + f2 * v2 == pytest.approx(30.0 * vx + 4.0 * omega, rel=1e-12)


def test_ref_and_meas_index_like_the_old_sequences() -> None:
    ref = Ref(1, 2, 3, 4, 5, 6, 7, 8, 9)
    assert ref[2] == ref.y == 3 and list(ref[6:]) == [7, 8, 9] and len(ref) == 9


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_registered_controller_runs_every_scenario(name: str) -> None:
    """The contract: exact and under full realism, no fault, named loops and a design rule."""
    for scenario in SCENARIOS:
        for realism in (gt.EXACT, PAPER):
            result = gt.run_scenario(gt.get_scenario(scenario), name, realism=realism, seed=3)
            assert result.recording.fault is None, (scenario, realism.active)
            assert result.controller.name == name
            assert result.metrics["peak_tracking_error_m"] < 1e-3
    controller = gt.make_controller(name, TABLE_I, 1e-4, (1500.0, 1500.0, 800.0))
    assert controller.loops and controller.design
    out = controller.update(Ref(*[0.0] * 9), gt.Meas(*[0.0] * 6))
    assert len(out) == 3 and all(isinstance(f, float) for f in out)


def test_cross_coupling_and_the_model_feedforward_earn_their_gains() -> None:
    comparison = gt.compare(gt.get_scenario("p2p-sync"),
                            ["independent", "cross-coupled", "independent-modelff"])
    cut = comparison.reductions
    assert cut["cross-coupled"]["peak_sync_error_m"] >= 0.30  # measured 51 %
    assert cut["independent-modelff"]["peak_tracking_error_m"] >= 0.50  # measured 100 %


_USER = """
class Zero:
    name = "zero"

    def __init__(self, params, dt, force_limits, bandwidth):
        self.calls = 0

    def reset(self):
        pass

    def update(self, ref, meas):
        return 0.0, 0.0, 0.0


class Broken(Zero):
    def update(self, ref, meas):
        return (1.0, float("nan"), 0.0) if ref.x1 > -0.15 else (0.0, 0.0, 0.0)


class Short(Zero):
    def update(self, ref, meas):
        return 1.0, 2.0
"""


@pytest.fixture
def user_file(tmp_path: pathlib.Path) -> pathlib.Path:
    path = tmp_path / "mine.py"
    path.write_text(textwrap.dedent(_USER))
    return path


def test_a_zero_force_controller_leaves_the_stage_where_it_is(user_file: pathlib.Path,
                                                              tmp_path: pathlib.Path) -> None:
    out = tmp_path / "run.json"
    assert main(["run", "p2p-sync", "--controller", f"{user_file}:Zero", "--no-supervision",
                 "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())["metrics"]
    # Static friction holds the carriages at -0.2 m while the set-point goes to +0.2 m.
    assert metrics["peak_tracking_error_m"] == pytest.approx(0.4, abs=1e-9)
    run = gt.run_scenario(gt.get_scenario("p2p-sync"), f"{user_file}:Zero", limits=None)
    assert run.metrics["peak_tracking_error_m"] == pytest.approx(0.4, abs=1e-9)


def test_a_user_controller_runs_in_an_n_way_comparison(user_file: pathlib.Path,
                                                       tmp_path: pathlib.Path) -> None:
    out = tmp_path / "compare.json"
    spec = f"{user_file}:Zero"
    assert main(["compare", "p2p-sync", "--controllers", f"decoupled,{spec},independent",
                 "--baseline", "independent", "--no-supervision", "--json", str(out)]) == 0
    payload = json.loads(out.read_text())
    assert list(payload["controllers"]) == ["independent", "decoupled", spec]
    assert payload["baseline"] == "independent"
    assert set(payload["reduction"]) == {"decoupled", spec}
    assert payload["reduction"][spec]["peak_tracking_error_m"] < -100.0  # far worse


@pytest.mark.parametrize(("spec", "message"), [
    ("{dir}/missing.py:Zero", "no file"),
    ("{file}:Nope", "has no callable 'Nope'"),
    ("{dir}/bad.py:Zero", "importing"),
    ("no_such_module_x:Zero", "importing no_such_module_x failed"),
])
def test_a_controller_that_cannot_load_exits_2(user_file: pathlib.Path, spec: str, message: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    (user_file.parent / "bad.py").write_text("def broken(:\n")
    spec = spec.format(dir=user_file.parent, file=user_file)
    assert main(["run", "p2p-sync", "--controller", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


@pytest.mark.parametrize("name", ["Broken", "Short"])
def test_bad_output_is_a_named_fault(user_file: pathlib.Path, tmp_path: pathlib.Path, name: str,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.json"
    assert main(["run", "p2p-sync", "--controller", f"{user_file}:{name}", "--no-supervision",
                 "--json", str(out)]) == 3
    payload = json.loads(out.read_text())
    assert payload["fault"]["name"] == "bad_controller_output"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad_controller_output" in err


def test_the_registry_is_every_command_s_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["gains"]) == 0
    printed = capsys.readouterr().out
    for name in CONTROLLERS:
        assert f"{name}:" in printed
    assert "Koren" in printed and "X1's encoder" in printed
    with pytest.raises(ValueError, match="taken"):
        gt.register("decoupled", CONTROLLERS["decoupled"][0], "again")


def test_feedforward_and_loops_are_the_kit_s() -> None:
    """independent-modelff is independent's loops with decoupled's feedforward, exactly."""
    dt, limits = 1e-4, (math.inf,) * 3
    modelff = gt.make_controller("independent-modelff", TABLE_I, dt, limits)
    independent = gt.make_controller("independent", TABLE_I, dt, limits)
    assert modelff.loops == independent.loops
    ref = Ref(0.01, 0.0, 0.1, 0.5, 0.4, -0.3, 12.0, 10.0, -8.0)
    expected = gt.ModelFeedforward(TABLE_I, dt).forces(ref)
    np.testing.assert_allclose(modelff.update(ref, gt.Meas(*ref[:6])), expected, rtol=1e-12)
