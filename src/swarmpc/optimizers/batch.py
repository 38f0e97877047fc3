"""Bookkeeping of A problems solved in lockstep by one population optimizer.

:func:`~swarmpc.optimizers.base.minimize_many` solves the local problems of all agents of a step
together. The population optimizers do that with one batched state whose arrays carry a leading
agent axis A, so that each round is a handful of array operations over (A, B, D) instead of A
separate ask/tell calls on (B, D). Every agent keeps its own random generator and draws exactly
what a solo solve would draw, in the same order, so agent a's result is identical, bit for bit,
to ``minimize(optimizer, f_a, bounds[a], rngs[a], warm_starts[a])``.

This module holds the batched counterpart of :class:`~swarmpc.optimizers.population.Progress`
and the helpers the algorithms share: warm starts and per-agent draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.errors import StateError
from swarmpc.optimizers.box import Boxes, readonly
from swarmpc.optimizers.population import Progress, check_warm_start
from swarmpc.optimizers.result import OptimizeResult

__all__ = ["BatchProgress", "WarmStarts", "Workspace", "draw", "scratch"]


class Workspace:
    """Scratch arrays reused from round to round of one batched solve.

    They hold temporaries only (draws, intermediate moves, chaotic iterates), never anything a
    state or a result keeps, so reusing them changes no value. Fresh arrays of hundreds of
    kilobytes (A = 30 and up) cost page faults on every round; reused ones stay in the cache.
    A state and the states derived from it share one workspace, so they must not be asked from
    several threads at once.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def array(self, name: str, shape: tuple[int, ...], dtype: type = float) -> np.ndarray:
        """The scratch array ``name`` with this shape and dtype (contents undefined)."""
        a = self._arrays.get(name)
        if a is None or a.shape != shape or a.dtype != dtype:
            a = self._arrays[name] = np.empty(shape, dtype)
        return a


def scratch(
    work: Workspace | None, name: str, shape: tuple[int, ...], dtype: type = float
) -> np.ndarray:
    """``work.array(name, shape, dtype)``, or a new array without a workspace."""
    return np.empty(shape, dtype) if work is None else work.array(name, shape, dtype)


def draw(
    rngs: Sequence[np.random.Generator], shape: tuple[int, ...], out: np.ndarray | None = None
) -> np.ndarray:
    """U(0, 1) draws, shape (A, *shape): row a is ``rngs[a].random(shape)``, the same numbers.

    Written to ``out`` (C-contiguous, that shape) if given.
    """
    if out is None:
        out = np.empty((len(rngs), *shape))
    for rng, row in zip(rngs, out, strict=True):
        rng.random(out=row)
    return out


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
        """Validate ``None`` or one entry (D,) or ``None`` per problem, as a solo init would."""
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

    def insert_last(self, batch: np.ndarray) -> None:
        """Put each given warm start in the last row of its problem's batch (A, B, D)."""
        if self.given.all():
            batch[:, -1] = self.points
        elif self.given.any():
            batch[self.given, -1] = self.points[self.given]


@dataclass(frozen=True, eq=False)
class BatchProgress:
    """:class:`~swarmpc.optimizers.population.Progress` of A problems in lockstep.

    Attributes
    ----------
    iteration
        Iterations told so far; -1 until the initial batch has been told.
    evaluations
        Rows told so far, per problem.
    best_x
        Best point so far of each problem, shape (A, D); where ``found`` is false, nothing was
        told nor given as warm start and the row is the centre of the box.
    best_cost
        Their costs, shape (A,) (``inf`` while nothing finite was seen).
    found
        Whether ``best_x`` holds a told point or a warm start, shape (A,).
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
    def start(cls, warm: WarmStarts) -> BatchProgress:
        """Nothing told yet; the warm starts (if any) are the best points."""
        count = warm.given.shape[0]
        return cls(warm.points, readonly(np.full(count, np.inf)), warm.given)

    def record(self, candidates: np.ndarray, costs: np.ndarray) -> BatchProgress:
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
        best_cost = readonly(best_cost)
        return BatchProgress(
            best_x=readonly(best_x),
            best_cost=best_cost,
            found=self.found if self.iteration >= 0 else readonly(np.ones_like(self.found)),
            iteration=self.iteration + 1,
            evaluations=self.evaluations + int(costs.shape[1]),
            trace=(*self.trace, best_cost),
        )

    def advanced(self, best_x: np.ndarray, best_cost: np.ndarray, rows: int) -> BatchProgress:
        """Progress after a round of ``rows`` per problem whose bests were found elsewhere
        (a compiled tell); ``best_x`` (A, D), ``best_cost`` (A,)."""
        best_cost = readonly(best_cost)
        return BatchProgress(
            best_x=readonly(best_x),
            best_cost=best_cost,
            found=self.found if self.iteration >= 0 else readonly(np.ones_like(self.found)),
            iteration=self.iteration + 1,
            evaluations=self.evaluations + rows,
            trace=(*self.trace, best_cost),
        )

    def agent(self, a: int) -> Progress:
        """The solo progress of problem a."""
        return Progress(
            iteration=self.iteration,
            evaluations=self.evaluations,
            best_x=self.best_x[a] if self.found[a] else None,
            best_cost=float(self.best_cost[a]),
            trace=tuple(float(t[a]) for t in self.trace),
        )

    def traces(self) -> np.ndarray:
        """All traces, shape (A, k + 1)."""
        if not self.trace:
            return np.zeros((self.best_cost.shape[0], 0))
        return np.stack(self.trace, axis=1)

    def results(self, boxes: Boxes) -> list[OptimizeResult]:
        """One result per problem, as :func:`~swarmpc.optimizers.base.result_of` would give."""
        traces = self.traces()
        results = []
        for a, box in enumerate(boxes.bounds):
            x = self.best_x[a] if self.found[a] else box.center
            results.append(
                OptimizeResult(
                    x=x,
                    cost=float(self.best_cost[a]),
                    evaluations=self.evaluations,
                    trace=readonly(traces[a].copy()),
                    iterations=max(traces.shape[1] - 1, 0),
                    stop_reason="iterations",
                )
            )
        return results
