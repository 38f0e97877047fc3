"""Box-constrained, batched, ask/tell optimizers: CGWO (the paper's), GWO and PSO.

See :mod:`swarmpc.optimizers.base` for the interface and :func:`minimize` /
:func:`minimize_many` for the drivers, and :mod:`swarmpc.optimizers.registry` for lookup by name.
"""

from swarmpc.optimizers.base import (
    Bounds,
    Optimizer,
    OptimizeResult,
    PopulationOptimizer,
    minimize,
    minimize_many,
)
from swarmpc.optimizers.cgwo import CGWO, CGWOParams, CGWOState
from swarmpc.optimizers.chaos import CHAOTIC_MAPS, chaotic_seed, chaotic_sequence
from swarmpc.optimizers.gwo import GWO, GWOParams, GWOState
from swarmpc.optimizers.pso import PSO, PSOParams, PSOState
from swarmpc.optimizers.registry import available, make, make_params, params_type, register

__all__ = [
    "CGWO",
    "CHAOTIC_MAPS",
    "GWO",
    "PSO",
    "Bounds",
    "CGWOParams",
    "CGWOState",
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
]
