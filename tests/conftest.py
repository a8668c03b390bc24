"""Shared fixtures: Table I and a second, different, physically plausible machine."""

from __future__ import annotations

import pathlib
import sys
import time
from collections.abc import Callable, Iterator

import pytest

from gantry_twin.models import TABLE_I, UNTUNED, GantryParameters


def other_machine() -> GantryParameters:
    """A plausible gantry unlike Table I in every value, with unequal flexures and d < 0."""
    return UNTUNED


def wait_for(ready: Callable[[], bool], what: str, timeout_s: float = 180.0) -> None:
    """Polls ``ready()`` until it holds: the test waits for an event (a file, a process), and
    fails saying ``what`` never happened only after ``timeout_s``, far above any run's time."""
    deadline = time.monotonic() + timeout_s
    while not ready():
        assert time.monotonic() < deadline, f"{what} never happened"
        time.sleep(0.05)


@pytest.fixture(params=["table1", "other"])
def params(request: pytest.FixtureRequest) -> GantryParameters:
    return TABLE_I if request.param == "table1" else other_machine()


# A campaign on an exact twin is deterministic (the suite checks that bit for bit), and the
# same one, Table I's, is asked for by the identification tests, the identify CLI, `demo` and
# `report`: each worker computes each distinct exact campaign once. Noise, realism, LuGre or a
# custom model make a bench uncacheable, and those campaigns always run.
_CAMPAIGNS: dict[tuple[object, ...], object] = {}
_HOMES = ("gantry_twin.identification", "gantry_twin.identification.campaign",
          "gantry_twin.identification.commands", "gantry_twin.identification.session",
          "gantry_twin.identification.calibration")


def _campaign_key(bench: object, bias: bool) -> tuple[object, ...] | None:
    import dataclasses

    from gantry_twin.models.realism import EXACT
    from gantry_twin.twin.friction import IdealCoulomb

    twin = bench.twin  # type: ignore[attr-defined]
    if twin.realism != EXACT or type(twin.friction) is not IdealCoulomb:
        return None
    model = twin.model
    fields = tuple((f.name, repr(getattr(bench, f.name)))
                   for f in dataclasses.fields(bench) if f.name != "twin")  # type: ignore[arg-type]
    arrays = tuple(getattr(model, name).tobytes() for name in (
        "body_mass", "body_inertia", "body_pos", "body_ipos", "dof_damping", "dof_armature",
        "dof_frictionloss", "jnt_stiffness", "actuator_gear", "actuator_ctrlrange"))
    return (repr(twin.params), fields, arrays, float(model.opt.timestep), bias)


@pytest.fixture(autouse=True, scope="session")
def _one_exact_campaign_per_worker() -> Iterator[None]:
    """Session scope: in place before any module's campaign fixture runs."""
    import importlib

    from gantry_twin.identification import campaign as campaign_module

    compute = campaign_module.run_campaign

    def run_campaign(bench, progress=None, bias=True):  # type: ignore[no-untyped-def]
        key = _campaign_key(bench, bias)
        if key is None:
            return compute(bench, progress, bias)
        if key not in _CAMPAIGNS:
            _CAMPAIGNS[key] = compute(bench, progress, bias)
        elif progress is not None:
            for result in _CAMPAIGNS[key].experiments:  # type: ignore[attr-defined]
                progress(result.name)
        return _CAMPAIGNS[key]

    tests = pathlib.Path(__file__).parent
    modules = [importlib.import_module(home) for home in _HOMES]
    modules += [m for m in list(sys.modules.values())
                if pathlib.Path(getattr(m, "__file__", None) or "/").parent == tests]
    with pytest.MonkeyPatch.context() as patch:
        for module in modules:
            if getattr(module, "run_campaign", None) is compute:
                patch.setattr(module, "run_campaign", run_campaign)
        yield


UNTUNED_REALISM = """
# Every phenomenon on, none at the paper's values.
[base]
frequency_hz = 45.0
modal_mass = 250.0
damping_ratio = 0.03
[cogging]
amplitude = [11.0, 6.0, 4.0]
pitch = 0.032
phase = [0.7, 2.9, 5.1]
[friction]
amplitude = 0.12
wavelength = 0.07
phase = [1.0, 3.3, 0.2]
[lugre]
bristle_stiffness = 6e6
bristle_damping = 2000.0
static_ratio = 1.4
stribeck_velocity = 3e-3
[encoder]
resolution = 5e-8
noise = 2e-8
[drive]
bandwidth_hz = 800.0
delay_ticks = 1
[saturation]
peak_force = [1500.0, 1500.0, 800.0]
"""
"""A realism file none of the defaults was tuned for: every phenomenon on, none at the
paper's values (learning and logs tests)."""
