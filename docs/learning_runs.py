"""The measurements of docs/learning.md: ILC on the twin, exact and under `--realism paper`.

    python docs/learning_runs.py --out learning_rows.jsonl --seeds 1 2 3 4 --workers 2
    python docs/learning_runs.py --summary learning_rows.jsonl
    python docs/learning_runs.py --study out/learning/results.parquet   # a sweep's

``--study`` reads what ``gantry-twin sweep studies/learning.toml`` wrote and prints, per
scenario, controller and structure, the medians over the machines of the peak
synchronisation error (and the ballbar's radius error) at trial 0 and trial 10, and of
the error 2-norm at trials 1, 2, 3, 5 and 10 over trial 0's (the study's own
summary.md has the tracking error and the convergence figures).

A unit is one scenario, one controller and one machine (the exact twin, or the
paper's realism with its detent and friction phases drawn from the seed as
``studies/realism.toml`` draws them): its FRF is measured once and each of the
three structures learns for 10 trials on it (``twin.learning``). With
``--payload`` the feedforward each learned is also replayed on the same machine
with the payload 1.5 times heavier (the controller still believing Table I),
beside that machine without it. Rows are appended as JSON lines as units
finish; a rerun skips the units already in the file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import statistics
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from gantry_twin.controllers.ilc import STRUCTURES
from gantry_twin.models import TABLE_I
from gantry_twin.models.realism import EXACT
from gantry_twin.twin.learning import LEARNING_EXCITATION, frf_position, learn, session_row
from gantry_twin.twin.scenarios import get_scenario
from gantry_twin.twin.session import measure_loops, run_scenario

SCENARIOS = ("p2p-sync", "p2p-diagonal", "ballbar")
CONTROLLERS = ("independent", "decoupled")
TRIALS = 10
STUDY = pathlib.Path(__file__).resolve().parent.parent / "studies" / "realism.toml"


def _machine(seed: int | None) -> Any:
    if seed is None:
        return EXACT
    from gantry_twin.twin.study import Case, load_study

    return load_study(STUDY).realism_of(Case(0, "", seed, (), ()))


def unit(scenario_name: str, controller: str, seed: int | None, payload: bool
         ) -> list[dict[str, Any]]:
    """Every structure on one scenario, controller and machine: one row each."""
    scenario = get_scenario(scenario_name)
    realism = _machine(seed)
    frf = measure_loops(controller, y=frf_position(scenario), excitation=LEARNING_EXCITATION,
                        analysed=False, realism=realism, seed=seed).data
    heavy = dataclasses.replace(TABLE_I, m_h=1.5 * TABLE_I.m_h)
    rows = []
    for structure in STRUCTURES:
        session = learn(scenario, controller, structure, TRIALS, realism=realism, seed=seed,
                        frf=frf)
        row = session_row(session)
        row["realism"] = "exact" if seed is None else "paper"
        if payload:
            noise = session.last.noise_seed
            for label, samples in (("heavy_none", None), ("heavy_learned",
                                                          session.last.feedforward)):
                run = run_scenario(scenario, controller, params=heavy, model_params=TABLE_I,
                                   realism=realism, seed=noise, feedforward=samples)
                for key in ("peak_tracking_error_m", "peak_sync_error_m",
                            "max_radius_error_m"):
                    if key in run.metrics:
                        row[f"{label}.{key}"] = run.metrics[key]
        rows.append(row)
    return rows


def _key(row: dict[str, Any]) -> tuple[Any, ...]:
    return row["scenario"], row["controller"], row["realism"], row["seed"]


def run(out: pathlib.Path, seeds: list[int], workers: int, payload_seeds: int) -> None:
    done = set()
    if out.exists():
        done = {_key(json.loads(line)) for line in out.read_text().splitlines() if line}
    todo = [(s, c, seed) for seed in [None, *seeds] for s in SCENARIOS for c in CONTROLLERS
            if (s, c, "exact" if seed is None else "paper", seed) not in done]
    with ProcessPoolExecutor(max_workers=min(workers, 2)) as pool, out.open("a") as file:
        futures = [pool.submit(unit, s, c, seed,
                               seed is None or seed in seeds[:payload_seeds])
                   for s, c, seed in todo]
        for future in futures:
            for row in future.result():
                file.write(json.dumps(row) + "\n")
                file.flush()
                print(row["scenario"], row["controller"], row["ilc"], row["seed"],
                      f"{row.get('ratio.peak_tracking_error_m', 0):.3f}", flush=True)


def summary(path: pathlib.Path) -> None:
    """Median over seeds of each (realism, scenario, controller, structure)."""
    rows = [json.loads(line) for line in path.read_text().splitlines() if line]
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["realism"], row["scenario"], row["controller"], row["ilc"]),
                          []).append(row)
    keys = ("peak_tracking_error_m", "peak_sync_error_m", "max_radius_error_m")
    print("| machine | scenario | controller | ILC | seeds | max convergence figure | "
          "peak tracking (µm), trial 0 -> 10 | peak sync (µm) | ballbar max radius (µm) | "
          "error 2-norm, trial 10 / trial 0 |")
    print("| --- | --- | --- | --- | ---: | ---: | --- | --- | --- | ---: |")
    for group, members in sorted(groups.items()):
        cells = []
        for key in keys:
            if f"trial0.{key}" not in members[0]:
                cells.append("")
                continue
            first = statistics.median(m[f"trial0.{key}"] for m in members) * 1e6
            last = statistics.median(m[f"last.{key}"] for m in members) * 1e6
            cells.append(f"{first:.3g} -> {last:.3g}")
        figure = statistics.median(max(m[k] for k in m if k.startswith("convergence."))
                                   for m in members)
        norm = statistics.median(m[f"error_2norm_m.{TRIALS}"] / m["error_2norm_m.0"]
                                 for m in members)
        print(f"| {' | '.join(group)} | {len(members)} | {figure:.2f} | {' | '.join(cells)} "
              f"| {norm:.3f} |")


def study(path: pathlib.Path) -> None:
    """Medians over a learning study's machines (its results.parquet)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path).to_pylist()
    trials = (1, 2, 3, 5, TRIALS)
    print("| scenario | controller.ILC | machines | peak sync (µm), trial 0 -> 10 | "
          "max radius (µm), trial 0 -> 10 | " + " | ".join(f"2-norm {k}/0" for k in trials)
          + " |")
    print("| --- | --- | ---: | --- | --- |" + " ---: |" * len(trials))
    for scenario in SCENARIOS:
        for controller in CONTROLLERS:
            for structure in STRUCTURES:
                prefix = f"{scenario}.{controller}.{structure}."
                rows = [r for r in table if r.get(prefix + "status") == "ok"]
                if not rows:
                    continue
                cells = []
                for key in ("peak_sync_error_m", "max_radius_error_m"):
                    if rows[0].get(f"{prefix}trial0.{key}") is None:
                        cells.append("")
                        continue
                    first = statistics.median(r[f"{prefix}trial0.{key}"] for r in rows)
                    last = statistics.median(r[f"{prefix}last.{key}"] for r in rows)
                    cells.append(f"{first * 1e6:.3g} -> {last * 1e6:.3g}")
                norms = [statistics.median(r[f"{prefix}error_2norm_m.{k}"]
                                           / r[f"{prefix}error_2norm_m.0"] for r in rows)
                         for k in trials]
                print(f"| {scenario} | {controller}.{structure} | {len(rows)} | "
                      f"{' | '.join(cells)} | {' | '.join(f'{n:.3f}' for n in norms)} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path)
    parser.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--payload-seeds", type=int, default=2,
                        help="replay on the heavier payload for the exact twin and this many seeds")
    parser.add_argument("--summary", type=pathlib.Path)
    parser.add_argument("--study", type=pathlib.Path, help="a learning study's results.parquet")
    args = parser.parse_args()
    if args.summary is not None:
        summary(args.summary)
    if args.study is not None:
        study(args.study)
    if args.out is not None:
        run(args.out, args.seeds, args.workers, args.payload_seeds)


if __name__ == "__main__":
    main()
