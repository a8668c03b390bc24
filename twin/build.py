"""Builds the MuJoCo twin: the MJCF structure of models/ with a parameter set applied.

``models/gantry.xml`` holds the structure; every value that depends on the
parameters is listed once in :func:`_assignments` and written from there,
both into the MjSpec and, at full precision, into an exported MJCF file.
"""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import mujoco

from gantry_twin.models import GANTRY_XML, SCENE_XML, TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism

__all__ = [
    "ACTUATORS",
    "FLEXURE2_MASS_FRACTION",
    "FLEXURE2_YAW_INERTIA_FRACTION",
    "apply_parameters",
    "apply_realism",
    "build_model",
    "build_spec",
    "physics_timestep",
    "write_xml",
]

FLEXURE2_MASS_FRACTION = 0.05
"""Share of m_2 carried by the flexure-2 body (it translates with carriage 2)."""
FLEXURE2_YAW_INERTIA_FRACTION = 0.05
"""Share of J_b carried by the flexure-2 body (it yaws with the cross-arm)."""
_CARRIAGE_INERTIA = 0.02
"""Rotary inertia of a carriage, kg m^2: it never rotates, so it does not act."""
_LAYER = 0.04
"""Height step between rails, carriages, cross-arm and payload, m (visual only)."""

# (kind, name, spec attribute, value); a spec attribute maps to an MJCF one below.
_Assignment = tuple[str, str, str, float | Sequence[float]]
_XML_ATTRIBUTE = {
    ("body", "pos"): (None, "pos"),
    ("body", "mass"): ("inertial", "mass"),
    ("body", "inertia"): ("inertial", "diaginertia"),
    ("body", "ipos"): ("inertial", "pos"),
    ("joint", "pos"): (None, "pos"),
    ("joint", "damping"): (None, "damping"),
    ("joint", "frictionloss"): (None, "frictionloss"),
    ("joint", "stiffness"): (None, "stiffness"),
    ("geom", "pos"): (None, "pos"),
    ("geom", "size"): (None, "size"),
}


def _body(name: str, mass: float, yaw_inertia: float,
          ipos: Sequence[float] = (0.0, 0.0, 0.0)) -> list[_Assignment]:
    # Only the z inertia acts (planar stage); an isotropic tensor keeps it valid.
    return [("body", name, "mass", mass), ("body", name, "inertia", [yaw_inertia] * 3),
            ("body", name, "ipos", list(ipos))]


def _joint(name: str, damping: float, frictionloss: float = 0.0,
           stiffness: float = 0.0) -> list[_Assignment]:
    return [("joint", name, "damping", damping), ("joint", name, "frictionloss", frictionloss),
            ("joint", name, "stiffness", stiffness)]


def _assignments(p: GantryParameters, spec: mujoco.MjSpec) -> list[_Assignment]:
    """Every parameter-dependent value of the MJCF."""
    half = p.L_b / 2.0
    flexure_mass = FLEXURE2_MASS_FRACTION * p.m_2
    flexure_yaw = FLEXURE2_YAW_INERTIA_FRACTION * p.J_b
    arm, payload = spec.geom("crossarm").size, spec.geom("payload").size
    return [
        ("body", "carriage1", "pos", [0.0, -half, 0.0]),
        ("body", "carriage2", "pos", [0.0, half, 0.0]),
        ("body", "crossarm", "pos", [0.0, half, _LAYER]),
        ("joint", "flex1", "pos", [0.0, -half, 0.0]),
        ("geom", "rail1", "pos", [0.0, -half, -0.03]),
        ("geom", "rail2", "pos", [0.0, half, -0.03]),
        ("geom", "crossarm", "size", [arm[0], half, arm[2]]),
        ("geom", "payload", "size", [payload[0], p.L_h / 2.0, payload[2]]),
        ("geom", "payload", "pos", [-p.d, 0.0, 0.0]),
        *_body("carriage1", p.m_1, _CARRIAGE_INERTIA),
        *_body("carriage2", p.m_2 - flexure_mass, _CARRIAGE_INERTIA),
        *_body("flexure2", flexure_mass, flexure_yaw),
        *_body("crossarm", p.m_b, p.J_b - flexure_yaw),
        *_body("payload", p.m_h, p.J_h, (-p.d, 0.0, 0.0)),
        *_joint("x1", p.c_g1, p.c_c1),
        *_joint("x2", p.c_g2, p.c_c2),
        *_joint("y", p.c_y, p.c_cy),
        *_joint("flex1", p.c_b1, stiffness=p.k_b1),
        *_joint("flex2", p.c_b2, stiffness=p.k_b2),
    ]


def _set(spec: mujoco.MjSpec, kind: str, name: str, attribute: str,
         value: float | Sequence[float]) -> None:
    element = getattr(spec, kind)(name)
    if kind == "joint" and attribute in ("damping", "stiffness"):
        value = [value, 0.0, 0.0]  # MuJoCo 4 stores polynomial coefficients
    setattr(element, attribute, value)


