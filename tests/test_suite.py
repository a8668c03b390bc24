"""The twin as a dm_control suite and a Gymnasium environment: their own checkers, the
zero residual against ``run``, faults, bad actions and seeding."""

from __future__ import annotations

import csv
import json
import pathlib
import subprocess
import sys
import unittest

import dm_env
import gymnasium
import numpy as np
import pytest
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env

import gantry_twin  # noqa: F401 (registers the Gymnasium ids)
from gantry_twin import suite
from gantry_twin.cli import main
from gantry_twin.models.realism import parse_realism
from gantry_twin.suite.gantry import ERROR_SCALE_M, POSITION_SCALE_M
from gantry_twin.suite.registration import env_ids
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario

_CASES = [(task, action) for task in suite.TASKS for action in suite.ACTIONS]


def _mixin_case(task: str, action: str) -> type[unittest.TestCase]:
    class Case(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self) -> dm_env.Environment:
            return suite.load(task, action=action, seed=3)

        def make_action_sequence(self):  # type: ignore[no-untyped-def]
            # The drives' most negative forces: the supervision ends the episode.
            for _ in range(150):
                yield self.environment.action_spec().minimum.copy()

    Case.__name__ = Case.__qualname__ = f"TestDmEnv_{task.replace('-', '_')}_{action}"
    return Case


for _task, _action in _CASES:
    _case = _mixin_case(_task, _action)
    globals()[_case.__name__] = _case


@pytest.mark.filterwarnings("ignore:.*(Box action spaces|Box observation space).*")
@pytest.mark.parametrize(("task", "action"), _CASES)
def test_gymnasium_checker_passes(task: str, action: str) -> None:
    env = gymnasium.make(env_ids()[task], action=action, seed=3)
    check_env(env.unwrapped, skip_render_check=True)
    assert isinstance(env.action_space, gymnasium.spaces.Box)
    assert env.action_space.shape == (3,)
    assert set(env.observation_space.spaces) == {"setpoint", "encoders", "errors", "time_left",
                                                "fault"}


@pytest.mark.filterwarnings("ignore:.*(Box action spaces|Box observation space).*")
def test_a_scenario_file_is_a_task(tmp_path: pathlib.Path) -> None:
    move = tmp_path / "move.toml"
    move.write_text('name = "short"\nkind = "point_to_point"\nstart = [0.0, 0.0]\n'
                    'end = [0.02, 0.01]\nv_max = 0.5\na_max = 5.0\njerk_time = 0.0\n'
                    'settle_window = 1e-6\ndwell = 0.01\n')
    env = gymnasium.make(env_ids()["scenario"], task=str(move), action="residual")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped._env.task.episode.scenario.name == "short"


def _zero_residual(controller: str, realism: str | None, seed: int | None
                   ) -> tuple[dm_env.Environment, np.ndarray]:
    env = suite.load("p2p-sync", base_controller=controller, realism=realism, seed=seed)
    step, encoders = env.reset(), []
    while not step.last():
        step = env.step(np.zeros(3))
        encoders.append(step.observation["encoders"][:3] * POSITION_SCALE_M)
    return env, np.array(encoders)


@pytest.mark.parametrize(("controller", "realism", "seed"), [
    ("independent", None, None), ("decoupled", None, None),
    ("independent", "paper", 1), ("decoupled", "paper", 1)])
def test_a_zero_residual_is_run(controller: str, realism: str | None, seed: int | None) -> None:
    env, encoders = _zero_residual(controller, realism, seed)
    run = run_scenario(get_scenario("p2p-sync"), controller,
                       realism=parse_realism(realism or "exact"), seed=seed)
    period = 10  # ticks of one agent step at 1 ms
    last = np.minimum(np.arange(1, len(encoders) + 1) * period, len(run.recording.time)) - 1
    assert len(run.recording.time) == env.task.episode.ticks_done
    assert np.max(np.abs(encoders - run.recording.position[last])) <= 1e-9
    metrics = env.task.metrics()
    assert metrics.keys() == run.metrics.keys()
    for key, value in run.metrics.items():
        if isinstance(value, float):
            assert metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-15, nan_ok=True), key


def test_a_zero_residual_is_run_series(tmp_path: pathlib.Path) -> None:
    """Against what ``gantry-twin run --series`` wrote, every agent step."""
    series = tmp_path / "run.csv"
    assert main(["run", "p2p-sync", "--realism", "paper", "--seed", "1",
                 "--series", str(series)]) == 0
    with series.open() as file:
        rows = list(csv.DictReader(row for row in file if not row.startswith("#")))
    logged = np.array([[float(r["x1_m"]), float(r["x2_m"]), float(r["y_m"])] for r in rows])
    _, encoders = _zero_residual("independent", "paper", 1)
    last = np.minimum(np.arange(1, len(encoders) + 1) * 10, len(logged)) - 1
    assert np.max(np.abs(encoders - logged[last])) <= 1e-9


