"""A learned residual on the gantry: SAC trains on ``random-moves`` under the paper's
realism, then the policy is judged by ``compare``'s metrics on p2p-sync and the ballbar
against its base controller alone.

    pip install -e ".[rl]"                     # Stable-Baselines3 (and PyTorch)
    python examples/learn_residual.py --timesteps 60000 --save residual_sac.zip
    python examples/learn_residual.py --evaluate residual_sac.zip   # judge it again
    python examples/learn_residual.py --smoke  # the environment side only, no [rl]

The agent acts every 1 ms on the residual of ``independent`` (its forces are added to
the PID's, which keeps running at 10 kHz). Its action in [-1, 1]^3 is scaled to
+-``--residual-n`` newtons per motor (:class:`ScaledResidual`): the full drive range
would have a random policy trip the supervision in a few milliseconds. Observations
are the suite's, flattened. ``--smoke`` runs a random policy for a few hundred steps
of the same training environment and the same evaluation, which CI runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

import gantry_twin  # noqa: F401 (registers GantryTwin/<task>-v0)

TASK = "GantryTwin/random-moves-v0"
EVALUATED = ("p2p-sync", "ballbar")
METRICS = {"p2p-sync": ("peak_tracking_error_m", "peak_sync_error_m", "rms_tracking_error_m"),
           "ballbar": ("max_radius_error_m", "peak_sync_error_m", "rms_tracking_error_m")}
Policy = Callable[[np.ndarray], np.ndarray]


class ScaledResidual(gymnasium.ActionWrapper):
    """The agent's action in [-1, 1]^3, scaled to +-``newtons`` on F1, F2, Fy."""

    def __init__(self, env: gymnasium.Env, newtons: float) -> None:
        super().__init__(env)
        self.newtons = newtons
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float64)

    def action(self, action: np.ndarray) -> np.ndarray:
        return self.newtons * np.clip(action, -1.0, 1.0)


def make_env(seed: int, newtons: float, task: str = TASK) -> gymnasium.Env:
    """The training environment (random moves under the paper's realism), or ``task``'s
    through the same wrappers: the policy sees its observations flattened as in training
    (Gymnasium's Dict space orders them by name, not as the dm_env spec does)."""
    env = gymnasium.make(task, realism="paper", seed=seed)
    return ScaledResidual(gymnasium.wrappers.FlattenObservation(env), newtons)


def episode(policy: Policy | None, task: str, newtons: float, seed: int,
            max_steps: int | None = None) -> tuple[float, dict[str, Any], str]:
    """One episode of ``task`` (the machine and noise of ``seed``) with ``policy``'s
    action in [-1, 1]^3, or the zero residual (None): the return, the metrics and the
    fault's name ("" for none)."""
    env = make_env(seed, newtons, task)
    observation, _ = env.reset()
    total, steps, done = 0.0, 0, False
    while not done and (max_steps is None or steps < max_steps):
        action = np.zeros(3) if policy is None else policy(observation)
        observation, reward, terminated, truncated, _ = env.step(action)
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    gantry = env.unwrapped.task
    fault = gantry.fault
    return total, gantry.metrics(), "" if fault is None else fault.name


def evaluate(policy: Policy, newtons: float, seed: int, max_steps: int | None = None
             ) -> dict[str, dict[str, dict[str, Any]]]:
    """``policy``'s episodes and the base controller's (zero residual) on each scenario of
    :data:`EVALUATED`, on the same machine and noise seed: their metrics."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for scenario in EVALUATED:
        out[scenario] = {}
        for label, acting in (("independent", None), ("independent + policy", policy)):
            _, metrics, fault = episode(acting, f"GantryTwin/{scenario}-v0", newtons, seed,
                                        max_steps)
            out[scenario][label] = {key: metrics[key] for key in METRICS[scenario]}
            out[scenario][label]["fault"] = fault
    return out


def print_evaluation(result: dict[str, dict[str, dict[str, Any]]]) -> None:
    for scenario, rows in result.items():
        print(f"{scenario} (--realism paper):")
        for label, metrics in rows.items():
            cells = ", ".join(f"{key} {1e6 * value:.3g} um" for key, value in metrics.items()
                              if key != "fault")
            fault = f", fault {metrics['fault']}" if metrics["fault"] else ""
            print(f"  {label:22s} {cells}{fault}")


def smoke(steps: int, newtons: float, seed: int) -> None:
    """A random policy through the training environment and the evaluation."""
    env = make_env(seed, newtons)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    print(f"{steps} random steps of {TASK} in {time.perf_counter() - start:.2f} s")
    rng = np.random.default_rng(seed)
    print_evaluation(evaluate(lambda obs: rng.uniform(-1.0, 1.0, 3), newtons, seed, steps))


def _sac() -> Any:
    try:
        from stable_baselines3 import SAC
    except ImportError:
        sys.exit("learn_residual.py: training needs the [rl] extra: pip install -e '.[rl]'")
    return SAC


def training_task(policy: Policy, newtons: float, seed: int, episodes: int = 12) -> None:
    """The training task itself (random moves, new seeds): the medians over ``episodes`` of
    the return and the errors, the policy against the zero residual."""
    for label, acting in (("zero residual", None), ("policy", policy)):
        rows = []
        for k in range(episodes):
            total, metrics, _ = episode(acting, TASK, newtons, seed + k)
            rows.append((total, *(1e6 * metrics[key] for key in METRICS["p2p-sync"])))
        ret, peak, sync, rms = np.median(np.array(rows), axis=0)
        print(f"random-moves, {label:13s} return {ret:.1f}, peak tracking {peak:.3g} um, "
              f"peak sync {sync:.3g} um, rms tracking {rms:.3g} um ({episodes} episodes)")


def judge(model: Any, newtons: float, seed: int) -> None:
    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    print_evaluation(evaluate(policy, newtons, seed + 1000))
    training_task(policy, newtons, seed + 5000)


def train(timesteps: int, newtons: float, seed: int, save: str | None) -> None:
    env = make_env(seed, newtons)
    model = _sac()("MlpPolicy", env, learning_starts=2000, buffer_size=200_000, seed=seed,
                   verbose=0)
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=timesteps, progress_bar=False)
    print(f"SAC: {timesteps} steps of {TASK} trained in {time.perf_counter() - start:.0f} s "
          f"wall, {time.process_time() - cpu:.0f} s CPU")
    if save:
        model.save(save)
    judge(model, newtons, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true",
                        help="a random policy for --steps steps, no training, no [rl] extra")
    parser.add_argument("--steps", type=int, default=300, help="--smoke's steps (300)")
    parser.add_argument("--timesteps", type=int, default=60_000, help="SAC's steps (60000)")
    parser.add_argument("--residual-n", type=float, default=40.0,
                        help="the residual's range per motor, N (40)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--save", help="where to write the trained policy (.zip)")
    parser.add_argument("--evaluate", metavar="POLICY.zip",
                        help="judge a saved policy (what --save wrote) instead of training")
    args = parser.parse_args()
    if args.smoke:
        smoke(args.steps, args.residual_n, args.seed)
    elif args.evaluate:
        judge(_sac().load(args.evaluate), args.residual_n, args.seed)
    else:
        train(args.timesteps, args.residual_n, args.seed, args.save)


if __name__ == "__main__":
    main()
