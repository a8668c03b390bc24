"""One colour per controller, the same in every figure (ColorBrewer Dark2)."""

from __future__ import annotations

import zlib

__all__ = ["controller_color"]

_BUILT_IN = {
    "independent": "#d95f02", "independent-pid": "#a6761d", "independent-modelff": "#7570b3",
    "master-slave": "#e7298a", "cross-coupled": "#66a61e", "yaw-loop": "#e6ab02",
    "decoupled": "#1b9e77", "decoupled-unmatched": "#666666", "twin": "#1b9e77", "model": "#7570b3",
}
_OTHERS = ("#1f78b4", "#b2df8a", "#fb9a99", "#cab2d6", "#ff7f00", "#6a3d9a", "#b15928")


def controller_color(name: str) -> str:
    """The colour of controller (or series) ``name``; a user's from a stable hash of its name."""
    if name in _BUILT_IN:
        return _BUILT_IN[name]
    return _OTHERS[zlib.crc32(name.encode()) % len(_OTHERS)]
