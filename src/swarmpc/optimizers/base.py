"""The optimizer interface: the result record, the batched ask/tell protocol and the drivers.

The ask/tell split with explicit, immutable state follows evosax (Lange, "evosax: JAX-based
evolution strategies", GECCO 2023 Companion, doi:10.1145/3583133.3590733); the single driver
written once for all optimizers follows pycma (Hansen et al., "CMA-ES/pycma",
doi:10.5281/zenodo.2559634).

An optimizer never owns the objective, and it always solves a batch of A problems in lockstep:
it hands out candidates ``(A, B, D)`` with ``ask_many``, receives their costs ``(A, B)`` with
``tell_many``, says when it is ``done`` and gives one :class:`OptimizeResult` per problem. A
single problem is a batch of one over the same code (``init``, ``ask`` and ``tell`` below, and
:func:`minimize`). Invariants of every optimizer here: candidates lie inside the box; the
best-so-far never gets worse; NaN and infinite costs count as ``+inf`` and so never become the
best; a warm start is evaluated in the first batch, so a solve never returns anything worse.
Every problem draws from its own generator, so problem a of a batch gets what it would get
alone.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Protocol, TypeGuard, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.errors import StateError
from swarmpc.optimizers.box import Bounds, Boxes, readonly

__all__ = [
    "Bounds",
    "Boxes",
    "CompiledObjective",
    "OptimizeResult",
    "Optimizer",
    "Rngs",
    "WarmRows",
    "minimize",
    "minimize_many",
    "offers_compiled",
    "readonly",
    "run",
]

StateT = TypeVar("StateT")
Rngs = Sequence[np.random.Generator]
"""One generator per problem."""
WarmRows = Sequence[np.ndarray | None] | None
"""``None``, or one warm start (D,) or ``None`` per problem."""


@runtime_checkable
class CompiledObjective(Protocol):
    """An objective that also offers its compiled kernel, for an optimizer whose whole solve can
    run in one compiled call (``fuses``; :class:`swarmpc.cost.kernel.KernelObjective`)."""

    def fused(self, candidates: int, dim: int, rounds: int) -> Any:
        """The kernel's records for a compiled loop of ``rounds`` batches (A, candidates, dim)."""
        ...


def offers_compiled(objective: object) -> TypeGuard[CompiledObjective]:
    """``isinstance(objective, CompiledObjective)``, as the protocol's check decides it (it
    has a callable ``fused``), without that check's cost (about 40 µs a call, in Python's
    typing module: 3 % of an Example 1 run, asked twice per step)."""
    return callable(getattr(objective, "fused", None))


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """Outcome of one solve.

    Attributes
    ----------
    x
        Best point found, shape (D,), inside the box.
    cost
        Its cost; ``inf`` if no evaluated cost was finite.
    evaluations
        Number of objective evaluations (rows) used.
    trace
        Best cost after the initial batch and after each iteration, shape (iterations + 1,);
        non-increasing.
    iterations
        Iterations performed after the initial batch.
    stop_reason
        Why the solve stopped, e.g. ``"iterations"`` (budget used up).
    """

    x: np.ndarray
    cost: float
    evaluations: int
    trace: np.ndarray
    iterations: int
    stop_reason: str


