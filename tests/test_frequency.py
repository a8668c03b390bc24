"""The frequency domain: FRFs measured on the twin, loops, margins, matched tuning."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
from conftest import other_machine

from gantry_twin.cli import main
from gantry_twin.controllers import CONTROLLERS, make_controller
from gantry_twin.controllers.matching import crossovers
from gantry_twin.models import TABLE_I, mass_matrix, yaw_natural_frequency
from gantry_twin.models.linear import damping_matrix, plant
from gantry_twin.models.realism import parse_realism
from gantry_twin.twin.frf import Excitation, FrfData, multisine
from gantry_twin.twin.loops import FIT_DOUBTFUL, disk_margin, loop_margins, rigid_fit
from gantry_twin.twin.session import measure_loops

DT = 1e-4


@pytest.fixture(scope="module")
def measured() -> dict[str, object]:
    """Every built-in measured on the exact Table I twin at Y = 0."""
    return {name: measure_loops(name) for name in CONTROLLERS}


def _crossover(result: object, channel: str) -> float:
    return result.analysis.loops[channel].crossover_hz  # type: ignore[attr-defined]


def test_multisine_has_unit_rms_and_only_its_lines() -> None:
    lines = Excitation().lines()
    period = multisine(lines, 10_000)
    assert np.sqrt(np.mean(period**2)) == pytest.approx(1.0)
    spectrum = np.abs(np.fft.rfft(period))
    excited = np.zeros(len(spectrum), dtype=bool)
    excited[lines] = True
    assert spectrum[~excited].max() < 1e-9 * spectrum[excited].min()
    assert np.max(np.abs(period)) < 2.0  # Schroeder phases: crest factor under 2


def _synthetic(params: object, y: float) -> FrfData:
    """FrfData of the linear X-Θ model (payload held) in open loop: T_ud = I."""
    frequency = np.arange(1.0, 501.0)
    response = plant(params, y, y_locked=True)  # type: ignore[arg-type]
    held = control.sample_system(response, DT, method="zoh")
    p2 = np.moveaxis(held.frequency_response(2 * np.pi * frequency).complex, -1, 0)
    t_yd = np.zeros((len(frequency), 3, 3), dtype=complex)
    t_yd[:, :2, :2] = p2
    t_yd[:, 2, 2] = 1.0
    t_ud = np.broadcast_to(np.eye(3, dtype=complex), t_yd.shape).copy()
    return FrfData(frequency, t_ud, t_yd, np.ones((len(frequency), 2, 3)), y, {})


@pytest.mark.parametrize("y", [0.0, 0.2])
def test_rigid_fit_recovers_the_mass_damping_and_stiffness_matrices(y: float) -> None:
    m, c, k = rigid_fit(_synthetic(TABLE_I, y), DT)
    keep = np.ix_([0, 1], [0, 1])
    np.testing.assert_allclose(m, mass_matrix(TABLE_I, y)[keep], rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(c, damping_matrix(TABLE_I)[keep], rtol=1e-2, atol=0.05)
    assert k[1, 1] == pytest.approx(TABLE_I.k_b1 + TABLE_I.k_b2, rel=1e-3)


def test_margins_of_a_known_loop() -> None:
    """L = wc²(1 + s/wz)/(s² (1 + s/wp)) with wz wp = wc²: PM = asin((wp-wz)/(wp+wz))."""
    wc, ratio = 2 * np.pi * 40.0, 5.0
    wz, wp = wc / math.sqrt(ratio), wc * math.sqrt(ratio)
    frequency = np.arange(1.0, 501.0)
    s = 2j * np.pi * frequency
    loop = wc**2 / math.sqrt(ratio) * (1 + s / wz) / (s**2 * (1 + s / wp))
    sensitivity = 1.0 / (1.0 + loop)
    t_ud = np.zeros((len(frequency), 3, 3), dtype=complex)
    for j in range(3):
        t_ud[:, j, j] = sensitivity
    data = FrfData(frequency, t_ud, t_ud.copy(), np.ones((len(frequency), 2, 3)), 0.0, {})
    margins = loop_margins(data, "X")
    assert margins.crossover_hz == pytest.approx(40.0, rel=2e-3)
    expected = math.degrees(math.asin((wp - wz) / (wp + wz)))
    assert margins.phase_margin_deg == pytest.approx(expected, abs=0.2)
    assert margins.gain_margin_db is None  # the phase never reaches -180 deg above crossover
    assert margins.sensitivity_peak_db == pytest.approx(
        20 * np.log10(np.abs(sensitivity).max()))


def test_disk_margin_matches_python_control() -> None:
    """SISO and 2x2 loops with known models: the measured-data disk margin equals
    control.disk_margins on the model."""
    omega = 2 * np.pi * np.arange(1.0, 501.0)
    s = control.tf("s")
    siso = 2.0e4 * (1 + s / 100) / (s**2 * (1 + s / 2000))
    mimo = control.ss(control.tf([[[2.0e4, 2.0e6], [500.0]], [[300.0], [1.0e4, 1.0e6]]],
                                 [[[1.0, 0.0, 0.0], [1.0, 50.0]], [[1.0, 80.0], [1.0, 0.0, 0.0]]]))
    for loop in (siso, mimo):
        n = loop.ninputs
        response = np.atleast_3d(loop.frequency_response(omega).complex)
        if n == 1:
            response = response.reshape(1, 1, -1)
        sens = np.linalg.inv(np.eye(n)[None] + np.moveaxis(response, -1, 0))
        ours = disk_margin(sens, omega / (2 * np.pi))
        alpha, gain, phase = control.disk_margins(loop, omega)
        assert ours.alpha == pytest.approx(alpha, rel=1e-6)
        assert ours.gain_db == pytest.approx(gain, rel=1e-6)
        assert ours.phase_deg == pytest.approx(phase, rel=1e-6)


def test_predicted_crossover_of_the_bandwidth_rule() -> None:
    """A PID from the rule on the mass a loop sees crosses over at the specification."""
    controller = make_controller("decoupled-unmatched", TABLE_I, DT, (math.inf,) * 3)
    x, _, y = crossovers(controller, TABLE_I, DT)
    assert x == pytest.approx(40.0, rel=0.02)
    assert y == pytest.approx(40.0, rel=0.02)


@pytest.mark.parametrize(("machine", "y"), [("table1", 0.0), ("table1", 0.2), ("other", 0.1)])
def test_measured_yaw_mode_is_the_analytic_one(machine: str, y: float) -> None:
    params = TABLE_I if machine == "table1" else other_machine()
    result = measure_loops("independent", params=params, y=y)
    yaw = result.analysis.modes[0]
    analytic = yaw_natural_frequency(params, y) / (2 * math.pi)
    assert yaw.name == "yaw"
    assert yaw.measured_hz == pytest.approx(analytic, rel=0.02)
    assert yaw.damping_ratio == pytest.approx(yaw.analytic_damping_ratio, rel=0.05)
    assert result.analysis.coherence_min > 0.99
    assert result.analysis.checks["x_speed_min_over_bias"] > 0.2  # X never reversed
    assert yaw.fit_residual < 0.1 * FIT_DOUBTFUL


def test_base_mode_appears_in_the_measured_plant() -> None:
    realism = parse_realism("base")
    result = measure_loops("independent", realism=realism, seed=1)
    found = {m.name: m for m in result.analysis.modes}
    assert "base" in found
    assert found["base"].measured_hz == pytest.approx(realism.base.frequency_hz, rel=0.03)
    exact = measure_loops("independent")
    assert [m.name for m in exact.analysis.modes] == ["yaw"]


def test_detent_forces_make_the_yaw_fit_doubtful() -> None:
    """Detent forces along the stroke disturb the lowest lines: the fit says so."""
    result = measure_loops("independent", realism=parse_realism("cogging"), seed=1)
    assert result.analysis.modes[0].fit_residual > FIT_DOUBTFUL


def test_baseline_meets_the_specification(measured: dict[str, object]) -> None:
    baseline = measured["independent"]
    assert _crossover(baseline, "X") == pytest.approx(40.0, rel=0.1)
    assert _crossover(baseline, "Y") == pytest.approx(40.0, rel=0.1)
    # Per-axis loops put the yaw 1.35-1.7 times faster than the common mode.
    assert 1.35 < _crossover(baseline, "yaw") / _crossover(baseline, "X") < 1.8


def test_every_built_in_is_matched_to_the_baseline(measured: dict[str, object]) -> None:
    baseline = measured["independent"]
    for name, result in measured.items():
        channels = ("X", "yaw", "Y")
        if name == "decoupled-unmatched":
            channels = ("X", "Y")
        for channel in channels:
            assert _crossover(result, channel) == pytest.approx(
                _crossover(baseline, channel), rel=0.1), (name, channel)
        for channel, margins in result.analysis.loops.items():  # type: ignore[attr-defined]
            assert margins.phase_margin_deg >= 35.0, (name, channel)
    unmatched = _crossover(measured["decoupled-unmatched"], "yaw")
    assert unmatched < 0.7 * _crossover(baseline, "yaw")


def test_classic_master_slave_cannot_be_matched() -> None:
    """Its slave's one loop serves X and yaw: yaw over X above 2.7 for any pair of loops."""
    from gantry_twin.controllers import Bandwidth, MasterSlave

    for x, yaw in ((40.0, 20.0), (60.0, 60.0), (40.0, 10.0)):
        classic = MasterSlave(TABLE_I, DT, (math.inf,) * 3, Bandwidth(channels=(x, yaw, 40.0)),
                              share_correction=False)
        cx, cyaw, _ = crossovers(classic, TABLE_I, DT)
        assert cyaw / cx > 2.7


