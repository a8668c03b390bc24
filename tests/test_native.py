"""Native code: the zero timer, the compiled friction step and control loop (the Python
ones to the last bit), the one-line fallback without numba."""

from __future__ import annotations

import math
import subprocess
import sys
from typing import Any

import mujoco
import numpy as np
import pytest

from gantry_twin.controllers import BASELINE, CANDIDATE, CONTROLLERS, make_controller
from gantry_twin.models.phenomena import Cogging, Drive, Encoder, FrictionVariation, LuGre
from gantry_twin.models.realism import Realism, parse_realism
from gantry_twin.twin import native_run
from gantry_twin.twin.app.bench import UserPD
from gantry_twin.twin.injection import INJECTIONS, Injection
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.runner import Recording, simulate
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.supervision import DEFAULT_LIMITS, Limits


def test_the_twin_runs_with_mujocos_timers_off() -> None:
    twin = GantryTwin()
    twin.reset(0.0, 0.0, 0.0)
    twin.step(10)
    assert mujoco.get_mjcb_time() is not None  # the native timer, installed at the first step
    step = int(mujoco.mjtTimer.mjTIMER_STEP)
    assert twin.data.timer[step].number > 0 and twin.data.timer[step].duration == 0.0


def test_without_numba_the_twin_says_so_in_one_line_and_runs() -> None:
    probe = ("import sys; sys.modules['numba'] = None\n"
             "from gantry_twin.twin.machine import GantryTwin\n"
             "twin = GantryTwin(); twin.reset(); twin.step(5); print(twin.data.time)")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) > 0.0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gantry-twin: numba unavailable")


def _open_loop(twin: GantryTwin, stepper: str) -> tuple[np.ndarray, int]:
    """Forces that reverse, stick and break away every axis; the state after each burst."""
    twin.reset(-0.1, -0.1, 0.05)
    forces = np.random.default_rng(3).uniform(-60.0, 60.0, (40, 3))
    states = []
    for k, force in enumerate(forces):
        twin.data.ctrl[:] = force if k % 3 else 0.0  # every third burst at rest: they stick
        if stepper == "python":
            for _ in range(250):
                twin.friction.step()
        else:
            twin.step(250)
        states.append(np.concatenate([twin.data.qpos, twin.data.qvel, [twin.data.time]]))
    return np.array(states), twin.friction.events


def test_the_compiled_friction_step_is_the_python_one_to_the_last_bit() -> None:
    compiled, python = GantryTwin(), GantryTwin()
    assert compiled.friction.compiled
    states, events = _open_loop(compiled, "compiled")
    expected, expected_events = _open_loop(python, "python")
    assert events == expected_events > 20  # reversals and breakaways, resolved in Python
    assert np.array_equal(states, expected)


