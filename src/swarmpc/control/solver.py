"""The solver seam of the MPC layer: one call solves the local problems of the solving agents.

:class:`ProblemSolver` is what the closed loop calls (``solve(problems, rngs)``); it hides
whether the optimizer works on cost values alone (the population optimizers, driven by
:func:`~swarmpc.optimizers.base.minimize_many` on the batched objective) or needs each problem in
symbolic form (IPOPT, :class:`IpoptSolver`, which builds the CasADi cost of each
:class:`~swarmpc.control.mpc.LocalProblem` and drives :class:`~swarmpc.optimizers.ipopt.IPOPT`'s
ask/tell). :func:`problem_solver` picks the one that fits an optimizer.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from swarmpc.control.mpc import LocalProblem
from swarmpc.core.model import UAVModel
from swarmpc.cost.terms import CostFunction
from swarmpc.errors import StateError
from swarmpc.optimizers.base import (
    Bounds,
    Optimizer,
    OptimizeResult,
    minimize_many,
    readonly,
    result_of,
)
from swarmpc.optimizers.ipopt import IPOPT, SymbolicProblem, symbolic_module

__all__ = ["IpoptSolver", "PopulationSolver", "ProblemSolver", "problem_solver"]

ObjectiveOf = Callable[[Sequence[LocalProblem]], Callable[[np.ndarray], Any]]


class ProblemSolver(Protocol):
    """Solves A local problems at once, each with its own random stream."""

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        """One result per problem, in order; ``rngs`` holds one generator per problem."""
        ...


@dataclass(frozen=True, eq=False)
class PopulationSolver:
    """An ask/tell optimizer on the batched objective of the problems (warm starts if on).

    ``objective_of(problems)`` gives ``f(X (A, B, D)) -> (A, B)``.
    """

    optimizer: Optimizer[Any]
    objective_of: ObjectiveOf
    bounds: Bounds
    warm_start: bool = True

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        warm = [p.warm_start for p in problems] if self.warm_start else None
        return minimize_many(self.optimizer, self.objective_of(problems), self.bounds, rngs, warm)


@dataclass(frozen=True, eq=False)
class IpoptSolver:
    """IPOPT on each problem's symbolic cost; the numpy objective scores every batch.

    One numpy objective call per round for all problems (as :func:`minimize_many` makes);
    batches of unequal sizes (a screened step-0 problem beside warm ones) are padded with their
    last row and the padding's costs dropped. After step 0 a problem with a warm start gets
    one IPOPT run from it (``[solver.ipopt] later_starts = "warm"``).
    """

    optimizer: IPOPT
    model: UAVModel
    cost: CostFunction
    bounds: Bounds
    objective_of: ObjectiveOf

    def symbolic(self, problem: LocalProblem) -> SymbolicProblem:
        """The symbolic form of ``problem`` (its compiled solver is built once per structure)."""
        cc = symbolic_module()
        layout = cc.ParameterLayout.of(problem)
        key = cc.cost_signature(self.model, self.cost, layout)
        nlp = self.optimizer.nlp_for(key, lambda: cc.symbolic_cost(self.model, self.cost, layout))
        return SymbolicProblem(nlp, readonly(nlp.cost.parameters(problem)))

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        if len(problems) != len(rngs):
            raise StateError(f"expected one rng per problem, got {len(rngs)} for {len(problems)}")
        opt, objective = self.optimizer, self.objective_of(problems)
        later = opt.params.later_starts
        states = [
            opt.init(
                self.bounds,
                rng,
                p.warm_start,
                problem=self.symbolic(p),
                screen=later == "screened" or p.step == 0,
            )
            for p, rng in zip(problems, rngs, strict=True)
        ]
        while states and not all(opt.done(s) for s in states):
            batches = []
            for i, s in enumerate(states):
                states[i], batch = opt.ask(s)
                batches.append(batch)
            size = max(b.shape[0] for b in batches)
            stacked = np.stack(
                [np.concatenate((b, np.repeat(b[-1:], size - b.shape[0], 0))) for b in batches]
            )
            costs = np.asarray(objective(stacked), dtype=float)
            if costs.shape != stacked.shape[:2]:
                raise StateError(
                    f"objective must return shape {stacked.shape[:2]}, got {costs.shape}"
                )
            states = [
                opt.tell(s, b, c[: b.shape[0]])
                for s, b, c in zip(states, batches, costs, strict=True)
            ]
        return [result_of(opt, s) for s in states]


def problem_solver(
    optimizer: Optimizer[Any],
    model: UAVModel,
    cost: CostFunction,
    bounds: Bounds,
    objective_of: ObjectiveOf,
    warm_start: bool = True,
) -> ProblemSolver:
    """The :class:`ProblemSolver` of ``optimizer``: IPOPT needs the problems in symbolic form
    (it screens its own warm starts), every other optimizer works on the objective's values."""
    if isinstance(optimizer, IPOPT):
        return IpoptSolver(optimizer, model, cost, bounds, objective_of)
    return PopulationSolver(optimizer, objective_of, bounds, warm_start)