def test_design_crossovers_predict_the_measured_ones(measured: dict[str, object]) -> None:
    for name, result in measured.items():
        analysis = result.analysis  # type: ignore[attr-defined]
        for channel, margins in analysis.loops.items():
            assert margins.crossover_hz == pytest.approx(
                analysis.design_crossover_hz[channel], rel=0.05), (name, channel)


def test_frf_cli_json_and_bad_input(tmp_path: object, capsys: pytest.CaptureFixture[str]
                                    ) -> None:
    out = tmp_path / "frf.json"  # type: ignore[operator]
    png = tmp_path / "frf.png"  # type: ignore[operator]
    assert main(["frf", "--json", str(out), "--png", str(png)]) == 0
    document = json.loads(out.read_text())
    assert document["controller"] == "independent"
    assert set(document["loops"]) == {"X", "yaw", "Y"}
    assert {"crossover_hz", "design_crossover_hz", "phase_margin_deg", "gain_margin_db",
            "sensitivity_peak_db"} <= set(document["loops"]["X"])
    assert {"alpha", "gain_db", "phase_deg"} <= set(document["disk_margin"])
    assert document["modes"][0]["name"] == "yaw"
    assert png.stat().st_size > 10_000
    capsys.readouterr()
    assert main(["frf", "--y", "0.5"]) == 2
    assert "--y" in capsys.readouterr().err
