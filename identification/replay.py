"""How good a twin of a logged machine is: each logged experiment's commanded forces
replayed on the twin, its encoders against the logged ones (``validate --from-logs``).

Every experiment starts at rest at its program's first set-point, so the twin starts
there too and is driven open loop by the logged forces, tick by tick: what it does not
model (a mass, a friction, a spring) moves it away from the logged encoders, and the
more the experiment excites it, the further. The figures are RMS and peak of the
distance over the run, µm, the largest of X1, X2 and Y.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.models import GantryParameters
from gantry_twin.twin import GantryTwin, simulate

from .bench import Bench
from .experiments import EXPERIMENTS
from .logs import Logs, Machine

__all__ = ["replay_errors"]


class _Replay:
    """A controller that commands the logged forces, one row per tick."""

    name = "replay"

    def __init__(self, forces: np.ndarray) -> None:
        self._forces = forces.tolist()
        self._k = 0

    def reset(self) -> None:
        self._k = 0

    def update(self, ref: Sequence[float], meas: Sequence[float]) -> tuple[float, float, float]:
        f1, f2, fy = self._forces[min(self._k, len(self._forces) - 1)]
        self._k += 1
        return f1, f2, fy


def replay_errors(params: GantryParameters, logs: Logs, machine: Machine,
                  names: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
    """Per logged experiment (those ``names`` says, or all): the twin of ``params`` (with
    ``machine``'s drives) driven by its commanded forces, ``rms_um`` and ``peak_um`` of its
    encoders from the logged ones, the ``axis`` where the peak is, and the ``fault`` that
    stopped the replay, if any. (The logged forces hold whatever the drive fed forward:
    the twin needs no compensation file to replay them.)"""
    realism = machine.realism
    twin = GantryTwin(params, realism=realism)
    bench = Bench(twin, machine.rail_spacing or params.L_b,
                  machine.payload_length or params.L_h, prior=params)
    out = {}
    for experiment in EXPERIMENTS:
        if names is not None and experiment.name not in names:
            continue
        reference = experiment.program(bench).reference()
        logged = logs.recording(experiment.run_name, reference)
        replayed = simulate(twin, _Replay(logged.force), reference,
                            control_rate_hz=bench.rate_hz)
        n = replayed.ticks
        distance = np.abs(replayed.position - logged.position[:n])
        per_axis = np.sqrt(np.mean(distance**2, axis=0))
        out[experiment.name] = {
            "log": str(logs.used[experiment.run_name]),
            "rms_um": float(np.max(per_axis)) * 1e6,
            "peak_um": float(np.max(distance)) * 1e6,
            "axis": ("X1", "X2", "Y")[int(np.argmax(np.max(distance, axis=0)))],
            "fault": None if replayed.fault is None else dataclasses.asdict(replayed.fault)}
    return out
