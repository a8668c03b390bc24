"""Study files: what a sweep varies and its cases (one case run: ``study_run``).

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

A registered study kind's key (``study_kinds``) makes each case something else:
``identify = true`` (registered by the identification package) takes no scenarios
and no controllers (nor [model], nor compensation: the campaign finds its own
maps), and each case runs the campaign of ``gantry-twin identify`` on its machine
(params, realism, seed and [true] or [sample.true] as above): one row of
identified values, standard errors, bias bounds, intervals, z and coverage per
value; the summary is the calibration's (z's spread, coverage, interval
half-width over the RMS error, per value).

Errors are relative to the nominal machine: [true] changes the machine while
the controllers keep believing the nominal values (an unknown payload), [model]
changes what they believe. ``grid = "full"`` takes every combination of the
[model] and [true] values; ``"one-at-a-time"`` varies one symbol at a time, the
others nominal. A case is one scenario, one seed and one (model, true) point;
every controller of the study runs it on the same set-points.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from gantry_twin.controllers import check_controller
from gantry_twin.controllers.compensation import Compensation, load_compensation
from gantry_twin.controllers.fmu import is_fmu_spec, split_fmu_spec
from gantry_twin.models import TABLE_I, GantryParameters, load_parameters
from gantry_twin.models.realism import EXACT, Realism, parse_realism
from gantry_twin.models.validation import check_keys, check_number, read_toml

from .cases import MAX_CASES, Case, Cases, FullGrid, Point, Points, Sample, count_text
from .scenarios import get_scenario
from .study_kinds import STUDY_KINDS, StudyKind

__all__ = ["MAX_CASES", "Case", "Study", "StudyFileError", "load_study"]

_KEYS = ("name", "scenarios", "controllers", "params", "realism", "seeds", "phases", "grid",
         "compensation", "model", "true", "sample")
_REQUIRED = ("name", "scenarios", "controllers")
_SYMBOLS = tuple(TABLE_I.as_dict())
CHECKED_POINTS = 2000
"""Points of a study whose machines are checked when the file is read (about 0.7 s);
a larger study's other points are checked by the case that runs them."""


class StudyFileError(ValueError):
    """A study file could not be used; the message names the file and the key."""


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
    cases: Cases
    model_symbols: tuple[str, ...]
    true_symbols: tuple[str, ...]
    source: dict[str, Any]
    compensation: Compensation | None = None
    kind: type[StudyKind] | None = None

    @functools.cached_property
    def digest(self) -> str:
        """A hash of everything that sets the study's numbers (sha256 of canonical JSON)."""
        text = json.dumps(self.source, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def machine(self, case: Case) -> tuple[GantryParameters, GantryParameters]:
        """(the machine, what the controllers believe) of ``case``; ``ValueError`` naming
        the parameter when either is not a plausible parameter set."""
        return self.machine_at((case.model, case.true))

    def machine_at(self, point: Point) -> tuple[GantryParameters, GantryParameters]:
        """(the machine, what the controllers believe) at a (model, true) ``point``."""
        nominal = self.params.as_dict()
        model_errors, true_errors = dict(point[0]), dict(point[1])
        true = {k: v * (1.0 + true_errors.get(k, 0.0)) for k, v in nominal.items()}
        model = {k: v * (1.0 + model_errors.get(k, 0.0)) for k, v in nominal.items()}
        return GantryParameters(**true), GantryParameters(**model)

    def lean(self) -> Study:
        """This study without its cases: all a worker needs to run one (a few kB, where
        a large sample's cases weigh megabytes)."""
        return dataclasses.replace(self, cases=Cases(self.scenarios, self.seeds, ()))

    def realism_of(self, case: Case) -> Realism:
        """The realism of ``case``: the study's, the seeded fields of its phenomena (detent
        and friction phases) drawn from the case's seed when the study asks for it."""
        if not self.seeded_phases or case.seed is None:
            return self.realism
        rng = np.random.default_rng(case.seed)
        changes: dict[str, Any] = {}
        for phenomenon in self.realism.sections:
            drawn = {field: tuple(float(p) for p in rng.uniform(
                0.0, 2.0 * math.pi, len(getattr(phenomenon, field))))
                for field in phenomenon.seeded}
            if drawn:
                changes[phenomenon.section] = dataclasses.replace(phenomenon, **drawn)
        return self.realism.replace(**changes)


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
          one_at_a_time: bool) -> Sequence[Point]:
    """(model errors, true errors) points, each as (symbol, error) pairs in file order."""
    axes = tuple([("model", s, v) for s, v in model.items()]
                 + [("true", s, v) for s, v in true.items()])
    if not axes:
        return (((), ()),)
    if not one_at_a_time:
        return FullGrid(axes)
    points: list[Point] = [((), ())]
    seen = set(points)
    for kind, symbol, values in axes:
        for value in values:
            pair = ((symbol, value),)
            point: Point = (pair, ()) if kind == "model" else ((), pair)
            if value != 0.0 and point not in seen:
                seen.add(point)
                points.append(point)
    return tuple(points)


