"""The exported FMU's slave (PythonFMU's ``Fmi2Slave``): FMI 2.0 co-simulation over a
:class:`twin.fmu_plant.Plant`. ``twin.fmu_export`` writes the script that derives it and
the resources it reads (:data:`CONFIG`).

Inputs F1, F2, Fy (N); outputs the encoders x1, x2, y (m), vx1, vx2, vy (m/s), the yaw
(rad, the true one, for inspection) and ``fault`` (an integer: its description lists the
names); parameters Table I's symbols, the start position ``X_start``, ``Y_start`` (m) and,
under a realism, the noise ``seed``, read when initialisation ends, so an importing tool
changes the machine without rebuilding. A communication step must be whole control
ticks from the twin's own time and within the horizon (the experiment's stop time):
otherwise ``doStep`` refuses it, the twin stays where it is and the reason is logged at
fmi2Error. The status it returns is fmi2Discard: a PythonFMU slave returns fmi2OK or
fmi2Discard, and an exception would be fmi2Fatal. After a fault (the ``fault`` output,
logged at fmi2Warning) every later step is refused alike.
"""

from __future__ import annotations

import math
import pathlib
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from gantry_twin.controllers.fmu import INPUTS, OUTPUTS, error_line
from gantry_twin.models import GantryParameters
from gantry_twin.models.realism import parse_realism
from gantry_twin.models.validation import read_toml

from .fmu_plant import FAULT_CODES, Plant, StepError
from .scenarios import MAX_DURATION_S

__all__ = ["CONFIG", "ENCODERS", "FORCES", "NEEDS", "GantryTwinSlave"]

CONFIG = "gantry_twin_fmu.toml"
"""The resource the slave is built from: the machine, the realism, the seed."""
FORCES = OUTPUTS
"""The plant's inputs: a controller FMU's outputs (``controllers.fmu``), N."""
ENCODERS = INPUTS[9:]
"""The plant's encoder outputs: a controller FMU's measurement inputs, m and m/s."""
NEEDS = ("This FMU calls Python: the importing process must load a CPython 3.11 or newer "
         "whose packages hold gantry-twin (pip install gantry-twin) and PythonFMU; FMPy in "
         "that environment runs it in its own interpreter.")
"""What an importing machine needs (the model description's and the README's words)."""
DEFAULT_HORIZON_S = 10.0
"""The run's length when the master sets no stop time, s (the recording costs about 7 MB
per simulated second; a stop time may reach ``MAX_DURATION_S``)."""
_START = (("X_start", "m", "X1 = X2 at the start, at rest"),
          ("Y_start", "m", "Y at the start, at rest"))


