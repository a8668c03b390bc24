"""Each un-modelled phenomenon against its law, its effect, and the determinism of noise."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

import mujoco
import numpy as np
import pytest

from gantry_twin.controllers import IndependentAxis, make_controller
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import (
    EXACT,
    PHENOMENA,
    BaseMode,
    Cogging,
    Drive,
    Encoder,
    FrictionVariation,
    Realism,
    Saturation,
    parse_realism,
)
from gantry_twin.twin import GantryTwin, simulate
from gantry_twin.twin.plant import AxisForces
from gantry_twin.twin.scenarios import SCENARIOS
from gantry_twin.twin.session import run_scenario

PAPER = parse_realism("paper")


def _residual(realism: Realism, jerk_time: float) -> tuple[float, float]:
    """Peak base displacement and X1 encoder error after the p2p-sync move ends, m."""
    scenario = dataclasses.replace(SCENARIOS["p2p-sync"], jerk_time=jerk_time)
    result = run_scenario(scenario, "independent", realism=realism)
    recording = result.recording
    moving = np.any(np.abs(recording.reference.velocity) > 1e-9, axis=1)
    after = np.arange(recording.ticks) > np.flatnonzero(moving)[-1]
    return (float(np.abs(recording.base[after]).max()),
            float(np.abs(recording.tracking_error[after, 0]).max()))


def test_the_paper_preset_holds_every_phenomenon() -> None:
    assert PAPER.active == PHENOMENA
    assert PAPER.base.frequency_hz == 37.7
    assert parse_realism("base,encoder").active == ("base", "encoder")
    assert parse_realism("exact") == EXACT and not EXACT.active


def test_base_mode_rings_at_the_papers_frequency() -> None:
    """Free vibration of the base under frictionless carriages: f = sqrt(k / m) = 37.7 Hz."""
    frictionless = TABLE_I.replace(c_g1=0.0, c_g2=0.0, c_y=0.0, c_c1=0.0, c_c2=0.0, c_cy=0.0)
    twin = GantryTwin(frictionless, realism=Realism(base=BaseMode(damping_ratio=0.0)))
    model, data = twin.model, twin.data
    twin.reset()
    twin.physics.named.data.qpos["base_x"] = 1e-4
    samples, adr = [], int(model.joint("base_x").qposadr[0])
    for _ in range(2000):  # 0.2 s
        mujoco.mj_step(model, data)
        samples.append(float(data.qpos[adr]))
    x = np.array(samples)
    crossings = np.flatnonzero(np.diff(np.sign(x)) != 0)
    period = 2 * np.mean(np.diff(crossings)) * model.opt.timestep
    assert 1.0 / period == pytest.approx(37.7, rel=5e-3)
    dof = int(model.joint("base_x").dofadr[0])
    assert GantryTwin(realism=Realism(base=BaseMode())).model.dof_damping[dof] == pytest.approx(
        2 * 0.02 * 300.0 * 2 * math.pi * 37.7)


def test_jerk_time_cancels_the_base_vibration() -> None:
    """Section 2.4: a jerk time of 1 / 37.7 Hz cancels the base's residual vibration."""
    realism = Realism(base=BaseMode())
    base_0, error_0 = _residual(realism, 0.0)
    base_j, error_j = _residual(realism, 0.0265)
    assert base_0 > 20e-6  # tens of micrometres of residual vibration without jerk time
    assert base_j <= 0.5 * base_0
    assert error_j <= 0.5 * error_0


def test_the_encoders_read_relative_to_the_moving_base() -> None:
    twin = GantryTwin(realism=Realism(base=BaseMode()))
    twin.reset(0.01, 0.01, 0.0)
    physics = twin.physics
    physics.named.data.qpos["base_x"] = 0.003
    mujoco.mj_forward(twin.model, twin.data)
    assert physics.named.data.sensordata["x1_pos"][0] == pytest.approx(0.01, abs=1e-12)
    assert physics.named.data.xpos["carriage1", "x"] == pytest.approx(0.013, abs=1e-12)