@dataclasses.dataclass(frozen=True)
class _SampleSpec:
    """A [sample] table, checked; its points are drawn only once the study's size is."""

    n: int
    seed: int
    columns: tuple[tuple[str, str], ...]
    bounds: tuple[tuple[float, float], ...]

    def draw(self) -> Sample:
        """n points, uniform within the bounds (the same numbers as drawing them one by one,
        point after point, model then true, in file order)."""
        rng = np.random.default_rng(self.seed)
        low = np.array([b[0] for b in self.bounds], dtype=float)
        high = np.array([b[1] for b in self.bounds], dtype=float)
        return Sample(self.columns, rng.uniform(low, high, size=(self.n, len(self.bounds))))


def _sample_spec(sample: Any, context: str) -> _SampleSpec:
    if not isinstance(sample, dict):
        raise ValueError(f"{context}[sample] must be a table")
    unknown = set(sample) - {"n", "seed", "model", "true"}
    if unknown:
        raise ValueError(f"{context}[sample] unknown key '{sorted(unknown)[0]}' "
                         "(known: n, seed, model, true)")
    check_keys([k for k in sample if k in ("n", "seed")], ("n", "seed"), "key",
               f"{context}[sample] ")
    n, seed = sample["n"], sample["seed"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_CASES:
        raise ValueError(f"{context}[sample] 'n' must be an integer in 1..{MAX_CASES}, "
                         f"got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{context}[sample] 'seed' must be an integer >= 0, got {seed!r}")
    columns, bounds = [], []
    for kind in ("model", "true"):
        for symbol, pair in _relative(sample.get(kind, {}), f"sample.{kind}", context).items():
            if len(pair) != 2 or not pair[0] < pair[1]:
                raise ValueError(f"{context}[sample.{kind}] '{symbol}' must be [low, high]")
            columns.append((kind, symbol))
            bounds.append((pair[0], pair[1]))
    return _SampleSpec(n, seed, tuple(columns), tuple(bounds))


def _check_size(scenarios: Sequence[str], seeds: Sequence[int | None], grid: Sequence[Point],
                sample: _SampleSpec | None) -> None:
    """Refuses a study of more than MAX_CASES cases, counted from its axes alone."""
    points = len(grid) + (sample.n if sample is not None else 0)
    count = len(scenarios) * len(seeds) * points
    if count > MAX_CASES:
        raise ValueError(f"{count_text(count)} cases ({len(scenarios)} scenarios x "
                         f"{len(seeds)} seeds x {count_text(points)} points), more than the "
                         f"{MAX_CASES} a study may have: vary fewer symbols or values, or "
                         "split the study")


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
    known = _KEYS + tuple(STUDY_KINDS)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown key '{unknown[0]}' (known: {', '.join(known)}; study "
                         "kinds such as identify are registered by their packages: "
                         "gantry_twin.identification)")
    kind = _kind(values)
    for key in ("name",) if kind else _REQUIRED:
        if key not in values:
            raise ValueError(f"missing key '{key}'")
    name = values["name"]
    if not isinstance(name, str) or not name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"'name' must be letters, digits, '-' or '_', got {name!r}")
    names = (kind.scenario,) if kind else _strings("scenarios", values["scenarios"], "")
    controllers = (kind.controller,) if kind else tuple(
        _resolve(c, folder, ".py") for c in _strings("controllers", values["controllers"], ""))
    seeds = _seeds(values.get("seeds"))
    phases = values.get("phases", "fixed")
    if phases not in ("fixed", "seeded"):
        raise ValueError(f"'phases' must be 'fixed' or 'seeded', got {phases!r}")
    grid_kind = values.get("grid", "full")
    if grid_kind not in ("full", "one-at-a-time"):
        raise ValueError(f"'grid' must be 'full' or 'one-at-a-time', got {grid_kind!r}")
    model = _relative(values.get("model", {}), "model", "")
    true = _relative(values.get("true", {}), "true", "")
    grid = _grid(model, true, grid_kind == "one-at-a-time")
    sample = None if "sample" not in values else _sample_spec(values["sample"], "")
    if kind and sample is not None and any(k == "model" for k, _ in sample.columns):
        raise ValueError(f"[sample.model] has no place in a study with {kind.key} = true: "
                         "no controller believes a model (vary [sample.true])")
    if sample is not None and not (model or true):
        grid = ()  # the sample replaces the lone nominal point
    _check_size(names, seeds, grid, sample)
    scenarios = names if kind else tuple(_resolve(s, folder, ".toml") for s in names)
    loaded = [] if kind else [get_scenario(s) for s in scenarios]
    for controller in () if kind else controllers:
        check_controller(controller)
    params = TABLE_I if "params" not in values else load_parameters(
        folder / _string("params", values["params"]))
    realism = EXACT if "realism" not in values else parse_realism(
        _resolve(_string("realism", values["realism"]), folder, ".toml"))
    compensation = None if "compensation" not in values else load_compensation(
        folder / _string("compensation", values["compensation"]))
    source = {**values, "params": params.as_dict(), "realism": realism.as_dict(),
              "scenarios": [s.__repr__() for s in loaded] or list(scenarios),
              "controllers": list(controllers),
              "compensation": None if compensation is None else compensation.as_dict()}
    points = Points((grid,) if sample is None else (grid, sample.draw()))
    study = Study(name, scenarios, controllers, params, realism, seeds, phases == "seeded",
                  Cases(scenarios, seeds, points), *_symbols(grid, sample), source,
                  compensation, kind)
    _check_machines(study, grid)
    return study