class GantryTwinSlave(Fmi2Slave):
    """The twin of ``gantry-twin`` as an FMI 2.0 co-simulation slave (see the module)."""

    author = "gantry-twin"
    description = ("A MuJoCo dual-drive (H-type) gantry stage, the digital twin of "
                   "gantry-twin: motor forces in, encoders out. " + NEEDS)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        folder = pathlib.Path(self.resources)
        config = read_toml(folder / CONFIG)
        spec = str(config["realism"])
        self._realism = parse_realism(str(folder / spec) if spec.endswith(".toml") else spec)
        self._rate = float(config["control_rate_hz"])
        self.units: dict[str, str] = {}
        for name in FORCES:
            self._real(name, 0.0, Fmi2Causality.input, "N", "motor force, held over the step")
        for name in ENCODERS:
            unit = "m" if name[0] != "v" else "m/s"
            self._real(name, 0.0, Fmi2Causality.output, unit, "encoder reading")
        self._real("yaw", 0.0, Fmi2Causality.output, "rad", "cross-arm yaw (true)")
        self.fault = 0
        self.register_variable(Integer("fault", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       description="supervision: " + ", ".join(
                                           f"{i} {n}" for i, n in enumerate(FAULT_CODES))))
        for key, value in config["params"].items():
            self._real(key, float(value), Fmi2Causality.parameter,
                       GantryParameters.unit(key), GantryParameters.description(key))
        for (key, unit, what), value in zip(_START, config["start"], strict=True):
            self._real(key, float(value), Fmi2Causality.parameter, unit, what)
        self.seed = int(config.get("seed", 0))
        if self._realism.encoder is not None:
            self.register_variable(Integer("seed", causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed,
                                           description="encoder noise seed"))
        self.default_experiment = DefaultExperiment(0.0, float(config["stop_time_s"]),
                                                    1.0 / self._rate)
        self._plant: Plant | None = None
        self._refused = ""
        """Why initialisation failed: every step is refused with it."""
        self._start_time, self._stop_time = 0.0, None

    def _real(self, name: str, start: float, causality: Fmi2Causality, unit: str,
              description: str) -> None:
        setattr(self, name, start)
        variability = (Fmi2Variability.fixed if causality == Fmi2Causality.parameter
                       else Fmi2Variability.continuous)
        self.register_variable(Real(name, causality=causality, variability=variability,
                                    description=f"{description}, {unit}"))
        self.units[name] = unit

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """PythonFMU's description with the outputs as initial unknowns (FMI 2.0 asks it
        of outputs calculated at initialisation) and the variables' units."""
        root = super().to_xml(model_options or {})
        structure = root.find("ModelStructure")
        assert structure is not None
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", dict(unknown.attrib))
        definitions = Element("UnitDefinitions")
        for unit in dict.fromkeys(self.units.values()):
            SubElement(definitions, "Unit", {"name": unit})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        for variable in root.iter("ScalarVariable"):
            real = variable.find("Real")
            if real is not None and variable.get("name") in self.units:
                real.set("unit", self.units[variable.attrib["name"]])
        return root

    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        self._start_time, self._stop_time = start_time, stop_time

    def exit_initialization_mode(self) -> None:
        try:
            params = GantryParameters.from_mapping(
                {key: getattr(self, key) for key in GantryParameters.symbols()})
            horizon = DEFAULT_HORIZON_S if self._stop_time is None else (
                self._stop_time - self._start_time)
            if not 0.0 < horizon <= MAX_DURATION_S:
                raise ValueError(f"the experiment's stop time must be within "
                                 f"{MAX_DURATION_S:g} s of its start, got {horizon!r} s")
            seed = self.seed if self._realism.encoder is not None else None
            self._plant = Plant(params, self._realism, seed, self.X_start, self.Y_start,
                                horizon, self._rate)
            self._publish()
        except Exception as error:  # raised out of the slave it would be fmi2Fatal
            self._refused = f"initialisation failed: {error_line(error)}"
            self._plant = None
            self.log(self._refused, Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        plant = self._plant
        if plant is None:
            self.log(self._refused or "doStep before initialisation ended", Fmi2Status.error)
            return False
        if plant.simulation.fault is not None:
            fault = plant.simulation.fault
            self.log(f"the twin stopped at t = {fault.time:.4f} s ({fault.name}): "
                     f"{fault.reason}", Fmi2Status.error)
            return False
        try:
            forces = tuple(float(getattr(self, name)) for name in FORCES)
            plant.step(forces, plant.ticks_of(current_time - self._start_time, step_size))
            self._publish()
        except StepError as error:
            self.log(str(error), Fmi2Status.error)
            return False
        except Exception as error:  # raised out of the slave it would be fmi2Fatal
            self.log(error_line(error), Fmi2Status.error)
            return False
        fault = plant.simulation.fault
        if fault is not None:
            self.log(f"{fault.name} at t = {fault.time:.4f} s: {fault.reason}",
                     Fmi2Status.warning)
        return True

    def _publish(self) -> None:
        plant = self._plant
        assert plant is not None
        for name, value in zip(ENCODERS, plant.encoders(), strict=True):
            setattr(self, name, value)
        self.yaw = plant.yaw()
        self.fault = plant.fault_code()
        if not all(math.isfinite(getattr(self, name)) for name in ENCODERS):
            self.log("the encoders are not finite", Fmi2Status.warning)