@pytest.mark.parametrize("q", [0.0, 0.006, 0.0137, -0.031])
def test_cogging_and_friction_follow_their_laws(q: float) -> None:
    cogging, friction = Cogging(), FrictionVariation()
    twin = GantryTwin()
    forces = AxisForces(twin.model, twin.data, TABLE_I, cogging, friction)
    named = twin.physics.named.data
    named.qpos["x1"] = named.qpos["x2"] = named.qpos["y"] = q
    v = 0.7
    named.qvel["x1"] = named.qvel["x2"] = named.qvel["y"] = v
    forces.apply()
    viscous = (TABLE_I.c_g1, TABLE_I.c_g2, TABLE_I.c_y)
    coulomb = (TABLE_I.c_c1, TABLE_I.c_c2, TABLE_I.c_cy)
    for i, joint in enumerate(("x1", "x2", "y")):
        g = friction.amplitude * math.sin(2 * math.pi * q / friction.wavelength + friction.phase[i])
        detent = cogging.amplitude[i] * math.sin(2 * math.pi * q / cogging.pitch
                                                 + cogging.phase[i])
        assert named.qfrc_applied[joint] == pytest.approx(detent - viscous[i] * g * v, abs=1e-12)
        assert twin.physics.named.model.dof_frictionloss[joint] == pytest.approx(
            coulomb[i] * (1 + g), abs=1e-12)
    forces.reset()
    assert twin.physics.named.model.dof_frictionloss["x1"] == TABLE_I.c_c1


@pytest.mark.parametrize("phenomenon", ["cogging", "friction"])
def test_axis_force_phenomena_disturb_the_tracking(phenomenon: str) -> None:
    exact = run_scenario(SCENARIOS["p2p-diagonal"], "decoupled")
    real = run_scenario(SCENARIOS["p2p-diagonal"], "decoupled", realism=PAPER.only((phenomenon,)))
    diff = real.recording.force - exact.recording.force
    assert exact.metrics["peak_tracking_error_m"] < 1e-6  # the model-based control is exact
    assert real.metrics["peak_tracking_error_m"] > 2 * exact.metrics["peak_tracking_error_m"]
    assert np.abs(diff).max() > 0.5  # N: the loops fight the disturbance


def test_encoders_count_resolution_and_are_seeded() -> None:
    encoder = Encoder(resolution=1e-6, noise=2e-7)
    readings = []
    for seed in (5, 5, 6):
        twin = GantryTwin(realism=Realism(encoder=encoder), seed=seed)
        controller = IndependentAxis(TABLE_I, 1e-4, twin.force_limits)
        readings.append(simulate(twin, controller, SCENARIOS["p2p-sync"].reference(1e4)))
    counts = readings[0].position / 1e-6
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_array_equal(readings[0].position, readings[1].position)
    np.testing.assert_array_equal(readings[0].force, readings[1].force)
    assert not np.array_equal(readings[0].position, readings[2].position)
    # Velocity is the count difference over one period.
    np.testing.assert_allclose(readings[0].velocity[1:], np.diff(readings[0].position, axis=0)
                               / 1e-4, atol=1e-9)
    assert readings[0].seed == 5


def test_noise_level_is_the_parameter() -> None:
    noise = 2e-7
    twin = GantryTwin(realism=Realism(encoder=Encoder(resolution=1e-9, noise=noise)), seed=3)
    controller = IndependentAxis(TABLE_I, 1e-4, twin.force_limits, feedforward=False)
    reference = SCENARIOS["p2p-sync"].reference(1e4)
    recording = simulate(twin, controller, reference)
    exact = GantryTwin()
    truth = simulate(exact, IndependentAxis(TABLE_I, 1e-4, exact.force_limits,
                                            feedforward=False), reference)
    # At standstill before the move both stay at the start: the reading's
    # spread is the noise (to the loop's small reaction to it).
    still = slice(0, 200)
    spread = np.std(recording.position[still, 0] - truth.position[still, 0])
    assert spread == pytest.approx(noise, rel=0.2)


class _Step(IndependentAxis):
    def update(self, ref, meas):  # type: ignore[no-untyped-def]
        return (100.0, 0.0, 0.0)


def _short(ticks: int) -> Any:
    reference = SCENARIOS["p2p-sync"].reference(1e4)
    return dataclasses.replace(reference, time=reference.time[:ticks],
                               position=reference.position[:ticks],
                               velocity=reference.velocity[:ticks],
                               acceleration=reference.acceleration[:ticks])


def test_drive_force_lags_with_the_bandwidth_and_one_period_delay() -> None:
    drive = Drive(bandwidth_hz=500.0, delay_ticks=1)
    twin = GantryTwin(realism=Realism(drive=drive))
    simulate(twin, _Step(TABLE_I, 1e-4, twin.force_limits), _short(40))
    # The command of tick 0 reaches the loop at tick 1: at tick 39 its output has risen for
    # 38 periods, and the motor applies the loop's mean over period 39.
    tau, dt = drive.time_constant, 1e-4
    start = 100.0 * (1.0 - math.exp(-38 * dt / tau))
    expected = 100.0 + (start - 100.0) * tau * (1.0 - math.exp(-dt / tau)) / dt
    actual = twin.physics.named.data.actuator_force["F1"]
    assert actual == pytest.approx(expected, rel=1e-9)


