"""Box-constrained, batched, ask/tell optimizers: CGWO (the paper's), DE, GWO, PSO and
IPOPT.

See :mod:`swarmpc.optimizers.base` for the interface and the drivers :func:`minimize` (one
problem) and :func:`minimize_many` (A problems in lockstep), and
:mod:`swarmpc.optimizers.registry` for lookup by name.
"""

from swarmpc.optimizers.base import (
    Bounds,
    Boxes,
    Optimizer,
    OptimizeResult,
    minimize,
    minimize_many,
    run,
)
from swarmpc.optimizers.cgwo import CGWO, CGWOParams, CGWOState
from swarmpc.optimizers.chaos import chaotic_seed
from swarmpc.optimizers.chaos_maps import CHAOTIC_MAPS, chaotic_sequence
from swarmpc.optimizers.de import DE, DEParams, DEState
from swarmpc.optimizers.gwo import GWO, GWOParams, GWOState
from swarmpc.optimizers.population import PopulationOptimizer
from swarmpc.optimizers.pso import PSO, PSOParams, PSOState
from swarmpc.optimizers.registry import available, make, make_params, params_type, register

__all__ = [
    "CGWO",
    "CHAOTIC_MAPS",
    "DE",
    "GWO",
    "PSO",
    "Bounds",
    "Boxes",
    "CGWOParams",
    "CGWOState",
    "DEParams",
    "DEState",
    "GWOParams",
    "GWOState",
    "OptimizeResult",
    "Optimizer",
    "PSOParams",
    "PSOState",
    "PopulationOptimizer",
    "available",
    "chaotic_seed",
    "chaotic_sequence",
    "make",
    "make_params",
    "minimize",
    "minimize_many",
    "params_type",
    "register",
    "run",
]
