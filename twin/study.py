"""Study files: what a sweep varies, its cases, and one case run.

A study is a TOML file (validated like every input; paths relative to it)::

    name = "mass-error"
    scenarios = ["p2p-sync", "ballbar"]          # built-in names or scenario files
    controllers = ["independent", "decoupled"]   # the first is the baseline
    params = "machine.toml"                       # optional: the nominal machine
    realism = "paper"                             # optional, as --realism
    seeds = [1, 2, 3]                             # optional realism seeds
    phases = "seeded"                             # optional: detent and friction
                                                  # phases drawn from each seed
    grid = "one-at-a-time"                        # optional, default "full"
    compensation = "maps.toml"                    # optional: detent and friction maps
                                                  # fed forward to every controller

    [model]   # what the controllers believe: relative errors on the nominal values
    m_h = [-0.3, 0.0, 0.3]
    [true]    # variations of the machine itself, same form
    m_h = [0.0, 0.5]
    [sample]  # optional Monte Carlo: n cases, uniform relative errors, seeded
    n = 200
    seed = 7
    model = { m_h = [-0.3, 0.3] }

Errors are relative to the nominal machine: [true] changes the machine while
the controllers keep believing the nominal values (an unknown payload), [model]
changes what they believe. ``grid = "full"`` takes every combination of the
[model] and [true] values; ``"one-at-a-time"`` varies one symbol at a time, the
others nominal. A case is one scenario, one seed and one (model, true) point;
every controller of the study runs it on the same set-points.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import pathlib
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import check_controller
from gantry_twin.controllers.compensation import Compensation, load_compensation
from gantry_twin.models import TABLE_I, GantryParameters, load_parameters
from gantry_twin.models.realism import EXACT, Realism, parse_realism
from gantry_twin.models.validation import check_keys, check_number, read_toml

from .scenarios import Scenario, get_scenario

__all__ = ["Case", "Study", "StudyFileError", "load_study", "run_case"]

_KEYS = ("name", "scenarios", "controllers", "params", "realism", "seeds", "phases", "grid",
         "compensation", "model", "true", "sample")
_REQUIRED = ("name", "scenarios", "controllers")
_SYMBOLS = tuple(TABLE_I.as_dict())


class StudyFileError(ValueError):
    """A study file could not be used; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One point of a study: a scenario, a seed, relative errors of model and machine."""

    index: int
    scenario: str
    seed: int | None
    model: tuple[tuple[str, float], ...]
    true: tuple[tuple[str, float], ...]


@dataclasses.dataclass(frozen=True)
class Study:
    """A validated study (see the module); paths resolved against the study file."""

    name: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    params: GantryParameters
    realism: Realism
    seeds: tuple[int | None, ...]
    seeded_phases: bool
    cases: tuple[Case, ...]
    model_symbols: tuple[str, ...]
    true_symbols: tuple[str, ...]
    source: dict[str, Any]
    compensation: Compensation | None = None

    @property
    def digest(self) -> str:
        """A hash of everything that sets the study's numbers (sha256 of canonical JSON)."""
        text = json.dumps(self.source, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def machine(self, case: Case) -> tuple[GantryParameters, GantryParameters]:
        """(the machine, what the controllers believe) of ``case``."""
        nominal = self.params.as_dict()
        true = {k: v * (1.0 + dict(case.true).get(k, 0.0)) for k, v in nominal.items()}
        model = {k: v * (1.0 + dict(case.model).get(k, 0.0)) for k, v in nominal.items()}
        return GantryParameters(**true), GantryParameters(**model)

    def realism_of(self, case: Case) -> Realism:
        """The realism of ``case``: the study's, its detent and friction phases drawn
        from the case's seed when the study asks for it."""
        if not self.seeded_phases or case.seed is None:
            return self.realism
        rng = np.random.default_rng(case.seed)
        changes: dict[str, Any] = {}
        for section in ("cogging", "friction"):
            phenomenon = getattr(self.realism, section)
            if phenomenon is not None:
                phases = tuple(float(p) for p in rng.uniform(0.0, 2.0 * math.pi, 3))
                changes[section] = dataclasses.replace(phenomenon, phase=phases)
        return dataclasses.replace(self.realism, **changes)


def _strings(key: str, value: Any, context: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v
                                                           for v in value):
        raise ValueError(f"{context}'{key}' must be a non-empty list of names")
    if len(set(value)) != len(value):
        raise ValueError(f"{context}'{key}' lists a name twice")
    return tuple(value)


def _relative(table: Any, section: str, context: str) -> dict[str, tuple[float, ...]]:
    if not isinstance(table, dict):
        raise ValueError(f"{context}[{section}] must be a table of symbol = [errors]")
    unknown = sorted(set(table) - set(_SYMBOLS))
    if unknown:
        raise ValueError(f"{context}[{section}] unknown symbol '{unknown[0]}' "
                         f"(known: {', '.join(_SYMBOLS)})")
    out = {}
    for symbol, values in table.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"{context}[{section}] '{symbol}' must be a non-empty list")
        numbers = tuple(check_number(symbol, v, context=f"{context}[{section}] ") for v in values)
        if any(v <= -1.0 for v in numbers):
            raise ValueError(f"{context}[{section}] '{symbol}': a relative error must be > -1")
        out[symbol] = numbers
    return out


