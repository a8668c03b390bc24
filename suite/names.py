"""The suite's names, free of imports (Gymnasium registers them without loading the twin)."""

from __future__ import annotations

__all__ = ["RANDOM_MOVES", "TASKS"]

RANDOM_MOVES = "random-moves"
TASKS = ("p2p-sync", "p2p-diagonal", "ballbar", RANDOM_MOVES)
"""The named tasks (any scenario file is one too)."""
