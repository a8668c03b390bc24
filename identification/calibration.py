"""Calibration of the campaign's uncertainty: coverage and z over seeds.

:func:`campaign_case` runs what ``gantry-twin identify`` runs (the maps first when
realism is on, then the campaign with its bias passes; not the friction dynamics, which
only feed forward) for one machine, realism
and seed, and returns a flat row: per reported value its identified value,
standard error, bias bound, interval, true value, z and whether the interval
covers the truth, and the maps found. :func:`summarise` turns rows over seeds
into, per value, the standard deviation of z, the coverage, and the median
interval half-width over the RMS error.

    python -m gantry_twin.identification.calibration --machine other \\
        --realism encoder --seeds 16 --jobs 2 --json out/calibration_encoder.json
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.models import TABLE_I, UNTUNED, GantryParameters, load_parameters
from gantry_twin.models.realism import Realism, parse_realism
from gantry_twin.twin import GantryTwin
from gantry_twin.twin.study_kinds import StudyKind, register_study_kind

from .bench import Bench
from .campaign import SPLITS, run_campaign
from .comparison import SUM_LABELS, comparison

__all__ = ["ENCODER_INTERVAL", "UNTUNED", "CampaignStudy", "campaign_bench", "campaign_case",
           "summarise"]

ENCODER_INTERVAL = 20
"""Ticks per fitted interval with noisy encoders (2 ms means, as an engineer filters such
data); 1 with exact encoders."""

IDENTIFIED = tuple(k for k in GantryParameters.symbols()
                   if k not in SPLITS and k not in ("L_b", "L_h")) + tuple(SUM_LABELS)
"""Values the calibration judges: every identifiable Table I symbol and the measured sums
(the split flexures are only their sums; L_b and L_h are given)."""


def campaign_bench(params: GantryParameters, realism: Realism, seed: int | None,
                   compensation: Any = None) -> Bench:
    """The bench ``identify`` uses: a twin of ``params`` under ``realism``, the drives'
    settings known, ENCODER_INTERVAL means when the encoders are noisy."""
    interval = 1 if realism.encoder is None else ENCODER_INTERVAL
    return Bench(GantryTwin(params, realism=realism, seed=seed), params.L_b, params.L_h,
                 interval=interval, compensation=compensation, drive=realism.drive)


def _maps(params: GantryParameters, realism: Realism, seed: int | None
          ) -> tuple[Any, dict[str, Any]]:
    """The detent and friction maps ``identify`` finds first (its friction dynamics only
    feed forward, the campaign does not use them)."""
    from .maps import identify_maps

    bench = Bench(GantryTwin(params, realism=realism, seed=seed), params.L_b, params.L_h,
                  drive=realism.drive)
    fits = identify_maps(bench)
    return fits.compensation, fits.as_json(realism)


def _map_columns(document: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for kind in ("cogging", "friction"):
        out[f"maps.{kind}"] = ",".join(sorted(document[kind]))
        for axis, entry in document[kind].items():
            for key, value in entry.items():
                if key == "true":
                    out.update({f"maps.{kind}.{axis}.true.{k}": v for k, v in value.items()})
                else:
                    out[f"maps.{kind}.{axis}.{key}"] = value
        for axis, test in document["significance"][kind].items():
            out[f"maps.{kind}.{axis}.p_value"] = test["p_value"]
    return out


def campaign_case(params: GantryParameters, realism: str | Realism, seed: int | None
                  ) -> dict[str, Any]:
    """One identification campaign as a flat row (the study key's case).

    Columns ``{key}.{field}`` for every value of :func:`comparison` (Table I symbols and
    the measured sums by their short names), fields identified, std_error, dof,
    bias_bound, lo, hi, true, z, covered; ``maps.*`` with the maps found when realism is on;
    ``seed``, ``realism``, ``wall_time_s``.
    """
    real = parse_realism(realism) if isinstance(realism, str) else realism
    row: dict[str, Any] = {"seed": seed, "realism": ",".join(real.active) or "exact"}
    compensation = None
    if real.active:
        compensation, document = _maps(params, real, seed)
        row.update(_map_columns(document))
    campaign = run_campaign(campaign_bench(params, real, seed, compensation))
    result = comparison(campaign, params)
    labels = {label: key for key, label in SUM_LABELS.items()}
    for group in ("parameters", "measured"):
        for label, entry in result[group].items():
            key = labels.get(label, label)
            lo, hi = entry["interval_95"]
            row.update({f"{key}.identified": entry["identified"],
                        f"{key}.std_error": entry["std_error"], f"{key}.dof": entry["dof"],
                        f"{key}.bias_bound": entry["bias_bound"], f"{key}.lo": lo,
                        f"{key}.hi": hi, f"{key}.true": entry["true"],
                        f"{key}.z": entry["z"], f"{key}.covered": entry["covered"],
                        f"{key}.correction": entry["bias_correction"]})
            for part, value in entry["bias_from"].items():
                row[f"{key}.bias.{part}"] = value
            if "eq21_allowance" in entry:
                row[f"{key}.eq21_allowance"] = entry["eq21_allowance"]
                row[f"{key}.rel_error"] = entry["rel_error"]
    row["wall_time_s"] = campaign.wall_time_s
    return row


def summarise(rows: Sequence[dict[str, Any]], keys: Sequence[str] = IDENTIFIED
              ) -> dict[str, dict[str, float]]:
    """Per value over ``rows``: ``z_std`` (sample standard deviation of z), ``coverage``
    (fraction of intervals covering the truth), ``half_width_over_rms`` (median interval
    half-width over the RMS error), ``rms_rel`` (RMS error relative to the truth) and
    ``misses`` (seeds whose interval missed; a study's cases, "case N", where its seeds repeat)."""
    seeds = [r["seed"] for r in rows]
    by_seed = len(set(seeds)) == len(seeds)
    out = {}
    for key in keys:
        true = np.array([r[f"{key}.true"] for r in rows])
        value = np.array([r[f"{key}.identified"] for r in rows])
        z = np.array([math.nan if r[f"{key}.z"] is None else r[f"{key}.z"] for r in rows])
        half = np.array([(r[f"{key}.hi"] - r[f"{key}.lo"]) / 2.0 for r in rows])
        rms = float(np.sqrt(np.mean((value - true) ** 2)))
        out[key] = {
            "z_std": float(np.std(z, ddof=1)) if len(rows) > 1 else math.nan,
            "z_mean": float(np.mean(z)),
            "coverage": float(np.mean([r[f"{key}.covered"] for r in rows])),
            "half_width_over_rms": float(np.median(half) / rms) if rms > 0 else math.inf,
            "rms_rel": rms / abs(float(true[0])) if true[0] != 0 else rms,
            "misses": [r["seed"] if by_seed else f"case {r['case']}" for r in rows
                       if not r[f"{key}.covered"]]}
    return out


def markdown(summary: dict[str, dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    lines = ["| value | z std | z mean | coverage | median half-width / RMS error | "
             "RMS error | missed on seeds |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for key, s in summary.items():
        lines.append(f"| {key} | {s['z_std']:.2f} | {s['z_mean']:+.2f} | {s['coverage']:.3g} | "
                     f"{s['half_width_over_rms']:.2f} | {100 * s['rms_rel']:.3f} % | "
                     f"{', '.join(map(str, s['misses'])) or '-'} |")
    return "\n".join(lines) + "\n"


class CampaignStudy(StudyKind):
    """``identify = true`` in a study file: each case is :func:`campaign_case` on the
    case's machine, realism and seed; the summary :func:`summarise`, per value."""

    key = "identify"
    scenario = "identify"
    controller = "campaign"
    describe = "the identification campaign on each machine"
    run = staticmethod(campaign_case)
    summarise = staticmethod(summarise)

    @staticmethod
    def markdown(summary: dict[str, Any]) -> str:
        return ("Per identified value over the cases: z = (identified - true) / std error, "
                "its spread and mean; the share of 95 % intervals holding the true value; the "
                "median interval half-width over the RMS error; the seeds missed:\n\n"
                + markdown(summary))


register_study_kind(CampaignStudy)


def _case(job: tuple[GantryParameters, str, int]) -> dict[str, Any]:
    return campaign_case(*job)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--machine", default="other",
                        help="'other' (UNTUNED), 'table1', or a parameter TOML file")
    parser.add_argument("--realism", default="encoder")
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=2, choices=(1, 2))
    parser.add_argument("--json", default=None, help="write rows and summary here")
    args = parser.parse_args(argv)
    params = {"other": UNTUNED, "table1": TABLE_I}.get(args.machine) or load_parameters(
        args.machine)
    jobs = [(params, args.realism, s) for s in range(args.first_seed,
                                                      args.first_seed + args.seeds)]
    rows = []
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(_case, jobs):  # each row as it comes, so a long run keeps them
            rows.append(row)
            if args.json is not None:
                with open(f"{args.json}.rows.jsonl", "a") as out:
                    out.write(json.dumps(row) + "\n")
    summary = summarise(rows)
    print(markdown(summary))
    if args.json is not None:
        with open(args.json, "w") as out:
            json.dump({"machine": args.machine, "realism": args.realism,
                       "params": dataclasses.asdict(params), "rows": rows,
                       "summary": summary}, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
