"""Detent and friction maps: identified from traverses, fed forward, read from files."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import pytest

from gantry_twin.controllers import make_controller
from gantry_twin.controllers.compensation import (
    Compensated,
    Compensation,
    CompensationFileError,
    DetentMap,
    FrictionMap,
    load_compensation,
    save_compensation,
)
from gantry_twin.identification.experiments import Bench
from gantry_twin.identification.maps import identify_maps
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import Cogging, FrictionVariation, Realism
from gantry_twin.twin import GantryTwin
from gantry_twin.twin.app.cli import main
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

# A machine the defaults were never tuned for: another pitch, amplitudes, phases, ripple.
OTHER = Realism(cogging=Cogging(amplitude=(5.0, 11.0, 3.0), pitch=0.0315, phase=(2.0, -0.7, 1.1)),
                friction=FrictionVariation(amplitude=0.12, wavelength=0.07,
                                           phase=(0.5, 3.0, -2.0)))


@pytest.fixture(scope="module")
def maps() -> object:
    twin = GantryTwin(TABLE_I, realism=OTHER, seed=3)
    return identify_maps(Bench(twin, TABLE_I.L_b, TABLE_I.L_h))


def _angle(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def test_detent_pitch_amplitude_and_phase_are_found(maps: object) -> None:
    found = maps.compensation.cogging  # type: ignore[attr-defined]
    for i, detent in enumerate(found):
        assert detent.pitch_m == pytest.approx(OTHER.cogging.pitch, rel=0.02)
        assert detent.amplitude_N == pytest.approx(OTHER.cogging.amplitude[i], rel=0.1)
        assert _angle(detent.phase_rad, OTHER.cogging.phase[i]) < 0.1
        assert detent.amplitude2_N < 0.05 * detent.amplitude_N  # there is no second harmonic


def test_friction_ripple_is_found(maps: object) -> None:
    for i, ripple in enumerate(maps.compensation.friction):  # type: ignore[attr-defined]
        assert ripple.wavelength_m == pytest.approx(OTHER.friction.wavelength, rel=0.02)
        assert ripple.amplitude == pytest.approx(OTHER.friction.amplitude, rel=0.1)
        assert _angle(ripple.phase_rad, OTHER.friction.phase[i]) < 0.1
    coulomb = (TABLE_I.c_c1, TABLE_I.c_c2, TABLE_I.c_cy)
    viscous = (TABLE_I.c_g1, TABLE_I.c_g2, TABLE_I.c_y)
    for i, mean in enumerate(maps.friction_mean_N):  # type: ignore[attr-defined]
        assert mean == pytest.approx(coulomb[i] + viscous[i] * 0.04, rel=0.02)


def test_compensation_file_round_trip_and_errors(maps: object, tmp_path: pathlib.Path) -> None:
    path = tmp_path / "maps.toml"
    save_compensation(maps.compensation, path, "a test")  # type: ignore[attr-defined]
    assert load_compensation(path) == maps.compensation  # type: ignore[attr-defined]
    text = path.read_text()
    assert text.count("#") > 10  # a comment and a unit on every key
    for bad, needle in (("[cogging.X3]\npitch_m = 0.02\namplitude_N = 1.0\nphase_rad = 0.0\n",
                         "X3"),
                        ("[cogging.X1]\npitch_m = -0.02\namplitude_N = 1.0\nphase_rad = 0.0\n",
                         "pitch_m"),
                        ("[friction.Y]\nwavelength_m = 0.1\namplitude = 1.5\nphase_rad = 0.0\n",
                         "amplitude"),
                        ("[friction.Y]\nwavelength_m = 0.1\nphase_rad = 0.0\n", "amplitude"),
                        ("[detent]\n", "detent")):
        wrong = tmp_path / "wrong.toml"
        wrong.write_text(bad)
        with pytest.raises(CompensationFileError, match=needle):
            load_compensation(wrong)


def test_compensated_adds_the_negated_detent_and_the_friction_ripple() -> None:
    detent = DetentMap(pitch_m=0.02, amplitude_N=4.0, phase_rad=0.3)
    ripple = FrictionMap(wavelength_m=0.1, amplitude=0.1, phase_rad=0.0)
    maps = Compensation(cogging=(detent, None, None), friction=(None, None, ripple))
    inner = make_controller("independent-pid", TABLE_I, 1e-4, (1500.0, 1500.0, 800.0))
    wrapped = Compensated(make_controller("independent-pid", TABLE_I, 1e-4,
                                          (1500.0, 1500.0, 800.0)), maps, TABLE_I)
    ref = (0.0, 0.0, 0.025, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0)
    meas = (0.007, 0.0, 0.025, 0.0, 0.0, 0.3)
    plain, extra = inner.update(ref, meas), wrapped.update(ref, meas)
    assert extra[0] - plain[0] == pytest.approx(-detent.force(0.007))
    assert extra[1] == pytest.approx(plain[1])
    friction = TABLE_I.c_cy + TABLE_I.c_y * 0.3
    assert extra[2] - plain[2] == pytest.approx((ripple.factor(0.025) - 1.0) * friction)


def test_identified_maps_remove_most_of_the_detent_error(maps: object) -> None:
    """Fig. 5 under the maps' machine: the identified feedforward takes the detent out."""
    scenario = get_scenario("p2p-sync")
    errors = []
    for compensation in (None, maps.compensation):  # type: ignore[attr-defined]
        run = run_scenario(scenario, "decoupled", realism=OTHER, seed=3,
                           compensation=compensation)
        errors.append(run.metrics["peak_sync_error_m"])
    assert errors[1] < 0.2 * errors[0]


def test_cli_compensation_option(maps: object, tmp_path: pathlib.Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "maps.toml"
    save_compensation(maps.compensation, path)  # type: ignore[attr-defined]
    assert main(["run", "p2p-sync", "--realism", "cogging", "--seed", "1",
                 "--compensation", str(path)]) == 0
    assert "detent and friction maps fed forward" in " ".join(capsys.readouterr().out.split())
    assert main(["run", "p2p-sync", "--compensation", str(tmp_path / "missing.toml")]) == 2
    assert main(["paper", "--compensation", str(path)]) == 2
    assert "needs --realism" in capsys.readouterr().err


def test_dataclass_validation() -> None:
    with pytest.raises(ValueError, match="pitch_m"):
        DetentMap(pitch_m=0.0, amplitude_N=1.0, phase_rad=0.0)
    with pytest.raises(ValueError, match="amplitude"):
        FrictionMap(wavelength_m=0.1, amplitude=-1.0, phase_rad=0.0)
    assert dataclasses.asdict(DetentMap(0.02, 1.0, 0.0))["amplitude2_N"] == 0.0


def test_identification_with_the_maps_recovers_table_i(maps: object) -> None:
    """On detent and friction never tuned for, the campaign with the maps in its
    estimators recovers every Table I parameter within 3 % (J_h within eq. 21's allowance)."""
    from gantry_twin.identification import comparison, run_campaign

    twin = GantryTwin(TABLE_I, realism=OTHER, seed=3)
    bench = Bench(twin, TABLE_I.L_b, TABLE_I.L_h,
                  compensation=maps.compensation)  # type: ignore[attr-defined]
    rows = comparison(run_campaign(bench), TABLE_I)["parameters"]
    for key, row in rows.items():
        if row["true"] == 0.0:
            continue
        bound = row.get("eq21_allowance", 0.0) + 0.03 if key == "J_h" else 0.03
        assert abs(row["rel_error"]) < bound, (key, row["rel_error"])
