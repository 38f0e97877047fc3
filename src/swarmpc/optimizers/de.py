"""Differential evolution, DE/rand/1/bin.

Storn and Price, "Differential Evolution - A Simple and Efficient Heuristic for Global
Optimization over Continuous Spaces", Journal of Global Optimization 11, 341-359, 1997,
doi:10.1023/A:1008202821328; the defaults F = 0.5, CR = 0.9 are theirs.

Each iteration every member x_i gets a trial: three distinct others r1, r2, r3 (uniform, none
of them i) give the mutant ``v = x_r1 + F (x_r2 - x_r3)``; binomial crossover takes each
coordinate from v with probability CR, and coordinate j_rand always; a coordinate outside the
box bounces back to midway between the target's and the bound (Price, Storn and Lampinen,
"Differential Evolution: A Practical Approach to Global Optimization", Springer 2005). The
trial replaces x_i if its cost is no worse (``<=``, as in the paper). Costs are ranks (a plan
that breaks a constraint costs more than any that keeps them), so the plain comparison is also
Deb's feasibility rule. The first population is P uniform points with the warm start last; the
best-so-far (the base's) never gets worse. Evaluations per solve: P + iterations · P.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpc.optimizers.box import readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    PopulationState,
    check_real,
    draw,
    evolve,
    gather,
)

__all__ = ["DE", "DEParams", "DEState"]


@dataclass(frozen=True)
class DEParams:
    """Parameters of DE (scenario table ``[solver.de]``).

    Attributes
    ----------
    differential_weight
        F in (0, 2], the scale of the difference vector.
    crossover_rate
        CR in [0, 1], the probability of a coordinate taken from the mutant.
    """

    differential_weight: float = 0.5
    crossover_rate: float = 0.9

    def __post_init__(self) -> None:
        weight = check_real(
            self.differential_weight, "solver.de.differential_weight", 0.0, 2.0, open_low=True
        )
        object.__setattr__(self, "differential_weight", weight)
        rate = check_real(self.crossover_rate, "solver.de.crossover_rate", 0.0, 1.0)
        object.__setattr__(self, "crossover_rate", rate)


@dataclass(frozen=True, eq=False)
class DEState(PopulationState):
    """State of A DE solves in lockstep: :class:`PopulationState` and

    Attributes
    ----------
    positions, costs
        Populations, shapes (A, P, D) and (A, P); ``None`` before the initial batch is told.
    """

    positions: np.ndarray | None = None
    costs: np.ndarray | None = None


class DE(PopulationOptimizer[DEState, DEParams]):
    """DE/rand/1/bin; budget and parameters as :class:`PopulationOptimizer`, with
    :class:`DEParams`."""

    name = "de"
    params_type = DEParams
    state_type = DEState

    def _ask(self, state: DEState) -> tuple[DEState, np.ndarray]:
        """The initial population, then one trial per member; shape (A, P, D). Each problem
        draws (P, P + D + 1) in turn: the keys choosing r1, r2, r3, the crossover draws and
        j_rand."""
        x = state.positions
        if x is None:
            return state, self._uniform(state)
        P, D = x.shape[1], x.shape[2]
        u = draw(state.rngs, (P, P + D + 1))
        keys = u[..., :P]
        keys[:, np.arange(P), np.arange(P)] = np.inf  # never i itself
        r = np.argsort(keys, axis=-1, kind="stable")[..., :3]  # (A, P, 3), distinct
        mutant = gather(x, r[..., 1]) - gather(x, r[..., 2])
        mutant *= self.params.differential_weight
        mutant += gather(x, r[..., 0])
        cross = u[..., P : P + D] < self.params.crossover_rate
        j_rand = np.minimum((u[..., P + D] * D).astype(np.intp), D - 1)
        np.put_along_axis(cross, j_rand[..., None], True, axis=-1)
        trial = np.where(cross, mutant, x)
        box = state.boxes.rows(P)
        trial = np.where(trial < box.lower, 0.5 * (x + box.lower), trial)
        return state, np.where(trial > box.upper, 0.5 * (x + box.upper), trial)

    def _tell(self, state: DEState, candidates: np.ndarray, costs: np.ndarray) -> DEState:
        """A trial no worse than its target replaces it (ranks: Deb's rules)."""
        if state.positions is None or state.costs is None:
            return evolve(state, positions=candidates, costs=readonly(costs))
        kept = costs <= state.costs
        positions = np.where(kept[..., None], candidates, state.positions)
        costs = np.where(kept, costs, state.costs)
        return evolve(state, positions=readonly(positions), costs=readonly(costs))
