"""The records of CGWO: its parameters and the state of a solo and of a batched solve.

The algorithm is in :mod:`~swarmpc.optimizers.cgwo`, which re-exports these.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from swarmpc.optimizers.batch import BatchProgress, WarmStarts, Workspace
from swarmpc.optimizers.box import Bounds, Boxes
from swarmpc.optimizers.chaos import CHAOTIC_MAPS
from swarmpc.optimizers.population import Progress, check_choice, check_count, check_real

MAX_CHAOTIC_STEPS = 1000
"""Upper bound of ``chaotic_search_steps``: beyond it one solve takes practically for ever."""

__all__ = ["CGWOBatch", "CGWOParams", "CGWOState"]


@dataclass(frozen=True)
class CGWOParams:
    """Parameters of CGWO (scenario table ``[solver.cgwo]``).

    Attributes
    ----------
    chaotic_map
        Name in :data:`~swarmpc.optimizers.chaos.CHAOTIC_MAPS`.
    chaotic_a
        ``"decaying"`` (a = 2ϑ(1 - t/t_max)) or ``"pure"`` (a = 2ϑ).
    leader_weights
        ``"fitness"`` (w_L ∝ 1/f) or ``"equal"``.
    personal_best_weight
        λ_p in [0, 1].
    chaotic_search
        ``"carrier"`` (whole box) or ``"local"`` (shrinking box around the wolf).
    chaotic_search_steps
        C_max >= 0 chaotic candidates per wolf and iteration (0 switches the search off), at
        most ``MAX_CHAOTIC_STEPS`` (1000).
    greedy_threshold
        ξ_G in [0, 1], probability that a better chaotic candidate is taken.
    """

    chaotic_map: str = "logistic"
    chaotic_a: str = "decaying"
    leader_weights: str = "fitness"
    personal_best_weight: float = 0.2
    chaotic_search: str = "carrier"
    chaotic_search_steps: int = 5
    greedy_threshold: float = 0.5

    def __post_init__(self) -> None:
        check_choice(self.chaotic_map, "solver.cgwo.chaotic_map", tuple(CHAOTIC_MAPS))
        check_choice(self.chaotic_a, "solver.cgwo.chaotic_a", ("decaying", "pure"))
        check_choice(self.leader_weights, "solver.cgwo.leader_weights", ("fitness", "equal"))
        check_choice(self.chaotic_search, "solver.cgwo.chaotic_search", ("carrier", "local"))
        for name in ("personal_best_weight", "greedy_threshold"):
            value = check_real(getattr(self, name), f"solver.cgwo.{name}", 0.0, 1.0)
            object.__setattr__(self, name, value)
        steps = check_count(
            self.chaotic_search_steps, "solver.cgwo.chaotic_search_steps", 0, MAX_CHAOTIC_STEPS
        )
        object.__setattr__(self, "chaotic_search_steps", steps)


@dataclass(frozen=True, eq=False)
class CGWOState:
    """State of a CGWO solve.

    Attributes
    ----------
    bounds, rng
        Box and random source of the solve.
    progress
        Iteration, evaluations, best-so-far and trace.
    warm_start
        Clipped warm start, shape (D,), or ``None``.
    theta
        Chaotic variable ϑ of the parameter a.
    positions, costs
        Pack, shapes (P, D) and (P,); ``None`` before the initial batch is told.
    personal_best, personal_best_costs
        Each wolf's best position and cost, shapes (P, D) and (P,).
    leaders, leader_costs
        α, β, δ, shapes (3, D) and (3,).
    pending
        Batch asked for and not yet told, shape (2P, D) first, then (P·(1 + C_max), D).
    """

    bounds: Bounds
    rng: np.random.Generator
    progress: Progress
    warm_start: np.ndarray | None = None
    theta: float = 0.5
    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None
    pending: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class CGWOBatch:
    """State of A CGWO solves in lockstep: the fields of :class:`CGWOState` with a leading axis.

    Attributes
    ----------
    boxes, rngs
        The A boxes and random sources.
    progress
        Iteration, evaluations, best-so-far and traces of all problems.
    warm
        Warm starts.
    theta
        ϑ of each problem, shape (A,).
    positions, costs, personal_best, personal_best_costs, leaders, leader_costs, pending
        As in :class:`CGWOState`, each with a leading axis A.
    work
        Scratch arrays of the solve (:class:`~swarmpc.optimizers.batch.Workspace`).
    """

    boxes: Boxes
    rngs: tuple[np.random.Generator, ...]
    progress: BatchProgress
    warm: WarmStarts
    theta: np.ndarray | None = None
    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None
    pending: np.ndarray | None = None
    work: Workspace = dataclasses.field(default_factory=Workspace, repr=False)
