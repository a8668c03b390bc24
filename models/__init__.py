"""The machine: MJCF structure (gantry.xml), parameters and analytic model."""

import pathlib

from .analytic import (
    ModalModel,
    actuator_to_generalised,
    bearing_m23,
    coulomb_viscous_force,
    mass_matrix,
    phi12,
    yaw_modal_inertia,
    yaw_natural_frequency,
)
from .parameters import (
    TABLE_I,
    GantryParameters,
    ParameterFileError,
    load_parameters,
    save_parameters,
)

MODELS_DIR = pathlib.Path(__file__).resolve().parent
"""Folder holding gantry.xml, scene.xml, table1.toml and untuned.toml."""
GANTRY_XML = MODELS_DIR / "gantry.xml"
SCENE_XML = MODELS_DIR / "scene.xml"
TABLE_I_TOML = MODELS_DIR / "table1.toml"
UNTUNED_TOML = MODELS_DIR / "untuned.toml"
UNTUNED = load_parameters(UNTUNED_TOML)
"""A plausible gantry the campaign was never tuned for (untuned.toml): the calibration's
machine and the test suite's other machine."""

__all__ = [
    "GANTRY_XML",
    "MODELS_DIR",
    "SCENE_XML",
    "TABLE_I",
    "TABLE_I_TOML",
    "UNTUNED",
    "UNTUNED_TOML",
    "GantryParameters",
    "ModalModel",
    "ParameterFileError",
    "actuator_to_generalised",
    "bearing_m23",
    "coulomb_viscous_force",
    "load_parameters",
    "mass_matrix",
    "phi12",
    "save_parameters",
    "yaw_modal_inertia",
    "yaw_natural_frequency",
]
