"""Detent and friction maps: identified from traverses, fed forward, read from files."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import pytest

from gantry_twin.cli import main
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
from gantry_twin.identification.maps import identify_maps, significance_lines
from gantry_twin.identification.presliding import identify_friction_dynamics
from gantry_twin.identification.spectral import LEVEL
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import (
    PAPER_REALISM_TOML,
    BaseMode,
    Cogging,
    FrictionVariation,
    LuGre,
    Realism,
    load_realism,
)
from gantry_twin.twin import GantryTwin
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

# A machine the defaults were never tuned for: another pitch, amplitudes, phases, ripple and
# base mode, with every other phenomenon of the paper set (LuGre, encoder, drive, saturation).
OTHER = load_realism(PAPER_REALISM_TOML).replace(
    base=BaseMode(frequency_hz=31.0, modal_mass=300.0, damping_ratio=0.02),
    cogging=Cogging(amplitude=(5.0, 11.0, 3.0), pitch=0.0315, phase=(2.0, -0.7, 1.1)),
    friction=FrictionVariation(amplitude=0.12, wavelength=0.07, phase=(0.5, 3.0, -2.0)))


# The same detent and ripple alone: what the campaign recovers within 3 % (under the whole
# set it is within 1.2 % with the base at 31 Hz, d +3.9 % with it at 37.7 Hz: noise).
OTHER_DETENT = Realism(cogging=OTHER.cogging, friction=OTHER.friction)


@pytest.fixture(scope="module")
def maps() -> object:
    twin = GantryTwin(TABLE_I, realism=OTHER, seed=3)
    return identify_maps(Bench(twin, TABLE_I.L_b, TABLE_I.L_h, drive=OTHER.drive))


@pytest.fixture(scope="module")
def dynamics(maps: object) -> object:
    twin = GantryTwin(TABLE_I, realism=OTHER, seed=3)
    bench = Bench(twin, TABLE_I.L_b, TABLE_I.L_h, drive=OTHER.drive,
                  compensation=maps.compensation)  # type: ignore[attr-defined]
    return identify_friction_dynamics(bench, maps.friction_mean_N)  # type: ignore[attr-defined]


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
        assert mean == pytest.approx(coulomb[i] + viscous[i] * 0.04, rel=0.03)


def test_maps_are_kept_with_their_significance(maps: object) -> None:
    tests = maps.significance  # type: ignore[attr-defined]
    for kind in ("cogging", "friction"):
        assert set(tests[kind]) == {"X1", "X2", "Y"}
        for test in tests[kind].values():
            assert test["kept"] and test["p_value"] < LEVEL
    document = maps.as_json()  # type: ignore[attr-defined]
    assert document["significance"] == tests
    assert "X1 detent: kept" in significance_lines(document)


def test_noise_alone_gives_no_detent_and_no_ripple_map() -> None:
    """Encoder noise only (no detent, no ripple): every axis's strongest spectral peak is
    not significant, so the compensation has no detent and no friction map."""
    twin = GantryTwin(TABLE_I, realism=Realism(encoder=OTHER.encoder), seed=5)
    fits = identify_maps(Bench(twin, TABLE_I.L_b, TABLE_I.L_h))
    assert fits.compensation.cogging == (None, None, None)
    assert fits.compensation.friction == (None, None, None)
    for kind in ("cogging", "friction"):
        for test in fits.significance[kind].values():
            assert not test["kept"] and test["p_value"] >= LEVEL
    assert fits.friction_mean_N[0] == pytest.approx(TABLE_I.c_c1 + TABLE_I.c_g1 * 0.04,
                                                   rel=0.03)


def test_friction_dynamics_are_found(dynamics: object) -> None:
    """The LuGre constants of every axis: break-away ratio and Stribeck velocity from slow moves
    and reversals, bristle stiffness and damping at standstill (the base mode and the
    cross-arm's coupling leave X's up to 25 % high, its damping up to 50 %)."""
    truth = OTHER.lugre
    for model in dynamics:  # type: ignore[attr-defined]
        assert model.static_ratio == pytest.approx(truth.static_ratio, rel=0.1)
        assert model.stribeck_velocity == pytest.approx(truth.stribeck_velocity, rel=0.5)  # loosest
        assert model.bristle_stiffness == pytest.approx(truth.bristle_stiffness, rel=0.25)
        assert model.bristle_damping == pytest.approx(truth.bristle_damping, rel=0.6)


def test_compensation_file_round_trip_and_errors(maps: object, dynamics: object,
                                                 tmp_path: pathlib.Path) -> None:
    path = tmp_path / "maps.toml"
    whole = dataclasses.replace(maps.compensation, lugre=dynamics,  # type: ignore[attr-defined]
                                lead_s=2.6e-4)
    save_compensation(whole, path, "a test")
    assert load_compensation(path) == whole
    text = path.read_text()
    assert text.count("#") > 30  # a comment and a unit on every key
    for bad, needle in (("[cogging.X3]\npitch_m = 0.02\namplitude_N = 1.0\nphase_rad = 0.0\n",
                         "X3"),
                        ("[cogging.X1]\npitch_m = -0.02\namplitude_N = 1.0\nphase_rad = 0.0\n",
                         "pitch_m"),
                        ("[friction.Y]\nwavelength_m = 0.1\namplitude = 1.5\nphase_rad = 0.0\n",
                         "amplitude"),
                        ("[friction.Y]\nwavelength_m = 0.1\nphase_rad = 0.0\n", "amplitude"),
                        ("[lugre.Y]\nstatic_ratio = 0.5\nstribeck_m_s = 0.002\n"
                         "stiffness_N_m = 1e7\ndamping_N_s_m = 0.0\n", "static_ratio"),
                        ("[drive]\nlag_s = 0.001\n", "lead_s"),
                        ("[drive]\nlead_s = -0.001\n", "lead_s"),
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


class _Ramp:
    """A controller whose feedforward ramps by 10 N per tick on every axis."""

    name, loops, design = "ramp", (), "test"

    def __init__(self) -> None:
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def feedforward(self, ref: object) -> tuple[float, float, float]:
        return (10.0 * self.k, 10.0 * self.k, 10.0 * self.k)

    def update(self, ref: object, meas: object) -> tuple[float, float, float]:
        self.k += 1
        return self.feedforward(ref)


def test_lead_advances_the_controllers_feedforward() -> None:
    wrapped = Compensated(_Ramp(), Compensation(lead_s=2.5e-4), TABLE_I, 1e-4)  # type: ignore[arg-type]
    ref = (0.0,) * 9
    meas = (0.0,) * 6
    wrapped.update(ref, meas)
    first, second = wrapped.update(ref, meas), wrapped.update(ref, meas)
    # 10 N per tick is 1e5 N/s: led by 250 us, 25 N more than the ramp's own value.
    assert second[0] - 30.0 == pytest.approx(25.0)
    assert first[2] - 20.0 == pytest.approx(25.0)


def test_lugre_feedforward_builds_up_over_the_bristles_and_fades_when_sliding() -> None:
    """From rest the friction feedforward rises over the pre-sliding micrometres (not at
    once, as c_c sign(v) does); slow, it holds the break-away level; fast, it is c_c."""
    model = LuGre(static_ratio=1.3, stribeck_velocity=2e-3, bristle_stiffness=1e7,
                  bristle_damping=0.0)
    maps = Compensation(lugre=(None, None, model))
    limits = (1500.0, 1500.0, 800.0)
    inner = make_controller("independent-pid", TABLE_I, 1e-4, limits)
    wrapped = Compensated(make_controller("independent-pid", TABLE_I, 1e-4, limits), maps,
                          TABLE_I, 1e-4)

    def extra(v: float) -> float:
        ref = (0.0, 0.0, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0)
        meas = (0.0, 0.0, 0.0, 0.0, 0.0, v)
        return wrapped.update(ref, meas)[2] - inner.update(ref, meas)[2]

    c_c = TABLE_I.c_cy
    assert extra(1e-4) == pytest.approx(-c_c, rel=0.01)  # 10 nm moved: bristles unloaded
    for _ in range(5000):  # 0.5 s at 0.1 mm/s: 50 um, far beyond pre-sliding
        slow = extra(1e-4)
    assert slow == pytest.approx(0.3 * c_c, rel=0.01)  # break-away level, 1.3 c_c in all
    for _ in range(100):
        fast = extra(0.5)
    assert abs(fast) < 1e-6 * c_c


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


def _assert_within_3_percent(bench: Bench) -> None:
    """Every Table I parameter within 3 % of the campaign on ``bench`` (J_h within its
    eq. (21) allowance plus 3 %)."""
    from gantry_twin.identification import comparison, run_campaign

    rows = comparison(run_campaign(bench, bias=False), TABLE_I)["parameters"]
    for key, row in rows.items():
        if row["true"] == 0.0:
            continue
        bound = abs(row.get("eq21_error", 0.0)) + 0.03 if key == "J_h" else 0.03
        assert abs(row["rel_error"]) < bound, (key, row["rel_error"])


def test_identification_with_the_maps_recovers_table_i() -> None:
    """On detent and friction never tuned for, the campaign with the maps in its
    estimators recovers every Table I parameter within 3 % (J_h within eq. 21's allowance)."""
    twin = GantryTwin(TABLE_I, realism=OTHER_DETENT, seed=3)
    found = identify_maps(Bench(twin, TABLE_I.L_b, TABLE_I.L_h)).compensation
    bench = Bench(twin, TABLE_I.L_b, TABLE_I.L_h, compensation=found)
    _assert_within_3_percent(bench)


def test_identification_under_every_phenomenon_recovers_table_i(maps: object) -> None:
    """The same on the whole machine never tuned for (LuGre, encoder, drive, base at 31 Hz)."""
    twin = GantryTwin(TABLE_I, realism=OTHER, seed=3)
    bench = Bench(twin, TABLE_I.L_b, TABLE_I.L_h, interval=20, drive=OTHER.drive,
                  compensation=maps.compensation)  # type: ignore[attr-defined]
    _assert_within_3_percent(bench)