def build_spec(params: GantryParameters = TABLE_I, *, scene: bool = False,
               realism: Realism = EXACT) -> mujoco.MjSpec:
    """Returns the gantry's MjSpec with ``params`` applied.

    Args:
      params: physical parameters; Table I by default.
      scene: start from models/scene.xml (floor, lights, camera) instead of
        the bare machine in models/gantry.xml.
      realism: un-modelled phenomena whose structure lives in the MJCF (the
        base mode, the force loop's lag, saturation); the exact model by default.
    """
    if realism.base is None:
        spec = mujoco.MjSpec.from_file(str(SCENE_XML if scene else GANTRY_XML))
    elif scene:
        raise ValueError("the scene model is the exact machine: build it without the base mode")
    else:
        spec = mujoco.MjSpec.from_string(_on_moving_base(GANTRY_XML))
    apply_parameters(spec, params)
    apply_realism(spec, realism)
    return spec


def _on_moving_base(path: pathlib.Path) -> str:
    """gantry.xml with both carriages moved into the base body, which gets a slide joint.

    The exact model keeps the carriages at the top of the tree (their own
    kinematic roots): nesting them under a fixed base changes MuJoCo's
    rounding, not the physics, and the landed results stay bit-identical.
    """
    root = ET.parse(path).getroot()
    world = root.find("worldbody")
    base = world.find("body[@name='base']") if world is not None else None
    if base is None:
        raise RuntimeError(f"{path} has no body 'base' at the top of its worldbody")
    ET.SubElement(base, "joint", name="base_x", type="slide", axis="1 0 0")
    for name in ("carriage1", "carriage2"):
        carriage = world.find(f"body[@name='{name}']")
        if carriage is None:
            raise RuntimeError(f"{path} has no body '{name}' at the top of its worldbody")
        world.remove(carriage)
        base.append(carriage)
    return ET.tostring(root, encoding="unicode")


ACTUATORS = ("F1", "F2", "Fy")
"""Motor names, in the order of the force vector (F1, F2, Fy)."""


def apply_realism(spec: mujoco.MjSpec, realism: Realism) -> None:
    """Adds the base joint and the force clamp, in place (the drives' force loop runs in
    the control loop: ``twin.plant.ForceLoop``).

    Without saturation the motors are ideal force sources (no ctrl clamp);
    their ctrlrange still states the drive ratings the controllers use.
    """
    if realism.base is not None:
        joint = spec.joint("base_x")  # see _on_moving_base
        joint.stiffness = [realism.base.stiffness, 0.0, 0.0]
        joint.damping = [realism.base.damping, 0.0, 0.0]
        base = spec.body("base")
        base.explicitinertial = True
        base.mass = realism.base.modal_mass
        base.inertia = [1.0, 1.0, 1.0]  # it only translates
        for key in spec.keys:
            key.qpos = [0.0, *key.qpos]  # base_x is the first joint of the tree
    for index, name in enumerate(ACTUATORS):
        actuator = spec.actuator(name)
        if realism.saturation is None:
            actuator.ctrllimited = actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:
            peak = realism.saturation.peak_force[index]
            actuator.ctrlrange = actuator.forcerange = [-peak, peak]
            actuator.ctrllimited = actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for phenomenon in realism.sections:  # a registered phenomenon's own edits, after these
        phenomenon.edit_spec(spec)


def apply_parameters(spec: mujoco.MjSpec, params: GantryParameters) -> None:
    """Writes every parameter-dependent value of ``params`` into a gantry ``spec``, in place."""
    for assignment in _assignments(params, spec):
        _set(spec, *assignment)


def build_model(params: GantryParameters = TABLE_I, *, scene: bool = False,
                realism: Realism = EXACT) -> mujoco.MjModel:
    """Returns the compiled twin for ``params`` (see :func:`build_spec`)."""
    return build_spec(params, scene=scene, realism=realism).compile()


def physics_timestep() -> float:
    """The physics timestep of models/gantry.xml, s: control periods are whole multiples."""
    return float(mujoco.MjSpec.from_file(str(GANTRY_XML)).option.timestep)


def _text(value: float | Sequence[float]) -> str:
    # repr() round-trips a float exactly; MjSpec.to_xml keeps 6 digits only.
    values = value if isinstance(value, Sequence) else [value]
    return " ".join(repr(float(v)) for v in values)


def write_xml(params: GantryParameters, path: str | pathlib.Path) -> None:
    """Writes the scene with ``params`` applied as one standalone MJCF file.

    Element names are those of models/gantry.xml; parameter values are
    written at full double precision.
    """
    spec = build_spec(params, scene=True)
    spec.compile()
    root = ET.fromstring(spec.to_xml())
    for kind, name, attribute, value in _assignments(params, spec):
        child, xml_attribute = _XML_ATTRIBUTE[(kind, attribute)]
        element = root.find(f".//{kind}[@name='{name}']")
        if element is None:
            raise RuntimeError(f"MJCF export lost {kind} '{name}'")
        if child is not None:
            element = element.find(child)
            if element is None:
                raise RuntimeError(f"MJCF export lost the {child} of {kind} '{name}'")
        element.set(xml_attribute, _text(value))
    ET.indent(root, space="  ")
    tree = ET.ElementTree(root)
    tree.write(path, encoding="unicode", xml_declaration=False)
