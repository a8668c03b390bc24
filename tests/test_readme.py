"""The README's commands and example, and docs/cli.md's usage block, against what runs."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)```", text, flags=re.S)
    return [line for block in blocks[:2] for line in block.splitlines() if line.strip()]


def test_ci_runs_the_readme_commands() -> None:
    commands = _readme_commands()
    assert len(commands) == 2
    assert "gantry-twin demo" in commands[0] and "pytest" in commands[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    for command in commands:
        assert command in ci, command


def test_the_readme_example_script_runs_as_written(tmp_path: pathlib.Path) -> None:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Your own controller, from Python"):]
    script = re.search(r"```python\n(.*?)```", section, flags=re.S)
    assert script is not None
    lines = script.group(1).strip().splitlines()
    assert len([line for line in lines if line.strip()]) <= 20  # short enough to read
    done = subprocess.run([sys.executable, "-c", script.group(1)], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    printed = dict(line.split(maxsplit=1) for line in done.stdout.splitlines())
    assert set(printed) == {"slow-pd", "decoupled"}
    slow = float(printed["slow-pd"].split()[-2])
    assert slow > 10.0 * float(printed["decoupled"].split()[-2])  # µm against nm


_OPTION = re.compile(r"--[a-z][a-z-]*")


def _documented_options() -> dict[str, set[str]]:
    """Each command's options as docs/cli.md's usage block lists them; "[the options of
    run but --a and --b]" stands for run's options less those."""
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    block = re.search(r"## Commands\n\n```text\n(.*?)```", text, flags=re.S)
    assert block is not None
    entries = {entry.split()[1]: entry
               for entry in re.split(r"^(?=gantry-twin )", block.group(1), flags=re.M)
               if entry.strip()}

    def options(name: str) -> set[str]:
        entry = entries[name]
        own, _, inherited = entry.partition("the options of ")
        found = set(_OPTION.findall(own))
        if inherited:
            source, _, excluded = inherited.partition(" but ")
            found |= options(source.split("]")[0].strip()) - set(
                _OPTION.findall(excluded.split("]")[0]))
        return found

    return {name: options(name) for name in entries}


def test_docs_cli_lists_every_option_of_every_command() -> None:
    import argparse

    from gantry_twin.cli import parser

    sub = next(action for action in parser()._actions
               if isinstance(action, argparse._SubParsersAction))
    actual = {name: {option for action in command._actions for option in action.option_strings
                     if option.startswith("--") and option != "--help"}
              for name, command in sub.choices.items()}
    documented = _documented_options()
    assert sorted(documented) == sorted(actual)
    wrong = {name: {"missing": sorted(actual[name] - documented[name]),
                    "not an option": sorted(documented[name] - actual[name])}
             for name in actual if actual[name] != documented[name]}
    assert not wrong, wrong