def _kind(values: dict[str, Any]) -> type[StudyKind] | None:
    """The study kind a registered key turns on, and the keys it must leave out."""
    on = []
    for key, kind in STUDY_KINDS.items():
        if key in values:
            if not isinstance(values[key], bool):
                raise ValueError(f"'{key}' must be true or false, got {values[key]!r}")
            if values[key]:
                on.append(kind)
    if len(on) > 1:
        raise ValueError(f"'{on[0].key}' and '{on[1].key}' cannot both be true")
    for key in on[0].excludes if on else ():
        if key in values:
            raise ValueError(f"'{key}' has no place in a study with {on[0].key} = true "
                             f"({on[0].describe})")
    return on[0] if on else None


def scenario_name(study: Study, name: str) -> str:
    """The name rows carry for ``study``'s scenario ``name`` (a built-in, a file, a kind's)."""
    return name if study.kind is not None else get_scenario(name).name


def _check_machines(study: Study, grid: Sequence[Point]) -> None:
    """Every machine and model must be a plausible parameter set: the first CHECKED_POINTS
    points, and every corner of a full grid (each axis at its lowest or highest value)."""
    points = study.cases.points
    for i in range(min(len(points), CHECKED_POINTS)):
        study.machine_at(points[i])
    if isinstance(grid, FullGrid) and len(grid.axes) <= 10:
        corners = FullGrid(tuple((kind, symbol, tuple(sorted({min(v), max(v)})))
                                 for kind, symbol, v in grid.axes))
        for corner in corners:
            study.machine_at(corner)


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"'{key}' must be a file name or a name")
    return value


def _resolve(name: str, folder: pathlib.Path, suffix: str) -> str:
    """A built-in name stays as it is; a file (``.toml``, ``FILE.py:NAME``, ``FILE.fmu``,
    ``FILE.fmu:MAP.toml``) becomes absolute."""
    if suffix == ".py" and is_fmu_spec(name):
        fmu, mapping = split_fmu_spec(name)
        return ":".join(str((folder / part).resolve()) for part in (fmu, mapping) if part)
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


def _symbols(grid: Sequence[Point], sample: _SampleSpec | None
             ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The model and the true symbols some point varies, each sorted."""
    found: dict[str, set[str]] = {"model": set(), "true": set()}
    if isinstance(grid, FullGrid):
        for kind, symbol, _ in grid.axes:
            found[kind].add(symbol)
    else:
        for model, true in grid:
            found["model"].update(s for s, _ in model)
            found["true"].update(s for s, _ in true)
    for kind, symbol in () if sample is None else sample.columns:
        found[kind].add(symbol)
    return tuple(sorted(found["model"])), tuple(sorted(found["true"]))
