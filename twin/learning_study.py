"""``learn = true`` in a study file: each case is iterative learning on one machine.

A case learns, on its machine (the study's parameters, realism and seed: under
``phases = "seeded"`` the detent and friction phases are the seed's), every
structure of :data:`STRUCTURES` on every controller of :data:`CONTROLLERS` and
scenario of :data:`SCENARIOS`, for :data:`TRIALS` trials each (``twin.learning``),
the FRF measured once per scenario and controller. Its row holds
:func:`twin.learning.session_row` of each session under the prefix
``{scenario}.{controller}.{structure}.``. The summary answers the question of
docs/learning.md per scenario: the medians over the machines of the error left
after learning, per pairing, and how often decoupling plus its learning ends
below the baseline plus its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import BASELINE, CANDIDATE
from gantry_twin.controllers.ilc import STRUCTURES
from gantry_twin.models import GantryParameters
from gantry_twin.models.realism import Realism

from .learning import LEARNING_EXCITATION, frf_position, learn, session_row
from .scenarios import get_scenario
from .session import measure_loops
from .study_kinds import StudyKind, register_study_kind

__all__ = ["CONTROLLERS", "SCENARIOS", "TRIALS", "LearningStudy", "learning_case",
           "summarise"]

SCENARIOS = ("p2p-sync", "p2p-diagonal", "ballbar")
CONTROLLERS = (BASELINE, CANDIDATE)
TRIALS = 10
HEADLINE = {"p2p-sync": "peak_tracking_error_m", "p2p-diagonal": "peak_tracking_error_m",
            "ballbar": "max_radius_error_m"}
"""The error each scenario's summary compares (the issue's: tracking, or the ballbar's)."""
_SHARED = ("scenario", "controller", "ilc", "seed")


def learning_case(params: GantryParameters, realism: Realism, seed: int | None, *,
                  scenarios: Sequence[str] = SCENARIOS,
                  controllers: Sequence[str] = CONTROLLERS,
                  structures: Sequence[str] = STRUCTURES, trials: int = TRIALS
                  ) -> dict[str, Any]:
    """Every learning session on the machine ``params`` as one flat row."""
    row: dict[str, Any] = {"seed": seed, "realism": ",".join(realism.active) or "exact"}
    for name in scenarios:
        scenario = get_scenario(name)
        for controller in controllers:
            frf = measure_loops(controller, params=params, y=frf_position(scenario),
                                excitation=LEARNING_EXCITATION, analysed=False,
                                realism=realism, seed=seed).data
            for structure in structures:
                session = learn(scenario, controller, structure, trials, params=params,
                                realism=realism, seed=seed, frf=frf)
                prefix = f"{name}.{controller}.{structure}."
                row.update({prefix + key: value for key, value in session_row(session).items()
                            if key not in _SHARED})
    return row


def _median(rows: Sequence[dict[str, Any]], key: str) -> float:
    values = [r[key] for r in rows if isinstance(r.get(key), float) and math.isfinite(r[key])]
    return float(np.median(values)) if values else math.nan


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per scenario and pairing (controller.structure): the medians over the machines of
    trial 0's and the last trial's headline error, m, their ratio, the largest
    convergence figure and the error 2-norm's ratio after :data:`TRIALS` trials; per
    scenario, the share of machines where the best decoupled pairing ends below the
    best independent one."""
    out: dict[str, Any] = {}
    for scenario, metric in HEADLINE.items():
        pairs = sorted({key.split(".")[1] + "." + key.split(".")[2] for r in rows for key in r
                        if key.startswith(scenario + ".") and key.endswith(".status")})
        if not pairs:
            continue
        entry: dict[str, Any] = {"metric": metric, "pairs": {}}
        for pair in pairs:
            p = f"{scenario}.{pair}."
            entry["pairs"][pair] = {
                "trial0": _median(rows, p + f"trial0.{metric}"),
                "last": _median(rows, p + f"last.{metric}"),
                "ratio": _median(rows, p + f"ratio.{metric}"),
                "figure": _median([{"f": max(v for k, v in r.items()
                                             if k.startswith(p + "convergence."))}
                                   for r in rows if p + "status" in r], "f"),
                "norm": _median([{"r": r[p + f"error_2norm_m.{TRIALS}"] / r[p + "error_2norm_m.0"]}
                                 for r in rows if p + f"error_2norm_m.{TRIALS}" in r], "r"),
                "n": sum(1 for r in rows if r.get(p + "status") == "ok")}
        entry["decoupled_wins"] = _wins(rows, scenario, metric)
        out[scenario] = entry
    return out


def _wins(rows: Sequence[dict[str, Any]], scenario: str, metric: str) -> float:
    """Share of machines where the best decoupled pairing's last error is below the best
    independent one's."""
    def best(row: dict[str, Any], controller: str) -> float:
        values = [v for k, v in row.items() if k.startswith(f"{scenario}.{controller}.")
                  and k.endswith(f".last.{metric}") and math.isfinite(v)]
        return min(values) if values else math.nan

    pairs = [(best(r, CANDIDATE), best(r, BASELINE)) for r in rows]
    pairs = [(d, i) for d, i in pairs if math.isfinite(d) and math.isfinite(i)]
    return sum(d < i for d, i in pairs) / len(pairs) if pairs else math.nan


def markdown(summary: dict[str, Any]) -> str:
    """The summary as one Markdown table per scenario."""
    lines = []
    for scenario, entry in summary.items():
        lines += [f"`{scenario}`, {entry['metric']} (µm), median over the machines; decoupled "
                  f"learning ends below independent learning on "
                  f"{100 * entry['decoupled_wins']:.0f} % of them:\n",
                  "| controller.ILC | machines | max convergence figure | trial 0 | "
                  f"trial {TRIALS} | last / trial 0 | error 2-norm, trial {TRIALS} / trial 0 |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
        for pair, s in entry["pairs"].items():
            lines.append(f"| {pair} | {s['n']} | {s['figure']:.2f} | {1e6 * s['trial0']:.3g} | "
                         f"{1e6 * s['last']:.3g} | {s['ratio']:.3f} | {s['norm']:.3f} |")
        lines.append("")
    return "\n".join(lines) + "\n"


class LearningStudy(StudyKind):
    """``learn = true``: each case is :func:`learning_case` on the case's machine."""

    key = "learn"
    scenario = "learn"
    controller = "ilc"
    describe = "iterative learning of every controller, structure and scenario on each machine"
    run = staticmethod(learning_case)
    summarise = staticmethod(summarise)
    markdown = staticmethod(markdown)


register_study_kind(LearningStudy)