def test_a_residual_at_the_force_limit_trips_the_supervision() -> None:
    env = suite.load("p2p-sync", seed=2)
    env.reset()
    push, last = env.action_spec().maximum, None
    for _ in range(100):  # 0.1 s
        last = env.step(push)
        if last.last():
            break
    assert last is not None and last.last()
    assert last.discount == 0.0 and last.observation["fault"][0] == 1.0
    fault = env.task.fault
    assert fault is not None and fault.name and fault.reason
    assert env.task.metrics()["duration_s"] < 0.1
    assert env.step(np.zeros(3)).first()  # and the next episode starts


def test_the_first_action_of_an_episode_is_applied_from_the_first_tick() -> None:
    env = suite.load("p2p-sync", action="forces")
    for _ in range(2):  # and again in the next episode
        env.reset()
        env.step(np.array([100.0, -50.0, 20.0]))
        _, forces = env.task.episode.simulation.measured(0, 10)
        np.testing.assert_array_equal(forces, np.tile([100.0, -50.0, 20.0], (10, 1)))


def test_a_non_finite_action_is_refused_and_nothing_breaks() -> None:
    env = suite.load("p2p-sync")
    env.reset()
    for _ in range(5):
        env.step(np.zeros(3))
    for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [1.0, 2.0]):
        with pytest.raises(ValueError, match="three finite forces"):
            env.step(np.array(bad))
    step = env.step(np.zeros(3))
    while not step.last():
        step = env.step(np.zeros(3))
    run = run_scenario(get_scenario("p2p-sync"), "independent")
    assert env.task.metrics()["peak_tracking_error_m"] == run.metrics["peak_tracking_error_m"]


def _episode(env: dm_env.Environment, steps: int = 30) -> list[np.ndarray]:
    step, seen = env.reset(), []
    for k in range(steps):
        step = env.step(np.full(3, 5.0 * np.sin(k)))
        seen.append(np.concatenate(list(step.observation.values())))
    return seen


def test_the_same_seed_gives_the_same_episodes() -> None:
    first = suite.load("random-moves", realism="paper", seed=11)
    again = suite.load("random-moves", realism="paper", seed=11)
    other = suite.load("random-moves", realism="paper", seed=12)
    a1, a2, b = _episode(first), _episode(first), _episode(again)
    assert all(np.array_equal(x, y) for x, y in zip(a1, b, strict=True))
    assert not np.array_equal(a1[-1], a2[-1])  # a new move, new noise
    assert not np.array_equal(a1[-1], _episode(other)[-1])
    gym = gymnasium.make(env_ids()["random-moves"], realism="paper")
    one, _ = gym.reset(seed=4)
    two, _ = gym.reset(seed=4)
    assert all(np.array_equal(one[k], two[k]) for k in one)


def test_physics_and_observation_are_the_twins() -> None:
    env = suite.load("ballbar")
    start = env.reset()
    x1 = env.physics.named.data.qpos["x1"]
    assert x1[0] == pytest.approx(start.observation["encoders"][0] * POSITION_SCALE_M)
    step = env.step(np.zeros(3))
    assert step.observation["time_left"][0] < 1.0
    errors = step.observation["errors"] * ERROR_SCALE_M
    assert errors[3] == pytest.approx(errors[1] - errors[0])
    assert 0.0 < step.reward <= 1.0


def test_bad_options_name_themselves() -> None:
    with pytest.raises(ValueError, match="action must be one of"):
        suite.load("p2p-sync", action="torques")
    with pytest.raises(ValueError, match="control_period_s"):
        suite.load("p2p-sync", control_period_s=1.5e-4)
    with pytest.raises(ValueError, match="task 'orbit'"):
        suite.load("orbit")


def test_the_example_runs_its_environment_side_without_the_rl_extra() -> None:
    example = pathlib.Path(__file__).resolve().parent.parent / "examples" / "learn_residual.py"
    done = subprocess.run([sys.executable, str(example), "--smoke", "--steps", "200"],
                          capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "200 random steps of GantryTwin/random-moves-v0" in done.stdout
    assert "p2p-sync (--realism paper):" in done.stdout and "ballbar" in done.stdout


def test_bench_env_reports_the_ratio(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--env", "--repeats", "1", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    ticks = len(get_scenario("p2p-sync").reference(1e4).time)
    assert result["agent_steps"] == -(-ticks // 10)  # 1 ms steps of ten 0.1 ms ticks
    assert result["ratio"] > 0.0 and result["run_ratio"] > 0.0
