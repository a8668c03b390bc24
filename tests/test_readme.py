"""The README's two commands are the ones CI runs."""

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
