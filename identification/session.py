"""Identification of a machine end to end, also under realism: its detent and friction
maps first (when it has them), then the campaign that takes them into account."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, MutableMapping
from typing import Any

from gantry_twin.controllers.compensation import Compensation
from gantry_twin.models import TABLE_I, GantryParameters
from gantry_twin.models.realism import EXACT, Realism
from gantry_twin.twin.machine import GantryTwin, resolve_seed

from .bench import Bench, Captured
from .campaign import Campaign, run_campaign
from .presliding import identify_compensation

__all__ = ["NOISY_ENCODER_INTERVAL", "Identification", "campaign_bench", "identify",
           "identify_machine_maps"]

Runs = MutableMapping[str, Captured]
"""Runs kept by name (``Bench.captured``)."""

NOISY_ENCODER_INTERVAL = 20
"""Ticks averaged per fitted sample when the encoders are noisy (2 ms at 10 kHz), as an
engineer filters such data before fitting."""


@dataclasses.dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    Attributes:
      campaign: the seven experiments and every Table I parameter.
      compensation: the detent and friction maps identified first, or None.
      maps: their JSON document (``presliding.identify_compensation``), or None.
      seed: the machine's noise seed (drawn when realism is on and none was given).
    """

    campaign: Campaign
    compensation: Compensation | None
    maps: dict[str, Any] | None
    seed: int | None


def identify_machine_maps(params: GantryParameters, realism: Realism = EXACT,
                          seed: int | None = None, captured: Runs | None = None
                          ) -> tuple[Compensation, dict[str, Any]]:
    """The detent and friction traverses (``maps.MAP_SPEED_M_S`` forth and back) and the
    friction dynamics (moves at 0.25-16 mm/s) on the twin of ``params``, loops tuned from
    the nameplate values: the maps and their JSON document (each run kept in
    ``captured``)."""
    twin = GantryTwin(params, realism=realism, seed=seed)
    return identify_compensation(Bench(twin, params.L_b, params.L_h, drive=realism.drive,
                                       captured=captured))


def campaign_bench(params: GantryParameters, realism: Realism = EXACT, seed: int | None = None,
                   compensation: Compensation | None = None, captured: Runs | None = None
                   ) -> Bench:
    """The bench the campaign runs on: the twin of ``params`` with ``realism``, noisy
    encoders averaged (:data:`NOISY_ENCODER_INTERVAL`), the drives' force-loop bandwidth
    and delay known (their settings, like their ratings), ``compensation`` taken out, each
    run kept in ``captured``."""
    interval = 1 if realism.encoder is None else NOISY_ENCODER_INTERVAL
    return Bench(GantryTwin(params, realism=realism, seed=seed), params.L_b, params.L_h,
                 interval=interval, compensation=compensation, drive=realism.drive,
                 captured=captured)


def identify(params: GantryParameters = TABLE_I, realism: Realism = EXACT,
             seed: int | None = None, *, maps: bool | None = None,
             progress: Callable[[str], None] | None = None) -> Identification:
    """Identifies the twin of ``params`` with ``realism`` as ``gantry-twin identify`` does.

    Args:
      params: the machine. realism, seed: its un-modelled phenomena and noise seed.
      maps: identify the detent and friction maps first (:func:`identify_machine_maps`) and
        let the estimators take them into account; by default when realism is on.
      progress: called with each experiment's name when it is done.

    Raises ``twin.supervision.RunFaultError`` or ``SaturationError`` when a run faults
    or saturates, ``twin.interrupt.Interrupted`` on a signal.
    """
    seed = resolve_seed(realism, seed)  # one seed for the traverses and the campaign
    if maps is None:
        maps = bool(realism.active)
    compensation, document = identify_machine_maps(params, realism, seed) if maps else (None, None)
    campaign = run_campaign(campaign_bench(params, realism, seed, compensation),
                            progress=progress)
    return Identification(campaign, compensation, document, seed)
