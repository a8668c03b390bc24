"""CPU time per control tick of runs under ``--realism paper``, in one process.

    python benchmarks/realism_ticks.py
    PYTHONPATH=TREE python benchmarks/realism_ticks.py   # a tree of benchmarks/side_by_side.py

Both point-to-point moves' first and the ballbar, with ``independent`` and ``decoupled``,
seed 7, best of three; prints the loop each ran in (``Recording.loop``).
"""

from __future__ import annotations

import time

from gantry_twin.models.realism import parse_realism
from gantry_twin.twin.scenarios import SCENARIOS
from gantry_twin.twin.session import run_scenario


def main() -> None:
    paper = parse_realism("paper")
    for name in ("p2p-sync", "ballbar"):
        for controller in ("independent", "decoupled"):
            best = float("inf")
            for _ in range(3):
                start = time.process_time()
                recording = run_scenario(SCENARIOS[name], controller, realism=paper,
                                         seed=7).recording
                best = min(best, time.process_time() - start)
            loop = getattr(recording, "loop", "python")  # trees before the field: Python's
            print(f"{name:9} {controller:11} {best / recording.ticks * 1e6:7.1f} µs/tick  "
                  f"({loop} loop)")


if __name__ == "__main__":
    main()
