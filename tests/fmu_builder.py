"""Controller FMUs for the tests, built with PythonFMU from a slave source written here.

The PID slave runs the twin's own ``independent-pid`` law inside the FMU (a PythonFMU
FMU calls a Python that has gantry-twin installed): what the tests compare is the path
through FMI (inputs, ``doStep``'s timing, outputs, reset), not two PIDs.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import textwrap

from gantry_twin.controllers.fmu import INPUTS, OUTPUTS

_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

INPUTS = {inputs!r}
OUTPUTS = {outputs!r}
RENAMED = {renamed!r}
CAUSALITY = {causality!r}


class {name}(Fmi2Slave):
    description = "a test controller for gantry-twin"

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
    """``folder/name.fmu``: the PID slave, with ``inputs``/``outputs`` only, variables
    ``renamed``, a ``causality`` changed, or a ``doStep`` that fails from ``fail_at`` s."""
    folder.mkdir(parents=True, exist_ok=True)
    source = folder / f"{name}.py"
    source.write_text(textwrap.dedent(_SLAVE).format(
        inputs=tuple(inputs), outputs=tuple(outputs), renamed=renamed or {},
        causality=causality or {}, name=name, dt=dt, limits=tuple(limits), fail_at=fail_at))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(source), "-d",
                    str(folder)], check=True, capture_output=True, text=True)
    return folder / f"{name}.fmu"
