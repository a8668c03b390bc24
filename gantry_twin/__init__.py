"""gantry-twin: a MuJoCo digital twin of a dual-drive (H-type) gantry stage.

The repository's folders ``models/``, ``twin/``, ``controllers/`` and
``identification/`` install as ``gantry_twin.models``, ``gantry_twin.twin``,
``gantry_twin.controllers`` and ``gantry_twin.identification``.
"""

__version__ = "0.1.0"
