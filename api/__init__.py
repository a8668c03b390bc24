"""gantry-twin's Python API: a digital twin of a dual-drive gantry stage on MuJoCo.

Everything a study needs, from one import::

    import gantry_twin as gt

    result = gt.run_scenario(gt.get_scenario("p2p-sync"), "decoupled")
    comparison = gt.compare(gt.get_scenario("ballbar"), ["independent", "decoupled"])

- parameter sets: :data:`TABLE_I`, :class:`GantryParameters`, :func:`load_parameters`;
- realism: :class:`Realism` and its phenomena (:class:`Encoder`, :class:`Cogging`, ...),
  :func:`parse_realism`, :data:`EXACT`; a new phenomenon: a :class:`Phenomenon`
  registered by :func:`register_phenomenon`;
- scenarios: :data:`SCENARIOS`, :func:`get_scenario`, :func:`load_scenario`; a new
  kind of scenario: a :class:`Scenario` registered by :func:`register_kind`;
- the twin: :class:`GantryTwin`, :func:`simulate`, :class:`Recording`;
- runs: :func:`run_scenario` (a controller name or instance), :func:`compare`, with
  their :class:`Limits`, :class:`Injection`, :class:`Compensation`; :func:`measure_loops`
  (plant and loops in the frequency domain); studies: :func:`load_study`, and a study
  whose cases are something else (``identify = true``: the campaign on each machine): a
  :class:`StudyKind` registered by :func:`register_study_kind`;
- metrics: :func:`compute_metrics`, :func:`circle_metrics`;
- learning: ``gantry_twin.suite`` (dm_control tasks: ``suite.load``), and
  ``gymnasium.make("GantryTwin/<task>-v0")``, registered by this import;
- identification: :func:`identify` (also under realism, its maps first), the campaign
  :func:`run_campaign` on a :class:`Bench`;
- controllers: the registry :data:`CONTROLLERS`, :func:`register`,
  :func:`make_controller`, and the kit a control law is made of (:class:`Ref`,
  :class:`Meas`, :class:`Bandwidth`, :class:`PID`, :class:`AxisFeedforward`,
  :class:`ModelFeedforward`, coordinate maps, :func:`clamp`).

Every type these take or return is exported too (tests/test_api.py checks it). The
sub-packages ``gantry_twin.models``, ``.twin``, ``.controllers`` and
``.identification`` hold the rest; ``gantry_twin.cli`` is the command line.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import pathlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the one list of the API: a line per name, from its home module
    from gantry_twin.controllers import CONTROLLERS as CONTROLLERS
    from gantry_twin.controllers import DEFAULT_BANDWIDTH as DEFAULT_BANDWIDTH
    from gantry_twin.controllers import PID as PID
    from gantry_twin.controllers import AxisFeedforward as AxisFeedforward
    from gantry_twin.controllers import Bandwidth as Bandwidth
    from gantry_twin.controllers import Controller as Controller
    from gantry_twin.controllers import IndependentAxis as IndependentAxis
    from gantry_twin.controllers import Meas as Meas
    from gantry_twin.controllers import ModelFeedforward as ModelFeedforward
    from gantry_twin.controllers import PIDGains as PIDGains
    from gantry_twin.controllers import Ref as Ref
    from gantry_twin.controllers import Reference as Reference
    from gantry_twin.controllers import axis_masses as axis_masses
    from gantry_twin.controllers import clamp as clamp
    from gantry_twin.controllers import common_yaw as common_yaw
    from gantry_twin.controllers import coulomb as coulomb
    from gantry_twin.controllers import make_controller as make_controller
    from gantry_twin.controllers import motor_forces as motor_forces
    from gantry_twin.controllers import register as register
    from gantry_twin.controllers.ballbar import BallbarPath as BallbarPath
    from gantry_twin.controllers.compensation import Compensation as Compensation
    from gantry_twin.controllers.compensation import DetentMap as DetentMap
    from gantry_twin.controllers.compensation import FrictionMap as FrictionMap
    from gantry_twin.controllers.feedforward import FeedforwardFile as FeedforwardFile
    from gantry_twin.controllers.profiles import PiecewiseJerk as PiecewiseJerk
    from gantry_twin.identification import Bench as Bench
    from gantry_twin.identification import Campaign as Campaign
    from gantry_twin.identification import Identification as Identification
    from gantry_twin.identification import identify as identify
    from gantry_twin.identification import run_campaign as run_campaign
    from gantry_twin.identification.bench import Captured as Captured
    from gantry_twin.identification.bench import Logged as Logged
    from gantry_twin.identification.experiments import ExperimentResult as ExperimentResult
    from gantry_twin.identification.fit import Estimate as Estimate
    from gantry_twin.identification.fit import Fit as Fit
    from gantry_twin.identification.program import Move as Move
    from gantry_twin.identification.program import Program as Program
    from gantry_twin.identification.signals import Signals as Signals
    from gantry_twin.identification.uncertainty import Ledger as Ledger
    from gantry_twin.models import TABLE_I as TABLE_I
    from gantry_twin.models import GantryParameters as GantryParameters
    from gantry_twin.models import ModalModel as ModalModel
    from gantry_twin.models import load_parameters as load_parameters
    from gantry_twin.models.phenomena import BaseMode as BaseMode
    from gantry_twin.models.phenomena import Cogging as Cogging
    from gantry_twin.models.phenomena import Drive as Drive
    from gantry_twin.models.phenomena import Encoder as Encoder
    from gantry_twin.models.phenomena import FrictionVariation as FrictionVariation
    from gantry_twin.models.phenomena import LuGre as LuGre
    from gantry_twin.models.phenomena import Phenomenon as Phenomenon
    from gantry_twin.models.phenomena import Saturation as Saturation
    from gantry_twin.models.realism import EXACT as EXACT
    from gantry_twin.models.realism import Realism as Realism
    from gantry_twin.models.realism import parse_realism as parse_realism
    from gantry_twin.models.realism import register_phenomenon as register_phenomenon
    from gantry_twin.twin import SCENARIOS as SCENARIOS
    from gantry_twin.twin import GantryTwin as GantryTwin
    from gantry_twin.twin import Recording as Recording
    from gantry_twin.twin import RunResult as RunResult
    from gantry_twin.twin import compute_metrics as compute_metrics
    from gantry_twin.twin import get_scenario as get_scenario
    from gantry_twin.twin import run_scenario as run_scenario
    from gantry_twin.twin import simulate as simulate
    from gantry_twin.twin.cases import Case as Case
    from gantry_twin.twin.cases import Cases as Cases
    from gantry_twin.twin.compare import Comparison as Comparison
    from gantry_twin.twin.compare import compare as compare
    from gantry_twin.twin.frf import Excitation as Excitation
    from gantry_twin.twin.frf import FrfData as FrfData
    from gantry_twin.twin.injection import Injection as Injection
    from gantry_twin.twin.kinds import Scenario as Scenario
    from gantry_twin.twin.kinds import Strip as Strip
    from gantry_twin.twin.kinds.ballbar import Ballbar as Ballbar
    from gantry_twin.twin.kinds.point_to_point import PointToPoint as PointToPoint
    from gantry_twin.twin.metrics import circle_metrics as circle_metrics
    from gantry_twin.twin.scenarios import load_scenario as load_scenario
    from gantry_twin.twin.scenarios import register_kind as register_kind
    from gantry_twin.twin.session import FrfResult as FrfResult
    from gantry_twin.twin.session import measure_loops as measure_loops
    from gantry_twin.twin.study import Study as Study
    from gantry_twin.twin.study import load_study as load_study
    from gantry_twin.twin.study_kinds import StudyKind as StudyKind
    from gantry_twin.twin.study_kinds import register_study_kind as register_study_kind
    from gantry_twin.twin.supervision import Fault as Fault
    from gantry_twin.twin.supervision import Limits as Limits


def _homes() -> dict[str, str]:
    """Name -> home module, read from the import block above: type checkers see the
    imports, the runtime imports each name on first use from the same lines."""
    tree = ast.parse(pathlib.Path(__file__).read_text(encoding="utf-8"))
    block = next(node for node in tree.body
                 if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING")
    return {alias.asname or alias.name: str(statement.module)
            for statement in block.body if isinstance(statement, ast.ImportFrom)
            for alias in statement.names}


_HOME = _homes()
"""Where each name lives. Imported on first use, so ``import gantry_twin.controllers``
stays free of MuJoCo (PEP 562)."""
__all__ = sorted(_HOME)
_WITH = {"load_study": ("gantry_twin.identification", "gantry_twin.twin.learning_study")}
"""Names whose use needs other modules loaded: a study file may use the study kinds they
register (``identify = true``, ``learn = true``)."""


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'gantry_twin' has no attribute {name!r}")
    for module in _WITH.get(name, ()):
        importlib.import_module(module)
    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


def _register_gymnasium() -> None:
    """``gymnasium.make("GantryTwin/<task>-v0")`` after ``import gantry_twin``
    (``gantry_twin.suite.registration``; nothing where Gymnasium is not installed)."""
    if importlib.util.find_spec("gymnasium") is not None:
        importlib.import_module("gantry_twin.suite.registration").register()


_register_gymnasium()
