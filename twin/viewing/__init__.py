"""Viewing: Rerun recordings of runs and identification, and one colour per controller."""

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
