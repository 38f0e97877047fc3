"""The cost terms of the local finite-horizon problem (docs/method.md), in one import.

Each term kind lives in its own small module and is registered in
:data:`swarmpc.cost.base.TERMS`; this module only gathers them:

- :mod:`swarmpc.cost.formation_terms`: link distances, link bearings, the per-UAV slot;
- :mod:`swarmpc.cost.tracking`: centre tracking and its terminal penalty;
- :mod:`swarmpc.cost.no_fly`: no-fly zones;
- :mod:`swarmpc.cost.inputs`: effort and control rate;
- :mod:`swarmpc.cost.separation`: separation between UAVs.
"""

from __future__ import annotations

from swarmpc.cost.base import TERMS, Candidates, CostFunction, CostTerm, LocalData, band
from swarmpc.cost.formation_terms import AngleTerm, DistanceTerm, SlotTerm
from swarmpc.cost.inputs import EffortTerm, RateTerm
from swarmpc.cost.no_fly import NO_FLY_INSIDE_PENALTY, NoFlyTerm, NoFlyZones, no_fly_penalty
from swarmpc.cost.separation import SeparationTerm
from swarmpc.cost.tracking import TerminalTerm, TrackingTerm, centre_error_squared

__all__ = [
    "NO_FLY_INSIDE_PENALTY",
    "TERMS",
    "AngleTerm",
    "Candidates",
    "CostFunction",
    "CostTerm",
    "DistanceTerm",
    "EffortTerm",
    "LocalData",
    "NoFlyTerm",
    "NoFlyZones",
    "RateTerm",
    "SeparationTerm",
    "SlotTerm",
    "TerminalTerm",
    "TrackingTerm",
    "band",
    "centre_error_squared",
    "no_fly_penalty",
]
