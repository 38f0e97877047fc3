"""The bookkeeping of A problems solved in lockstep: their validated warm starts
(:class:`WarmStarts`) and their best-so-far, evaluations and traces (:class:`Progress`).

The population base (:mod:`swarmpc.optimizers.population`) records every tell here, so an
algorithm never updates a best itself; IPOPT reports its solves through the same record.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import StateError
from swarmpc.optimizers.base import OptimizeResult
from swarmpc.optimizers.box import Bounds, Boxes, readonly

__all__ = ["Progress", "WarmStarts", "check_warm_start"]


def check_warm_start(warm_start: ArrayLike | None, bounds: Bounds) -> np.ndarray | None:
    """Validate a warm start, shape (D,); finite, clipped into the box, read-only copy."""
    if warm_start is None:
        return None
    w = np.asarray(warm_start, dtype=float)
    if w.shape != (bounds.dim,):
        raise StateError(f"warm start must have shape ({bounds.dim},), got {w.shape}")
    if not np.isfinite(w).all():
        raise StateError("warm start must be finite")
    return readonly(bounds.clip(w))


@dataclass(frozen=True, eq=False)
class WarmStarts:
    """Validated warm starts of A problems.

    Attributes
    ----------
    points
        Clipped warm starts, shape (A, D); rows without one hold the centre of their box.
    given
        Which problems have one, shape (A,), bool.
    """

    points: np.ndarray
    given: np.ndarray

    @classmethod
    def of(
        cls, warm_starts: Sequence[np.ndarray | None] | np.ndarray | None, boxes: Boxes
    ) -> WarmStarts:
        """Validate ``None`` or one entry (D,) or ``None`` per problem."""
        rows: list[np.ndarray | None] = (
            [None] * boxes.count if warm_starts is None else list(warm_starts)
        )
        if len(rows) != boxes.count:
            raise StateError(f"warm_starts: expected {boxes.count} rows, got {len(rows)}")
        checked = [check_warm_start(w, b) for w, b in zip(rows, boxes.bounds, strict=True)]
        points = np.stack(
            [b.center if w is None else w for w, b in zip(checked, boxes.bounds, strict=True)]
        )
        given = np.array([w is not None for w in checked])
        return cls(readonly(points), readonly(given))

    def insert(self, batch: np.ndarray, row: int = -1) -> None:
        """Put each given warm start in row ``row`` of its problem's batch (A, B, D)."""
        if self.given.all():
            batch[:, row] = self.points
        elif self.given.any():
            batch[self.given, row] = self.points[self.given]


@dataclass(frozen=True, eq=False)
class Progress:
    """Iteration, evaluations, best-so-far and trace of A problems solved in lockstep.

    Attributes
    ----------
    best_x
        Best point so far of each problem, shape (A, D); where ``found`` is false, nothing was
        told nor given as warm start and the row is the centre of the box.
    best_cost
        Their costs, shape (A,) (``inf`` while nothing finite was seen).
    found
        Whether ``best_x`` holds a told point or a warm start, shape (A,).
    iteration
        Iterations told so far; -1 until the initial batch has been told.
    evaluations
        Rows told so far, per problem.
    trace
        Best costs (A,) after the initial batch and after each iteration.
    """

    best_x: np.ndarray
    best_cost: np.ndarray
    found: np.ndarray
    iteration: int = -1
    evaluations: int = 0
    trace: tuple[np.ndarray, ...] = ()

    @classmethod
    def start(cls, warm: WarmStarts) -> Progress:
        """Nothing told yet; the warm starts (if any) are the best points."""
        count = warm.given.shape[0]
        return cls(warm.points, readonly(np.full(count, np.inf)), warm.given)

    def record(self, candidates: np.ndarray, costs: np.ndarray) -> Progress:
        """Progress after telling sanitized ``costs`` (A, B) of ``candidates`` (A, B, D)."""
        rows = np.arange(costs.shape[0])
        i = np.argmin(costs, axis=1)
        f = costs[rows, i]
        better = (f < self.best_cost) | ~self.found
        if better.all():
            best_x, best_cost = candidates[rows, i], f
        elif better.any():
            best_x = np.where(better[:, None], candidates[rows, i], self.best_x)
            best_cost = np.where(better, f, self.best_cost)
        else:
            best_x, best_cost = self.best_x, self.best_cost
        return self.advanced(best_x, best_cost, int(costs.shape[1]))

    def advanced(self, best_x: np.ndarray, best_cost: np.ndarray, rows: int) -> Progress:
        """Progress after a round of ``rows`` per problem whose bests ``best_x`` (A, D) and
        ``best_cost`` (A,) are known (found by :meth:`record` or by a compiled tell)."""
        best_cost = readonly(best_cost)
        return Progress(
            best_x=readonly(best_x),
            best_cost=best_cost,
            found=self.found if self.iteration >= 0 else readonly(np.ones_like(self.found)),
            iteration=self.iteration + 1,
            evaluations=self.evaluations + rows,
            trace=(*self.trace, best_cost),
        )

    def finished(
        self, best_x: np.ndarray, best_cost: np.ndarray, trace: np.ndarray, rows: int
    ) -> Progress:
        """Progress after ``trace.shape[0]`` more rounds told by a compiled loop, ``rows``
        per problem in all: ``trace`` (T, A) their best costs, ``best_x`` (A, D) and
        ``best_cost`` (A,) the bests after the last; what :meth:`advanced` T times gives."""
        rounds = int(trace.shape[0])
        if rounds == 0:
            return self
        trace = readonly(trace)
        return Progress(
            best_x=readonly(best_x),
            best_cost=readonly(best_cost),
            found=readonly(np.ones_like(self.found)),  # every round told points
            iteration=self.iteration + rounds,
            evaluations=self.evaluations + rows,
            trace=(*self.trace, *trace),
        )

    def results(
        self,
        boxes: Boxes,
        evaluations: Sequence[int] | None = None,
        stop_reasons: Sequence[str] | None = None,
    ) -> list[OptimizeResult]:
        """One result per problem; ``evaluations`` and ``stop_reasons`` (one per problem)
        replace the rows told and ``"iterations"``."""
        count = self.best_cost.shape[0]
        traces = np.stack(self.trace, axis=1) if self.trace else np.zeros((count, 0))
        results = []
        for a, box in enumerate(boxes.bounds):
            results.append(
                OptimizeResult(
                    x=self.best_x[a] if self.found[a] else box.center,
                    cost=float(self.best_cost[a]),
                    evaluations=self.evaluations if evaluations is None else evaluations[a],
                    trace=readonly(traces[a].copy()),
                    iterations=max(traces.shape[1] - 1, 0),
                    stop_reason="iterations" if stop_reasons is None else stop_reasons[a],
                )
            )
        return results
