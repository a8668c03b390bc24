"""Wall time of gantry-twin commands before and after a change, side by side, one machine.

    python benchmarks/side_by_side.py --before COMMIT [--after COMMIT] [--repeats N]
        [--only demo,identify,sweep]

Extracts each commit's tree into a temporary folder and runs the same command
with it (put first on the import path; ``--after`` defaults to HEAD), alternately,
so a slow spell of a shared machine hits both alike; prints each best-of wall
time and CPU time (of the command and every process it waited for: on a machine
shared with other work the steadier of the two) and the ratios before/after.
The commands: ``demo``, ``identify`` (the exact campaign) and ``sweep`` of every
shipped study (one worker).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

_ROOT = pathlib.Path(__file__).resolve().parent.parent
_PACKAGES = ("twin", "models", "controllers", "identification")


def _tree(commit: str, folder: pathlib.Path) -> pathlib.Path:
    """COMMIT's files under ``folder``, with an import path that finds them as gantry_twin."""
    folder.mkdir()
    source = folder / "tree"
    source.mkdir()
    archive = subprocess.run(["git", "-C", str(_ROOT), "archive", commit], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(source)], input=archive, check=True)
    package = folder / "path" / "gantry_twin"
    package.mkdir(parents=True)
    for file in (source / "api").iterdir():
        (package / file.name).symlink_to(file)
    for name in _PACKAGES:
        (package / name).symlink_to(source / name)
    return folder / "path"


def _commands(out: pathlib.Path) -> dict[str, list[str]]:
    studies = sorted(str(p) for p in (_ROOT / "studies").glob("*.toml"))
    return {
        "demo": ["demo", "--rrd", str(out / "demo.rrd")],
        "identify": ["identify"],
        "sweep": ["sweep", *studies, "--out", str(out / "sweep"), "--workers", "1"],
    }


def _run(args: list[str], path: pathlib.Path, out: pathlib.Path) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(path)}
    if args[0] == "sweep":  # a fresh folder each time: a finished study would only resume
        subprocess.run(["rm", "-rf", str(out / "sweep")], check=True)
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", _entry(path), *args], env=env,
                          capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {done.returncode}: {done.stderr[-500:]}")
    return elapsed, _children_cpu() - cpu


def _entry(path: pathlib.Path) -> str:
    """The tree's command-line module (it moved from twin/app/cli.py to api/cli.py)."""
    return "gantry_twin.cli" if (path / "gantry_twin" / "cli.py").exists() else \
        "gantry_twin.twin.app.cli"


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="the commit to compare against")
    parser.add_argument("--after", default="HEAD", help="the commit to compare (HEAD)")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--only", default="demo,identify,sweep")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = pathlib.Path(scratch)
        trees = {"before": _tree(args.before, folder / "before"),
                 "after": _tree(args.after, folder / "after")}
        out = folder / "out"
        out.mkdir()
        commands = _commands(out)
        for name in args.only.split(","):
            wall = {"before": float("inf"), "after": float("inf")}
            cpu = dict(wall)
            for _ in range(args.repeats):
                for side, path in trees.items():
                    seconds, used = _run(commands[name], path, out)
                    wall[side], cpu[side] = min(wall[side], seconds), min(cpu[side], used)
            print(f"{name:9} wall {wall['before']:7.1f} s -> {wall['after']:7.1f} s "
                  f"({wall['before'] / wall['after']:.2f}x faster), CPU {cpu['before']:7.1f} s "
                  f"-> {cpu['after']:7.1f} s ({cpu['before'] / cpu['after']:.2f}x faster)",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
