"""One colour per controller, the same in every figure and recording.

The colours are Okabe and Ito's palette for colour-blind readers ("Color Universal
Design", Okabe & Ito 2008; B. Wong, "Points of view: Color blindness", Nature Methods
8, 441, 2011), its black replaced by Paul Tol's light grey #BBBBBB so that it shows on the
viewer's dark background as on white paper. The n-th controller of the registry
(``gantry_twin.controllers.CONTROLLERS``) gets the n-th colour; the order puts the
palette's closest pairs (orange/yellow, orange/vermillion, sky blue/blue) on controllers
whose curves differ, and the three whose nanometre residuals overlap (the model
feedforward family) on purple, green and grey.
"""

from __future__ import annotations

import zlib

from gantry_twin.controllers import CONTROLLERS

__all__ = ["OKABE_ITO", "controller_color", "controller_rgb"]

OKABE_ITO = ("#D55E00", "#F0E442", "#CC79A7", "#0072B2", "#56B4E9", "#E69F00", "#009E73",
             "#BBBBBB")
"""vermillion, yellow, reddish purple, blue, sky blue, orange, bluish green, grey (for black),
in the order the registry's controllers take them."""

_SERIES = {"twin": "#009E73", "model": "#CC79A7"}
"""Series that are not controllers: Fig. 3's twin against the simplified model."""


def controller_color(name: str) -> str:
    """The colour of controller (or series) ``name``, "#RRGGBB".

    A registered controller's from its place in the registry; any other name's (a
    ``FILE.py:NAME`` controller) from a stable hash of the name.
    """
    if name in _SERIES:
        return _SERIES[name]
    names = list(CONTROLLERS)
    if name in names:
        return OKABE_ITO[names.index(name) % len(OKABE_ITO)]
    return OKABE_ITO[zlib.crc32(name.encode()) % len(OKABE_ITO)]


def controller_rgb(name: str) -> list[int]:
    """:func:`controller_color` as [red, green, blue], 0-255 (Rerun's colours)."""
    colour = controller_color(name).lstrip("#")
    return [int(colour[i:i + 2], 16) for i in (0, 2, 4)]
