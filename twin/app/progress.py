"""Progress bars of the long commands: tqdm on a terminal, plain lines elsewhere."""

from __future__ import annotations

import sys
from typing import Any

from gantry_twin.models import GantryParameters

__all__ = ["experiments_with_progress", "with_progress"]


def with_progress(total: int, description: str, unit: str, work: Any) -> Any:
    """Runs ``work(progress)`` under a progress bar on stderr; ``progress(name)`` ticks it.

    On a terminal, a tqdm bar; into a file or a pipe, a plain line at each quarter.
    """
    from tqdm import tqdm

    if not sys.stderr.isatty():
        count = [0]
        marks = {max(1, round(total * q / 4)) for q in (1, 2, 3, 4)}

        def line(name: str) -> None:
            count[0] += 1
            if count[0] in marks:
                print(f"{description}: {count[0]}/{total} {unit}s done ({name})",
                      file=sys.stderr)

        return work(line)

    with tqdm(total=total, desc=description, unit=unit, file=sys.stderr, leave=True) as bar:
        def done(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update()

        return work(done)


def experiments_with_progress(params: GantryParameters,
                              model: GantryParameters | None = None, **machine: Any) -> Any:
    """The paper's three experiments with every controller, under a progress bar."""
    from .paper import CLAIMS, built_ins, run_experiments

    total = len({claim.scenario for claim in CLAIMS}) * len(built_ins())
    return with_progress(total, "experiments", "run",
                          lambda done: run_experiments(params, model, progress=done, **machine))
