"""MJCF files: compile and step without warnings, every element named, values cited."""

from __future__ import annotations

import pathlib
import re

import mujoco
import numpy as np
import pytest

from gantry_twin.models import GANTRY_XML, MODELS_DIR, TABLE_I
from gantry_twin.twin.build import build_model, write_xml
from gantry_twin.twin.machine import GantryTwin

XML_FILES = sorted(MODELS_DIR.glob("*.xml"))


def test_models_folder_holds_gantry_and_scene() -> None:
    assert {path.name for path in XML_FILES} == {"gantry.xml", "scene.xml"}


@pytest.mark.parametrize("path", XML_FILES, ids=lambda p: p.name)
def test_compiles_and_steps_without_warnings(path: pathlib.Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.ctrl[:] = [50.0, -50.0, 20.0]
    mujoco.mj_step(model, data, nstep=2000)
    assert [w.number for w in data.warning] == [0] * len(data.warning)


@pytest.mark.parametrize("path", XML_FILES, ids=lambda p: p.name)
def test_two_space_indentation(path: pathlib.Path) -> None:
    """Element lines nest by two spaces (continuation lines align freely)."""
    for number, line in enumerate(path.read_text().splitlines(), 1):
        assert "\t" not in line, f"{path.name}:{number} has a tab"
        if not line.lstrip().startswith("<"):
            continue
        indent = len(line) - len(line.lstrip(" "))
        assert indent % 2 == 0, f"{path.name}:{number} indented by {indent}"


def test_every_element_is_named() -> None:
    model = mujoco.MjModel.from_xml_path(str(GANTRY_XML))
    kinds = {
        "body": (model.nbody, model.body), "joint": (model.njnt, model.joint),
        "geom": (model.ngeom, model.geom), "actuator": (model.nu, model.actuator),
        "sensor": (model.nsensor, model.sensor), "equality": (model.neq, model.equality),
    }
    for kind, (count, accessor) in kinds.items():
        names = [accessor(i).name for i in range(count)]
        unnamed = [i for i, name in enumerate(names)
                   if not name and not (kind == "body" and i == 0)]  # 0 is the world
        assert not unnamed, f"unnamed {kind}(s) {unnamed}"
    assert [model.joint(i).name for i in range(model.njnt)] == [
        "x1", "flex1", "y", "x2", "transverse2", "flex2"]
    assert [model.actuator(i).name for i in range(model.nu)] == ["F1", "F2", "Fy"]
    for body in ("carriage1", "carriage2", "crossarm", "payload"):
        assert model.body(body).id > 0
    assert model.key("home").id == 0


def test_xml_values_are_table_i() -> None:
    """gantry.xml as written (with its Table I comments) equals the builder's Table I twin."""
    direct = mujoco.MjModel.from_xml_path(str(GANTRY_XML))
    built = build_model(TABLE_I)
    for field in ("body_mass", "body_inertia", "body_pos", "body_ipos", "dof_damping",
                  "dof_frictionloss", "jnt_stiffness", "jnt_pos", "geom_size", "geom_pos"):
        np.testing.assert_allclose(getattr(direct, field), getattr(built, field),
                                   rtol=1e-12, atol=1e-12, err_msg=field)


def test_every_physical_value_cites_table_i() -> None:
    text = GANTRY_XML.read_text()
    for symbol in ("m_1", "m_2", "m_b", "m_h", "J_b", "J_h", "c_g1", "c_g2", "c_y", "c_b1",
                   "c_b2", "c_c1", "c_c2", "c_cy", "k_b1", "k_b2", "d"):
        assert re.search(rf"{symbol} = [0-9.]+", text), f"no Table I comment for {symbol}"


def test_totals_are_table_i_for_any_parameter_set(params) -> None:
    model = build_model(params)
    moving = sum(model.body(name).mass[0] for name in
                 ("carriage1", "carriage2", "flexure2", "crossarm", "payload"))
    assert moving == pytest.approx(params.total_mass, rel=1e-12)
    yaw = model.body("crossarm").inertia[2] + model.body("flexure2").inertia[2]
    assert yaw == pytest.approx(params.J_b, rel=1e-12)
    twin = GantryTwin(params)
    assert twin.rail_spacing == pytest.approx(params.L_b, rel=1e-12)


def test_written_xml_keeps_names_and_values(tmp_path: pathlib.Path, params) -> None:
    path = tmp_path / "out.xml"
    write_xml(params, path)
    loaded = mujoco.MjModel.from_xml_path(str(path))
    built = build_model(params, scene=True)
    for field in ("body_mass", "body_inertia", "dof_damping", "dof_frictionloss",
                  "jnt_stiffness", "body_pos"):
        np.testing.assert_allclose(getattr(loaded, field), getattr(built, field), rtol=0, atol=0,
                                   err_msg=field)
    assert loaded.actuator("F1").id == 0 and loaded.sensor("y_vel").id >= 0
