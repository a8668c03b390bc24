"""``gantry-twin fmu OUT.fmu``: the twin written as an FMI 2.0 co-simulation FMU; and a
PID controller FMU (:func:`build_pid_fmu`), the reference a controller FMU is checked and
timed against.

PythonFMU builds it from a two-line script deriving ``twin.fmu_slave.GantryTwinSlave``
and a resource (``fmu_slave.CONFIG``) that holds the machine's parameters (the FMU's
parameters' start values), the realism (a named set, or its file copied in), the seed,
the start position and the control rate. FMPy's ``validate_fmu`` checks the result.
"""

from __future__ import annotations

import pathlib
import shutil
import subprocess
import sys
import tempfile
import textwrap
import uuid

from gantry_twin.controllers.fmu import INPUTS, OUTPUTS
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import parse_realism, realism_file

from .fmu_plant import Plant
from .fmu_slave import CONFIG, NEEDS
from .machine import resolve_seed
from .runner import DEFAULT_CONTROL_RATE_HZ

__all__ = ["MODEL_IDENTIFIER", "build_pid_fmu", "export_fmu"]

MODEL_IDENTIFIER = "GantryTwin"
"""The FMU's model identifier (its binary's name)."""
_SCRIPT = f'''"""gantry-twin as an FMU (written by gantry-twin fmu)."""
from gantry_twin.twin.fmu_slave import GantryTwinSlave

_HELD = []


class {MODEL_IDENTIFIER}(GantryTwinSlave):
    """The twin of gantry-twin."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # PythonFMU 0.7's loader releases, once per load, a reference to this module's
        # namespace that it does not own: a script whose classes define no function
        # lost it at its second load in one process. One is held per instance.
        _HELD.append(globals())
'''
DEFAULT_STOP_TIME_S = 1.0
"""The default experiment's stop time, s (an importing tool sets its own)."""


def export_fmu(out: str | pathlib.Path, params: GantryParameters = TABLE_I,
               realism: str = "exact", seed: int | None = None,
               start: tuple[float, float] = (0.0, 0.0),
               control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ) -> pathlib.Path:
    """Writes the twin as ``out`` (``.fmu``) and returns its path.

    Args:
      params: the machine (the parameters' start values). realism: what ``--realism``
        takes. seed: the noise seed's start value (drawn when None under realism).
      start: (X, Y) at rest at the start, m. control_rate_hz: the tick forces hold on.

    Raises ValueError naming the value when one is wrong (checked by building the plant).
    """
    out = pathlib.Path(out)
    if out.suffix != ".fmu":
        raise ValueError(f"the FMU's file name must end in .fmu, got {str(out)!r}")
    phenomena = parse_realism(realism)
    seed = resolve_seed(phenomena, seed)
    Plant(params, phenomena, seed, *start, 1e-3, control_rate_hz)  # its errors, now
    from pythonfmu import FmuBuilder  # the build's dependency, not the runtime's

    with tempfile.TemporaryDirectory(prefix="gantry_twin_fmu_") as folder:
        work = pathlib.Path(folder)
        spec = realism
        if realism_file(spec) is not None:
            shutil.copyfile(spec, work / "realism.toml")
            spec = "realism.toml"
        lines = [f"# {NEEDS}", f"realism = {spec!r}", f"control_rate_hz = {control_rate_hz!r}",
                 f"stop_time_s = {DEFAULT_STOP_TIME_S!r}",
                 f"start = [{float(start[0])!r}, {float(start[1])!r}]"]
        if seed is not None:
            lines.append(f"seed = {seed}")
        lines.append("[params]")
        lines += [f"{key} = {value!r}" for key, value in params.as_dict().items()]
        (work / CONFIG).write_text("\n".join(lines) + "\n", encoding="utf-8")
        # PythonFMU imports the script by its name: one name per FMU, so that two twins
        # (another machine, another realism) load side by side in one process.
        script = work / f"gantry_twin_fmu_{uuid.uuid4().hex[:12]}.py"
        script.write_text(_SCRIPT, encoding="utf-8")
        resources = [work / CONFIG] + ([work / "realism.toml"] if spec == "realism.toml" else [])
        out.parent.mkdir(parents=True, exist_ok=True)
        try:
            built = FmuBuilder.build_FMU(script, dest=out, project_files=resources)
        finally:  # the builder leaves the script's folder on sys.path
            while str(work) in sys.path:
                sys.path.remove(str(work))
    return pathlib.Path(built)


_PID_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

INPUTS = {inputs!r}
OUTPUTS = {outputs!r}
RENAMED = {renamed!r}
CAUSALITY = {causality!r}


class {name}(Fmi2Slave):
    description = "a PID controller FMU of gantry-twin (its independent-pid inside)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for own in INPUTS + OUTPUTS:
            name = RENAMED.get(own, own)
            setattr(self, name, 0.0)
            causality = CAUSALITY.get(own, "input" if own in INPUTS else "output")
            self.register_variable(Real(name, causality=getattr(Fmi2Causality, causality)))
        self.law = None

    def exit_initialization_mode(self):
        from gantry_twin.controllers import make_controller
        from gantry_twin.models import TABLE_I

        self.law = make_controller("independent-pid", TABLE_I, {dt!r}, {limits!r})
        self.law.reset()

    def do_step(self, current_time, step_size):
        if current_time >= float("{fail_at!r}"):
            return False
        values = [getattr(self, RENAMED.get(own, own)) for own in INPUTS]
        forces = self.law.update(values[:9], values[9:])
        for own, force in zip(OUTPUTS, forces):
            setattr(self, RENAMED.get(own, own), force)
        return True
'''


def build_pid_fmu(folder: pathlib.Path, name: str = "pid", *, dt: float = 1e-4,
                  limits: tuple[float, float, float] = (1.0, 1.0, 1.0),
                  inputs: tuple[str, ...] = INPUTS, outputs: tuple[str, ...] = OUTPUTS,
                  renamed: dict[str, str] | None = None,
                  causality: dict[str, str] | None = None,
                  fail_at: float = float("inf")) -> pathlib.Path:
    """``folder/name.fmu``: a PID controller FMU (PythonFMU) running the twin's own
    ``independent-pid`` law for a machine with force ``limits`` (N) at period ``dt`` (s),
    so what a comparison with the built-in law measures is the path through FMI (inputs,
    ``doStep``'s timing, outputs, reset). The rest makes the bad FMUs the tests use:
    ``inputs``/``outputs`` only, variables ``renamed``, a ``causality`` changed, a
    ``doStep`` that fails from ``fail_at`` s. The build runs in a subprocess (PythonFMU
    imports the slave by its file's name)."""
    folder.mkdir(parents=True, exist_ok=True)
    source = folder / f"{name}.py"
    source.write_text(textwrap.dedent(_PID_SLAVE).format(
        inputs=tuple(inputs), outputs=tuple(outputs), renamed=renamed or {},
        causality=causality or {}, name=name, dt=dt, limits=tuple(limits), fail_at=fail_at))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(source), "-d",
                    str(folder)], check=True, capture_output=True, text=True)
    return folder / f"{name}.fmu"
