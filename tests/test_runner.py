"""The runner: control callback life cycle, timing, determinism and faults."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import pytest

from gantry_twin.controllers import IndependentAxis, point_to_point
from gantry_twin.models import TABLE_I
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.runner import (
    SimulationBusyError,
    control_callback_installed,
    simulate,
)
from gantry_twin.twin.scenarios import get_scenario


def _reference(rate_hz: float = 1e4, dwell: float = 0.02):
    return point_to_point((-0.05, 0.1), (0.05, 0.1), v_max=1.0, a_max=10.0,
                          jerk_time=0.0, dwell=dwell, rate_hz=rate_hz)


class _Counting(IndependentAxis):
    """The PID that also counts its calls and remembers the ticks' times."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.calls = 0

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        self.calls += 1
        return super().update(ref, meas)


class _Failing(IndependentAxis):
    def __init__(self, *args, fail_at: int, error: BaseException, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.calls, self.fail_at, self.error = 0, fail_at, error

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        self.calls += 1
        if self.calls > self.fail_at:
            raise self.error
        return super().update(ref, meas)


class _NaN(IndependentAxis):
    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        forces = super().update(ref, meas)
        return (float("nan"), *forces[1:]) if ref[0] > 0.0 else forces


def _pid(twin: GantryTwin, cls=IndependentAxis, rate_hz: float = 1e4, **kwargs):
    return cls(twin.params, 1.0 / rate_hz, twin.force_limits, **kwargs)


@pytest.mark.parametrize("rate_hz", [10_000.0, 5_000.0, 2_000.0])
def test_controller_runs_once_per_tick_from_the_callback(rate_hz: float) -> None:
    twin = GantryTwin()
    reference = _reference(rate_hz)
    controller = _pid(twin, _Counting, rate_hz)
    seen = []

    def spy(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        seen.append(mujoco.get_mjcb_control())

    original_update = controller.update
    controller.update = lambda ref, meas: (spy(None, None), original_update(ref, meas))[1]
    recording = simulate(twin, controller, reference, control_rate_hz=rate_hz)
    assert recording.fault is None
    assert controller.calls == len(reference.time) == recording.ticks
    assert all(hook is not None for hook in seen)  # it ran inside the installed hook
    assert not control_callback_installed()
    steps = round(1.0 / rate_hz / twin.model.opt.timestep)
    assert twin.data.time == pytest.approx(recording.ticks * steps * twin.model.opt.timestep)


def test_rows_are_the_state_at_each_tick() -> None:
    twin = GantryTwin()
    reference = _reference(5_000.0)
    recording = simulate(twin, _pid(twin, rate_hz=5_000.0), reference, control_rate_hz=5_000.0)
    twin.reset(*reference.position[0])
    named = twin.physics.named.data
    for k in range(recording.ticks):
        np.testing.assert_array_equal(named.qpos[["x1", "x2", "y"]], recording.position[k])
        np.testing.assert_array_equal(named.qvel[["x1", "x2", "y"]], recording.velocity[k])
        assert named.qpos["flex1"][0] == recording.yaw[k]
        twin.data.ctrl[:] = recording.force[k]
        twin.step(2)


def test_same_inputs_give_bit_identical_recordings() -> None:
    scenario = get_scenario("p2p-diagonal")
    runs = []
    for _ in range(2):
        twin = GantryTwin(TABLE_I)
        runs.append(simulate(twin, _pid(twin), scenario.reference(1e4)))
    for field in ("time", "position", "velocity", "force", "yaw"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field


def test_callback_is_removed_after_a_controller_exception() -> None:
    twin = GantryTwin()
    controller = _pid(twin, _Failing, fail_at=120, error=ZeroDivisionError("gain"))
    recording = simulate(twin, controller, _reference())
    assert not control_callback_installed()
    assert recording.fault is not None
    assert "ZeroDivisionError" in recording.fault.reason
    assert recording.ticks == 120
    assert recording.fault.time == pytest.approx(119e-4)


def test_callback_is_removed_when_an_interrupt_escapes() -> None:
    class Stop(BaseException):
        pass

    twin = GantryTwin()
    with pytest.raises(Stop):
        simulate(twin, _pid(twin, _Failing, fail_at=10, error=Stop()), _reference())
    assert not control_callback_installed()


def test_a_second_simulation_in_the_process_is_refused() -> None:
    def foreign(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        pass

    twin = GantryTwin()  # compiling runs mj_forward, hence any installed hook
    controller, reference = _pid(twin), _reference()
    mujoco.set_mjcb_control(foreign)
    try:
        with pytest.raises(SimulationBusyError):
            simulate(twin, controller, reference)
        assert mujoco.get_mjcb_control() is foreign
    finally:
        mujoco.set_mjcb_control(None)


def test_bad_force_stops_cleanly_with_data_up_to_the_fault() -> None:
    twin = GantryTwin()
    recording = simulate(twin, _pid(twin, _NaN), _reference(), chunk_ticks=50)
    assert recording.fault is not None
    assert recording.fault.name == "mujoco_warning" and recording.fault.axis == "X1"
    assert "BADCTRL" in recording.fault.reason
    assert 0 < recording.ticks < len(recording.reference.time)
    assert np.all(np.isfinite(recording.position))
    assert not control_callback_installed()


def test_control_rate_must_be_a_multiple_of_the_timestep() -> None:
    twin = GantryTwin()
    with pytest.raises(ValueError, match="must divide the control period"):
        simulate(twin, _pid(twin, rate_hz=3_000.0), _reference(3_000.0), control_rate_hz=3_000.0)


def test_reference_must_match_the_control_rate() -> None:
    twin = GantryTwin()
    with pytest.raises(ValueError, match="not sampled at the control rate"):
        simulate(twin, _pid(twin), _reference(5_000.0), control_rate_hz=10_000.0)


def test_the_hook_is_armed_once_per_tick_without_stage_forces() -> None:
    """RK4 runs four stages a step: the control hook is in MuJoCo at the first only."""
    twin = GantryTwin()
    reference = _reference(5_000.0)
    stages = []

    def passive(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        # mj_passive runs before the control callback at every stage.
        stages.append(mujoco.get_mjcb_control() is not None)

    mujoco.set_mjcb_passive(passive)
    try:
        recording = simulate(twin, _pid(twin, rate_hz=5_000.0), reference,
                             control_rate_hz=5_000.0)
    finally:
        mujoco.set_mjcb_passive(None)
    assert recording.fault is None and twin.friction is not None
    assert sum(stages) == recording.ticks
    assert len(stages) >= 4 * 2 * recording.ticks  # two RK4 steps a tick
    assert not control_callback_installed()