class Optimizer(ABC, Generic[StateT]):
    """Batched ask/tell optimizer over boxes, with an explicit immutable state ``StateT``.

    The first ``ask_many`` after ``init_many`` returns the initial batch (with the warm starts
    in it), then one ``ask_many`` per iteration; each must be followed by a ``tell_many`` with
    the costs of the same candidates before the next.

    Attributes
    ----------
    name
        Registered name, e.g. ``"cgwo"``.
    population_size
        P, the population size.
    iterations
        Iterations after the initial batch.
    requires_problem, fuses
        Capabilities, see below; the drivers read them, never the optimizer's type.
    """

    name: str = ""
    population_size: int
    iterations: int
    requires_problem: ClassVar[bool] = False
    """Whether ``init_many`` needs each problem in symbolic form (``problems=``, IPOPT) besides
    the values of the objective; the MPC layer's ``ProblemSolver`` seam provides them."""
    fuses: ClassVar[bool] = False
    """Whether :meth:`finish` may end a solve in one compiled call when the objective is a
    :class:`CompiledObjective`; :func:`run` offers it such an objective only if so."""

    @abstractmethod
    def init_many(self, boxes: Boxes, rngs: Rngs, warm_starts: WarmRows = None) -> StateT:
        """Start A solves, one generator and warm start (or ``None``) per problem."""

    @abstractmethod
    def ask_many(self, state: StateT) -> tuple[StateT, np.ndarray]:
        """Next batches of all problems, shape (A, B, D), inside their boxes (read-only)."""

    @abstractmethod
    def tell_many(self, state: StateT, candidates: np.ndarray, costs: ArrayLike) -> StateT:
        """Costs (A, B) of the batches (A, B, D) just asked for."""

    @abstractmethod
    def done(self, state: StateT) -> bool:
        """Whether the solves are finished (they finish together)."""

    @abstractmethod
    def results(self, state: StateT) -> list[OptimizeResult]:
        """One result per problem, in order (also of a solve stopped early)."""

    def finish(self, state: StateT, objective: Callable[[np.ndarray], ArrayLike]) -> StateT | None:
        """From a state whose batch was just asked for (not told), the state at the end of the
        solve, reached without returning to Python between rounds, if this optimizer and
        ``objective`` allow it (a compiled loop that gives what the ask/tell loop of
        :func:`run` gives); ``None`` otherwise (the default)."""
        return None

    # One problem: a batch of one, over the same code.
    def init(
        self, bounds: Bounds, rng: np.random.Generator, warm_start: ArrayLike | None = None
    ) -> StateT:
        """Start one solve; ``warm_start`` has shape (D,) (clipped into the box)."""
        start = None if warm_start is None else np.asarray(warm_start)
        return self.init_many(bounds.stacked, (rng,), (start,))

    def ask(self, state: StateT) -> tuple[StateT, np.ndarray]:
        """The next batch of a single solve, shape (B, D)."""
        state, batch = self.ask_many(state)
        return state, batch[0]

    def tell(self, state: StateT, candidates: np.ndarray, costs: ArrayLike) -> StateT:
        """Costs (B,) of a single solve's batch (B, D)."""
        x = np.asarray(candidates, dtype=float)
        return self.tell_many(state, x[None], np.asarray(costs, dtype=float)[None])

    def result(self, state: StateT) -> OptimizeResult:
        """The result of a single solve."""
        return self.results(state)[0]


def _checked_costs(objective: Callable[[np.ndarray], ArrayLike], x: np.ndarray) -> np.ndarray:
    costs = np.asarray(objective(x), dtype=float)
    if costs.shape != x.shape[:2]:
        raise StateError(f"objective must return shape {x.shape[:2]}, got {costs.shape}")
    return costs


def run(
    optimizer: Optimizer[StateT],
    state: StateT,
    objective: Callable[[np.ndarray], ArrayLike],
) -> list[OptimizeResult]:
    """Drive a started solve to its end: ask, evaluate ``objective`` (A, B, D) -> (A, B), tell;
    or, when the optimizer ``fuses`` and the objective is a :class:`CompiledObjective`, the rest
    in one compiled call (:meth:`Optimizer.finish`) if the optimizer takes it."""
    fusable = optimizer.fuses and offers_compiled(objective)
    while not optimizer.done(state):
        state, candidates = optimizer.ask_many(state)
        finished = optimizer.finish(state, objective) if fusable else None
        if finished is not None:
            state = finished
            break
        state = optimizer.tell_many(state, candidates, _checked_costs(objective, candidates))
    return optimizer.results(state)


def minimize(
    optimizer: Optimizer[StateT],
    objective: Callable[[np.ndarray], ArrayLike],
    bounds: Bounds,
    rng: np.random.Generator,
    warm_start: np.ndarray | None = None,
) -> OptimizeResult:
    """Minimize ``objective`` over ``bounds`` with ``optimizer``: :func:`minimize_many` of one.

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

    def one(x: np.ndarray) -> np.ndarray:
        return np.asarray(objective(x[0]), dtype=float)[None]

    return minimize_many(optimizer, one, bounds, [rng], [warm_start])[0]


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
    optimizer: Optimizer[StateT],
    objective: Callable[[np.ndarray], ArrayLike],
    bounds: Bounds | Sequence[Bounds],
    rngs: Sequence[np.random.Generator],
    warm_starts: np.ndarray | Sequence[np.ndarray | None] | None = None,
) -> list[OptimizeResult]:
    """Solve A independent problems in lockstep, with one objective call per round.

    The result of problem a is that of ``minimize(optimizer, f_a, bounds[a], rngs[a],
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
    if isinstance(bounds, Bounds):
        boxes = bounds.stacked if count == 1 else Boxes.of([bounds] * count)
    else:
        if len(bounds) != count:
            raise StateError(f"bounds: expected 1 or {count} boxes, got {len(bounds)}")
        boxes = Boxes.of(bounds)
    state = optimizer.init_many(boxes, rngs, _per_problem(warm_starts, count))
    return run(optimizer, state, objective)
