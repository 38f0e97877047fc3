"""The optimizer interface: box bounds, ask/tell protocol, results and the two drivers.

The ask/tell split with explicit, immutable state follows evosax (Lange, "evosax: JAX-based
evolution strategies", GECCO 2023 Companion, doi:10.1145/3583133.3590733); the single
``minimize`` driver written once for all optimizers follows pycma (Hansen et al., "CMA-ES/pycma",
doi:10.5281/zenodo.2559634).

An optimizer never owns the objective. It hands out a batch of candidates ``(B, D)`` with
``ask``, receives their costs ``(B,)`` with ``tell``, and says when it is ``done``. Invariants of
every optimizer here: candidates lie inside the box; the best-so-far never gets worse; NaN and
infinite costs count as ``+inf`` and so never become the best; a warm start is evaluated in the
first batch, so a solve never returns anything worse than it.

An optimizer may also solve A problems in lockstep from one batched state
(:class:`BatchOptimizer`: ``init_many``, ``ask_many``, ``tell_many`` over arrays with a leading
agent axis); :func:`minimize_many` then uses it, which gives the same results as A solo solves
with a fraction of the per-call overhead (the population optimizers do this, see
:mod:`~swarmpc.optimizers.batch`).

The box lives in :mod:`~swarmpc.optimizers.box`, the result record in
:mod:`~swarmpc.optimizers.result` and the shared machinery of the population optimizers in
:mod:`~swarmpc.optimizers.population`; all are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import StateError
from swarmpc.optimizers.box import Bounds, Boxes, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    Progress,
    check_choice,
    check_count,
    check_real,
    check_warm_start,
    sanitize_costs,
    uniform_population,
)
from swarmpc.optimizers.result import OptimizeResult

__all__ = [
    "BatchOptimizer",
    "Bounds",
    "Boxes",
    "OptimizeResult",
    "Optimizer",
    "PopulationOptimizer",
    "Progress",
    "check_choice",
    "check_count",
    "check_real",
    "check_warm_start",
    "minimize",
    "minimize_many",
    "readonly",
    "result_of",
    "sanitize_costs",
    "uniform_population",
]

StateT = TypeVar("StateT")
BatchT = TypeVar("BatchT")


@runtime_checkable
class Optimizer(Protocol[StateT]):
    """Ask/tell optimizer over a box, with an explicit immutable state of type ``StateT``.

    The first ``ask`` after ``init`` returns the initial batch (with the warm start in it), then
    one ``ask`` per iteration; each ``ask`` must be followed by a ``tell`` with the costs of the
    same candidates before the next. An optimizer may also define ``stop_reason(state) -> str``;
    :func:`minimize` reports ``"iterations"`` otherwise.

    Attributes
    ----------
    name
        Registered name, e.g. ``"cgwo"``.
    population_size
        P, the population size.
    iterations
        Iterations after the initial batch.
    """

    name: str
    population_size: int
    iterations: int

    def init(
        self,
        bounds: Bounds,
        rng: np.random.Generator,
        warm_start: np.ndarray | None = None,
    ) -> StateT:
        """Start a solve; ``warm_start`` has shape (D,) (clipped into the box)."""
        ...

    def ask(self, state: StateT) -> tuple[StateT, np.ndarray]:
        """Next batch of candidates, shape (B, D), inside the box (read-only)."""
        ...

    def tell(self, state: StateT, candidates: np.ndarray, costs: ArrayLike) -> StateT:
        """Costs ``(B,)`` of the batch ``(B, D)`` just asked for."""
        ...

    def done(self, state: StateT) -> bool:
        """Whether the solve is finished."""
        ...

    def best(self, state: StateT) -> tuple[np.ndarray, float]:
        """Best point so far, shape (D,), and its cost."""
        ...

    def evaluations(self, state: StateT) -> int:
        """Objective evaluations told so far."""
        ...

    def trace(self, state: StateT) -> np.ndarray:
        """Best cost after the initial batch and after each iteration so far, shape (k + 1,)."""
        ...


@runtime_checkable
class BatchOptimizer(Protocol[BatchT]):
    """An optimizer that can also solve A problems in lockstep from one batched state.

    Problem a of the batch must give exactly what a solo solve (``init``, ``ask``, ``tell``) with
    ``boxes.bounds[a]``, ``rngs[a]`` and ``warm_starts[a]`` gives; the problems finish together.
    Batches are (A, B, D), costs (A, B).
    """

    def init_many(
        self,
        boxes: Boxes,
        rngs: Sequence[np.random.Generator],
        warm_starts: Sequence[np.ndarray | None] | None = None,
    ) -> BatchT:
        """Start A solves; ``warm_starts`` holds one entry (D,) or ``None`` per problem."""
        ...

    def ask_many(self, state: BatchT) -> tuple[BatchT, np.ndarray]:
        """Next batches of all problems, shape (A, B, D), inside their boxes (read-only)."""
        ...

    def tell_many(self, state: BatchT, candidates: np.ndarray, costs: ArrayLike) -> BatchT:
        """Costs (A, B) of the batches (A, B, D) just asked for."""
        ...

    def done_many(self, state: BatchT) -> bool:
        """Whether the solves are finished."""
        ...

    def results_many(self, state: BatchT) -> list[OptimizeResult]:
        """One result per problem, in order."""
        ...


def result_of(optimizer: Optimizer[Any], state: Any) -> OptimizeResult:
    """Freeze the outcome of a finished (or stopped) solve into an :class:`OptimizeResult`."""
    x, cost = optimizer.best(state)
    trace = optimizer.trace(state)
    reason_of: Callable[[Any], str] | None = getattr(optimizer, "stop_reason", None)
    return OptimizeResult(
        x=x,
        cost=float(cost),
        evaluations=optimizer.evaluations(state),
        trace=readonly(trace),
        iterations=max(int(trace.shape[0]) - 1, 0),
        stop_reason=reason_of(state) if reason_of is not None else "iterations",
    )


def minimize(
    optimizer: Optimizer[Any],
    objective: Callable[[np.ndarray], ArrayLike],
    bounds: Bounds,
    rng: np.random.Generator,
    warm_start: np.ndarray | None = None,
) -> OptimizeResult:
    """Minimize ``objective`` over ``bounds`` with ``optimizer``.

    Parameters
    ----------
    optimizer
        Any :class:`Optimizer`.
    objective
        Vectorised cost ``f(X (B, D)) -> (B,)``. ``X`` is read-only.
    bounds
        The box, dimension D.
    rng
        Source of every random draw of the solve (used in place).
    warm_start
        Optional candidate, shape (D,), evaluated in the first batch.

    Returns
    -------
    OptimizeResult
    """
    state = optimizer.init(bounds, rng, warm_start)
    while not optimizer.done(state):
        state, candidates = optimizer.ask(state)
        state = optimizer.tell(state, candidates, objective(candidates))
    return result_of(optimizer, state)


def _per_problem(
    warm_starts: np.ndarray | Sequence[np.ndarray | None] | None, count: int
) -> list[np.ndarray | None]:
    if warm_starts is None:
        return [None] * count
    if isinstance(warm_starts, np.ndarray) and warm_starts.ndim != 2:
        raise StateError(f"warm_starts must have shape (A, D), got {warm_starts.shape}")
    rows = list(warm_starts)
    if len(rows) != count:
        raise StateError(f"warm_starts: expected {count} rows, got {len(rows)}")
    return rows


def minimize_many(
    optimizer: Optimizer[Any],
    objective: Callable[[np.ndarray], ArrayLike],
    bounds: Bounds | Sequence[Bounds],
    rngs: Sequence[np.random.Generator],
    warm_starts: np.ndarray | Sequence[np.ndarray | None] | None = None,
) -> list[OptimizeResult]:
    """Solve A independent problems in lockstep, with one objective call per round.

    The result of problem a is identical to ``minimize(optimizer, f_a, bounds[a], rngs[a],
    warm_starts[a])``, provided the objective treats rows independently.

    Parameters
    ----------
    optimizer
        Any :class:`Optimizer`; the same settings for all problems.
    objective
        ``f(X (A, B, D)) -> (A, B)``: row ``X[a]`` holds candidates of problem a. ``X`` is a new
        array each round, and may be read-only.
    bounds
        One box shared by all problems, or one per problem (all of the same dimension D).
    rngs
        One generator per problem, A in all; distinct objects for independent streams.
    warm_starts
        ``None``, an array (A, D), or a sequence of A entries each (D,) or ``None``.

    Returns
    -------
    list of OptimizeResult
        One per problem, in order.
    """
    count = len(rngs)
    if count == 0:
        return []
    boxes = [bounds] * count if isinstance(bounds, Bounds) else list(bounds)
    if len(boxes) != count:
        raise StateError(f"bounds: expected 1 or {count} boxes, got {len(boxes)}")
    if len({b.dim for b in boxes}) != 1:
        raise StateError("bounds: all problems must have the same dimension")
    starts = _per_problem(warm_starts, count)
    if isinstance(optimizer, BatchOptimizer):
        return _minimize_batched(optimizer, objective, Boxes.of(boxes), rngs, starts)
    return _minimize_lockstep(optimizer, objective, boxes, rngs, starts)


def _checked_costs(objective: Callable[[np.ndarray], ArrayLike], x: np.ndarray) -> np.ndarray:
    costs = np.asarray(objective(x), dtype=float)
    if costs.shape != x.shape[:2]:
        raise StateError(f"objective must return shape {x.shape[:2]}, got {costs.shape}")
    return costs


def _minimize_batched(
    optimizer: BatchOptimizer[Any],
    objective: Callable[[np.ndarray], ArrayLike],
    boxes: Boxes,
    rngs: Sequence[np.random.Generator],
    starts: list[np.ndarray | None],
) -> list[OptimizeResult]:
    state = optimizer.init_many(boxes, rngs, starts)
    while not optimizer.done_many(state):
        state, candidates = optimizer.ask_many(state)
        state = optimizer.tell_many(state, candidates, _checked_costs(objective, candidates))
    return optimizer.results_many(state)


def _minimize_lockstep(
    optimizer: Optimizer[Any],
    objective: Callable[[np.ndarray], ArrayLike],
    boxes: list[Bounds],
    rngs: Sequence[np.random.Generator],
    starts: list[np.ndarray | None],
) -> list[OptimizeResult]:
    """A solo ask/tell per problem and round, their batches stacked for one objective call."""
    count = len(rngs)
    states = [optimizer.init(b, r, w) for b, r, w in zip(boxes, rngs, starts, strict=True)]
    while True:
        active = [i for i, s in enumerate(states) if not optimizer.done(s)]
        if not active:
            break
        batches: dict[int, np.ndarray] = {}
        for i in active:
            states[i], batches[i] = optimizer.ask(states[i])
        sizes = {x.shape[0] for x in batches.values()}
        if len(active) == count and len(sizes) == 1:
            stacked = np.stack([batches[i] for i in range(count)])
        else:
            stacked = _padded(batches, states, optimizer, count, max(sizes))
        costs = _checked_costs(objective, stacked)
        for i in active:
            size = batches[i].shape[0]
            states[i] = optimizer.tell(states[i], batches[i], costs[i, :size])
    return [result_of(optimizer, s) for s in states]


def _padded(
    batches: dict[int, np.ndarray],
    states: list[Any],
    optimizer: Optimizer[Any],
    count: int,
    size: int,
) -> np.ndarray:
    """Stack batches of unequal sizes (or with finished problems) into (A, size, D).

    Missing rows repeat a point of the same problem that is inside its box; their costs are
    thrown away.
    """
    rows = []
    for i in range(count):
        batch = batches.get(i)
        if batch is None:
            batch = optimizer.best(states[i])[0][None, :]
        fill = np.repeat(batch[-1:], size - batch.shape[0], axis=0)
        rows.append(np.concatenate((batch, fill)))
    return np.stack(rows)
