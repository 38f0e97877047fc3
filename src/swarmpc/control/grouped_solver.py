"""Solving the problems of a mixed fleet: one :class:`ProblemSolver` per group of UAVs that
share their limits (their input box, speed box, model and cost normalisation).

Each problem keeps its own random stream and its rows of the objective are independent of the
other problems', so a UAV's result does not depend on the group it is solved in; a fleet of one
group is solved exactly as before.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.control.mpc import LocalProblem
from swarmpc.control.solver import ProblemSolver
from swarmpc.optimizers.base import OptimizeResult

__all__ = ["GroupedSolver"]


@dataclass(frozen=True, eq=False)
class GroupedSolver:
    """``solvers[g]`` solves the problems of the UAVs ``group_of`` maps to ``g``."""

    solvers: tuple[ProblemSolver, ...]
    group_of: Mapping[str, int]

    def solve(
        self, problems: Sequence[LocalProblem], rngs: Sequence[np.random.Generator]
    ) -> list[OptimizeResult]:
        results: list[OptimizeResult | None] = [None] * len(problems)
        for g, solver in enumerate(self.solvers):
            idx = [k for k, p in enumerate(problems) if self.group_of[p.name] == g]
            if idx:
                solved = solver.solve([problems[k] for k in idx], [rngs[k] for k in idx])
                for k, result in zip(idx, solved, strict=True):
                    results[k] = result
        return [r for r in results if r is not None]
