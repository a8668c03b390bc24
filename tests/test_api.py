"""The Python API: one list of names, each resolving, every type of its signatures exported;
the twin's package free of the identification's."""

from __future__ import annotations

import ast
import inspect
import pathlib
import subprocess
import sys
import types
import typing
from typing import Any

import pytest

import gantry_twin as gt

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_every_name_resolves_from_its_home() -> None:
    assert len(gt.__all__) == len(set(gt.__all__)) > 60
    assert sorted(dir(gt)) == sorted(gt.__all__)
    for name in gt.__all__:
        value = getattr(gt, name)
        home = __import__(gt._HOME[name], fromlist=[name])
        assert getattr(home, name) is value, name


def test_the_list_is_the_import_block() -> None:
    """The names type checkers see (the TYPE_CHECKING imports, re-exported as ``X as X``)
    are the names the runtime exports, and nothing else is defined beside them."""
    tree = ast.parse((ROOT / "api" / "__init__.py").read_text(encoding="utf-8"))
    blocks = [node for node in tree.body if isinstance(node, ast.If)]
    assert len(blocks) == 1
    aliases = [alias for statement in blocks[0].body
               for alias in typing.cast(ast.ImportFrom, statement).names]
    assert all(alias.asname == alias.name for alias in aliases)
    assert sorted(alias.name for alias in aliases) == sorted(gt.__all__)


def test_unknown_names_are_refused() -> None:
    with pytest.raises(AttributeError, match="no attribute 'simulated'"):
        _ = gt.simulated


def test_importing_the_api_or_the_controllers_imports_no_mujoco() -> None:
    code = ("import sys, gantry_twin, gantry_twin.controllers; "
            "print('mujoco' in sys.modules, 'dm_control' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["False", "False"]


def _types_in(hint: Any) -> set[type]:
    """The classes a hint names, through unions, generics and aliases."""
    found: set[type] = set()
    if isinstance(hint, type) and not isinstance(hint, types.GenericAlias):
        found.add(hint)
    origin = typing.get_origin(hint)
    if isinstance(origin, type):
        found.add(origin)
    for argument in typing.get_args(hint):
        found |= _types_in(argument)
    return found


def _signatures(value: Any) -> list[tuple[str, Any]]:
    """(what, callable) of each public signature of an exported value: a function, a
    class's constructor, public methods and properties."""
    if inspect.isfunction(value):
        return [("", value)]
    if not inspect.isclass(value):
        return []
    out: list[tuple[str, Any]] = [("__init__", value.__init__)]
    for key, member in vars(value).items():
        if key.startswith("_"):
            continue
        if isinstance(member, property):
            out.append((key, member.fget))
        elif inspect.isfunction(member) or isinstance(member, classmethod | staticmethod):
            out.append((key, getattr(value, key)))
    return out


def test_every_type_of_a_public_signature_is_exported() -> None:
    missing: dict[str, list[str]] = {}
    checked = 0
    for name in gt.__all__:
        for what, function in _signatures(getattr(gt, name)):
            hints = typing.get_type_hints(function)  # fails on an unresolvable annotation
            checked += len(hints)
            for hint in hints.values():
                for kind in _types_in(hint):
                    if not kind.__module__.startswith("gantry_twin"):
                        continue
                    if getattr(gt, kind.__name__, None) is not kind:
                        missing.setdefault(f"{kind.__module__}.{kind.__qualname__}",
                                           []).append(f"{name}.{what}".rstrip("."))
    assert checked > 200
    assert not missing, missing


@pytest.mark.parametrize("name", ["Compensation", "Limits", "Injection", "Realism",
                                  "measure_loops", "run_campaign", "load_study", "identify"])
def test_names_a_study_needs_are_exported(name: str) -> None:
    assert name in gt.__all__


def test_compare_names_a_bad_keyword() -> None:
    scenario = gt.get_scenario("p2p-sync")
    with pytest.raises(TypeError, match="compensatoin"):
        gt.compare(scenario, compensatoin=None)  # type: ignore[call-arg]
    parameters = inspect.signature(gt.compare).parameters
    passed_on = {"limits", "injection", "max_duration", "compensation", "feedforward"}
    assert passed_on <= set(parameters)
    run = inspect.signature(gt.run_scenario).parameters
    for key in passed_on:  # one home for each default: the run's
        assert parameters[key].default is run[key].default, key
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())


def _imported_modules(path: pathlib.Path, package: str) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in ``path`` (relative ones resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[:len(base) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            out += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
    return out


def test_the_twin_imports_nothing_from_the_identification() -> None:
    found = []
    for path in sorted((ROOT / "twin").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        package = ".".join(["gantry_twin", *parts[:-1]])
        for line, module in _imported_modules(path, package):
            if module.startswith(("gantry_twin.identification", "identification")):
                found.append(f"{path.relative_to(ROOT)}:{line} {module}")
    assert not found


def test_the_import_scan_sees_relative_and_lazy_imports(tmp_path: pathlib.Path) -> None:
    """The scan above would find the imports it forbids: relative, inside functions."""
    sample = tmp_path / "sample.py"
    sample.write_text("def f():\n    from ...identification import bench\n"
                      "    import gantry_twin.identification.maps\n", encoding="utf-8")
    modules = [m for _, m in _imported_modules(sample, "gantry_twin.twin.app")]
    assert modules == ["gantry_twin.identification.bench", "gantry_twin.identification.maps"]


def test_identify_under_realism_maps_first_then_the_campaign_on_one_seed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The composition only (the campaign itself is test_identification's): the maps'
    twin and the campaign's share the drawn seed, the bench averages noisy encoders and
    knows the drives, the maps go to the estimators."""
    from gantry_twin.identification import session

    seen: dict[str, Any] = {}
    maps = object()

    def fake_maps(params: Any, realism: Any, seed: Any) -> tuple[Any, dict[str, Any]]:
        seen["maps_seed"] = seed
        return maps, {"cogging": {}}

    def fake_campaign(bench: Any, progress: Any = None) -> str:
        seen["bench"], seen["progress"] = bench, progress
        return "campaign"

    monkeypatch.setattr(session, "identify_machine_maps", fake_maps)
    monkeypatch.setattr(session, "run_campaign", fake_campaign)
    realism = gt.parse_realism("paper")
    found = gt.identify(gt.TABLE_I, realism, progress=print)
    bench = seen["bench"]
    assert found.seed is not None and seen["maps_seed"] == found.seed == bench.twin.seed
    assert found.campaign == "campaign" and found.compensation is maps
    assert found.maps == {"cogging": {}} and bench.compensation is maps
    assert bench.interval == session.NOISY_ENCODER_INTERVAL and bench.drive == realism.drive
    assert seen["progress"] is print
    exact = gt.identify(gt.TABLE_I)
    assert exact.compensation is None and exact.maps is None and exact.seed is None
    assert seen["bench"].interval == 1 and seen["bench"].compensation is None
