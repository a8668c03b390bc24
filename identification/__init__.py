"""Identification: the paper's experiments (section 2.4) and their estimators.

The experiments drive the twin through its actuators and read its encoders
only; the campaign recovers every Table I parameter with standard errors.
"""

from .campaign import EXPERIMENTS, Campaign, comparison, eq21_allowance, run_campaign
from .experiments import Bench, ExperimentResult, SaturationError
from .fit import Estimate, Fit, least_squares
from .program import Move, Phase, Program
from .signals import Signals

__all__ = [
    "EXPERIMENTS",
    "Bench",
    "Campaign",
    "Estimate",
    "ExperimentResult",
    "Fit",
    "Move",
    "Phase",
    "Program",
    "SaturationError",
    "Signals",
    "comparison",
    "eq21_allowance",
    "least_squares",
    "run_campaign",
]
