"""Identification: the paper's experiments (section 2.4) and their estimators.

The experiments drive the twin through its actuators and read its encoders
only; the campaign recovers every Table I parameter with a noise standard
error, a bias bound and the 95 % interval of both.
"""

from .bench import Bench
from .calibration import CampaignStudy  # registers the study key identify = true
from .campaign import EXPERIMENTS, Campaign, run_campaign
from .comparison import comparison
from .experiments import Experiment, ExperimentResult
from .fit import Estimate, Fit, least_squares
from .program import Move, Phase, Program
from .session import Identification, identify
from .signals import Signals

__all__ = [
    "EXPERIMENTS",
    "Bench",
    "Campaign",
    "CampaignStudy",
    "Estimate",
    "Experiment",
    "ExperimentResult",
    "Fit",
    "Identification",
    "Move",
    "Phase",
    "Program",
    "Signals",
    "comparison",
    "identify",
    "least_squares",
    "run_campaign",
]
