"""A study's folder: ``study.json``, the verified case files, atomic writes, the tables
and their summary.

``DIR/study.json`` names the study a folder holds (its name, the hash of the
study, its number of cases). Each case is ``DIR/cases/INDEX.json``: the schema,
the study's hash, the case's index and parameters, and its rows. A case file
is used only when all of these match the study; any other (truncated, empty,
renamed, of another study or another version) is reported and computed again.
Every file is written whole or not at all: into a scratch file beside it,
then renamed over it.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import re
import tempfile
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .compare import lower_is_better
from .metrics import relative_reduction
from .study import Case, Study, StudyFileError

__all__ = ["SCHEMA", "OutputError", "atomic_write", "check_folder", "missing_ranges", "prepare",
           "read_rows", "summarise", "write_case", "write_tables", "write_text"]

SCHEMA = 1
"""Version of the case files' layout."""
_STATE = "study.json"
_CASE_NAME = re.compile(r"(0|[1-9][0-9]*)\.json")
_SCRATCH = re.compile(r"\..+\.tmp")
_WARNINGS_SHOWN = 10
"""Case files reported one by one; beyond, a count."""


class OutputError(ValueError):
    """An output folder that cannot be written; the message names it."""


def atomic_write(path: pathlib.Path, write: Callable[[pathlib.Path], None]) -> None:
    """``write(scratch)`` then rename ``scratch`` over ``path``: a reader, a crash or a
    full disk never leaves half a file; the scratch file is removed on any failure."""
    scratch = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(scratch)
        os.replace(scratch, path)
    except OSError as error:
        scratch.unlink(missing_ok=True)
        raise _naming(error, path) from error
    except BaseException:
        scratch.unlink(missing_ok=True)
        raise


def _naming(error: OSError, path: pathlib.Path) -> OSError:
    """``error`` naming ``path`` (not the scratch file) and its reason, also when it comes
    from pyarrow, whose errors carry the reason only in their text."""
    found = re.search(r"\[errno (\d+)\] ([^\n]+)", str(error))
    if found is not None:
        return OSError(int(found[1]), found[2].strip(), str(path))
    return OSError(error.errno, error.strerror or str(error) or type(error).__name__, str(path))


def write_text(path: pathlib.Path, text: str) -> None:
    """``text`` into ``path``, atomically (see :func:`atomic_write`)."""
    atomic_write(path, lambda scratch: scratch.write_text(text, encoding="utf-8"))


def check_folder(folder: pathlib.Path) -> None:
    """Creates ``folder`` and proves it writable, or :class:`OutputError` naming it."""
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"'{folder}' is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".gantry-twin-probe-", suffix=".tmp")
        os.close(handle)
        os.unlink(probe)
    except OSError as error:
        raise OutputError(f"'{folder}': cannot write there ({error.strerror})") from None


def _case_files(out: pathlib.Path) -> list[pathlib.Path]:
    cases = out / "cases"
    return sorted(p for p in cases.iterdir() if p.suffix == ".json") if cases.is_dir() else []


