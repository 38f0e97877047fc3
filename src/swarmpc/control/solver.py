"""The solver seam of the MPC layer: one call solves the local problems of the solving agents.

:class:`ProblemSolver` is what the closed loop calls (``solve(problems, rngs)``); it hides
whether the optimizer works on cost values alone (the population optimizers, driven by
:func:`~swarmpc.optimizers.base.minimize_many` on the batched objective) or needs each problem in
symbolic form as well (IPOPT, :class:`IpoptSolver`, which builds the CasADi cost of each
:class:`~swarmpc.control.mpc.LocalProblem`). Both end in the same batched ask/tell driver,
:func:`~swarmpc.optimizers.base.run`. :func:`problem_solver` picks the one that fits an
optimizer by the capability its class declares (``requires_problem``), not by its type.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, cast

import numpy as np

from swarmpc.control.mpc import LocalProblem
from swarmpc.core.model import UAVModel
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.terms import CostFunction
from swarmpc.errors import StateError
from swarmpc.optimizers.base import (
    Bounds,
    Boxes,
    Optimizer,
    OptimizeResult,
    minimize_many,
    readonly,
    run,
)
from swarmpc.optimizers.ipopt import SymbolicProblem, symbolic_module

__all__ = [
    "IpoptSolver",
    "PopulationSolver",
    "ProblemSolver",
    "SymbolicOptimizer",
    "problem_solver",
]

ObjectiveOf = Callable[[Sequence[LocalProblem]], Callable[[np.ndarray], Any]]


class ProblemSolver(Protocol):
    """Solves A local problems at once, each with its own random stream."""

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        """One result per problem, in order; ``rngs`` holds one generator per problem."""
        ...


class SymbolicOptimizer(Protocol):
    """An optimizer with ``requires_problem``: it compiles each problem structure's symbolic
    cost once (``nlp_for``) and starts a solve with the problems in symbolic form; ``params``
    has ``later_starts`` (``"screened"``: screen at every step). IPOPT is one."""

    requires_problem: bool
    params: Any

    def nlp_for(self, key: tuple[Any, ...], build: Callable[[], Any]) -> Any:
        """The compiled solver of the problem structure ``key``."""
        ...

    def init_many(
        self,
        boxes: Boxes,
        rngs: Sequence[np.random.Generator],
        warm_starts: Sequence[np.ndarray | None] | None = None,
        problems: Sequence[SymbolicProblem] | None = None,
        screen: Sequence[bool] | None = None,
    ) -> Any:
        """Start A solves of ``problems``."""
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

    One numpy objective call per round for all problems, as for the population optimizers.
    After step 0 a problem with a warm start gets one IPOPT run from it (``[solver.ipopt]
    later_starts = "warm"``).
    """

    optimizer: SymbolicOptimizer
    model: UAVModel
    cost: CostFunction
    bounds: Bounds
    objective_of: ObjectiveOf
    constraints: Constraints | None = None

    def symbolic(self, problem: LocalProblem) -> SymbolicProblem:
        """The symbolic form of ``problem`` (its compiled solver is built once per structure)."""
        cc = symbolic_module()
        layout = cc.ParameterLayout.of(problem)
        key = cc.cost_signature(self.model, self.cost, layout, self.constraints)
        nlp = self.optimizer.nlp_for(
            key, lambda: cc.symbolic_cost(self.model, self.cost, layout, self.constraints)
        )
        return SymbolicProblem(nlp, readonly(nlp.cost.parameters(problem)))

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        if len(problems) != len(rngs):
            raise StateError(f"expected one rng per problem, got {len(rngs)} for {len(problems)}")
        if not problems:
            return []
        opt = self.optimizer
        screened = opt.params.later_starts == "screened"
        state = opt.init_many(
            Boxes.of([self.bounds] * len(problems)),
            rngs,
            [p.warm_start for p in problems],
            problems=[self.symbolic(p) for p in problems],
            screen=[screened or p.step == 0 for p in problems],
        )
        return run(cast(Optimizer[Any], opt), state, self.objective_of(problems))


def problem_solver(
    optimizer: Optimizer[Any],
    model: UAVModel,
    cost: CostFunction,
    bounds: Bounds,
    objective_of: ObjectiveOf,
    warm_start: bool = True,
    constraints: Constraints | None = None,
) -> ProblemSolver:
    """The :class:`ProblemSolver` of ``optimizer``: IPOPT needs the problems in symbolic form
    (it screens its own warm starts, and takes ``constraints`` as constraints of its NLP),
    every other optimizer works on the objective's values (ranks: constraints first)."""
    if optimizer.requires_problem:
        symbolic = cast(SymbolicOptimizer, optimizer)
        return IpoptSolver(symbolic, model, cost, bounds, objective_of, constraints)
    return PopulationSolver(optimizer, objective_of, bounds, warm_start)
