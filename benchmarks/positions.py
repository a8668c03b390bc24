"""Positions of every scenario run, saved before a change of the loop and compared after it.

    python benchmarks/positions.py save out/positions_before.npz
    python benchmarks/positions.py check out/positions_before.npz [--tolerance 1e-9]

Runs every built-in scenario with every registered controller on the exact
twin (ideal Coulomb friction), the same with MuJoCo's soft friction and with
the paper's realism (seeded), and records what each run's recording holds:
encoder positions and velocities, forces, yaw, base, fault. ``check`` prints
the largest position difference per run and fails (exit 1) beyond the
tolerance (m), or on a different number of ticks or fault.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator

import numpy as np

from gantry_twin.controllers import CONTROLLERS
from gantry_twin.models.realism import EXACT, Realism, parse_realism
from gantry_twin.twin.machine import GantryTwin
from gantry_twin.twin.runner import Recording, simulate
from gantry_twin.twin.scenarios import SCENARIOS
from gantry_twin.twin.session import run_scenario
from gantry_twin.twin.supervision import DEFAULT_LIMITS

_SEED = 7


def _runs(only: str = "") -> Iterator[tuple[str, Recording]]:
    paper = parse_realism("paper")
    for scenario in SCENARIOS.values():
        names = [(f"{scenario.name}/{controller}/exact", controller, "exact")
                 for controller in CONTROLLERS]
        for controller in ("independent", "decoupled"):
            names += [(f"{scenario.name}/{controller}/{kind}", controller, kind)
                      for kind in ("paper", "soft")]
        for name, controller, kind in names:
            if only not in name:
                continue
            if kind == "soft":
                yield name, _soft(scenario.name, controller, EXACT)
            else:
                realism, seed = (paper, _SEED) if kind == "paper" else (EXACT, None)
                yield name, run_scenario(scenario, controller, realism=realism,
                                         seed=seed).recording


def _soft(scenario: str, controller: str, realism: Realism) -> Recording:
    from gantry_twin.controllers import make_controller

    twin = GantryTwin(realism=realism, friction="soft")
    dt = 1e-4
    law = make_controller(controller, twin.params, dt, twin.force_limits)
    return simulate(twin, law, SCENARIOS[scenario].reference(1.0 / dt), limits=DEFAULT_LIMITS)


def _arrays(recording: Recording) -> dict[str, np.ndarray]:
    return {"position": recording.position, "velocity": recording.velocity,
            "force": recording.force, "yaw": recording.yaw,
            "base": recording.base if recording.base is not None else np.zeros(0),
            "fault": np.array(recording.fault.name if recording.fault else "")}


def save(path: str) -> int:
    out = {}
    for name, recording in _runs():
        for key, value in _arrays(recording).items():
            out[f"{name}:{key}"] = value
        print(f"{name}: {recording.ticks} ticks", flush=True)
    np.savez_compressed(path, **out)
    return 0


def check(path: str, tolerance: float, only: str = "") -> int:
    before = np.load(path)
    worst, failed = 0.0, []
    for name, recording in _runs(only):
        now = _arrays(recording)
        old = {key: before[f"{name}:{key}"] for key in now}
        if old["position"].shape != now["position"].shape or old["fault"] != now["fault"]:
            failed.append(f"{name}: ticks {len(old['position'])} -> {recording.ticks}, "
                          f"fault {old['fault']} -> {now['fault']}")
            continue
        diff = float(np.max(np.abs(old["position"] - now["position"]), initial=0.0))
        identical = all(np.array_equal(old[key], now[key]) for key in now)
        worst = max(worst, diff)
        print(f"{name}: max |dx| {diff:.3e} m{' (bit-identical)' if identical else ''}",
              flush=True)
        if not diff <= tolerance:
            failed.append(f"{name}: {diff:.3e} m")
    print(f"largest position difference {worst:.3e} m (tolerance {tolerance:g} m)")
    for line in failed:
        print(f"FAILED {line}")
    return 1 if failed else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("save", "check"))
    parser.add_argument("path")
    parser.add_argument("--tolerance", type=float, default=1e-9, help="m (default 1 nm)")
    parser.add_argument("--only", default="", help="runs whose name contains this")
    args = parser.parse_args()
    if args.action == "save":
        return save(args.path)
    return check(args.path, args.tolerance, args.only)


if __name__ == "__main__":
    sys.exit(main())
