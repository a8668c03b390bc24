"""The README's ballbar under realism, with and without the identified compensation.

    gantry-twin identify --realism paper --seed 1 --save-compensation maps.toml \\
        --save-params identified.toml
    python docs/render_ballbar.py maps.toml identified.toml docs/figures/ballbar_compensation.png

Both controllers believe the identified parameters; the top row runs without the
compensation, the bottom row with it (``run_scenario``, as ``gantry-twin compare
ballbar --realism paper --seed 1 --model-params identified.toml [--compensation
maps.toml]`` runs them).
"""

from __future__ import annotations

import argparse
import pathlib

from gantry_twin.controllers.compensation import load_compensation
from gantry_twin.models import load_parameters
from gantry_twin.models.realism import PAPER_REALISM_TOML, load_realism
from gantry_twin.twin.app.report import ballbar_figure
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import run_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("compensation", type=pathlib.Path)
    parser.add_argument("params", type=pathlib.Path)
    parser.add_argument("out", type=pathlib.Path)
    args = parser.parse_args()
    compensation = load_compensation(args.compensation)
    params = load_parameters(args.params)
    realism = load_realism(PAPER_REALISM_TOML)
    runs, titles = [], []
    for fed, label in ((None, "without"), (compensation, "with compensation")):
        for controller in ("independent", "decoupled"):
            runs.append(run_scenario(get_scenario("ballbar"), controller, realism=realism,
                                     seed=1, model_params=params, compensation=fed))
            titles.append(f"{controller}, {label}")
    ballbar_figure(args.out, runs, gain=4e3, titles=titles, columns=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