def _grid(model: dict[str, tuple[float, ...]], true: dict[str, tuple[float, ...]],
          one_at_a_time: bool) -> list[tuple[tuple[tuple[str, float], ...], ...]]:
    """(model errors, true errors) points, each as sorted (symbol, error) pairs."""
    axes = [("model", s, v) for s, v in model.items()] + [("true", s, v) for s, v in true.items()]
    if not axes:
        return [((), ())]
    if one_at_a_time:
        points = [((), ())]
        for kind, symbol, values in axes:
            for value in values:
                pair = ((symbol, value),)
                point = (pair, ()) if kind == "model" else ((), pair)
                if value != 0.0 and point not in points:
                    points.append(point)
        return points
    points = []
    for combination in itertools.product(*(values for _, _, values in axes)):
        m = tuple((s, v) for (k, s, _), v in zip(axes, combination, strict=True) if k == "model")
        t = tuple((s, v) for (k, s, _), v in zip(axes, combination, strict=True) if k == "true")
        points.append((m, t))
    return points


def _sampled(sample: Any, context: str) -> list[tuple[tuple[tuple[str, float], ...], ...]]:
    if not isinstance(sample, dict):
        raise ValueError(f"{context}[sample] must be a table")
    unknown = set(sample) - {"n", "seed", "model", "true"}
    if unknown:
        raise ValueError(f"{context}[sample] unknown key '{sorted(unknown)[0]}' "
                         "(known: n, seed, model, true)")
    check_keys([k for k in sample if k in ("n", "seed")], ("n", "seed"), "key",
               f"{context}[sample] ")
    n, seed = sample["n"], sample["seed"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100_000:
        raise ValueError(f"{context}[sample] 'n' must be an integer in 1..100000, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{context}[sample] 'seed' must be an integer >= 0, got {seed!r}")
    ranges = {kind: _relative(sample.get(kind, {}), f"sample.{kind}", context)
              for kind in ("model", "true")}
    for kind, table in ranges.items():
        for symbol, bounds in table.items():
            if len(bounds) != 2 or not bounds[0] < bounds[1]:
                raise ValueError(f"{context}[sample.{kind}] '{symbol}' must be [low, high]")
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(n):
        drawn = {kind: tuple((s, float(rng.uniform(*b))) for s, b in table.items())
                 for kind, table in ranges.items()}
        points.append((drawn["model"], drawn["true"]))
    return points


def load_study(path: str | pathlib.Path) -> Study:
    """Reads and validates a study file; :class:`StudyFileError` naming file and key."""
    path = pathlib.Path(path)
    values = read_toml(path, StudyFileError)
    try:
        return _parse(values, path.resolve().parent)
    except StudyFileError:
        raise
    except (ValueError, TypeError) as error:
        raise StudyFileError(f"{path}: {error}") from None


def _parse(values: dict[str, Any], folder: pathlib.Path) -> Study:
    unknown = sorted(set(values) - set(_KEYS))
    if unknown:
        raise ValueError(f"unknown key '{unknown[0]}' (known: {', '.join(_KEYS)})")
    for key in _REQUIRED:
        if key not in values:
            raise ValueError(f"missing key '{key}'")
    name = values["name"]
    if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"'name' must be letters, digits, '-' or '_', got {name!r}")
    scenarios = tuple(_resolve(s, folder, ".toml") for s in _strings("scenarios",
                                                                     values["scenarios"], ""))
    loaded = [get_scenario(s) for s in scenarios]
    controllers = tuple(_resolve(c, folder, ".py") for c in _strings("controllers",
                                                                     values["controllers"], ""))
    for controller in controllers:
        check_controller(controller)
    params = TABLE_I if "params" not in values else load_parameters(
        folder / _string("params", values["params"]))
    realism = EXACT if "realism" not in values else parse_realism(
        _resolve(_string("realism", values["realism"]), folder, ".toml"))
    seeds = _seeds(values.get("seeds"))
    phases = values.get("phases", "fixed")
    if phases not in ("fixed", "seeded"):
        raise ValueError(f"'phases' must be 'fixed' or 'seeded', got {phases!r}")
    grid = values.get("grid", "full")
    if grid not in ("full", "one-at-a-time"):
        raise ValueError(f"'grid' must be 'full' or 'one-at-a-time', got {grid!r}")
    model = _relative(values.get("model", {}), "model", "")
    true = _relative(values.get("true", {}), "true", "")
    points = _grid(model, true, grid == "one-at-a-time")
    if "sample" in values:
        points = points[1:] if not (model or true) else points
        points += _sampled(values["sample"], "")
    study_cases = []
    for scenario, seed, (m, t) in itertools.product(scenarios, seeds, points):
        study_cases.append(Case(len(study_cases), scenario, seed, m, t))
    compensation = None if "compensation" not in values else load_compensation(
        folder / _string("compensation", values["compensation"]))
    source = {**values, "params": params.as_dict(), "realism": realism.as_dict(),
              "scenarios": [s.__repr__() for s in loaded], "controllers": list(controllers),
              "compensation": None if compensation is None else compensation.as_dict()}
    study = Study(name, scenarios, controllers, params, realism, seeds, phases == "seeded",
                  tuple(study_cases), _symbols(points, 0), _symbols(points, 1), source,
                  compensation)
    for case in study.cases:  # every machine and model must be a plausible parameter set
        study.machine(case)
    return study


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"'{key}' must be a file name or a name")
    return value