def test_under_a_python_hook_the_friction_law_steps_in_python() -> None:
    """A raw mj_step cannot carry a Python exception (MuJoCo would end the process)."""
    twin = GantryTwin()
    twin.reset(0.0, 0.0, 0.0)

    def hook(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        raise RuntimeError("tripped")

    mujoco.set_mjcb_control(hook)
    try:
        with pytest.raises(Exception, match="tripped"):
            twin.step(3)
    finally:
        mujoco.set_mjcb_control(None)
    twin.step(3)  # and the twin steps on


def _both_loops(controller: str, scenario: str, x1_mass: float | None = None, **kwargs: Any
                ) -> tuple[Recording, Recording]:
    recordings = []
    for native in (False, True):
        twin = GantryTwin()
        built = make_controller(controller, twin.params, 1e-4, twin.force_limits)
        if x1_mass is not None:
            built._law[1] = x1_mass  # the X1 mass the per-axis feedforward believes
        if native:
            assert native_run.plan(twin, built, get_scenario(scenario).reference(1e4), False,
                                   None, 1e-4, 1) is not None
        recordings.append(simulate(twin, built, get_scenario(scenario).reference(1e4),
                                   native=native, **kwargs))
    return recordings[0], recordings[1]


def _assert_same(python: Recording, native: Recording) -> None:
    assert python.ticks == native.ticks
    for field in ("time", "position", "velocity", "force", "yaw", "base"):
        assert np.array_equal(getattr(python, field), getattr(native, field), equal_nan=True), field
    assert repr(python.fault) == repr(native.fault)  # a NaN value equal to a NaN


@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_every_built_in_controller_runs_natively_as_in_python(controller: str) -> None:
    """The compiled loop is the Python loop to the last bit (the same flat law, the
    same recording), on both point-to-point moves, supervised."""
    for scenario in ("p2p-sync", "p2p-diagonal"):
        _assert_same(*_both_loops(controller, scenario, limits=DEFAULT_LIMITS))


@pytest.mark.parametrize("controller", [BASELINE, CANDIDATE])
def test_the_ballbar_runs_natively_as_in_python(controller: str) -> None:
    _assert_same(*_both_loops(controller, "ballbar", limits=DEFAULT_LIMITS))


@pytest.mark.parametrize("limits", [
    Limits(following_error=(2e-9, 5e-3, 5e-3)),  # X1 trips on a following error
    Limits(desync=1e-12),  # the first tick's X1 - X2 rounding is beyond it
    Limits(following_error=(5e-3, 1e-9, 5e-3), following_time=1e-3)])  # X2, for 10 ticks
def test_a_native_trip_is_the_python_trip(limits: Limits) -> None:
    python, native = _both_loops(BASELINE, "p2p-sync", limits=limits)
    _assert_same(python, native)
    assert native.fault is not None and native.ticks < len(native.reference.time)


@pytest.mark.parametrize(("x1_mass", "fault"), [(1e4, "force_saturation"),
                                                 (math.nan, "nonfinite_force")])
def test_a_native_force_trip_is_the_python_one(x1_mass: float, fault: str) -> None:
    python, native = _both_loops(BASELINE, "p2p-sync", x1_mass, limits=DEFAULT_LIMITS)
    _assert_same(python, native)
    assert native.fault is not None and native.fault.name == fault


def test_a_mujoco_warning_stops_the_native_loop_as_the_python_one() -> None:
    """Unsupervised, a force that is not finite trips MuJoCo's bad-control warning."""
    python, native = _both_loops(BASELINE, "p2p-sync", math.nan)
    _assert_same(python, native)
    assert native.fault is not None and native.fault.name == "mujoco_warning"


def test_the_native_loop_is_not_taken_where_it_cannot_be_the_same() -> None:
    """A user's controller, realism in the tick, a Python hook: the Python loop runs."""
    reference = get_scenario("p2p-sync").reference(1e4)
    twin = GantryTwin()
    built = make_controller(BASELINE, twin.params, 1e-4, twin.force_limits)

    class Own(type(built)):  # type: ignore[misc]
        def update(self, ref: Any, meas: Any) -> tuple[float, float, float]:
            return super().update(ref, meas)

    own = Own(twin.params, 1e-4, twin.force_limits)
    assert own.native() is None
    assert native_run.plan(twin, own, reference, False, None, 1e-4, 1) is None
    assert native_run.plan(twin, built, reference, True, None, 1e-4, 1) is None
    mujoco.set_mjcb_passive(lambda m, d: None)
    try:
        assert native_run.plan(twin, built, reference, False, None, 1e-4, 1) is None
    finally:
        mujoco.set_mjcb_passive(None)
    assert native_run.plan(twin, built, reference, False, None, 1e-4, 1) is not None


def _python_and_native(make: Any, realism: Realism | None = None,
                       injection: Injection | None = None, friction: str = "ideal"
                       ) -> tuple[Recording, Recording]:
    recordings = []
    for native in (False, True):
        twin = (GantryTwin(realism=realism, seed=3, friction=friction) if realism
                else GantryTwin(friction=friction))
        recordings.append(simulate(twin, make(twin), get_scenario("p2p-sync").reference(1e4),
                                   limits=DEFAULT_LIMITS, injection=injection, native=native))
    return recordings[0], recordings[1]


def _user(twin: GantryTwin) -> UserPD:
    return UserPD(twin.params, 1e-4)


def _baseline(twin: GantryTwin) -> Any:
    return make_controller(BASELINE, twin.params, 1e-4, twin.force_limits)


@pytest.mark.parametrize(("make", "realism"), [
    (_user, None), (_baseline, Realism(encoder=Encoder())),
    (_user, Realism(encoder=Encoder(), drive=Drive()))])
def test_a_python_tick_in_the_native_callback_is_the_python_hooks(make: Any,
                                                                   realism: Realism | None
                                                                   ) -> None:
    """A user's controller, realism that reads and delays in the tick: the tick stays
    Python, called from the native callback over the compiled physics, to the last bit."""
    twin = GantryTwin(realism=realism, seed=3) if realism else GantryTwin()
    assert native_run.plan_python(twin, lambda: None, 1e-4, 1) is not None
    _assert_same(*_python_and_native(make, realism))


@pytest.mark.parametrize("name", ["x2-decoupled", "nan-force", "y-overload", "divergence"])
def test_an_injected_fault_ends_the_native_run_as_the_python_one(name: str) -> None:
    python, native = _python_and_native(_baseline, injection=Injection(name, 0.1))
    _assert_same(python, native)
    assert native.fault is not None and native.fault.name == INJECTIONS[name].expected


def test_what_a_python_tick_raises_ends_the_run_as_in_the_python_hook() -> None:
    class Failing(UserPD):
        def update(self, ref: Any, meas: Any) -> tuple[float, ...]:
            if ref[0] > -0.19:
                raise ZeroDivisionError("the user's bug")
            return super().update(ref, meas)

    python, native = _python_and_native(lambda twin: Failing(twin.params, 1e-4))
    _assert_same(python, native)
    assert native.fault is not None and "the user's bug" in native.fault.reason


_STAGED = Realism(cogging=Cogging(), friction=FrictionVariation(), lugre=LuGre())


@pytest.mark.parametrize(("realism", "friction", "loop"), [
    (parse_realism("paper"), "ideal", "native"), (_STAGED, "ideal", "compiled"),
    (Realism(cogging=Cogging(), friction=FrictionVariation()), "soft", "compiled")])
def test_stage_forces_in_the_native_callback_are_the_python_hooks(realism: Realism,
                                                                   friction: str, loop: str
                                                                   ) -> None:
    """Detent, the friction's ripple and LuGre's friction at every integrator stage, and
    LuGre's step, compiled: the Python hook's forces to the last bit (with the paper's
    encoders and drives in a Python tick, or a compiled tick without them)."""
    python, native = _python_and_native(_baseline, realism, friction=friction)
    assert (python.loop, native.loop) == ("python", loop)
    assert np.ptp(native.yaw) > 0.0 and native.fault is None
    _assert_same(python, native)


def test_a_registered_phenomenons_stage_force_keeps_the_python_hook() -> None:
    from push_phenomenon import Push

    from gantry_twin.models.realism import register_phenomenon, unregister_phenomenon

    register_phenomenon(Push)
    try:
        twin = GantryTwin(realism=_STAGED.replace(push=Push(force=5.0)))
        recording = simulate(twin, _baseline(twin), get_scenario("p2p-sync").reference(1e4))
    finally:
        unregister_phenomenon("push")
    assert recording.loop == "python" and recording.fault is None