class _BothSteps(IndependentAxis):
    def update(self, ref, meas):  # type: ignore[no-untyped-def]
        return (200.0, 200.0, 0.0)


def test_drive_delays_the_motion_by_the_stated_lag() -> None:
    """A force step on both carriages: the velocity ramp starts delay + tau later, no more."""
    drive = Drive(bandwidth_hz=1000.0, delay_ticks=1)
    starts = []
    for realism in (Realism(), Realism(drive=drive)):
        twin = GantryTwin(realism=realism)
        recording = simulate(twin, _BothSteps(TABLE_I, 1e-4, twin.force_limits), _short(400))
        late = slice(250, 390)
        common = recording.velocity[late, :2].mean(axis=1)
        slope, intercept = np.polyfit(recording.time[late], common, 1)
        starts.append(-intercept / slope)
    # v = [F (t - D - tau) - c_c (t - t_break)] / m late in the ramp; behind the lag the
    # carriages break away D + delta later (delta: the loop reaching c_c), so the ramp's start
    # moves by [F (D + tau) - c_c (D + delta)] / (F - c_c), 273 us here. Measured 285 us;
    # MuJoCo's own filter dynamics gave 332 us.
    tau, delay, force = drive.time_constant, 1e-4, 200.0
    coulomb = 0.5 * (TABLE_I.c_c1 + TABLE_I.c_c2)
    delta = -tau * math.log(1.0 - coulomb / force)
    shift = (force * (delay + tau) - coulomb * (delay + delta)) / (force - coulomb)
    assert starts[1] - starts[0] == pytest.approx(shift, abs=15e-6)


@pytest.mark.parametrize("saturation", [None, Saturation(peak_force=(50.0, 50.0, 50.0))])
def test_saturation_clamps_at_the_peak_force(saturation: Saturation | None) -> None:
    twin = GantryTwin(realism=Realism(saturation=saturation))
    twin.data.ctrl[:] = (80.0, -80.0, 10.0)
    mujoco.mj_forward(twin.model, twin.data)
    expected = (80.0, -80.0, 10.0) if saturation is None else (50.0, -50.0, 10.0)
    np.testing.assert_allclose(twin.data.actuator_force, expected)


def test_realism_runs_are_bit_identical_with_a_seed() -> None:
    runs = [run_scenario(SCENARIOS["p2p-sync"], "decoupled", realism=PAPER, seed=11)
            for _ in range(2)]
    np.testing.assert_array_equal(runs[0].recording.position, runs[1].recording.position)
    np.testing.assert_array_equal(runs[0].recording.force, runs[1].recording.force)
    assert runs[0].metrics == runs[1].metrics
    drawn = run_scenario(SCENARIOS["p2p-sync"], "decoupled", realism=PAPER)
    assert isinstance(drawn.recording.seed, int) and drawn.as_json()["seed"] == drawn.recording.seed


def test_every_controller_runs_the_paper_realism() -> None:
    for name in ("independent", "decoupled"):
        twin = GantryTwin(realism=PAPER, seed=1)
        controller = make_controller(name, TABLE_I, 1e-4, twin.force_limits)
        recording = simulate(twin, controller, SCENARIOS["ballbar"].reference(1e4))
        assert recording.fault is None


def test_identification_with_encoder_noise_stays_within_3_percent(tmp_path: pathlib.Path) -> None:
    import json

    from gantry_twin.cli import main

    out = tmp_path / "identified.json"
    assert main(["identify", "--realism", "encoder", "--seed", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["parameters"]
    for key, row in rows.items():
        if row["true"] == 0.0:
            continue
        # J_h: eq. (21) alone allows its 5.2 % (see the exact campaign's test).
        bound = row.get("eq21_allowance", 0.0) + 0.03 if key == "J_h" else 0.03
        assert abs(row["rel_error"]) < bound, key
    # Each value carries its interval (noise and bias bound), m_1's narrower than the 3 %.
    lo, hi = rows["m_1"]["interval_95"]
    assert lo < rows["m_1"]["identified"] < hi and hi - lo < 0.03 * rows["m_1"]["true"]