def _resolve(name: str, folder: pathlib.Path, suffix: str) -> str:
    """A built-in name stays as it is; a file (``.toml``, ``FILE.py:NAME``) becomes absolute."""
    if suffix == ".py" and ".py:" in name:
        file, _, attr = name.rpartition(":")
        return f"{(folder / file).resolve()}:{attr}"
    if name.endswith(suffix):
        return str((folder / name).resolve())
    return name


def _seeds(value: Any) -> tuple[int | None, ...]:
    if value is None:
        return (None,)
    if not isinstance(value, list) or not value or not all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 for s in value):
        raise ValueError("'seeds' must be a non-empty list of integers >= 0")
    return tuple(value)


def _symbols(points: Sequence[tuple[Any, Any]], which: int) -> tuple[str, ...]:
    return tuple(sorted({symbol for point in points for symbol, _ in point[which]}))


_ONE_SIMULATION = threading.Lock()
"""MuJoCo's control callback is one per process: a worker with several threads
runs its cases one after the other."""


def run_case(study: Study, case: Case) -> list[dict[str, Any]]:
    """Every controller of ``study`` on ``case``: one row each (see ``twin.sweep``).

    A controller that faults or raises gets its row with ``status`` saying so;
    the other controllers of the case run all the same.
    """
    from .session import run_scenario

    scenario: Scenario = get_scenario(case.scenario)
    true, model = study.machine(case)
    realism = study.realism_of(case)
    rows = []
    with _ONE_SIMULATION:
        for controller in study.controllers:
            start = time.perf_counter()
            row: dict[str, Any] = _row_keys(study, case, controller, true, model)
            try:
                run = run_scenario(scenario, controller, params=true, model_params=model,
                                   realism=realism, seed=case.seed,
                                   compensation=study.compensation)
                fault = run.recording.fault
                row["status"] = "ok" if fault is None else f"fault:{fault.name}"
                row.update(run.metrics)
            except Exception as error:  # a user's controller may raise anything
                row["status"] = f"error:{type(error).__name__}: {error}"[:200]
            row["wall_s"] = time.perf_counter() - start
            rows.append(row)
    return rows


def _row_keys(study: Study, case: Case, controller: str, true: GantryParameters,
              model: GantryParameters) -> dict[str, Any]:
    row: dict[str, Any] = {"case": case.index, "scenario": get_scenario(case.scenario).name,
                           "controller": controller, "seed": case.seed}
    for symbol in study.model_symbols:
        row[f"model.{symbol}"] = getattr(model, symbol)
    for symbol in study.true_symbols:
        row[f"true.{symbol}"] = getattr(true, symbol)
    return row
