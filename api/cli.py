"""The ``gantry-twin`` entry point: the twin's command line (``twin.app.cli``) with the
sub-commands that need the identification (``identification.commands``) handed in.

Run it as ``gantry-twin ...`` or ``python -m gantry_twin.cli ...``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from gantry_twin.identification.commands import COMMANDS
from gantry_twin.twin.app.cli import build_parser, run_cli

__all__ = ["main", "parser"]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``gantry-twin``; returns the exit code (see ``twin.app.cli``)."""
    return run_cli(argv, COMMANDS)


def parser() -> argparse.ArgumentParser:
    """``gantry-twin``'s argument parser, every sub-command in (what --help shows)."""
    return build_parser(COMMANDS)


if __name__ == "__main__":
    sys.exit(main())
