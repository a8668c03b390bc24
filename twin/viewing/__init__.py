"""Viewing: Rerun recordings of runs and identification, and one colour per controller."""

import os

# The Rerun SDK logs its own write errors (a full disk, a file-size limit) to stderr in
# several lines; the command line reports the error it raises in one. RUST_LOG set by
# the user still wins.
os.environ.setdefault("RUST_LOG", "off")

from .palette import controller_color
from .recording import (
    BALLBAR_GAIN,
    YAW_GAIN,
    scratch_recording,
    spawn_viewer,
    write_recording,
    write_validation,
)

__all__ = [
    "BALLBAR_GAIN",
    "YAW_GAIN",
    "controller_color",
    "scratch_recording",
    "spawn_viewer",
    "write_recording",
    "write_validation",
]