def _check_state(study: Study, out: pathlib.Path) -> None:
    """Writes ``study.json`` into a new folder; refuses a folder of another study, or case
    files that no readable ``study.json`` vouches for."""
    state = out / _STATE
    held: Any = None
    if state.is_file():
        try:
            held = json.loads(state.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            held = None
    if not (isinstance(held, dict) and isinstance(held.get("digest"), str)):
        files = _case_files(out)
        if files:
            what = "is unreadable" if state.exists() else "is missing"
            raise StudyFileError(f"{out}: {_STATE} {what} but {out / 'cases'} holds "
                                 f"{len(files)} case files: which study they belong to cannot "
                                 "be checked; use another --out, or delete the folder")
        try:
            write_text(state, json.dumps({"schema": SCHEMA, "name": study.name,
                                          "digest": study.digest, "cases": len(study.cases)},
                                         indent=1))
        except OSError as error:
            raise OutputError(f"'{out}': cannot write {_STATE} there ({error.strerror})"
                              ) from None
        return
    if held["digest"] != study.digest:
        raise StudyFileError(f"{out} holds study '{held.get('name')}' with other content "
                             "(another study or a changed file): use another --out")


def prepare(study: Study, out: pathlib.Path, warn: Callable[[str], None]
            ) -> dict[int, list[dict[str, Any]]]:
    """Creates ``out`` for ``study`` or checks it holds the same study; returns the rows of
    every valid case file by case index, and ``warn``s once per file it cannot use."""
    check_folder(out)
    check_folder(out / "cases")
    _check_state(study, out)
    done: dict[int, list[dict[str, Any]]] = {}
    problems: list[str] = []
    for path in sorted((out / "cases").iterdir()):
        if _SCRATCH.fullmatch(path.name):  # left by a process killed mid-write
            path.unlink(missing_ok=True)
            continue
        match = _CASE_NAME.fullmatch(path.name)
        if match is None or int(match[1]) >= len(study.cases):
            problems.append(f"ignoring {path}: not a case of this study (its files are "
                            f"0.json to {len(study.cases) - 1}.json)")
            continue
        case = study.cases[int(match[1])]
        rows, reason = _verified(path, study, case)
        if rows is None:
            problems.append(f"{path} {reason}: computing case {case.index} again")
        else:
            done[case.index] = rows
    for line in problems[:_WARNINGS_SHOWN]:
        warn(line)
    if len(problems) > _WARNINGS_SHOWN:
        warn(f"... and {len(problems) - _WARNINGS_SHOWN} more files in {out / 'cases'} "
             "not used")
    return done


def _identity(study: Study, case: Case) -> dict[str, Any]:
    """What a case file must hold to be ``case`` of ``study`` (as JSON reads it back)."""
    return {"schema": SCHEMA, "study": study.digest, "case": case.index,
            "scenario": case.scenario, "seed": case.seed,
            "model": [list(pair) for pair in case.model],
            "true": [list(pair) for pair in case.true]}


def _verified(path: pathlib.Path, study: Study, case: Case
              ) -> tuple[list[dict[str, Any]] | None, str]:
    """(the rows, "") of a valid case file, else (None, what is wrong with it)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        return None, f"is unreadable ({type(error).__name__}: {error})"
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        return None, "is not a case file of this version of gantry-twin"
    expected = _identity(study, case)
    for key, value in expected.items():
        if data.get(key) != value:
            return None, ("belongs to another study" if key == "study"
                          else f"does not hold this study's case {case.index} ('{key}' differs)")
    rows = data.get("rows")
    if not (isinstance(rows, list) and len(rows) == len(study.controllers) and all(
            isinstance(row, dict) and row.get("case") == case.index
            and row.get("controller") == name and isinstance(row.get("status"), str)
            for row, name in zip(rows, study.controllers, strict=False))):
        return None, "does not hold one row per controller of the study"
    return rows, ""


def write_case(out: pathlib.Path, study: Study, case: Case, rows: list[dict[str, Any]]
               ) -> None:
    """``DIR/cases/INDEX.json``, atomically: a reader never sees half a case."""
    text = json.dumps({**_identity(study, case), "rows": rows}, default=_plain)
    write_text(out / "cases" / f"{case.index}.json", text)


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def read_rows(study: Study, out: pathlib.Path) -> list[dict[str, Any]]:
    """The rows of every valid case file of ``study`` in ``out``, in case order."""
    done = prepare(study, out, lambda _: None)
    return [row for index in sorted(done) for row in done[index]]


def write_tables(rows: Sequence[dict[str, Any]], out: pathlib.Path) -> None:
    """``results.parquet`` and ``results.csv``: one column per key any row has."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows])
    atomic_write(out / "results.parquet", lambda scratch: pq.write_table(table, scratch))
    atomic_write(out / "results.csv", lambda scratch: pa_csv.write_csv(table, scratch))


def missing_ranges(missing: Sequence[int]) -> list[list[int]]:
    """Sorted case indices as inclusive [first, last] ranges: [0, 1, 2, 5] -> [[0, 2], [5, 5]]."""
    ranges: list[list[int]] = []
    for index in sorted(missing):
        if ranges and index == ranges[-1][1] + 1:
            ranges[-1][1] = index
        else:
            ranges.append([index, index])
    return ranges


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(values)), "q05": float(np.quantile(values, 0.05)),
            "q95": float(np.quantile(values, 0.95))}


def summarise(study: Study, rows: Sequence[dict[str, Any]], missing: Sequence[int] = ()
              ) -> dict[str, Any]:
    """Per scenario, metric and controller: median, 5 % and 95 % quantiles, the worst
    case, and against the baseline (the first controller) the per-case reduction's
    quantiles and the fraction of cases it beats the baseline in; whether every case
    was computed (``complete``, ``computed``, ``missing`` as inclusive index ranges). A
    study kind's summary is its own over the ``ok`` rows (``values``: the calibration's per
    identified value for ``identify``), with how many were not (``not_ok``)."""
    baseline = study.controllers[0]
    out: dict[str, Any] = {"study": study.name, "baseline": baseline, "cases": len(study.cases),
                           "complete": not missing, "computed": len(study.cases) - len(missing),
                           "missing": missing_ranges(missing), "scenarios": {}}
    if study.kind is not None:
        ok = [row for row in rows if row.get("status") == "ok"]
        out.update(not_ok=len(rows) - len(ok), kind=study.kind.key,
                   values=study.kind.summarise(ok) if ok else {})
        return out
    by_case: dict[tuple[str, int], dict[str, dict[str, Any]]] = {}
    for row in rows:
        by_case.setdefault((row["scenario"], row["case"]), {})[row["controller"]] = row
    for scenario in dict.fromkeys(row["scenario"] for row in rows):
        cases = [c for (s, _), c in by_case.items() if s == scenario]
        metrics = [m for m in lower_is_better() if any(m in r for c in cases for r in c.values())]
        table: dict[str, Any] = {}
        for metric in metrics:
            table[metric] = {name: _controller_stats(cases, name, baseline, metric)
                             for name in study.controllers}
        failed = {name: sum(1 for c in cases if c.get(name, {}).get("status") != "ok")
                  for name in study.controllers}
        out["scenarios"][scenario] = {"metrics": table, "not_ok": failed}
    return out


def _value(row: dict[str, Any] | None, metric: str) -> float | None:
    if row is None or row.get("status") != "ok":
        return None
    value = row.get(metric)
    return None if value is None or not math.isfinite(value) else float(value)


def _controller_stats(cases: Sequence[dict[str, dict[str, Any]]], name: str, baseline: str,
                      metric: str) -> dict[str, Any]:
    values = [v for c in cases if (v := _value(c.get(name), metric)) is not None]
    if not values:
        return {"n": 0}
    stats: dict[str, Any] = {"n": len(values), **_stats(np.array(values)),
                             "worst": float(max(values))}
    if name != baseline:
        pairs = [(v, b) for c in cases if (v := _value(c.get(name), metric)) is not None
                 and (b := _value(c.get(baseline), metric)) is not None and b > 0.0]
        if pairs:
            reductions = np.array([relative_reduction(b, v) for v, b in pairs])
            stats["reduction"] = _stats(reductions)
            stats["beats_baseline"] = float(np.mean([v < b for v, b in pairs]))
    return stats
